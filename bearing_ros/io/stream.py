"""The vibration stream on the wire: chunk layout and stream metadata (no ROS import).

The simulator (or a real sensor driver) publishes two topics, both relative so that a namespace
applies to them:

``vibration`` (``std_msgs/Float64MultiArray``, reliable, keep-last :data:`VIBRATION_QOS_DEPTH`)
    One chunk of both sensor axes, row-major ``(2, n)``::

        layout.dim[0]  label "axis"                              size 2   stride 2 n
        layout.dim[1]  label "sample first=<F> seq=<S>"          size n   stride n
        layout.data_offset 0
        data           X_r''[0..n-1], then Y_r''[0..n-1], m/s^2

    ``F`` is the index of the chunk's first sample counted from the start of the stream (the
    sample clock: ``F / fs_hz`` s after the first sample) and ``S`` the chunk's sequence number
    (0, 1, 2, ...). A receiver finds a dropped chunk as a jump of ``S`` or a first sample other
    than the previous ``F + n``. Both are plain integers in the dimension label, so a generic tool
    still sees a 2 x n array.

``vibration/speed`` (``std_msgs/Float64MultiArray``, reliable, keep-last
:data:`VIBRATION_QOS_DEPTH`)
    The instantaneous shaft speed of every sample of the vibration chunk with the same first
    sample and sequence number, rev/min, published just before it: the same layout with one row,
    ``layout.dim[0]`` labelled ``"speed_rpm"`` of size 1 (:func:`speed_layout_dims`,
    :func:`parse_speed_chunk`). A receiver pairs the two by the first sample; a source without
    a speed channel does not publish it.

``vibration/meta`` (``std_msgs/String``, reliable, transient local, depth 1)
    One JSON object (:class:`StreamMeta`) with the sample rate, units, channel names, bearing
    geometry and operating conditions, re-sent whenever any of them changes and latched, so that
    a late subscriber and a replay of a recording get it. ``first_sample`` says from which sample
    index on the metadata holds, ``stream_id`` which run of the source it belongs to (a restarted
    source starts again at sample 0 with a new id) and ``continuous`` whether the signal runs on
    across ``first_sample``; ``rpm_profile`` the speed over the stream's sample clock
    (``T:RPM,...`` knots, s from sample 0; the speed is ``operating.rpm`` from the last on).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from ..limits import STREAM_META_LIMITS, shown

if TYPE_CHECKING:  # the physics loads when a metadata's bearing or operating point is asked for
    from ..physics.bearing import Bearing
    from ..physics.model import Operating

VIBRATION_TOPIC = "vibration"
META_TOPIC = "vibration/meta"
SPEED_TOPIC = "vibration/speed"
SPEED_LABEL = "speed_rpm"
"""Label of the speed chunk's row dimension."""
MAX_SPEED_RPM = 1e6
"""Largest speed a speed chunk may hold, rev/min (beyond it: a broken source)."""
VIBRATION_QOS_DEPTH = 50
"""Keep-last depth of the vibration topic: 5 s of 0.1 s chunks queued before a slow reader drops."""

META_FORMAT = "bearing_ros/vibration_meta/1"
MAX_META_CHARS = 65536
"""Longest stream metadata text taken (the simulator's is about 1 kB)."""
CHANNELS = ("x", "y")
CHANNEL_DESCRIPTIONS = ("X_r'': sensor acceleration, horizontal",
                        "Y_r'': sensor acceleration, vertical (load direction -y)")
UNITS = "m/s^2"
AXIS_LABEL = "axis"
_SAMPLE_LABEL = re.compile(r"sample first=(\d+) seq=(\d+)")

Dim = tuple[str, int, int]
"""One ``MultiArrayDimension`` as (label, size, stride)."""


MAX_ABS_M_S2 = 1e6
"""Largest sample magnitude a chunk may hold, m/s^2 (about 100 000 g, beyond any accelerometer);
larger values are a broken source, and their squares would overflow the analysis."""


class MalformedChunk(ValueError):
    """A vibration message that does not follow the layout; ``kind`` names the defect
    (``layout``, ``empty``, ``size``, ``nonfinite`` or ``range``) and ``sequence`` is the
    chunk's sequence number when its label could be read (else None)."""

    def __init__(self, kind: str, message: str, sequence: int | None = None) -> None:
        super().__init__(message)
        self.kind = kind
        self.sequence = sequence


@dataclass(frozen=True)
class Chunk:
    """One received chunk.

    Attributes:
        first_sample: stream index of the first sample.
        sequence: chunk sequence number.
        samples: (2, n) float64, m/s^2 (rows in :data:`CHANNELS` order); of a speed chunk
            (1, n), rev/min.
    """

    first_sample: int
    sequence: int
    samples: np.ndarray

    @property
    def n(self) -> int:
        return int(self.samples.shape[1])


def layout_dims(first_sample: int, sequence: int, n: int, label: str = AXIS_LABEL,
                rows: int = len(CHANNELS)) -> list[Dim]:
    """The two layout dimensions of a chunk of ``n`` samples per row (default: the vibration
    chunk's two axes)."""
    return [(label, rows, rows * n), (f"sample first={first_sample} seq={sequence}", n, n)]


def speed_layout_dims(first_sample: int, sequence: int, n: int) -> list[Dim]:
    """The layout of the speed chunk of the vibration chunk ``layout_dims(first_sample,
    sequence, n)``."""
    return layout_dims(first_sample, sequence, n, SPEED_LABEL, 1)


def parse_chunk(dims: Sequence[Dim], data_offset: int, data: Any) -> Chunk:
    """Check a message against the layout and return its samples.

    Args:
        dims: the layout dimensions as (label, size, stride).
        data_offset: ``layout.data_offset``.
        data: the ``data`` field (any buffer of float64, e.g. ``array.array('d')``).

    Raises:
        MalformedChunk: with ``kind`` ``"layout"``, ``"empty"``, ``"size"``, ``"nonfinite"`` or
            ``"range"`` (a sample beyond :data:`MAX_ABS_M_S2`).
    """
    return _parse_rows(dims, data_offset, data, AXIS_LABEL, len(CHANNELS), MAX_ABS_M_S2, "m/s^2")


def parse_speed_chunk(dims: Sequence[Dim], data_offset: int, data: Any) -> Chunk:
    """:func:`parse_chunk` for a ``vibration/speed`` message: ``samples`` (1, n), rev/min (a
    speed beyond :data:`MAX_SPEED_RPM` is ``"range"``)."""
    return _parse_rows(dims, data_offset, data, SPEED_LABEL, 1, MAX_SPEED_RPM, "rev/min")


def _parse_rows(dims: Sequence[Dim], data_offset: int, data: Any, label: str, rows: int,
                max_abs: float, unit: str) -> Chunk:
    if len(dims) != 2 or dims[0][0] != label or dims[0][1] != rows:
        raise MalformedChunk("layout", f"expected dims [{label!r} x {rows}, "
                                       f"'sample first=F seq=S' x n], got {list(dims)}")
    match = _SAMPLE_LABEL.fullmatch(dims[1][0])
    if match is None:
        raise MalformedChunk("layout", f"second dim label {dims[1][0]!r} is not "
                                       "'sample first=<int> seq=<int>'")
    n, sequence = dims[1][1], int(match.group(2))
    if data_offset != 0 or dims[0][2] != rows * n or dims[1][2] != n:
        raise MalformedChunk("layout", f"strides/offset do not describe a row-major {rows} x {n} "
                                       f"array: {list(dims)}, data_offset {data_offset}", sequence)
    values = np.frombuffer(data, dtype=np.float64) if not isinstance(data, np.ndarray) \
        else np.asarray(data, dtype=np.float64)
    if n == 0 or values.size == 0:
        raise MalformedChunk("empty", "chunk holds no samples", sequence)
    if values.size != rows * n:
        raise MalformedChunk("size", f"layout says {rows} x {n} values, data holds "
                                     f"{values.size}", sequence)
    low, high = float(values.min()), float(values.max())  # NaN propagates; no temporaries
    if not (math.isfinite(low) and math.isfinite(high)):
        raise MalformedChunk("nonfinite", "chunk holds NaN or infinite samples", sequence)
    if max(-low, high) > max_abs:
        raise MalformedChunk("range", f"chunk holds a sample of {max(-low, high):.3g} {unit}, "
                                      f"beyond the {max_abs:g} {unit} any sensor gives",
                             sequence)
    return Chunk(int(match.group(1)), sequence, values.reshape(rows, n))


@dataclass(frozen=True)
class StreamMeta:
    """What a receiver needs to interpret the stream (the JSON on ``vibration/meta``).

    Attributes:
        fs_hz: sample rate, Hz.
        bearing: the bearing geometry in catalogue units (``Bearing.as_dict_mm()``).
        operating: the operating and fault conditions (``Operating`` fields; for a simulator the
            truth, for a real sensor what is known).
        first_sample: the stream index from which this metadata holds.
        chunk_s: nominal chunk duration, s.
        source: ``"simulator"`` or the name of a sensor driver.
        stream_id: changes whenever the source restarts its sample clock.
        noise_rms: simulated sensor noise, m/s^2 (0 for none).
        seed: noise / slip seed, -1 for unseeded.
        continuous: False when the signal from ``first_sample`` on does not continue the one
            before it (the source restarted its model there, e.g. a new bearing or seed): a
            receiver must not analyse a window across that sample.
        rpm_profile: the shaft speed over the sample clock, ``T:RPM,...`` knots (s from sample
            0, linear between them, constant outside; '' for a constant ``operating.rpm``).
        defect_growth_mm_per_h: growth of the spall's width, mm per hour of running (0: none);
            ``operating.defect_width_mm`` is then the width in force at ``first_sample``, and the
            source re-sends the metadata as the width grows.
        units, channels, channel_descriptions: fixed by this format, carried for readers.
    """

    fs_hz: float
    bearing: dict[str, Any]
    operating: dict[str, Any]
    first_sample: int = 0
    chunk_s: float = 0.0
    source: str = "simulator"
    stream_id: str = ""
    noise_rms: float = 0.0
    seed: int = -1
    continuous: bool = True
    rpm_profile: str = ""
    defect_growth_mm_per_h: float = 0.0
    units: str = UNITS
    channels: tuple[str, ...] = CHANNELS
    channel_descriptions: tuple[str, ...] = CHANNEL_DESCRIPTIONS
    format: str = field(default=META_FORMAT)

    @classmethod
    def create(cls, fs_hz: float, bearing: Bearing, operating: Operating,
               **kwargs: Any) -> "StreamMeta":
        return cls(fs_hz=float(fs_hz), bearing=bearing.as_dict_mm(), operating=asdict(operating),
                   **kwargs)

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> "StreamMeta":
        """Parse and check the metadata JSON (:meth:`checked`).

        Raises:
            ValueError: one line, when it is not JSON of this format or a field is not
                allowed (naming the field).
        """
        if len(text) > MAX_META_CHARS:
            raise ValueError(f"stream metadata of {len(text)} characters, more than "
                             f"{MAX_META_CHARS}")
        try:
            data = json.loads(text)
        except (json.JSONDecodeError, ValueError) as exc:  # ValueError: a 5000-digit number
            raise ValueError(f"stream metadata is not JSON "
                             f"({getattr(exc, 'msg', 'a number too long')})") from exc
        if not isinstance(data, dict) or data.get("format") != META_FORMAT:
            raise ValueError(f"stream metadata is not of format {META_FORMAT!r}")
        known = set(cls.__dataclass_fields__)
        fields = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items() if k in known}
        try:
            meta = cls(**fields)
        except TypeError as exc:
            raise ValueError(f"stream metadata incomplete ({exc})") from exc
        return meta.checked()

    def checked(self) -> "StreamMeta":
        """The metadata itself when every field is one a receiver can take: the numbers in
        :data:`~bearing_ros.limits.STREAM_META_LIMITS` (a sample rate typed in kHz, 25.6, is
        refused here, not taken and every chunk then refused), the operating point an
        :class:`~bearing_ros.physics.model.Operating`, the speed profile a
        :class:`~bearing_ros.physics.speed.SpeedProfile`, the texts texts, the channels and
        units this format's. The bearing geometry is checked where it is built
        (:meth:`bearing_model`).

        Raises:
            ValueError: one line naming the field (its value cut by
                :func:`~bearing_ros.limits.shown`).
        """
        from ..physics.speed import SpeedProfile

        for name, limit in STREAM_META_LIMITS.items():
            limit.check(name, getattr(self, name))
        for name in ("stream_id", "source", "rpm_profile", "units"):
            if not isinstance(getattr(self, name), str):
                raise ValueError(f"{name} must be text, got {shown(getattr(self, name))}")
        if not isinstance(self.continuous, bool):
            raise ValueError(f"continuous must be true or false, got {shown(self.continuous)}")
        for name in ("bearing", "operating"):
            if not isinstance(getattr(self, name), dict):
                raise ValueError(f"{name} must be a mapping, got {shown(getattr(self, name))}")
        if self.channels != CHANNELS or self.units != UNITS:
            raise ValueError(f"stream channels {shown(self.channels)} in {shown(self.units)} "
                             f"are not {CHANNELS} in {UNITS!r}")
        try:
            self.operating_point()
        except (TypeError, ValueError) as exc:  # TypeError: a field of the wrong kind
            raise ValueError(f"operating: {exc}") from None
        if self.rpm_profile:
            try:
                SpeedProfile.parse(self.rpm_profile)
            except ValueError as exc:
                raise ValueError(f"rpm_profile: {exc}") from None
        return self

    def bearing_model(self) -> Bearing:
        """The :class:`Bearing` the metadata describes: the catalogue's own object when the
        geometry is the catalogue entry's (so that it compares equal, bit for bit)."""
        from ..physics.bearing import bearing_from_mapping, catalogue, get_bearing

        name = str(self.bearing.get("name", "stream"))
        if name in catalogue() and get_bearing(name).as_dict_mm() == self.bearing:
            return get_bearing(name)
        return bearing_from_mapping(name, {k: v for k, v in self.bearing.items() if k != "name"})

    def operating_point(self) -> Operating:
        """The :class:`Operating` the metadata describes (unknown fields ignored)."""
        from ..physics.model import Operating

        known = set(Operating.__dataclass_fields__)
        return Operating(**{k: v for k, v in self.operating.items() if k in known})
