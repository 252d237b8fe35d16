"""Deep-groove ball bearing geometry, kinematics, local defects and ISO clearance classes.

Pure Python/NumPy/SciPy, SI units internally (m, kg, Pa, Hz); names ending in ``_mm`` or ``_um``
are the catalogue's units. The catalogue is ``config/bearings.yaml``; the clearance classes are
``config/iso_clearance.yaml``.

The Hertzian contact of a ball with its races is :mod:`bearing_ros.physics.hertz`.
"""

from __future__ import annotations

import functools
import math
import numbers
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from ..config import load_config, load_yaml
from ..limits import shown, shown_path

STEEL_DENSITY_KG_M3 = 7850.0
DEFAULT_GROOVE_RATIO = 0.52


class BearingError(ValueError):
    """A bearing definition that is unknown, malformed or not physical."""


@dataclass(frozen=True)
class Bearing:
    """Geometry of a deep-groove ball bearing (SI units).

    Attributes:
        name: catalogue designation or file name.
        balls: number of balls N_b.
        ball_diameter: ball diameter d_b, m.
        pitch_diameter: pitch diameter d_m, m.
        contact_angle: nominal contact angle alpha, rad.
        inner_raceway: inner raceway (groove bottom) diameter, m.
        outer_raceway: outer raceway (groove bottom) diameter, m.
        bore: bore diameter, m (selects the ISO clearance row).
        outside: outside diameter, m.
        inner_groove_ratio: inner groove radius over ball diameter, f_i.
        outer_groove_ratio: outer groove radius over ball diameter, f_o.
        ball_mass: mass of one ball, kg.
    """

    name: str
    balls: int
    ball_diameter: float
    pitch_diameter: float
    contact_angle: float
    inner_raceway: float
    outer_raceway: float
    bore: float
    outside: float
    inner_groove_ratio: float = DEFAULT_GROOVE_RATIO
    outer_groove_ratio: float = DEFAULT_GROOVE_RATIO
    ball_mass: float = field(default=0.0)

    def __post_init__(self) -> None:
        _validate(self)

    @property
    def gamma(self) -> float:
        """Dimensionless d_b cos(alpha) / d_m."""
        return self.ball_diameter * math.cos(self.contact_angle) / self.pitch_diameter

    def as_dict_mm(self) -> dict[str, Any]:
        """The geometry in catalogue units (mm, deg, kg), as in ``bearings.yaml``."""
        return {
            "name": self.name,
            "balls": self.balls,
            "ball_diameter_mm": self.ball_diameter * 1e3,
            "pitch_diameter_mm": self.pitch_diameter * 1e3,
            "contact_angle_deg": math.degrees(self.contact_angle),
            "inner_raceway_mm": self.inner_raceway * 1e3,
            "outer_raceway_mm": self.outer_raceway * 1e3,
            "bore_mm": self.bore * 1e3,
            "outside_mm": self.outside * 1e3,
            "inner_groove_ratio": self.inner_groove_ratio,
            "outer_groove_ratio": self.outer_groove_ratio,
            "ball_mass_kg": self.ball_mass,
        }


def _validate(b: Bearing) -> None:
    def need(ok: bool, message: str) -> None:
        if not ok:
            raise BearingError(f"bearing {shown(b.name)}: {message}")

    need(isinstance(b.balls, int) and b.balls >= 3, f"balls must be an integer >= 3, got {b.balls}")
    for attr in ("ball_diameter", "pitch_diameter", "inner_raceway", "outer_raceway", "bore",
                 "outside", "ball_mass"):
        value = getattr(b, attr)
        need(math.isfinite(value) and value > 0, f"{attr} must be positive, got {value}")
    need(0 <= b.contact_angle < math.pi / 2, "contact angle must lie in [0, 90) deg")
    need(b.ball_diameter < b.pitch_diameter, "ball diameter must be smaller than pitch diameter")
    gap = (b.outer_raceway - b.inner_raceway) / 2
    need(b.ball_diameter <= gap + 1e-6,
         f"ball ({b.ball_diameter * 1e3:.3f} mm) is larger than the raceway gap "
         f"({gap * 1e3:.3f} mm)")
    need(b.ball_diameter >= gap - 0.5e-3,
         f"ball ({b.ball_diameter * 1e3:.3f} mm) leaves the raceway gap ({gap * 1e3:.3f} mm) "
         "more than 0.5 mm of play")
    need(b.bore < b.inner_raceway < b.outer_raceway < b.outside,
         "diameters must grow: bore < inner raceway < outer raceway < outside")
    need(b.balls * b.ball_diameter < math.pi * b.pitch_diameter,
         "the balls do not fit around the pitch circle")
    for attr in ("inner_groove_ratio", "outer_groove_ratio"):
        value = getattr(b, attr)
        need(0.5 < value < 0.6, f"{attr} must lie in (0.5, 0.6), got {value}")


_REQUIRED = ("balls", "ball_diameter_mm", "pitch_diameter_mm", "contact_angle_deg")
_OPTIONAL = ("bore_mm", "outside_mm", "inner_raceway_mm", "outer_raceway_mm", "inner_groove_ratio",
             "outer_groove_ratio", "ball_mass_kg")


def bearing_from_mapping(name: str, data: Mapping[str, Any]) -> Bearing:
    """Build a :class:`Bearing` from catalogue units (mm, deg, kg).

    The four datasheet numbers (``balls``, ``ball_diameter_mm``, ``pitch_diameter_mm``,
    ``contact_angle_deg``) are enough. The raceway (groove bottom) diameters default to
    d_m -/+ d_b: the ball fills the gap between them whatever the contact angle, which enters the
    kinematics (gamma = d_b cos(alpha) / d_m) and not the groove's size (d_m -/+ d_b cos(alpha),
    the default before issue 24, left a gap narrower than the ball at any angle but 0, and
    refused the bearing); the Hertz contact takes its rolling curvature there. Bore and outside
    diameters, when absent, default to the raceways -/+ one ball diameter; the ball mass to a
    steel sphere. A ``name`` key (as
    :meth:`Bearing.as_dict_mm` writes) names the bearing instead of ``name``.

    Raises:
        BearingError: on missing or unknown keys, non-numeric values or non-physical geometry.
    """
    if not isinstance(data, Mapping):
        raise BearingError(f"bearing {shown(name)}: expected a mapping of geometry keys")
    if "name" in data:
        name, data = str(data["name"]), {k: v for k, v in data.items() if k != "name"}
    missing = [key for key in _REQUIRED if key not in data]
    if missing:
        raise BearingError(f"bearing {shown(name)}: missing {', '.join(missing)}")
    unknown = sorted(str(k) for k in set(data) - set(_REQUIRED) - set(_OPTIONAL))
    if unknown:
        raise BearingError(f"bearing {shown(name)}: unknown key(s) "
                           f"{shown(', '.join(unknown), False)}")
    values = {}
    for key, value in data.items():  # the value is not echoed: a file's text stays out of logs
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise BearingError(f"bearing {shown(name)}: {key} must be a number")
        try:
            values[key] = float(value)
        except OverflowError:
            raise BearingError(f"bearing {shown(name)}: {key} is too large") from None
    if values["balls"] != int(values["balls"]):
        raise BearingError(f"bearing {shown(name)}: balls must be an integer")
    d_b = values["ball_diameter_mm"] * 1e-3
    d_m = values["pitch_diameter_mm"] * 1e-3
    alpha = math.radians(values["contact_angle_deg"])
    d_i = values.get("inner_raceway_mm", (d_m - d_b) * 1e3) * 1e-3
    d_o = values.get("outer_raceway_mm", (d_m + d_b) * 1e3) * 1e-3
    return Bearing(
        name=name,
        balls=int(values["balls"]),
        ball_diameter=d_b,
        pitch_diameter=d_m,
        contact_angle=alpha,
        inner_raceway=d_i,
        outer_raceway=d_o,
        bore=values.get("bore_mm", (d_i - d_b) * 1e3) * 1e-3,
        outside=values.get("outside_mm", (d_o + d_b) * 1e3) * 1e-3,
        inner_groove_ratio=values.get("inner_groove_ratio", DEFAULT_GROOVE_RATIO),
        outer_groove_ratio=values.get("outer_groove_ratio", DEFAULT_GROOVE_RATIO),
        ball_mass=values.get("ball_mass_kg", STEEL_DENSITY_KG_M3 * math.pi * d_b**3 / 6),
    )


@functools.lru_cache(maxsize=1)
def _catalogue() -> Mapping[str, Mapping[str, Any]]:
    entries = bearings_in(load_config("bearings.yaml"), "bearings.yaml")
    return MappingProxyType({k: MappingProxyType(dict(v)) for k, v in entries.items()})


def catalogue() -> Mapping[str, Mapping[str, Any]]:
    """The raw catalogue entries of ``config/bearings.yaml`` by name (read once, read-only)."""
    return _catalogue()


def get_bearing(name: str) -> Bearing:
    """A catalogue bearing by designation (e.g. ``"6206"``).

    Raises:
        BearingError: for a name not in the catalogue.
    """
    entries = catalogue()
    if name not in entries:
        raise BearingError(f"unknown bearing {shown(name)}; known: "
                           f"{', '.join(sorted(entries))}")
    return bearing_from_mapping(name, entries[name])


def bearings_in(data: Any, source: str) -> dict[str, Mapping[str, Any]]:
    """The geometry mappings of a bearing file by name: the flat form (one geometry, named by its
    ``name`` key or else ``source``) or ``config/bearings.yaml``'s form (geometries keyed by
    name).

    Raises:
        BearingError: naming ``source`` when ``data`` is neither.
    """
    if not isinstance(data, Mapping) or not data:
        raise BearingError(f"{source}: expected a bearing geometry (balls, ball_diameter_mm, "
                           "pitch_diameter_mm, contact_angle_deg) or geometries keyed by name")
    nested = [isinstance(v, Mapping) for v in data.values()]
    if all(nested):
        return {str(k): v for k, v in data.items()}
    if any(nested):
        named = ", ".join(str(k) for k, v in data.items() if isinstance(v, Mapping))
        raise BearingError(f"{source}: mixes geometry keys with named entries "
                           f"({shown(named, False)})")
    return {str(data.get("name", source)): data}


def bearing_file_entries(path: str | Path) -> dict[str, Mapping[str, Any]]:
    """The geometries of a user YAML file by name (:func:`bearings_in`), not yet checked.

    Raises:
        BearingError: naming the file when it is unreadable or holds no bearing.
    """
    try:
        data = load_yaml(path)
    except ValueError as exc:
        raise BearingError(str(exc)) from exc
    return bearings_in(data, Path(path).name)


def load_bearing_file(path: str | Path, name: str | None = None) -> Bearing:
    """A bearing from a user YAML file, in catalogue units (mm, deg, kg): either one geometry
    (``balls: 9``, ``ball_diameter_mm: ...``, optional ``name``) or entries keyed by name as in
    ``config/bearings.yaml`` (:func:`bearings_in`). ``name`` picks an entry; without it the file
    must hold one.

    Raises:
        BearingError: naming the file when it is unreadable, malformed or not physical, or when
            ``name`` is not in it (or is needed and not given).
    """
    entries = bearing_file_entries(path)
    if name is None and len(entries) > 1:
        raise BearingError(f"{shown_path(path)}: holds {len(entries)} bearings "
                           f"({shown(', '.join(entries), False)}); "
                           "name the one to use (--bearing NAME, or the bearing parameter)")
    if name is not None and name not in entries:
        raise BearingError(f"{shown_path(path)}: no bearing {shown(name)}; it holds "
                           f"{shown(', '.join(entries), False)}")
    key = next(iter(entries)) if name is None else name
    try:
        return bearing_from_mapping(key, entries[key])
    except BearingError as exc:
        raise BearingError(f"{shown_path(path)}: {exc}") from None


# --- kinematics -------------------------------------------------------------------------------

@dataclass(frozen=True)
class FaultFrequencies:
    """Characteristic frequencies of a bearing with stationary outer ring, Hz."""

    fr_hz: float
    ftf_hz: float
    bpfo_hz: float
    bpfi_hz: float
    bsf_hz: float

    def as_dict(self) -> dict[str, float]:
        return dict(self.__dict__)


def fault_frequencies(bearing: Bearing, rpm: float) -> FaultFrequencies:
    """Shaft, cage (FTF), outer/inner race ball-pass and ball-spin frequencies.

    With gamma = d_b cos(alpha) / d_m and f_r = rpm / 60:
    FTF = f_r (1 - gamma) / 2, BPFO = N_b FTF, BPFI = N_b f_r (1 + gamma) / 2,
    BSF = f_r d_m / (2 d_b) (1 - gamma^2) (once-per-revolution spin of a ball; a ball defect
    striking both races repeats at 2 BSF).

    Raises:
        BearingError: for a negative or non-finite speed.
    """
    if not (math.isfinite(rpm) and rpm >= 0):
        raise BearingError(f"speed must be a finite non-negative rpm, got {rpm}")
    fr = rpm / 60.0
    g = bearing.gamma
    ftf = fr * (1 - g) / 2
    return FaultFrequencies(
        fr_hz=fr,
        ftf_hz=ftf,
        bpfo_hz=bearing.balls * ftf,
        bpfi_hz=bearing.balls * fr * (1 + g) / 2,
        bsf_hz=fr * bearing.pitch_diameter / (2 * bearing.ball_diameter) * (1 - g * g),
    )


# --- local defects ------------------------------------------------------------------------------

def defect_depth(ball_diameter: float, width: float, spall_depth: float) -> float:
    """Depth a ball centre drops into a spall of width W, m.

    Delta = d_b/2 - sqrt((d_b/2)^2 - (W/2)^2), capped at the spall depth (the ball touches the
    spall floor when the spall is shallower than that chord height).
    """
    if not (0 <= width < ball_diameter):
        raise BearingError(f"defect width must lie in [0, ball diameter), got {width * 1e3} mm")
    if spall_depth < 0:
        raise BearingError(f"spall depth must be non-negative, got {spall_depth * 1e3} mm")
    r = ball_diameter / 2
    return min(r - math.sqrt(r * r - width * width / 4), spall_depth)


def defect_depth_at(ball_diameter: float, width: float, spall_depth: float,
                    x: np.ndarray) -> np.ndarray:
    """Drop of the ball centre over a spall at positions ``x`` from the spall's centre along the
    rolling direction, m (the ``geometric`` profile).

    The ball rolls over the leading edge and pivots on it, its centre on the circle of radius
    d_b/2 about the edge, until it meets the trailing edge at the centre (x = 0), where it leaves
    the first edge for the second (the exit impact: the drop's slope reverses there, bounded);
    the spall floor caps the drop. With u = W/2 - |x|::

        drop(x) = min(d_b/2 - sqrt((d_b/2)^2 - u^2), spall_depth)   for |x| <= W/2, else 0

    At x = 0 it is :func:`defect_depth` (the ``step`` profile's drop over the whole spall).
    """
    r = ball_diameter / 2
    u = np.clip(width / 2 - np.abs(np.asarray(x, dtype=float)), 0.0, None)
    return np.minimum(r - np.sqrt(r * r - u * u), spall_depth)


# --- ISO radial internal clearance classes ------------------------------------------------------

CLEARANCE_CLASSES = ("C2", "CN", "C3", "C4", "C5")


@functools.lru_cache(maxsize=1)
def _clearance_rows() -> tuple[dict[str, Any], ...]:
    """``config/iso_clearance.yaml``, read once (a monitor asks for the class every update)."""
    return tuple(load_config("iso_clearance.yaml"))


def clearance_table(bore: float) -> dict[str, tuple[float, float]]:
    """ISO 5753-1 radial internal clearance classes for a bore diameter, um.

    Raises:
        BearingError: when the bore lies outside the tabulated range.
    """
    bore_mm = bore * 1e3
    for row in _clearance_rows():
        if row["over_mm"] < bore_mm <= row["incl_mm"]:
            return {c: (float(row[c][0]), float(row[c][1])) for c in CLEARANCE_CLASSES if c in row}
    raise BearingError(f"no ISO clearance row for a {bore_mm:g} mm bore")


def clearance_classes(clearance_um: float, bore: float) -> list[str]:
    """The ISO classes whose range holds a clearance (classes overlap), or ``["beyond C5"]``.

    Below the smallest tabulated minimum the answer is ``["below C2"]``.
    """
    table = clearance_table(bore)
    inside = [c for c, (low, high) in table.items() if low <= clearance_um <= high]
    if inside:
        return inside
    top = max(high for _, high in table.values())
    return ["beyond C5"] if clearance_um > top else ["below C2"]
