"""Clearance calibration: the model's indicators over clearance, for a bank of rigs the real one
may be, at one operating point or over a surface of them.

Pure NumPy/SciPy, no ROS. Signals are sensor acceleration in m/s^2 (the unit of the model); the
clearance is in micrometres.

**The bank** (:mod:`~.prior`, :mod:`~.bank`). A rig is never the model exactly: its sensor gain,
housing and contact damping, housing mass, the load it really carries and the spall width are
known only within priors (:data:`PRIOR`; any numeric rig-file parameter can be a coordinate).
A bank holds, for ``M`` draws from that prior (the same draws at every operating point and
condition) and clearance nodes 0-150 um every 10 um, the indicators of
:data:`CLEARANCE_INDICATORS` (``rms`` as its logarithm) of simulated records
(``gain x acceleration + noise``). A window is judged by the mixture over the draws
(:class:`Mixture`): its clearance posterior, the interval the union of the central 95 % and the
95 % profile over the draws, no estimate where no draw explains it. This replaces linearised
nuisance columns, which cannot carry a rig off in several quantities at once (research issue 22:
the gain moves the "gain-free" indicators through the signal-to-noise ratio, a healthy bearing
is quiet or rattling, the indicators depend on the rig erratically).

**The surface** (:mod:`~.surface`, :mod:`~.build`): banks over a grid of speed x load nodes,
built ahead on a Dask cluster (``bearing-ros calibrate -o FILE``) and interpolated (load in
``c / delta0(F)``, speed linearly); a :class:`Calibrator` given one judges the points inside it
without simulating. None is committed (generated data): without one, each point's banks are
simulated on demand.

**A baseline** (:mod:`~.baseline`): a window at a known clearance weights the draws by how well
each explains it; those weights apply at every point and condition.

A :class:`Calibrator` gives the mixture of a point: from its surface when the point is inside,
else from banks simulated on demand and kept in its store (:mod:`~.store`: memory, or disk
shared between processes), keyed by :func:`calibration_key` (the point, the settings, a hash of
every source file the banks depend on and the library versions).

**Modules**, in the order they import each other (each only those before it):

- :mod:`~.prior`: :class:`Coordinate`, :data:`PRIOR`, :func:`~.prior.draw_rigs`;
- :mod:`~.settings`: :class:`OperatingPoint`, :class:`CalibrationSettings`,
  :data:`EXACT_RIG`, :data:`CLEARANCE_INDICATORS`;
- :mod:`~.key`: :data:`CURVE_MODULES`, :func:`source_files`, :func:`source_hash`,
  :func:`calibration_key`;
- :mod:`~.bank`: :func:`~.bank.simulate_node`, :class:`Bank`, :class:`Mixture`,
  :class:`Judgement`, :func:`indicator_vector`, :func:`window_indicators`,
  :func:`record_windows`;
- :mod:`~.store`: :class:`~.store.MemoryStore`, :class:`~.store.DiskStore`,
  :func:`~.store.open_store` (not re-exported: import them from the module; the default
  directory is :mod:`bearing_ros.cache`'s);
- :mod:`~.baseline`: :class:`Baseline`, :func:`baseline_from`, :func:`draws_key`;
- :mod:`~.surface`: :class:`Surface`, :class:`SurfaceError`;
- :mod:`~.build`: :func:`~.build.build_surface` (Dask; not re-exported);
- :mod:`~.calibrator`: :class:`Calibrator`, :class:`CalibrationProgress`.
"""

from .bank import Bank, Judgement, Mixture, indicator_vector, record_windows, window_indicators
from .baseline import Baseline, baseline_from, draws_key
from .calibrator import CalibrationProgress, Calibrator, open_calibrator
from .key import CURVE_MODULES, calibration_key, source_files, source_hash
from .prior import PRIOR, Coordinate
from .settings import (BANKED_CONDITIONS, CLEARANCE_INDICATORS, EXACT_RIG, CalibrationSettings,
                       OperatingPoint)
from .surface import Surface, SurfaceError

__all__ = ["BANKED_CONDITIONS", "CLEARANCE_INDICATORS", "CURVE_MODULES", "EXACT_RIG", "PRIOR",
           "Bank", "Baseline", "CalibrationProgress", "CalibrationSettings", "Calibrator",
           "Coordinate", "Judgement", "Mixture", "OperatingPoint", "Surface", "SurfaceError",
           "baseline_from", "calibration_key", "draws_key", "indicator_vector", "open_calibrator",
           "record_windows", "source_files", "source_hash", "window_indicators"]
