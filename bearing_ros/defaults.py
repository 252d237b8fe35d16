"""Default values that several layers share, in one place: the stream's sample rate, the
monitor's window and hop, the spectra's segment, the simulator's chunk.

Pure Python; it imports nothing, so every layer may read it. A default that only one module uses
stays in that module (a dataclass field or a keyword default); one that two or more use lives
here and they import it.
"""

from __future__ import annotations

FS_HZ = 25600.0
"""Output sample rate of the simulator and the rate the monitor assumes before metadata, Hz."""

WINDOW_S = 1.0
"""Length of the monitor's analysis window, s."""

HOP_S = 0.25
"""Time between the monitor's updates, s (the window is a whole number of hops)."""

SEGMENT_S = 0.125
"""Segment length of the Welch amplitude spectrum, s."""

CHUNK_S = 0.1
"""Duration of one published chunk of the simulator's stream, s."""
