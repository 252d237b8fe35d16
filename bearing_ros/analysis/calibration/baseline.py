"""A window of the rig at a known clearance: the posterior over the bank's draws it gives.

:class:`Baseline` (made by :func:`baseline_from`) and its JSON file format
(:meth:`Baseline.to_json`, :meth:`Baseline.save`, :meth:`Baseline.load`); :func:`draws_key`,
which tells whether a baseline applies to a rig.

The baseline identifies the rig, not an offset of the indicators at one operating point: each
draw of the bank (:mod:`~.prior`: gain, damping, masses, load, spall width...) is weighted by how
well it explains the baseline's window at its stated clearance (or an ISO class's spread), and
every later window, at its own load, speed and condition, is judged with those weights
(:meth:`~.bank.Mixture.judge`): the draws are the same everywhere, so the posterior carries to
every point and condition. Where the baseline identifies little (a quiet healthy window under
sensor noise) the weights stay near uniform (:attr:`Baseline.ess`, the effective number of draws)
and the answer stays as wide as without it.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...io.files import read_regular, write_replacing
from ...limits import LIMITS, shown
from ...physics.version import MODEL_VERSION
from .bank import Mixture
from .settings import CalibrationSettings, OperatingPoint

BASELINE_FORMAT = 2
FIELDS = ("format", "weights", "condition", "clearance_um", "clearance_sd_um", "width_mm",
          "reduced_cost", "ess", "draws_key")
"""The keys of a baseline file (:meth:`Baseline.to_json`)."""
MAX_FILE_BYTES = 1 << 20
"""The largest baseline file read, bytes (one is about 1 kB)."""


@functools.lru_cache(maxsize=64)
def draws_key(point: OperatingPoint, settings: CalibrationSettings) -> str:
    """What a baseline's weights refer to: the bank's draws of this rig (bearing, structure,
    prior, count, seed) and the model version; the same at every speed, load, condition and
    sample rate (the weights are a posterior over rigs). Remembered (a monitor asks every
    window)."""
    draws = settings.rig_draws(point.structure)
    text = json.dumps({"bearing": point.bearing.name, "draws": draws.round(12).tolist(),
                       "prior": [repr(c) for c in settings.prior], "model": MODEL_VERSION},
                      sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


@dataclass(frozen=True)
class Baseline:
    """The posterior over the bank's draws given a window at a known clearance.

    Attributes:
        weights: each draw's posterior weight (M,), summing to 1.
        condition: the baseline window's condition.
        clearance_um, clearance_sd_um: its clearance, um, and that value's standard deviation.
        width_mm: the draws' posterior mean spall width, mm (NaN when healthy).
        reduced_cost: how well the best draw explains it (chi2 / k).
        ess: the weights' effective number of draws (``1 / sum w^2``; M: the baseline told
            nothing).
        draws_key: :func:`draws_key` of the rig it was taken on (``""``: any).
    """

    weights: np.ndarray
    condition: str
    clearance_um: float
    clearance_sd_um: float
    width_mm: float
    reduced_cost: float
    ess: float
    draws_key: str = ""

    def applies_at(self, point: OperatingPoint, settings: CalibrationSettings) -> bool:
        """Whether windows at ``point`` may be judged with these weights (the same rig's
        draws; any speed, load and condition)."""
        return not self.draws_key or self.draws_key == draws_key(point, settings)

    def to_json(self) -> str:
        """The baseline as JSON (:meth:`from_json` reads it), e.g. to keep it across restarts."""
        return json.dumps({"format": BASELINE_FORMAT, "weights": self.weights.tolist(),
                           "condition": self.condition, "clearance_um": self.clearance_um,
                           "clearance_sd_um": self.clearance_sd_um,
                           "width_mm": self.width_mm if math.isfinite(self.width_mm) else None,
                           "reduced_cost": self.reduced_cost, "ess": self.ess,
                           "draws_key": self.draws_key})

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
                raise ValueError(f"format {shown(d.get('format'))}, expected {BASELINE_FORMAT} "
                                 "(a baseline of an older version: take it again)")
            try:
                weights = np.asarray(d["weights"], float)
            except ValueError:  # ragged
                weights = np.empty((0, 0))
            if weights.ndim != 1 or weights.size < 1:
                raise ValueError("weights of the wrong shape")
            width = math.nan if d["width_mm"] is None else float(d["width_mm"])
            out = cls(weights, str(d["condition"]), float(d["clearance_um"]),
                      float(d["clearance_sd_um"]), width, float(d["reduced_cost"]),
                      float(d["ess"]), str(d["draws_key"]))
        except (KeyError, TypeError, AttributeError, json.JSONDecodeError) as exc:
            raise ValueError(f"not a baseline ({type(exc).__name__}: {exc})") from None
        refusal = out.refusal()
        if refusal:
            raise ValueError(f"not a baseline ({refusal})")
        return out

    def refusal(self) -> str | None:
        """Why these values cannot be a baseline (one line), or None: weights finite, >= 0 and
        summing to 1, the clearance within its limit (:data:`~bearing_ros.limits.LIMITS`), its
        sd in [0, the clearance's upper limit], the spall width NaN or within its limit, the
        cost and the effective size finite and >= 0."""
        clearance = LIMITS["clearance_um"]
        w = self.weights
        checks = (
            None if np.all(np.isfinite(w)) and np.all(w >= 0) and abs(w.sum() - 1) < 1e-6
            else "weights must be finite, >= 0 and sum to 1",
            clearance.reason("clearance_um", self.clearance_um),
            None if 0.0 <= self.clearance_sd_um <= clearance.high else
            f"clearance_sd_um must lie in [0, {clearance.high:g}], got {self.clearance_sd_um:g}",
            None if math.isnan(self.width_mm) else
            LIMITS["defect_width_mm"].reason("width_mm", self.width_mm),
            None if math.isfinite(self.reduced_cost) and self.reduced_cost >= 0.0 else
            f"reduced_cost must be finite and >= 0, got {self.reduced_cost:g}",
            None if math.isfinite(self.ess) and self.ess >= 0.0 else
            f"ess must be finite and >= 0, got {self.ess:g}")
        return next((c for c in checks if c), None)

    def describe(self) -> str:
        """One line: clearance, condition, spall width, how much it singles out."""
        sd = f" +/- {self.clearance_sd_um:.1f}" if self.clearance_sd_um else ""
        width = f", spall {self.width_mm:.2f} mm" if math.isfinite(self.width_mm) else ""
        return (f"{self.clearance_um:g}{sd} um, {self.condition}{width}, rig draws "
                f"{self.ess:.1f} of {self.weights.size} effective")


def baseline_from(mixture: Mixture, features: np.ndarray, clearance_um: float,
                  clearance_sd_um: float = 0.0, key: str = "") -> Baseline:
    """The posterior over the draws given a record's indicator vector at ``clearance_um``
    (+/- ``clearance_sd_um``: a Gaussian over the estimate's grid), judged by ``mixture``.

    Raises:
        ValueError: for a clearance outside the mixture's grid.
    """
    fine = mixture.fine_um
    if not fine[0] - 1e-9 <= clearance_um <= fine[-1] + 1e-9:
        raise ValueError(f"baseline clearance {clearance_um:g} um outside the calibrated "
                         f"range {fine[0]:g}-{fine[-1]:g} um")
    chi2, ll = mixture.loglik(features)
    if clearance_sd_um > 0:
        prior = np.exp(-0.5 * ((fine - clearance_um) / clearance_sd_um) ** 2)
    else:
        prior = (np.abs(fine - clearance_um) == np.abs(fine - clearance_um).min()).astype(float)
    at = prior @ mixture.t                                   # (P*C,)
    lik = (np.exp(ll - ll.max()) * at[None, :]).sum(axis=1)  # (M,)
    weights = lik / lik.sum()
    width = math.nan if mixture.widths_mm is None else float(weights @ mixture.widths_mm)
    near = at > 0
    best = float(chi2[:, near].min()) if near.any() else float(chi2.min())
    return Baseline(weights, mixture.condition, float(clearance_um), float(clearance_sd_um),
                    width, best / mixture.k, float(1.0 / (weights ** 2).sum()), key)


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
    a baseline's keys, in format :data:`BASELINE_FORMAT` or the first one, whatever its values)
    is a user's, kept."""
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
    if not isinstance(data, dict) or data.get("format") not in (1, BASELINE_FORMAT) \
            or not {"condition", "clearance_um", "clearance_sd_um"} <= set(data):
        return "not a baseline file"
    return None
