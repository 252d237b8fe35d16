"""The physics: bearing geometry and contact, the 6-DOF model, its oracle and its fast solvers.

``bearing`` (geometry, kinematics, Hertz, ISO classes), ``model`` (the equations), ``reference``
(SciPy oracle), ``kernels`` (a package: the compiled right-hand side and time stepping, their
state), ``integrator`` (the streaming solver around them), ``batch`` (many cases on all cores),
``warm`` (the kernels loaded alike in every process).
May import NumPy, SciPy, numba and :mod:`bearing_ros.config`, :mod:`bearing_ros.limits`,
:mod:`bearing_ros.defaults`; nothing else of the package.
"""
