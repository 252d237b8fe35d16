"""Folders of labelled real records: a ``manifest.csv`` beside the signal files, one row per
record, as ``../shared/data/cwru`` and ``hit_sm`` lay them out (a user's own folder works the
same way).

Columns: ``file`` (relative to the folder), ``record`` (a name), ``condition`` (one of
:data:`~bearing_ros.physics.model.CONDITIONS`), ``fs_hz``, ``rpm`` (the stated speed, rev/min),
``bearing`` (a name) and the faulted bearing's four datasheet numbers ``balls``,
``ball_diameter_mm``, ``pitch_diameter_mm``, ``contact_angle_deg`` (deg); optional:
``faulted_bearing`` (``drive end``, ``fan end``, ``none``, ...), ``channel`` (``DE``, ``FE``,
``vertical``, ...), ``units``, ``rig`` (rows are grouped by folder and rig), and any other
column (kept in :attr:`LabelledRecord.extra`). A row that cannot be read is a
:class:`RowProblem` naming the manifest and its line, and the other rows are still read; the
samples are read only when asked for (:meth:`LabelledRecord.samples`), never copied.

**Roles.** A record is counted as a ``target`` of its condition unless its ``channel`` is the
sensor of another bearing than the faulted one (``DE`` on a ``fan end`` fault): such a record
sees the fault from further away and is a ``cross`` record (own rows); a record the caller
excludes (``exclude``: ``record`` or ``folder:record``) is ``excluded``.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from ..physics.bearing import Bearing, BearingError, bearing_from_mapping
from ..physics.model import CONDITIONS
from .records import read_record, select_channel

MANIFEST = "manifest.csv"
REQUIRED_COLUMNS: tuple[str, ...] = ("file", "record", "condition", "fs_hz", "rpm", "bearing",
                                     "balls", "ball_diameter_mm", "pitch_diameter_mm",
                                     "contact_angle_deg")
KNOWN_COLUMNS: tuple[str, ...] = REQUIRED_COLUMNS + ("faulted_bearing", "channel", "units", "rig")
POSITIONS: dict[str, str] = {"DE": "drive end", "FE": "fan end", "NDE": "non-drive end"}
"""Channel names that are a bearing's sensor, and the bearing's position they name."""
ROLES: tuple[str, ...] = ("target", "cross", "excluded")


@dataclass(frozen=True)
class RowProblem:
    """A manifest row (``line``: 1-based line of ``manifest``) or file that could not be read."""

    manifest: Path
    line: int
    reason: str

    def __str__(self) -> str:
        return f"{self.manifest}:{self.line}: {self.reason}"


@dataclass(frozen=True)
class LabelledRecord:
    """One manifest row.

    Attributes:
        path: the signal file. folder: the folder's name. line: the row's line in the manifest.
        record: its name. condition: ``normal``, ``outer``, ``inner`` or ``ball``.
        fs_hz: the stated sample rate, Hz. rpm: the stated shaft speed, rev/min.
        bearing: the faulted (or, healthy, the measured) bearing's geometry.
        faulted: ``faulted_bearing`` ("" if absent). channel: ``channel`` ("" if absent).
        units: ``units`` ("" if absent). rig: ``rig``, else the folder's name.
        role: ``target``, ``cross`` or ``excluded`` (see the module docstring).
        extra: the row's other columns.
    """

    path: Path
    folder: str
    line: int
    record: str
    condition: str
    fs_hz: float
    rpm: float
    bearing: Bearing
    faulted: str = ""
    channel: str = ""
    units: str = ""
    rig: str = ""
    role: str = "target"
    extra: Mapping[str, str] = field(default_factory=dict)

    @property
    def key(self) -> str:
        """``folder:record:channel``, unique in a well-made folder."""
        return f"{self.folder}:{self.record}:{self.channel}"

    def samples(self) -> np.ndarray:
        """The record's samples in the file's units (1-D, float).

        Raises:
            ValueError: for a missing, unreadable or multi-channel file (naming it).
        """
        rec = read_record(self.path)
        if len(rec.channels) != 1:
            raise ValueError(f"{self.path}: {len(rec.channels)} channels; a labelled record "
                             "holds one")
        return np.asarray(select_channel(rec, next(iter(rec.channels)), self.path), dtype=float)


def role_of(condition: str, faulted: str, channel: str) -> str:
    """``cross`` where ``channel`` is the sensor of another bearing (:data:`POSITIONS`) than the
    ``faulted`` one of a faulty record, else ``target``."""
    position = POSITIONS.get(channel.strip().upper())
    if condition == "normal" or position is None:
        return "target"
    return "target" if faulted.strip().lower() == position else "cross"


def _number(row: Mapping[str, str], column: str, positive: bool = True) -> float:
    text = (row.get(column) or "").strip()
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{column} is not a number: {text[:40]!r}") from None
    if not np.isfinite(value) or (positive and value <= 0) or value < 0:
        raise ValueError(f"{column} must be {'positive' if positive else '>= 0'}: {text[:40]!r}")
    return value


def _row(folder: Path, line: int, row: Mapping[str, str | None], exclude: set[str]
         ) -> LabelledRecord:
    missing = [c for c in REQUIRED_COLUMNS if not (row.get(c) or "").strip()]
    if missing:
        raise ValueError(f"empty or missing {', '.join(missing)}")
    if None in row:  # csv.DictReader's key for fields beyond the header
        raise ValueError("more fields than the header has")
    condition = str(row["condition"]).strip().lower()
    if condition not in CONDITIONS:
        raise ValueError(f"condition {str(row['condition'])[:40]!r} is not one of "
                         f"{', '.join(CONDITIONS)}")
    file = Path(str(row["file"]).strip())
    if file.is_absolute() or ".." in file.parts:
        raise ValueError(f"file {str(file)[:80]!r} is outside the folder")
    geometry = {"balls": int(_number(row, "balls")),
                "ball_diameter_mm": _number(row, "ball_diameter_mm"),
                "pitch_diameter_mm": _number(row, "pitch_diameter_mm"),
                "contact_angle_deg": _number(row, "contact_angle_deg", positive=False)}
    try:
        bearing = bearing_from_mapping(str(row["bearing"]).strip(), geometry)
    except BearingError as exc:
        raise ValueError(str(exc)) from None
    record = str(row["record"]).strip()
    faulted = (row.get("faulted_bearing") or "").strip()
    channel = (row.get("channel") or "").strip()
    role = "excluded" if {record, f"{folder.name}:{record}"} & exclude \
        else role_of(condition, faulted, channel)
    return LabelledRecord(folder / file, folder.name, line, record, condition,
                          _number(row, "fs_hz"), _number(row, "rpm"), bearing, faulted, channel,
                          (row.get("units") or "").strip(),
                          (row.get("rig") or "").strip() or folder.name, role,
                          {k: str(v) for k, v in row.items()
                           if k is not None and k not in KNOWN_COLUMNS})


def read_folder(folder: str | Path, exclude: Iterable[str] = ()
                ) -> tuple[list[LabelledRecord], list[RowProblem]]:
    """Every row of ``folder``'s manifest as a record, and the rows that could not be read.

    Raises:
        ValueError: for a folder without a readable manifest or one that lacks a required
            column (naming the manifest).
    """
    folder = Path(folder)
    manifest = folder / MANIFEST
    if not manifest.is_file():
        raise ValueError(f"{folder}: no {MANIFEST}")
    records, problems = [], []
    try:
        with open(manifest, newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            absent = [c for c in REQUIRED_COLUMNS if c not in (reader.fieldnames or ())]
            if absent:
                raise ValueError(f"{manifest}: no column {', '.join(absent)}")
            for row in reader:
                line = reader.line_num
                try:
                    records.append(_row(folder, line, row, set(exclude)))
                except ValueError as exc:
                    problems.append(RowProblem(manifest, line, str(exc)))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ValueError(f"{manifest}: cannot be read ({type(exc).__name__})") from None
    return records, problems
