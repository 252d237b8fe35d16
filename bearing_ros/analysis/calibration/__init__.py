"""Clearance calibration: indicator-versus-clearance curves simulated with the model.

Pure NumPy/SciPy, no ROS. Signals are sensor acceleration in m/s^2 (the unit of the model); the
clearance is in micrometres.

For one operating point (:class:`OperatingPoint`: bearing, speed, load, sample rate, defect size,
sensor noise, channel, window) and one condition (normal, outer, inner), the batch integrator
simulates a grid of clearances (:class:`CalibrationSettings`, 0-150 um in 5 um steps), and every
window of every case gives the indicators of :data:`CLEARANCE_INDICATORS` (``rms`` as its
logarithm). Per clearance the mean and the scatter over the windows and, pooled over all
clearances, the correlation of the indicators make a :class:`Curve`, interpolated (PCHIP,
shape-preserving) onto a 0.5 um grid. The scatter is pooled over neighbouring clearances,
includes half of each node's departure from the mean of its neighbours (what interpolation cannot
know between nodes) and is floored (:data:`SIGMA_FLOOR`).

**What the rig does not tell: nuisances.** The rig is never the model exactly. A curve also holds,
per clearance, how its mean moves when each quantity of :attr:`CalibrationSettings.nuisances` (load,
housing and contact damping, housing mass) moves by one prior standard deviation, up and down (two
columns each, so an effect that is not linear in the quantity is covered both ways): the difference
of a run with the quantity stepped (:class:`Nuisance`) from the nominal run, over the first
:data:`NUISANCE_WINDOWS` windows with the same noise (common random numbers, so the difference is
the effect, not the noise), divided by the prior standard deviations the step spans. The sensor's
gain moves ``log(rms)`` by ``log(gain)`` (the other indicators only through the signal-to-noise
ratio; :attr:`CalibrationSettings.gain_prior`, by default unknown). The clearance's likelihood is
marginalised over all of them in the linear-Gaussian approximation: at every clearance the
indicators' covariance is ``D R D + J J^T + g g^T`` (``D`` the scatter, ``R`` the correlation, ``J``
the nuisance columns, ``g`` the gain column), so a quantity the rig may differ in widens the
interval instead of moving a tight one. :meth:`Curve.cost` also gives the gain-free cost (the gain
unbounded: ``log(rms)`` dropped from the marginal), which a gain error changes only through the
signal-to-noise ratio: the fault decision uses it.

**The spall width** moves the fault curves far more than the clearance does, so it is no
linearised nuisance but a dimension of its own: a :class:`Surface` holds the curves of the spall
widths :data:`WIDTH_OFFSETS_MM` around the stated one (each a curve of the store; the nuisance
columns are the stated width's), linear in width between them, and the estimate profiles the
clearance over the width (and estimates the width).

**A baseline** (:class:`Baseline`, :meth:`Surface.baseline`): a window of the rig at a known
clearance gives the offset of its indicators from the surface there, which
:meth:`Surface.cost` carries to every clearance; the nuisance columns then only enter through
how they change the indicators between the baseline's clearance and another
(:mod:`bearing_ros.analysis.estimator` says how the estimate uses it).

A :class:`Calibrator` makes curves on demand and keeps them in the store it is given
(:mod:`~.store`: memory, or disk shared between processes), keyed by :func:`calibration_key`:
the operating point, the settings, a hash of every source file the curves depend on and the
versions of NumPy, SciPy and numba, so a code change never reuses a stale curve.

**Modules**, in the order they import each other (each only those before it):

- :mod:`~.settings`: :class:`OperatingPoint`, :class:`Nuisance`, :data:`NUISANCES`,
  :data:`GAIN_PRIOR`, :data:`WIDTH_OFFSETS_MM`, :data:`MIN_WIDTH_MM`,
  :class:`CalibrationSettings`, :data:`EXACT_RIG`, :data:`CLEARANCE_INDICATORS`;
- :mod:`~.key`: :data:`CURVE_MODULES`, :func:`source_files`, :func:`source_hash`,
  :func:`calibration_key`;
- :mod:`~.curve`: :class:`Curve` (and its ``.npz`` file), :func:`indicator_vector`,
  :data:`SIGMA_FLOOR`, :data:`POOL_NODES`, the covariance helpers;
- :mod:`~.store`: :class:`~.store.MemoryStore`, :class:`~.store.DiskStore`,
  :func:`~.store.open_store` (not re-exported here: import them from the module; the default
  directory is :mod:`bearing_ros.cache`'s);
- :mod:`~.baseline`: :class:`Baseline` (and its JSON file), :func:`baseline_point_key`,
  :data:`WIDTH_SHRINK_MM`;
- :mod:`~.surface`: :class:`Surface`, :data:`WIDTH_STEP_MM`;
- :mod:`~.simulate`: :func:`simulate_windows`, :func:`make_curve`, :data:`NUISANCE_WINDOWS`,
  :func:`window_indicators`, :func:`record_indicators`;
- :mod:`~.calibrator`: :class:`Calibrator`, :class:`CalibrationProgress`, :data:`RECENT_KEYS`.

The names above (the stores' aside) are re-exported here for the rest of the package
(``from bearing_ros.analysis.calibration import Calibrator``); the modules of this package import
each other directly.
"""

from .baseline import WIDTH_SHRINK_MM, Baseline, baseline_point_key
from .calibrator import RECENT_KEYS, CalibrationProgress, Calibrator
from .curve import POOL_NODES, SIGMA_FLOOR, Curve, indicator_vector
from .key import CURVE_MODULES, calibration_key, source_files, source_hash
from .settings import (CLEARANCE_INDICATORS, EXACT_RIG, GAIN_PRIOR, MIN_WIDTH_MM, NUISANCES,
                       WIDTH_OFFSETS_MM, CalibrationSettings, Nuisance, OperatingPoint)
from .simulate import (NUISANCE_WINDOWS, make_curve, record_indicators, simulate_windows,
                       window_indicators)
from .surface import WIDTH_STEP_MM, Surface

__all__ = ["CLEARANCE_INDICATORS", "CURVE_MODULES", "EXACT_RIG", "GAIN_PRIOR", "MIN_WIDTH_MM",
           "NUISANCES", "NUISANCE_WINDOWS", "POOL_NODES", "RECENT_KEYS", "SIGMA_FLOOR",
           "WIDTH_OFFSETS_MM", "WIDTH_SHRINK_MM", "WIDTH_STEP_MM", "Baseline",
           "CalibrationProgress", "CalibrationSettings", "Calibrator", "Curve", "Nuisance",
           "OperatingPoint", "Surface",
           "baseline_point_key", "calibration_key", "indicator_vector", "make_curve",
           "record_indicators", "simulate_windows", "source_files", "source_hash",
           "window_indicators"]
