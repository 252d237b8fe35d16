"""The model's stated version: what a shipped calibration surface was simulated with.

A surface (:mod:`bearing_ros.analysis.calibration.surface`) records :data:`MODEL_VERSION` and the
hash of the code it was made by; at run time a surface of another model version is refused (the
curves would be another model's). Bump it with any change that moves simulated records (the
equations, the integrator, a default of the rig), then rebuild the shipped surface (``bearing-ros
calibrate``, docs/monitor.md says how); the slow test ``test_surface_slice`` rebuilds a slice of
the shipped surface and fails when the code moved it without a bump.
"""

MODEL_VERSION = 1
