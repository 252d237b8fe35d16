"""The speed channel: the shaft speed a source measures, sent beside its vibration chunks.

Pure NumPy, no ROS. A source that measures the shaft speed sends it one value per sample
(rev/min), in chunks placed by the same first sample as the vibration chunks (:meth:`~
bearing_ros.analysis.stream_monitor.StreamMonitor.speed`); a vibration chunk whose speed has come
is analysed with it, so that a window whose speed varies by more than ``family_slip``
is judged over shaft angle (:func:`~bearing_ros.analysis.diagnostics.analyze`) and without a
clearance. Once a source has sent a speed, and for the first chunk of a stream (whether the
source sends one is not known yet), a chunk that comes before its speed waits for it until the
next chunk (the two topics are not ordered against each other: a recorder may log them either way
round, and the replay must judge as the live monitor did). A chunk whose speed does not come
counts as of unknown speed, and a window holding one is judged at the nominal speed of the facts.
At most :data:`SPEED_CHUNKS_KEPT` speed chunks wait.
"""

from __future__ import annotations

import numpy as np

SPEED_CHUNKS_KEPT = 64
"""Speed chunks kept waiting for their vibration chunks (the oldest go first)."""


class SpeedChannel:
    """The speed chunks that came and wait for their vibration chunks, by first sample."""

    def __init__(self) -> None:
        self._speeds: dict[int, np.ndarray] = {}  # first sample -> shaft speed, rev/min
        self.sent = False
        """Whether the source sends a speed channel (a well-formed speed chunk came)."""

    def add(self, first_sample: int, speed_rpm: np.ndarray) -> None:
        """Keep the shaft speed of the samples from ``first_sample`` on, rev/min.

        Raises:
            ValueError: for a speed that is empty, not finite or negative (nothing is kept).
        """
        rpm = np.asarray(speed_rpm, dtype=float).ravel()
        if rpm.size == 0 or not np.all(np.isfinite(rpm)) or rpm.min() < 0:
            raise ValueError(f"skipping a speed chunk at sample {first_sample} that is empty, "
                             "not finite or negative")
        self._speeds[int(first_sample)] = rpm
        self.sent = True
        while len(self._speeds) > SPEED_CHUNKS_KEPT:
            del self._speeds[min(self._speeds)]

    def awaited(self, first_sample: int, stream_start: bool) -> bool:
        """Whether the chunk at ``first_sample`` is to wait for its speed: it has not come, and
        the source sends one (or, at a stream's start, may)."""
        return (self.sent or stream_start) and first_sample not in self._speeds

    def take(self, first_sample: int, n: int) -> np.ndarray | None:
        """The shaft speed of the ``n`` samples from ``first_sample`` on, rev/s, when it came
        (None otherwise); older speeds are dropped."""
        for first in [f for f in self._speeds if f < first_sample]:
            del self._speeds[first]
        rpm = self._speeds.pop(first_sample, None)
        return None if rpm is None or rpm.size != n else rpm / 60.0
