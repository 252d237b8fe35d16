"""The node parameters whose defaults are the integrator's own (sample rate, noise, slip, defect
growth), shared by the simulator and the monitor.

Apart from :mod:`.common` so that the recorder and the player, which simulate nothing, do not
load the integrator and numba with it (63 MiB of each process).
"""

from __future__ import annotations

import inspect

from ..physics.integrator import StreamingSimulator
from .common import ParamSpec

SIMULATOR_DEFAULTS = inspect.signature(StreamingSimulator).parameters
"""The integrator's own defaults (sample rate, noise, slip), which the node parameters take."""

FS_SPEC = ParamSpec.limited("fs_hz", float(SIMULATOR_DEFAULTS["fs_hz"].default))
NOISE_SPEC = ParamSpec.limited("noise_rms", float(SIMULATOR_DEFAULTS["noise_rms"].default))
"""The stream's parameters that simulator and monitor share (default, range, description)."""
