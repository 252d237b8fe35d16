"""The real records of the shared data (CWRU, HIT-SM) as the tests and
``bearing-ros bench-transfer`` read them: each folder's ``manifest.csv`` rows, the faulted
bearing's geometry, and the role issue 20 counts a record in.

- ``target``: the faulted bearing's channel (DE of a drive-end fault, FE of a fan-end fault),
  every healthy record and every HIT-SM record; record 174 left out (its README: doubtful);
- ``cross``: the other bearing's channel (own rows, not in the targets);
- ``excluded``: record 174.

The samples are read from the data folder where they are (``numpy.load``), never copied.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..physics.bearing import Bearing, bearing_from_mapping

FOLDERS = ("cwru", "hit_sm")


@dataclass(frozen=True)
class Record:
    path: Path
    folder: str
    record: str
    condition: str     # normal, outer, inner, ball
    faulted: str       # drive end, fan end, non-drive end, none
    channel: str
    fs_hz: float
    rpm: float
    bearing: Bearing

    @property
    def rig(self) -> str:
        """cwru, hit_sq (SpectraQuest) or hit_sb (the self-built rig)."""
        if self.folder == "cwru":
            return "cwru"
        return "hit_sq" if self.record.startswith("SQ") else "hit_sb"

    @property
    def role(self) -> str:
        if self.record == "174":
            return "excluded"
        if self.folder == "cwru" and self.condition != "normal":
            own = {"drive end": "DE", "fan end": "FE"}[self.faulted]
            return "target" if self.channel == own else "cross"
        return "target"

    @property
    def key(self) -> str:
        return f"{self.rig}:{self.record}:{self.channel[:2]}"

    def samples(self) -> np.ndarray:
        return np.load(self.path).astype(float)


def records(data_dir: Path) -> list[Record]:
    """Every manifest row of the folders of ``data_dir`` that exist (none: an empty list)."""
    return [r for folder in FOLDERS if (data_dir / folder / "manifest.csv").is_file()
            for r in folder_records(data_dir / folder)]


def folder_records(folder: Path) -> list[Record]:
    """Every row of ``folder/manifest.csv`` (columns: file, record, condition, faulted_bearing,
    channel, fs_hz, rpm, bearing and its geometry: balls, ball_diameter_mm, pitch_diameter_mm,
    contact_angle_deg).

    Raises:
        OSError: for a folder without a readable manifest.csv.
        KeyError, ValueError: for a manifest missing a column or with a malformed value.
    """
    out = []
    with open(folder / "manifest.csv", newline="") as fh:
        for row in csv.DictReader(fh):
            geom = {"balls": int(row["balls"]),
                    "ball_diameter_mm": float(row["ball_diameter_mm"]),
                    "pitch_diameter_mm": float(row["pitch_diameter_mm"]),
                    "contact_angle_deg": float(row["contact_angle_deg"])}
            out.append(Record(folder / row["file"], folder.name, row["record"],
                              row["condition"], row["faulted_bearing"], row["channel"],
                              float(row["fs_hz"]), float(row["rpm"]),
                              bearing_from_mapping(row["bearing"], geom)))
    return out
