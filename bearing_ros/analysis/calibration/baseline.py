"""A window of the rig at a known clearance, which later windows are estimated relative to.

:class:`Baseline` (made by :meth:`.surface.Surface.baseline`) and its JSON file format
(:meth:`Baseline.to_json`, :meth:`Baseline.save`, :meth:`Baseline.load`);
:func:`baseline_point_key`, which tells whether a baseline applies at an operating point.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from ...io.files import read_regular, write_replacing
from ...limits import LIMITS, shown
from .key import code_key
from .settings import CLEARANCE_INDICATORS, OperatingPoint

BASELINE_FORMAT = 1
FIELDS = ("format", "offset", "scatter", "jac", "nuisances", "condition", "clearance_um",
          "clearance_sd_um", "width_mm", "reduced_cost", "point_key")
"""The keys of a baseline file (:meth:`Baseline.to_json`)."""
MAX_FILE_BYTES = 1 << 20
"""The largest baseline file read, bytes (one is about 2 kB)."""
LEVEL_BOUND = math.log(1e6)
"""The largest ``|offset[0]|``: the level ratio (:attr:`Baseline.level_ratio`) lies between 1e-6
and 1e6 of the model's (120 dB either way), beyond any sensor gain (``sensor_gain`` <= 100) or
rig; past about 709 its ``exp`` overflows."""
OFFSET_BOUND = LIMITS["record_fs_hz"].high
"""The largest ``|offset|`` of the other indicators, their scatter's square root and ``|jac|``
(1e6): the widest is the centroid's, a difference of two frequencies below the Nyquist frequency
of the fastest record (500 kHz); kurtosis, crest factor and entropy of a real window are far
smaller. Within it the estimator's squares (1e12) are far from overflowing."""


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
        """Write :meth:`to_json` to ``path`` atomically (a reader never sees half a file), where
        no file is or over a baseline file only.

        Raises:
            ValueError: for a file there that may not be replaced (:func:`check_replaceable`).
            OSError: when it cannot be written.
        """
        check_replaceable(path, "overwritten")
        path.parent.mkdir(parents=True, exist_ok=True)
        write_replacing(path, self.to_json() + "\n")

    @staticmethod
    def remove(path: Path) -> None:
        """Remove the baseline file ``path`` (nothing when there is none; :func:`check_replaceable`
        first, OSError when it cannot be removed)."""
        check_replaceable(path, "removed")
        path.unlink(missing_ok=True)

    @classmethod
    def load(cls, path: Path) -> "Baseline":
        """Read a baseline written by :meth:`save`.

        Raises:
            OSError: for a file that cannot be read; ValueError: for one that is no baseline or
                holds values no baseline has (naming the file).
        """
        text = _read_small(path)  # its errors name the file
        try:
            return cls.from_json(text)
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
                raise ValueError(f"format {shown(d.get('format'))}, expected {BASELINE_FORMAT}")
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
        refusal = out.refusal()
        if refusal:
            raise ValueError(f"not a baseline ({refusal})")
        return out

    def refusal(self) -> str | None:
        """Why these values cannot be a baseline (one line), or None: every value finite, the
        clearance within its limit (:data:`~bearing_ros.limits.LIMITS`), its sd in [0, the
        clearance's upper limit], the spall width NaN or within its limit, the cost >= 0, the
        level within :data:`LEVEL_BOUND`, the other offsets, the scatter's square root and the
        nuisance columns within :data:`OFFSET_BOUND`, the scatter's variances >= 0."""
        arrays = {"offset": self.offset, "scatter": self.scatter, "jac": self.jac}
        for name, values in arrays.items():
            if not np.all(np.isfinite(values)):
                return f"non-finite values in {name}"
        clearance = LIMITS["clearance_um"]
        checks = (
            clearance.reason("clearance_um", self.clearance_um),
            None if 0.0 <= self.clearance_sd_um <= clearance.high else
            f"clearance_sd_um must lie in [0, {clearance.high:g}], got {self.clearance_sd_um:g}",
            None if math.isnan(self.width_mm) else
            LIMITS["defect_width_mm"].reason("width_mm", self.width_mm),
            None if math.isfinite(self.reduced_cost) and self.reduced_cost >= 0.0 else
            f"reduced_cost must be finite and >= 0, got {self.reduced_cost:g}",
            None if abs(self.offset[0]) <= LEVEL_BOUND else
            f"level ratio exp({self.offset[0]:g}) outside [1e-06, 1e+06]",
            None if np.all(np.abs(self.offset[1:]) <= OFFSET_BOUND)
            and np.all(np.abs(self.jac) <= OFFSET_BOUND)
            and np.all(np.abs(self.scatter) <= OFFSET_BOUND ** 2) else
            f"offset, jac or scatter beyond {OFFSET_BOUND:g} (squared for the scatter)",
            None if np.all(np.diag(self.scatter) >= 0.0) else "negative variances in scatter")
        return next((c for c in checks if c), None)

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


def _read_small(path: Path) -> str:
    """The text of a regular file of at most :data:`MAX_FILE_BYTES`
    (:func:`~bearing_ros.io.files.read_regular`).

    Raises:
        OSError: when it cannot be read; ValueError (naming the file): when it is larger, not a
            regular file, or not UTF-8.
    """
    data = read_regular(path, MAX_FILE_BYTES)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a baseline (not UTF-8 text)") from None


def check_replaceable(path: Path, verb: str) -> None:
    """Raises ValueError (``PATH: why; not VERB``) unless ``path`` is no file, or a baseline
    file: a link, something not a file, or a file that is no baseline file (a JSON object of
    :data:`FIELDS` in format :data:`BASELINE_FORMAT`, whatever its values) is a user's, kept."""
    refusal = _not_replaceable(path)
    if refusal:
        raise ValueError(f"{path}: {refusal}; not {verb}")


def _not_replaceable(path: Path) -> str | None:
    if path.is_symlink():
        return "a symbolic link"
    if not path.exists():
        return None
    if not path.is_file():
        return "not a file"
    try:
        data = json.loads(_read_small(path))
    except OSError as exc:
        return f"cannot be read ({exc.strerror or exc})"
    except ValueError:  # JSONDecodeError too
        return "not a baseline file"
    if not isinstance(data, dict) or data.get("format") != BASELINE_FORMAT \
            or not set(FIELDS) <= set(data):
        return "not a baseline file"
    return None
