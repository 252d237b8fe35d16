"""The compiled kernels of :mod:`bearing_ros.physics.integrator` and the state they advance.

The method is described in the integrator's docstring; this package holds its compiled parts
(numba, ``cache=True``, ``fastmath``, the kernels release the GIL), one concern a module:

* :mod:`.params`: the data layout, by name: the parameter vector (``P_*``, built by
  :func:`~.params.parameters`), the float and integer state (``F_*``, ``I_*``), the right-hand
  side's tuple of scalars (``R_*``);
* :mod:`.contact`: the right-hand side of :mod:`bearing_ros.physics.model`'s equations, written
  once as scalar functions inlined into every kernel (``inline="always"``): a ball's contact
  line, deflection and force, the sensor spring force and acceleration, the accelerations of
  shaft, housing and sensor; they take and return scalars only, so the scalar kernel passes one
  case's values and the lock-step kernel calls them per case inside its loops over the cases,
  which LLVM then vectorises;
* :mod:`.spall`: the ball's drop over the spall and the pass phase's breakpoints;
* :mod:`.surface`: the rig's terms (race surface profile, bearing force output), numba
  overloads that compile to nothing for the paper's model and to the kernel's rig variant for a
  rig;
* :mod:`.rk`: Butcher's RK6 tableau and one step;
* :mod:`.scalar`: the scalar kernel (RK6 steps split at the spall edges and pass boundaries,
  contact events located);
* :mod:`.block`: the lock-step kernel (a block of cases vectorised over the cases, a case whose
  step holds an event redone by the scalar kernel);
* :mod:`.state`: :class:`KernelState`, the arrays one case's kernels read and advance, and the
  calls :func:`integrate` and :func:`lockstep`;
* :mod:`.cache`: numba's cache of the kernels made fresh when any module of the package changes
  (registered here, before the kernels are defined).
"""

from __future__ import annotations

from . import cache

cache.register()

from .block import LOCKSTEP_LANES  # noqa: E402 (after the cache's registration)
from .params import MAX_BALLS  # noqa: E402
from .state import KernelState, integrate, lockstep, rig_arrays  # noqa: E402

__all__ = ["LOCKSTEP_LANES", "MAX_BALLS", "KernelState", "integrate", "lockstep", "rig_arrays"]
