"""The node parameters of the stream that the simulator and the monitor share: the sample rate
(:data:`bearing_ros.defaults.FS_HZ`) and those whose defaults are the integrator's own (noise,
slip, defect growth).

Apart from :mod:`.common` so that the recorder and the player, which simulate nothing, do not
load the integrator and numba with it (63 MiB of each process).
"""

from __future__ import annotations

import inspect

from ..defaults import FS_HZ
from ..physics.integrator import StreamingSimulator
from .common import ParamSpec

SIMULATOR_DEFAULTS = inspect.signature(StreamingSimulator).parameters
"""The integrator's own defaults (noise, slip, growth), which the node parameters take."""

FS_SPEC = ParamSpec.limited("fs_hz", FS_HZ)
NOISE_SPEC = ParamSpec.limited("noise_rms", float(SIMULATOR_DEFAULTS["noise_rms"].default))
"""The stream's parameters that simulator and monitor share (default, range, description)."""
