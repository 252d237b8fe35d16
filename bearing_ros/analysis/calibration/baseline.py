"""A window of the rig at a known clearance, which later windows are estimated relative to.

:class:`Baseline` (made by :meth:`.surface.Surface.baseline`) and its JSON file format
(:meth:`Baseline.to_json`, :meth:`Baseline.save`, :meth:`Baseline.load`);
:func:`baseline_point_key`, which tells whether a baseline applies at an operating point.
"""

from __future__ import annotations

import functools
import json
import math
import os
import threading
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from .key import code_key
from .settings import CLEARANCE_INDICATORS, OperatingPoint

BASELINE_FORMAT = 1


@functools.lru_cache(maxsize=64)
def baseline_point_key(point: OperatingPoint) -> str:
    """A key of what a baseline depends on besides itself: the operating point (its stated spall
    width aside: the baseline finds its own) and the model code (:func:`~.key.source_hash`).
    Remembered: a monitor asks for it every window, and hashing costs 0.1 ms."""
    return code_key({"point": asdict(replace(point, defect_width_mm=0.0))})


WIDTH_SHRINK_MM = 0.1
"""How far below a baseline's spall width a later window's may be estimated, mm: a spall does not
shrink (the tolerance is the width grid's resolution twice)."""


@dataclass(frozen=True)
class Baseline:
    """A window of the rig at a known clearance (:meth:`.surface.Surface.baseline`), which later
    windows are estimated relative to.

    Attributes:
        offset: the baseline's indicators minus the model's at its clearance and spall width
            (:data:`CLEARANCE_INDICATORS`, ``log(rms)`` first): what the rig adds, the gain's
            ``log`` included, carried to every clearance.
        scatter: covariance of ``offset`` (the window scatter, and the clearance's uncertainty
            along the curve's slope).
        jac: the nuisance columns at the baseline (k, p): the rig's departure moves the
            indicators by ``J(c) - jac`` more at clearance ``c`` than at the baseline, which a
            window's covariance holds, each nuisance at its prior.
        nuisances: their names (:attr:`.curve.Curve.nuisances`).
        condition: the curves the baseline was fitted on.
        clearance_um, clearance_sd_um: its clearance, um, and that value's standard deviation.
        width_mm: its spall width, mm (NaN when healthy).
        reduced_cost: how well the model explains it, gain-free (chi2 / (k - 1)).
        point_key: :func:`baseline_point_key` of the operating point it was taken at (``""``:
            not stated); a window at another point (the spall width aside), or judged by other
            model code, is estimated without it.
    """

    offset: np.ndarray
    scatter: np.ndarray
    jac: np.ndarray
    nuisances: tuple[str, ...]
    condition: str
    clearance_um: float
    clearance_sd_um: float
    width_mm: float
    reduced_cost: float
    point_key: str = ""

    def applies_at(self, point: OperatingPoint) -> bool:
        """Whether a window at ``point`` may be estimated relative to this baseline."""
        return not self.point_key or self.point_key == baseline_point_key(point)

    def to_json(self) -> str:
        """The baseline as JSON (:meth:`from_json` reads it), e.g. to keep it across restarts."""
        return json.dumps({"format": BASELINE_FORMAT, "offset": self.offset.tolist(),
                           "scatter": self.scatter.tolist(), "jac": self.jac.tolist(),
                           "nuisances": list(self.nuisances), "condition": self.condition,
                           "clearance_um": self.clearance_um,
                           "clearance_sd_um": self.clearance_sd_um,
                           "width_mm": self.width_mm if math.isfinite(self.width_mm) else None,
                           "reduced_cost": self.reduced_cost, "point_key": self.point_key})

    def save(self, path: Path) -> None:
        """Write :meth:`to_json` to ``path`` atomically: a reader never sees half a file."""
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
        tmp.write_text(self.to_json() + "\n")
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: Path) -> "Baseline":
        """Read a baseline written by :meth:`save`.

        Raises:
            OSError: for a file that cannot be read; ValueError: for one that is no baseline
                (naming the file).
        """
        try:
            return cls.from_json(path.read_text())
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None

    @classmethod
    def from_json(cls, text: str) -> "Baseline":
        """Read :meth:`to_json`'s text.

        Raises:
            ValueError: for anything else (one line).
        """
        try:
            d = json.loads(text)
            if d.get("format") != BASELINE_FORMAT:
                raise ValueError(f"format {d.get('format')!r}, expected {BASELINE_FORMAT}")
            k = len(CLEARANCE_INDICATORS)
            offset, scatter = np.asarray(d["offset"], float), np.asarray(d["scatter"], float)
            jac, nuisances = np.asarray(d["jac"], float), tuple(str(n) for n in d["nuisances"])
            if offset.shape != (k,) or scatter.shape != (k, k) or \
                    jac.shape != (k, len(nuisances)):
                raise ValueError("offset, scatter or jac of the wrong shape")
            width = math.nan if d["width_mm"] is None else float(d["width_mm"])
            out = cls(offset, scatter, jac, nuisances, str(d["condition"]),
                      float(d["clearance_um"]), float(d["clearance_sd_um"]), width,
                      float(d["reduced_cost"]), str(d["point_key"]))
        except (KeyError, TypeError, AttributeError, json.JSONDecodeError) as exc:
            raise ValueError(f"not a baseline ({type(exc).__name__}: {exc})") from None
        if not (np.all(np.isfinite(offset)) and np.all(np.isfinite(scatter))
                and np.all(np.isfinite(jac))):
            raise ValueError("not a baseline (non-finite values)")
        return out

    def describe(self) -> str:
        """One line: clearance, condition, spall width, level ratio."""
        sd = f" +/- {self.clearance_sd_um:.1f}" if self.clearance_sd_um else ""
        width = f", spall {self.width_mm:.2f} mm" if math.isfinite(self.width_mm) else ""
        return (f"{self.clearance_um:g}{sd} um, {self.condition}{width}, level x"
                f"{self.level_ratio:.3g} of the model's")

    @property
    def level_ratio(self) -> float:
        """The record's RMS over the model's at the baseline: the sensor gain, times what the
        rig's other departures do to the level."""
        return math.exp(float(self.offset[0]))

    def columns(self, names: tuple[str, ...]) -> np.ndarray:
        """:attr:`jac` in the order of ``names`` (a column the baseline lacks: zero)."""
        index = {name: i for i, name in enumerate(self.nuisances)}
        out = np.zeros((self.jac.shape[0], len(names)))
        for j, name in enumerate(names):
            if name in index:
                out[:, j] = self.jac[:, index[name]]
        return out
