"""The model's stated version: what a calibration surface was simulated with.

A surface (:mod:`bearing_ros.analysis.calibration.surface`, built ahead by ``bearing-ros
calibrate``) records :data:`MODEL_VERSION` and the hash of the code it was made by; at run time a
surface of another model version is refused (its banks would be another model's). Bump it with
any change that moves simulated records (the equations, the integrator, a default of the rig),
and rebuild the surfaces kept (banks simulated on demand are keyed by the source hash and are
made again by themselves).
"""

MODEL_VERSION = 1
