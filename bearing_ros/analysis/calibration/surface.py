"""A calibration surface: the banks of a grid of operating points, interpolated between them.

A :class:`Surface` holds a :class:`~.bank.Bank` per (speed node, load node, condition), all of
the same draws (:mod:`~.prior`), made once by ``bearing-ros calibrate`` (:mod:`~.build`) and read
by the monitor and ``analyze`` (``--surface``, node parameter ``surface_file``), so that an
operating point inside the grid is judged at once, without simulating.

**Between nodes** (measured, research issue 22): a point between two load nodes is the mixture of
both nodes' banks, each node's clearance axis scaled to this load in the dimensionless clearance
``u = c / delta0(F)`` (``delta0`` the static deflection at zero clearance, ``~ F^(2/3)`` for
Hertzian point contacts: the scale is ``(F_node / F)^(2/3)``), with shares linear in ``log F``:
``u`` puts a healthy bearing's threshold between quiet and rattling (``u ~ 2.2-2.6``) at the same
place at every load, and load nodes a factor 2 apart interpolate to 0.1-0.3 of the rig prior's
spread. Between speed nodes the clearance is not scaled and the shares are linear in rpm; fault
curves change steeply with speed (0.6-0.9 prior sd per 50 rpm), so speed nodes are 100 rpm apart.

**The file** (``.npz``, float32): the nodes, the conditions, the clearance nodes, the draws,
the means (rpm, load, condition, draw, clearance, indicator) and window covariances, and a JSON
``meta``: what the surface holds (bearing, sample rate, noise, channel, window, rig, indicator
settings), the settings, :data:`~bearing_ros.physics.version.MODEL_VERSION`, the code's
:func:`~.key.source_hash`, the library versions and the command that made it. A surface of
another model version is refused (:meth:`Surface.load`); one whose point does not match (another
rig, sample rate or noise) covers nothing (:meth:`Surface.covers`).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ...physics.model import Structure
from ...physics.version import MODEL_VERSION
from .bank import Bank, Mixture
from .key import jsonable
from .settings import CalibrationSettings, OperatingPoint

SURFACE_FORMAT = 1
VARYING = ("rpm", "load_n", "defect_width_mm")
"""The fields of an :class:`~.settings.OperatingPoint` a surface spans (the spall width is a
draw coordinate), all others must match it."""
LOAD_EXPONENT = 2.0 / 3.0
"""``delta0 ~ F^(2/3)``: the static deflection of Hertzian point contacts at zero clearance."""


INDICATOR_CONFIG = ("segment_s", "centroid_band_hz")
"""The :class:`~bearing_ros.analysis.diagnostics_config.DiagnosticsConfig` fields the
indicators depend on (the fault decision's settings do not enter a surface)."""


def point_signature(point: OperatingPoint) -> dict[str, Any]:
    """What a surface must match of an operating point: everything but :data:`VARYING`, of the
    indicator settings only :data:`INDICATOR_CONFIG`, and of the rig only the fields that differ
    from the default :class:`~bearing_ros.physics.model.Structure` (a field added later with a
    default that keeps the model as it was changes nothing; the model version covers the rest)."""
    out = jsonable(asdict(point))
    for name in VARYING:
        out.pop(name)
    out["config"] = {k: out["config"][k] for k in INDICATOR_CONFIG}
    default = jsonable(asdict(Structure()))
    out["structure"] = {k: v for k, v in out["structure"].items() if default.get(k) != v}
    return out


def settings_signature(settings: CalibrationSettings) -> dict[str, Any]:
    """:meth:`~.settings.CalibrationSettings.build_signature` as JSON values."""
    return jsonable(settings.build_signature())


class SurfaceError(ValueError):
    """A surface file that cannot be used (one line)."""


def brackets(nodes: np.ndarray, value: float, log: bool = False) -> list[tuple[int, float]]:
    """The nodes around ``value`` and their shares (linear, or linear in log), one node when
    ``value`` is on it; [] outside."""
    if not nodes[0] - 1e-9 <= value <= nodes[-1] + 1e-9:
        return []
    i = int(np.clip(np.searchsorted(nodes, value, side="right") - 1, 0, max(0, nodes.size - 2)))
    if nodes.size == 1 or math.isclose(value, nodes[i], rel_tol=1e-9):
        return [(i, 1.0)]
    if math.isclose(value, nodes[i + 1], rel_tol=1e-9):
        return [(i + 1, 1.0)]
    f = np.log if log else (lambda v: v)
    a = float((f(value) - f(nodes[i])) / (f(nodes[i + 1]) - f(nodes[i])))
    return [(i, 1.0 - a), (i + 1, a)]


@dataclass
class Surface:
    """The banks of a grid of operating points (module docstring).

    Attributes:
        rpm, load_n: the speed and load nodes (ascending).
        conditions: the conditions held.
        clearances_um: the clearance nodes, um.
        mu: means (R, L, Q, M, C, k); sw: window covariances (R, L, Q, C, k, k).
        n_bank: windows per record.
        draws: the draws (M, D).
        meta: the JSON description (module docstring).
    """

    rpm: np.ndarray
    load_n: np.ndarray
    conditions: tuple[str, ...]
    clearances_um: np.ndarray
    mu: np.ndarray
    sw: np.ndarray
    n_bank: int
    draws: np.ndarray
    meta: dict[str, Any]
    _banks: dict[tuple[int, int, int], Bank] = field(default_factory=dict, repr=False)

    @classmethod
    def from_banks(cls, rpm: Sequence[float], load_n: Sequence[float],
                   conditions: Sequence[str], banks: dict[tuple[int, int, int], Bank],
                   draws: np.ndarray, meta: dict[str, Any]) -> "Surface":
        """From a bank per (rpm index, load index, condition index), every one present."""
        first = next(iter(banks.values()))
        shape = (len(rpm), len(load_n), len(conditions))
        mu = np.empty(shape + first.mu.shape, dtype=np.float32)
        sw = np.empty(shape + first.sw.shape, dtype=np.float32)
        for (i, j, q), bank in banks.items():
            mu[i, j, q], sw[i, j, q] = bank.mu, bank.sw
        return cls(np.asarray(rpm, float), np.asarray(load_n, float), tuple(conditions),
                   first.clearances_um, mu, sw, first.n_bank, np.asarray(draws, float), meta)

    def save(self, path: str | Path) -> None:
        """As ``.npz`` (compressed), atomically."""
        from ...io.files import replacing

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with replacing(path) as handle:
            np.savez_compressed(handle, rpm=self.rpm, load_n=self.load_n,
                                conditions=np.array(self.conditions),
                                clearances_um=self.clearances_um, mu=self.mu, sw=self.sw,
                                n_bank=self.n_bank, draws=self.draws,
                                meta=json.dumps(self.meta, sort_keys=True))

    @classmethod
    def load(cls, path: str | Path) -> "Surface":
        """Read a surface written by :meth:`save`.

        Raises:
            SurfaceError: for a file that is missing, damaged, of another format or of another
                model version (one line naming the file).
        """
        try:
            with np.load(Path(path)) as z:
                meta = json.loads(str(z["meta"]))
                out = cls(z["rpm"].astype(float), z["load_n"].astype(float),
                          tuple(str(c) for c in z["conditions"]), z["clearances_um"].astype(float),
                          z["mu"], z["sw"], int(z["n_bank"]), z["draws"].astype(float), meta)
        except (OSError, ValueError, KeyError) as exc:
            raise SurfaceError(f"{path}: not a calibration surface ({type(exc).__name__}: "
                               f"{exc})") from None
        if meta.get("format") != SURFACE_FORMAT:
            raise SurfaceError(f"{path}: surface format {meta.get('format')}, this version "
                               f"reads {SURFACE_FORMAT}")
        if meta.get("model_version") != MODEL_VERSION:
            raise SurfaceError(f"{path}: made with model version {meta.get('model_version')}, "
                               f"this code is model version {MODEL_VERSION}: rebuild it "
                               "(bearing-ros calibrate, see docs/monitor.md)")
        return out

    def covers(self, point: OperatingPoint, settings: CalibrationSettings) -> bool:
        """Whether this surface judges ``point`` under ``settings``: the same bearing, rig,
        sample rate, noise, channel, window and indicator settings, the same settings, and the
        speed and load inside the grid."""
        return (self.meta.get("point") == point_signature(point)
                and self.meta.get("settings") == settings_signature(settings)
                and bool(brackets(self.rpm, point.rpm))
                and bool(brackets(self.load_n, point.load_n, log=True)))

    def bank(self, i: int, j: int, q: int) -> Bank:
        """The bank of speed node ``i``, load node ``j``, condition ``q``."""
        key = (i, j, q)
        if key not in self._banks:
            self._banks[key] = Bank(self.conditions[q], self.clearances_um,
                                    self.mu[i, j, q].astype(float),
                                    self.sw[i, j, q].astype(float), self.n_bank)
        return self._banks[key]

    def parts(self, point: OperatingPoint, condition: str) -> list[tuple[Bank, float, float]]:
        """The (bank, share, clearance scale) of the nodes around ``point`` (module docstring).

        Raises:
            KeyError: for a condition the surface does not hold.
        """
        if condition not in self.conditions:
            raise KeyError(f"the surface holds no {condition} condition")
        q = self.conditions.index(condition)
        out = []
        for i, a in brackets(self.rpm, point.rpm):
            for j, b in brackets(self.load_n, point.load_n, log=True):
                scale = (self.load_n[j] / point.load_n) ** LOAD_EXPONENT
                out.append((self.bank(i, j, q), a * b, float(scale)))
        return out

    def mixture(self, point: OperatingPoint, condition: str, settings: CalibrationSettings,
                n_windows: int, gain_free: bool = False) -> Mixture:
        """The :class:`~.bank.Mixture` of ``point`` (inside the grid: :meth:`covers`)."""
        return Mixture(self.parts(point, condition), settings.fine_um, n_windows,
                       settings.kernel, settings.guard, settings.widths_mm(self.draws),
                       gain_free)

    def describe(self) -> str:
        """One line: the grid and what it was made for."""
        p = self.meta.get("point", {})
        return (f"{self.rpm[0]:g}-{self.rpm[-1]:g} rpm ({self.rpm.size} nodes) x "
                f"{self.load_n[0]:g}-{self.load_n[-1]:g} N ({self.load_n.size}) x "
                f"{', '.join(self.conditions)}, {self.draws.shape[0]} draws, "
                f"{p.get('fs_hz', '?')} Hz, noise {p.get('noise_rms', '?')} m/s^2, model "
                f"version {self.meta.get('model_version')}")


def named_surface(text: str) -> Surface | None:
    """The surface a ``--surface`` option or ``surface_file`` parameter names: ``""`` or
    ``none`` none (every point calibrated on demand), else the file (``~`` expanded).

    Raises:
        SurfaceError: for a file that cannot be used (one line).
    """
    if text == "" or text.lower() == "none":
        return None
    return Surface.load(Path(text).expanduser())
