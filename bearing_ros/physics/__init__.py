"""The physics: bearing geometry and contact, the 6-DOF model, its oracle and its fast solvers.

``bearing`` (geometry, kinematics, Hertz, ISO classes), ``model`` (the equations), ``reference``
(SciPy oracle), ``kernels`` (a package: the compiled right-hand side and time stepping, their
state), ``integrator`` (the streaming solver around them), ``batch`` (many cases on all cores),
``warm`` (the kernels loaded alike in every process).
May import NumPy, SciPy, numba and :mod:`bearing_ros.config`, :mod:`bearing_ros.limits`,
:mod:`bearing_ros.defaults`; nothing else of the package.
"""

from __future__ import annotations

from pathlib import Path

_HERE = Path(__file__).resolve().parent

KERNEL_SOURCES: tuple[str, ...] = tuple(
    f"physics/kernels/{path.name}" for path in sorted((_HERE / "kernels").glob("*.py")))
"""The files of the compiled kernels (relative to the package), every module of
:mod:`bearing_ros.physics.kernels`."""

SIMULATION_SOURCES: tuple[str, ...] = ("physics/bearing.py", "physics/model.py",
                                       *KERNEL_SOURCES, "physics/integrator.py",
                                       "physics/batch.py")
"""Source files (relative to the package) a simulated signal's values depend on: those whose
hash keys a calibration curve or a dataset shard list these first."""
