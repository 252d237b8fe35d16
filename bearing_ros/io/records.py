"""Signal records on disk: ``.npy``, ``.npz``, ``.csv`` and ``.wav`` read, ``.npz`` and ``.csv``
written.

A :class:`Record` holds the samples of one or both sensor axes and what the file says about
itself (sample rate, unit, metadata). :func:`write_record` writes what ``bearing-ros simulate``
makes: ``.npz`` with ``accel_m_s2`` (2, n), ``t_s``, ``fs_hz``, ``meta_json`` and (optional)
``speed_rpm`` (n,), the instantaneous shaft speed of every sample, or ``.csv`` with a ``# {json}``
metadata line, a header ``t_s,x_r_m_s2,y_r_m_s2[,speed_rpm]`` and one row per sample.
:func:`read_record` reads those and plain files of other tools (one 1-D ``.npy`` array, a
header-less or headed CSV, a mono or two-channel WAV: integer PCM as a fraction of full scale).
Integer samples carry no physical unit (:attr:`Record.raw`) until the user gives one.
:func:`to_si` turns samples into m/s^2.
"""

from __future__ import annotations

import json
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Mapping

import numpy as np

from .files import replacing
from .stream import CHANNELS

STANDARD_GRAVITY = 9.80665
"""m/s^2 per g."""
UNITS = {"m/s^2": 1.0, "g": STANDARD_GRAVITY}
SUFFIXES = (".npy", ".npz", ".csv", ".wav")
"""Signal files :func:`read_record` reads (logs are :mod:`bearing_ros.io.mcap`'s)."""
WRITE_SUFFIXES = (".npz", ".csv")
"""Signal files :func:`write_record` writes."""
SPEED_FIELD = "speed_rpm"
"""Name of the per-sample shaft speed (rev/min) in ``.npz`` and ``.csv`` records."""


@dataclass
class Record:
    """Samples of both axes where the file has them, and what the file says about itself.

    ``raw`` is the samples' unit when they carry no physical one: integer PCM read as a fraction
    of full scale (``"full scale (16-bit PCM)"``), integer arrays as counts (``"counts
    (int16)"``). Only a scale the user gives (``--scale``, ``--units``) makes them accelerations.
    """

    channels: dict[str, np.ndarray]
    fs_hz: float | None = None
    units: str | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    raw: str = ""
    speed_rpm: np.ndarray | None = None
    """Shaft speed of every sample, rev/min, where the file has it (a ``speed_rpm`` field)."""


def _counts(arrays: Any) -> str:
    """``raw`` of integer samples (counts of an ADC or a PCM file), '' for floats."""
    kinds = {np.asarray(a).dtype for a in arrays}
    integer = sorted(str(k) for k in kinds if np.issubdtype(k, np.integer))
    return f"counts ({', '.join(integer)})" if integer else ""


MAX_RECORD_BYTES = 1 << 28
"""The most a record file may hold, on disk and decoded, bytes (256 MiB: 16.7 million samples of
both axes in float64, 11 min at 25.6 kHz). A record is read whole and its analysis takes a few
times that again; a longer recording is a log (read chunk by chunk) or cut into records. Checked
before anything is read: a file's size, and what an ``.npy`` header or an ``.npz`` member says
it holds."""


def _load(path: Path, loader: Any) -> Any:
    try:
        return loader(path)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        if "allow_pickle" in reason:  # NumPy took the bytes for a pickle: say what the file is not
            reason = f"not a NumPy {path.suffix} file"
        reason = reason.splitlines()[0] if reason else repr(exc)
        raise ValueError(f"{path}: cannot read ({reason})") from exc


def _meta_from(value: Any) -> dict[str, Any]:
    try:
        data = json.loads(str(value))
    except json.JSONDecodeError:
        return {}
    return data if isinstance(data, dict) else {}


def _claimed_bytes(handle: IO[bytes]) -> tuple[int, str]:
    """What the ``.npy`` header at ``handle`` says its array holds: bytes, and ``shape dtype``.

    Raises:
        ValueError: for a header that is not an NPY 1.0 or 2.0 header of numbers.
    """
    try:
        version = np.lib.format.read_magic(handle)
    except ValueError:
        raise ValueError("not a NumPy .npy file") from None
    read = {(1, 0): np.lib.format.read_array_header_1_0,
            (2, 0): np.lib.format.read_array_header_2_0}.get(version)
    if read is None:
        raise ValueError(f"NPY format {version[0]}.{version[1]} (this reader reads 1.0 and 2.0)")
    shape, _, dtype = read(handle)
    if dtype.hasobject:
        raise ValueError("an array of Python objects, not numbers")
    return math.prod(shape) * dtype.itemsize, f"{shape} {dtype}"


def _refuse_size(claimed: int, what: str, holds: int | None = None) -> None:
    """Raises ValueError when an array claims more than :data:`MAX_RECORD_BYTES` or, given
    ``holds``, other than the bytes that hold it."""
    if claimed > MAX_RECORD_BYTES:
        raise ValueError(f"{what} claims {claimed} bytes, over the {MAX_RECORD_BYTES} a record "
                         "may hold")
    if holds is not None and claimed != holds:
        raise ValueError(f"{what} claims {claimed} bytes of data, the file holds {holds}")


def _check_npy(path: Path) -> None:
    """Refuse an ``.npy`` whose header claims more than the file holds or a record may hold."""
    with path.open("rb") as handle:
        claimed, what = _claimed_bytes(handle)
        holds = path.stat().st_size - handle.tell()
    _refuse_size(claimed, f"its header ({what})", holds)


def _check_npz(path: Path) -> None:
    """Refuse an ``.npz`` whose members, by their sizes in the archive and their ``.npy``
    headers, hold more than a record may, or whose headers disagree with the archive."""
    total = 0
    if not zipfile.is_zipfile(path):
        raise ValueError("not a NumPy .npz file")
    with zipfile.ZipFile(path) as archive:
        for info in archive.infolist():
            total += info.file_size
            _refuse_size(total, f"the archive (up to {info.filename})")
            if info.filename.endswith(".npy"):
                with archive.open(info) as member:
                    try:
                        claimed, what = _claimed_bytes(member)
                    except ValueError as exc:
                        raise ValueError(f"{info.filename}: {exc}") from None
                    _refuse_size(claimed, f"{info.filename} ({what})",
                                 info.file_size - member.tell())


def read_npy(path: Path) -> Record:
    _load(path, _check_npy)
    data = _load(path, lambda p: np.load(p, allow_pickle=False))
    if not isinstance(data, np.ndarray) or data.ndim != 1:
        raise ValueError(f"{path}: expected one 1-D array, got shape {np.shape(data)}")
    return Record({"": data}, raw=_counts([data]))


def read_npz(path: Path) -> Record:
    _load(path, _check_npz)
    with _load(path, lambda p: np.load(p, allow_pickle=False)) as data:
        arrays = {k: data[k] for k in data.files}
    meta: dict[str, Any] = {}
    for key in ("meta_json", "meta"):
        if key in arrays:
            meta = _meta_from(arrays.pop(key))
    channels = {name: arrays[name] for name in CHANNELS if name in arrays}
    for key in ("accel_m_s2", "accel"):
        if not channels and key in arrays:
            if arrays[key].ndim != 2 or arrays[key].shape[0] != len(CHANNELS):
                raise ValueError(f"{path}: {key!r} has shape {arrays[key].shape}, expected "
                                 f"({len(CHANNELS)}, n)")
            channels = dict(zip(CHANNELS, arrays[key]))
    if not channels:
        raise ValueError(f"{path}: no 'accel_m_s2' (2, n) array or x/y arrays in the archive; "
                         f"found {', '.join(sorted(arrays)) or 'nothing'}")
    fs = float(arrays["fs_hz"]) if "fs_hz" in arrays and arrays["fs_hz"].size == 1 \
        else float_or_none(meta.get("fs_hz"))
    speed = arrays.get(SPEED_FIELD)
    return Record(channels, fs, _units_of(meta), meta, raw=_counts(channels.values()),
                  speed_rpm=None if speed is None else np.asarray(speed, float))


def _units_of(meta: dict[str, Any]) -> str | None:
    """The samples' unit in ``bearing-ros simulate`` metadata (``units: {accel: m/s^2}``)."""
    units = meta.get("units")
    return units.get("accel") if isinstance(units, dict) else units


CSV_SEPARATORS = (",", ";", "\t")
"""Column separators a CSV may use; with ``;`` a decimal comma is read too (``1,5;2,25``)."""


def _csv_fields(line: str, separator: str) -> list[str]:
    fields = [f.strip() for f in line.split(separator)]
    return [f.replace(",", ".") for f in fields] if separator == ";" else fields


def _numbers(fields: list[str]) -> list[float] | None:
    try:
        return [float(f) for f in fields]
    except ValueError:
        return None


TIME_COLUMNS = ("t", "time")
"""Names of a CSV's time column (also with a unit: ``t_s``, ``time_s``, ``time_ms``; any case):
its steps give the sample rate where the metadata does not."""


def read_csv(path: Path) -> Record:
    """A CSV of samples: ``#`` lines are comments (one may hold JSON metadata or ``key=value``
    pairs), the first other line may be a header (a line that is not all numbers; ``nan`` and
    ``inf`` are numbers), every later line is a row of numbers. Columns are separated by ``,``,
    ``;`` (then a decimal comma is read too) or a tab."""
    text = _load(path, lambda p: p.read_text(encoding="utf-8"))
    meta: dict[str, Any] = {}
    lines: list[tuple[int, str]] = []
    for number, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if line.startswith("#"):
            body = line[1:].strip()
            meta.update(_meta_from(body) or dict(
                (k.strip(), v.strip()) for k, v in
                (part.split("=", 1) for part in body.split() if "=" in part)))
        elif line:
            lines.append((number, line))
    if not lines:
        raise ValueError(f"{path}: no data rows")
    separator = next((sep for sep in CSV_SEPARATORS[1:] if sep in lines[0][1]), ",")
    header: list[str] | None = None
    if _numbers(_csv_fields(lines[0][1], separator)) is None:
        header = [h.lower() for h in _csv_fields(lines[0][1], separator)]
        lines = lines[1:]
    rows = []
    for number, line in lines:
        row = _numbers(_csv_fields(line, separator))
        if row is None:
            raise ValueError(f"{path}: line {number} is not a row of numbers: {line[:40]!r}")
        if rows and len(row) != len(rows[0]):
            raise ValueError(f"{path}: line {number} has {len(row)} columns, the rows before "
                             f"{len(rows[0])}")
        rows.append(row)
    if not rows:
        raise ValueError(f"{path}: no data rows")
    values = np.array(rows, dtype=float)
    if header is not None and len(header) != values.shape[1]:
        raise ValueError(f"{path}: header has {len(header)} columns, rows have {values.shape[1]}")
    names = header or [""] * values.shape[1]
    channels = {}
    for name in CHANNELS:
        cols = [i for i, h in enumerate(names) if h == name or h.startswith(name + "_")]
        if cols:
            channels[name] = values[:, cols[0]]
    fs = float_or_none(meta.get("fs_hz"))
    time_cols = [i for i, h in enumerate(names) if h in TIME_COLUMNS
                 or h.startswith(tuple(f"{t}_" for t in TIME_COLUMNS))]
    if fs is None and time_cols and values.shape[0] > 1:
        step = np.diff(values[:, time_cols[0]])
        fs = float(1.0 / step.mean()) if np.all(step > 0) else None
    speed_cols = [i for i, h in enumerate(names) if h == SPEED_FIELD]
    speed = values[:, speed_cols[0]] if speed_cols else None
    if not channels:
        data_cols = [i for i in range(values.shape[1]) if i not in time_cols + speed_cols]
        if len(data_cols) != 1:
            what = f"header {', '.join(header)}" if header else "no header"
            raise ValueError(
                f"{path}: {len(data_cols)} data columns and none named x or y ({what}); name "
                f"them in a header line (t_s,x_r_m_s2,y_r_m_s2) or give one column"
                + ("" if header or separator == ";" else
                   "; if ',' is the decimal mark, separate the columns with ';'"))
        channels = {"": values[:, data_cols[0]]}
    return Record(channels, fs, _units_of(meta), meta, speed_rpm=speed)


def float_or_none(value: Any) -> float | None:
    try:
        return None if value is None else float(value)
    except (TypeError, ValueError):
        return None


def read_wav(path: Path) -> Record:
    """A mono or two-channel WAV. Integer PCM is read as a fraction of full scale (-1 to 1;
    8-bit WAV is unsigned) and marked ``raw``: the file does not say what full scale is in
    m/s^2. Float WAV samples are taken as they are."""
    from scipy.io import wavfile

    fs, data = _load(path, wavfile.read)
    raw = ""
    if np.issubdtype(data.dtype, np.integer):
        info = np.iinfo(data.dtype)
        offset = 0 if info.min < 0 else (info.max + 1) // 2  # 8-bit WAV is unsigned
        data = (data.astype(float) - offset) / (info.max + 1 - offset)
        raw = f"full scale ({info.bits}-bit PCM)"
    data = np.asarray(data, dtype=float)
    if data.ndim == 1:
        return Record({"": data}, float(fs), raw=raw)
    if data.ndim == 2 and data.shape[1] == len(CHANNELS):
        return Record(dict(zip(CHANNELS, data.T)), float(fs), raw=raw)
    raise ValueError(f"{path}: expected a mono or two-channel WAV, got {data.shape[1]} channels")


READERS = {".npy": read_npy, ".npz": read_npz, ".csv": read_csv, ".wav": read_wav}


def read_record(path: Path) -> Record:
    """The samples and self-description of a signal file.

    Raises:
        ValueError: for a missing or unreadable file, an unknown suffix, a bad layout, or more
            than :data:`MAX_RECORD_BYTES` (said by the file's size or an array's header).
    """
    suffix = path.suffix.lower()
    if suffix not in READERS:
        raise ValueError(f"{path}: unknown file type {suffix!r}; expected one of "
                         f"{', '.join(SUFFIXES)}")
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    size = path.stat().st_size
    if size > MAX_RECORD_BYTES:
        raise ValueError(f"{path}: {size} bytes, over the {MAX_RECORD_BYTES} a record may hold "
                         "(a longer recording is read as a log, or cut into records)")
    return READERS[suffix](path)


def select_channel(record: Record, channel: str, path: Path) -> np.ndarray:
    if "" in record.channels:
        return record.channels[""]
    if channel not in record.channels:
        raise ValueError(f"{path}: no {channel!r} axis; it has "
                         f"{', '.join(sorted(record.channels))}")
    return record.channels[channel]


def to_si(x: np.ndarray, units: str | None, scale: float, path: Path) -> np.ndarray:
    """``x`` in m/s^2: times ``scale``, then the unit's factor (m/s^2 when None)."""
    unit = units or "m/s^2"
    if unit not in UNITS:
        raise ValueError(f"{path}: unknown unit {unit!r}; pass --units ({', '.join(UNITS)})")
    return np.asarray(x, dtype=float) * (scale * UNITS[unit])


def write_record(path: Path, accel_m_s2: np.ndarray, fs_hz: float, meta: Mapping[str, Any],
                 speed_rpm: np.ndarray | None = None) -> None:
    """Write both axes (2, n), m/s^2, with their metadata (and the shaft speed of every sample,
    rev/min, when given) to ``.npz`` or ``.csv``.

    The file is written whole or not at all, never through a link (a link at ``path`` is
    replaced, its target untouched: :func:`~bearing_ros.io.files.replacing`).

    Raises:
        ValueError: for another suffix or a speed of another length, or naming the file when it
            cannot be written.
    """
    suffix = path.suffix.lower()
    if suffix not in WRITE_SUFFIXES:
        raise ValueError(f"output must end in {' or '.join(WRITE_SUFFIXES)}, got {path.name!r}")
    if speed_rpm is not None and np.shape(speed_rpm) != (accel_m_s2.shape[1],):
        raise ValueError(f"speed_rpm must hold one value per sample ({accel_m_s2.shape[1]}), "
                         f"got shape {np.shape(speed_rpm)}")
    t = np.arange(accel_m_s2.shape[1]) / fs_hz
    extra = {} if speed_rpm is None else {SPEED_FIELD: np.asarray(speed_rpm, float)}
    try:
        with replacing(path) as handle:  # whole or not at all; a link at the name replaced
            if suffix == ".npz":
                np.savez(handle, accel_m_s2=accel_m_s2, t_s=t, fs_hz=fs_hz,
                         meta_json=json.dumps(meta), **extra)
            else:
                header = "# " + json.dumps(meta) + "\nt_s,x_r_m_s2,y_r_m_s2" + "".join(
                    "," + name for name in extra)
                np.savetxt(handle, np.column_stack([t, accel_m_s2.T, *extra.values()]),
                           delimiter=",", header=header, comments="", fmt="%.9g",
                           encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"cannot write {path}: {exc.strerror}") from exc
