"""The facts a monitored stream states, which of them hold when, and how it is monitored.

Pure Python, no ROS. :class:`StreamFacts` are the operating facts the estimator takes (from the
stream's metadata, :class:`~bearing_ros.io.stream.StreamMeta`, or the user's parameters and
options); :class:`MonitorSettings` how the stream is monitored (the monitor node's parameters,
``bearing-ros analyze``'s options); :class:`MetadataRule` which metadata holds for a chunk.
:class:`~bearing_ros.analysis.stream_monitor.StreamMonitor` takes them.

**The metadata rule.** Stream metadata holds from its ``first_sample`` on, for the run of the
source it names (``stream_id``): a chunk is analysed with the latest metadata received whose
``first_sample`` is at or before the chunk's first sample. Metadata of another run waits until
that run starts (its sample clock back at 0). Every operating fact it states reaches the
estimator (sample rate, bearing incl. a custom geometry, speed, load, sensor noise, spall width
and depth). Without metadata (or with ``use_stream_meta`` off) the facts given at construction
hold.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..defaults import HOP_S, WINDOW_S
from ..io.stream import StreamMeta
from ..limits import LIMITS
from ..physics.bearing import Bearing
from ..physics.model import Operating
from ..physics.rig import Rig
from .diagnostics_config import DiagnosticsConfig


@dataclass(frozen=True)
class StreamFacts:
    """The operating facts a stream states (or the user gives), as the estimator takes them.

    Attributes:
        fs_hz: sample rate, Hz.
        bearing: the geometry.
        rpm: nominal shaft speed, rev/min (0: the machine stands).
        load_n: radial load, N.
        noise_rms: sensor noise, RMS m/s^2 (simulated into the calibration).
        defect_width_mm, defect_depth_mm: the spall size the fault curves assume, mm.
        source: where the facts come from (``metadata``, ``parameters``, ``options``); not
            compared.
    """

    fs_hz: float
    bearing: Bearing
    rpm: float
    load_n: float = Operating.load_n
    noise_rms: float = 0.0
    defect_width_mm: float = Operating.defect_width_mm
    defect_depth_mm: float = Operating.defect_depth_mm
    source: str = field(default="parameters", compare=False)

    @classmethod
    def from_meta(cls, meta: StreamMeta) -> "StreamFacts":
        """The facts of stream metadata (:meth:`~bearing_ros.io.stream.StreamMeta.checked`).

        Raises:
            ValueError: one line, for a field out of its range or of the wrong kind, or a
                geometry that does not make a bearing.
        """
        op = meta.checked().operating_point()
        return cls(float(meta.fs_hz), meta.bearing_model(), op.rpm, op.load_n,
                   float(meta.noise_rms), op.defect_width_mm, op.defect_depth_mm, "metadata")

    def describe(self) -> str:
        return (f"bearing {self.bearing.name}, {self.rpm:g} rpm, {self.load_n:g} N, fs "
                f"{self.fs_hz:g} Hz, noise {self.noise_rms:g} m/s^2, spall "
                f"{self.defect_width_mm:g} x {self.defect_depth_mm:g} mm")

    def changes_from(self, old: "StreamFacts") -> str:
        """The fields that differ from ``old``, e.g. ``rpm 1500 -> 1800``."""
        diffs = []
        for name in ("fs_hz", "rpm", "load_n", "noise_rms", "defect_width_mm",
                     "defect_depth_mm"):
            if getattr(self, name) != getattr(old, name):
                diffs.append(f"{name} {getattr(old, name):g} -> {getattr(self, name):g}")
        if self.bearing != old.bearing:
            diffs.append(f"bearing {old.bearing.name} -> {self.bearing.name}")
        return ", ".join(diffs)


@dataclass(frozen=True)
class MonitorSettings:
    """How the stream is monitored (the node's parameters, ``analyze``'s options).

    Attributes:
        window_s, hop_s: analysis window and update interval, s.
        channel: analysed axis (0 X, 1 Y).
        max_chunk_s: longest chunk accepted, s of data; a longer one is refused.
        hysteresis_updates: windows that must agree before a level moves without the interval's
            say (1: no hysteresis). With the default window and hop, the first and the fifth
            window share no sample.
        use_model: False for the fault lines alone (no calibration, no clearance).
        config: analysis settings.
        rig: the rig assumed (:mod:`bearing_ros.physics.rig`): its structure makes the curves,
            its sensor gain divides the samples.
    """

    window_s: float = WINDOW_S
    hop_s: float = HOP_S
    channel: int = 1
    max_chunk_s: float = 4.0
    hysteresis_updates: int = 5
    use_model: bool = True
    config: DiagnosticsConfig = DiagnosticsConfig()
    rig: Rig = Rig()

    def __post_init__(self) -> None:
        for name in ("window_s", "hop_s", "max_chunk_s", "hysteresis_updates"):
            LIMITS[name].check(name, getattr(self, name))


@dataclass
class _Pending:
    first_sample: int
    stream_id: str
    continuous: bool
    facts: StreamFacts


class MetadataRule:
    """The metadata received that does not hold yet, and the run in force (the rule: see the
    module docstring).

    Attributes:
        stream_id: the run of the source in force (None: none yet).
    """

    def __init__(self) -> None:
        self._pending: list[_Pending] = []
        self.stream_id: str | None = None

    def add(self, meta: StreamMeta, facts: StreamFacts) -> None:
        """Metadata received and its facts; it holds once a chunk of its run reaches its first
        sample. The current run's metadata and the newest other run's are kept, nothing
        older."""
        newest_other = meta.stream_id if meta.stream_id != self.stream_id else None
        self._pending = [p for p in self._pending
                         if p.stream_id in (self.stream_id, newest_other, meta.stream_id)]
        self._pending.append(_Pending(int(meta.first_sample), meta.stream_id,
                                      bool(meta.continuous), facts))

    def other_run_waits(self) -> bool:
        """Whether metadata of another run than the one in force waits."""
        return any(p.stream_id != self.stream_id for p in self._pending)

    def new_run(self) -> None:
        """A new run of the source starts: the current run's metadata is dropped, the newest
        other run's is the run in force (None: none waits)."""
        others = [p for p in self._pending if p.stream_id != self.stream_id]
        self._pending = others
        self.stream_id = others[-1].stream_id if others else None

    def peek(self, first_sample: int) -> StreamFacts | None:
        """The facts a chunk from ``first_sample`` on is sized by before it is placed: those
        of the latest metadata received (of any run kept) that holds from there on, None when
        none waits. A chunk refused by the facts in force can so be taken once metadata that
        fits it came."""
        applicable = [p for p in self._pending if p.first_sample <= first_sample]
        return applicable[-1].facts if applicable else None

    def take(self, first_sample: int) -> tuple[StreamFacts, bool] | None:
        """The facts of the latest metadata of the run that holds from ``first_sample`` on and
        whether the source ran on across it (no ``continuous: false`` after sample 0), taken off
        the waiting; None when no metadata waiting holds there."""
        applicable = [p for p in self._pending if p.first_sample <= first_sample
                      and (self.stream_id is None or p.stream_id == self.stream_id)]
        if not applicable:
            return None
        self._pending = [p for p in self._pending if p not in applicable]
        self.stream_id = applicable[-1].stream_id
        return applicable[-1].facts, all(p.continuous or p.first_sample == 0 for p in applicable)
