"""The dataset spec: what to simulate, read from YAML and checked key by key before any work.

A spec names the records (``records`` random draws, or a ``grid:`` of every combination), their
length and rate, the seed, the conditions, and for every quantity of :data:`QUANTITIES` a fixed
value, a ``[low, high]`` uniform range or ``{choice: [a, b, ...]}`` to draw from::

    records: 3000
    duration_s: 1.0
    fs_hz: 25600
    seed: 7
    conditions: [normal, outer, inner]
    rpm: {choice: [900, 1200, 1500, 1800]}
    load_n: [800, 3200]
    clearance_um: [0, 60]
    noise_rms: [0.05, 1.0]
    sensor_gain: [0.9, 1.1]
    housing_stiffness_n_per_m: [1.0e9, 1.4e9]

and the spall's profile (:data:`~bearing_ros.physics.model.DEFECT_PROFILES`), one named or
drawn per record::

    defect_profile: {choice: [step, geometric]}

or, on a rig file's structure, sources and chain, with their randomisation
(:mod:`~bearing_ros.dataset.rigs`)::

    rig: {choice: [cwru_drive_end, paper]}
    mode_freq_scale: [0.8, 1.2]
    daq_noise_scale: [0.5, 2.0]

and run-ups and coast-downs: ``rpm_end_ratio`` (default 1, steady) is the speed at the record's
end over ``rpm``, its speed at the start; in between it is linear in time
(:func:`~bearing_ros.dataset.shard.record_speed`)::

    rpm_end_ratio: {choice: [1.0, 0.5, 2.0]}

and where a race spall sits, from the load-zone centre (0: in it, 180: opposite; CWRU's 6:00,
3:00 and 12:00 are 0, 90 and 180)::

    defect_angle_deg: {choice: [0, 90, 180]}

Quantities (one source each): the numeric :class:`~bearing_ros.physics.model.Operating` fields
(their limits, like the signal quantities' and the sample rate's, from
:data:`bearing_ros.limits.LIMITS`, the table every command reads), the signal quantities
``noise_rms`` (white sensor noise at the output, m/s^2), ``cage_slip`` (see
:class:`~bearing_ros.physics.integrator.StreamingSimulator`) and ``sensor_gain`` (a factor on
the simulated acceleration: the sensor's sensitivity error), and every
:class:`~bearing_ros.physics.model.Structure` field (domain randomisation of the rig), or with a
``rig`` the factors of :data:`~bearing_ros.dataset.rigs.RIG_QUANTITIES` on the rig file's
sources and chain (the rig file then sets the structure), ``rpm_end_ratio`` and
``defect_angle_deg``. A quantity left
out keeps the model's default (the rig's, 1 for a factor or the ratio). Every error is one line
naming the key.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import yaml

from ..analysis.diagnostics import min_duration_s
from ..analysis.diagnostics_config import DiagnosticsConfig
from ..defaults import FS_HZ
from ..physics.bearing import BearingError, fault_frequencies, get_bearing
from ..limits import ANALYSED_RPM, LIMITS
from ..physics.model import CONDITIONS, DEFECT_PROFILES, OPERATING_LIMITS, Operating, Structure
from ..physics.rig import STRUCTURE_KEYS, SWITCHES
from .rigs import (LATER_RIG_QUANTITIES, RIG_DEFAULTS, RIG_QUANTITIES, RigFile, check_factors,
                   load_rig)

SPALL_QUANTITIES: tuple[str, ...] = ("defect_angle_deg",)
"""Where a race spall sits (an :class:`Operating` field added after the others: its variate comes
last, after those of :data:`SPEED_QUANTITIES`, and at its default it is left out of
:meth:`Spec.canonical`, so a spec without it makes the records and fingerprint it made before)."""
OPERATING_QUANTITIES: tuple[str, ...] = tuple(q for q in OPERATING_LIMITS
                                              if q not in SPALL_QUANTITIES)
"""The numeric :class:`Operating` fields drawn first: rpm, load_n, clearance_um, ..."""
SIGNAL_QUANTITIES: tuple[str, ...] = ("noise_rms", "cage_slip", "sensor_gain")
"""What the dataset adds to the simulated acceleration: noise, cage slip, sensor gain."""
STRUCTURE_QUANTITIES: tuple[str, ...] = tuple(k for k in STRUCTURE_KEYS if k not in SWITCHES)
"""The numeric :class:`Structure` fields (masses, stiffnesses, damping, elastic constants)."""
SPEED_QUANTITIES: tuple[str, ...] = ("rpm_end_ratio",)
"""How the speed moves over a record (run-ups and coast-downs; ``rpm`` is its start). Added
after the others: its variate follows the rig's and the profile's
(:func:`~bearing_ros.dataset.plan.record_words`), and at its default it is left out of
:meth:`Spec.canonical`, so a spec without it makes the records and fingerprint it made before."""
LATER_QUANTITIES: tuple[str, ...] = SPEED_QUANTITIES + SPALL_QUANTITIES + LATER_RIG_QUANTITIES
"""The quantities added after the first release of the spec, in the order they were added."""
QUANTITIES: tuple[str, ...] = (OPERATING_QUANTITIES + SIGNAL_QUANTITIES + STRUCTURE_QUANTITIES
                               + tuple(q for q in RIG_QUANTITIES if q not in LATER_QUANTITIES)
                               + LATER_QUANTITIES)
"""Every quantity a spec may fix, draw or put on the grid, in the order records draw them."""
SIGNAL_DEFAULTS: dict[str, float] = {"noise_rms": 0.0, "cage_slip": 0.0, "sensor_gain": 1.0}
DEFAULTS: dict[str, float] = {**{q: float(getattr(Operating, q)) for q in OPERATING_LIMITS},
                              **SIGNAL_DEFAULTS,
                              **{q: float(getattr(Structure, q)) for q in STRUCTURE_QUANTITIES},
                              **RIG_DEFAULTS, "rpm_end_ratio": 1.0}
"""Value of a quantity the spec leaves out."""

DEFAULT_SETTLE_S = 0.05
"""Start-up discarded before each record, s: the slowest mode at the defaults (1 % damped near
7 kHz) decays by e in 2.3 ms, so this is over 20 time constants."""
DEFAULT_BEARING = "6206"
DEFAULT_LICENSE = "CC-BY-4.0"
SHARD_SAMPLES = 64 * round(FS_HZ)
"""Samples per channel a shard holds by default (64 one-second records at the default
sample rate)."""
BLOCK_RECORDS = 16
"""Default shard sizes are a multiple of this (the batch integrator's lock-step lanes)."""
MAX_RECORDS = 10_000_000
MAX_GRID_VALUES = 10_000
DTYPES = ("float32", "float64")

REQUIRED = ("duration_s", "fs_hz", "seed", "conditions")
OPTIONAL = ("records", "grid", "repeats", "settle_s", "bearing", "shard_records", "indicators",
            "name", "license", "rig", "defect_profile")
KEYS = REQUIRED + OPTIONAL + QUANTITIES


class SpecError(ValueError):
    """A spec that cannot be run (one line, naming the key)."""


@dataclass(frozen=True)
class Draw:
    """How one quantity is set: ``fixed`` (values[0]), ``uniform`` on [values[0], values[1]] or
    ``choice`` among values (each equally likely)."""

    kind: str
    values: tuple[float, ...]

    def bounds(self) -> tuple[float, float]:
        return min(self.values), max(self.values)

    def pick(self, u: float) -> float:
        """The value for a uniform variate ``u`` in [0, 1)."""
        if self.kind == "fixed":
            return self.values[0]
        if self.kind == "uniform":
            low, high = self.values
            return low + (high - low) * u
        return self.values[choose(u, len(self.values))]


def choose(u: float, count: int) -> int:
    """The index of one of ``count`` items, each equally likely, for a uniform variate ``u`` in
    [0, 1)."""
    return min(int(u * count), count - 1)


@dataclass(frozen=True)
class Spec:
    """A checked spec. ``draws`` holds every quantity not on the grid (defaults filled in);
    ``grid`` the grid axes (quantity -> values; ``condition`` included) in :data:`QUANTITIES`
    order, empty for random records. ``text`` is the YAML as given."""

    duration_s: float
    fs_hz: float
    seed: int
    conditions: tuple[str, ...]
    draws: dict[str, Draw]
    grid: dict[str, tuple] = field(default_factory=dict)
    records: int = 0
    repeats: int = 1
    settle_s: float = DEFAULT_SETTLE_S
    bearing: str = DEFAULT_BEARING
    shard_records: int = 0
    indicators: bool = True
    name: str = ""
    license: str = DEFAULT_LICENSE
    text: str = ""
    rigs: tuple[RigFile, ...] = ()
    """The rig files records draw from (one each, equally likely; empty: the paper's rig with
    the structure quantities)."""
    base: str = ""
    """The folder relative rig paths were read against (the spec file's)."""
    profiles: tuple[str, ...] = ()
    """The spall profiles records draw from (one each, equally likely; empty: the key left out,
    every record :class:`~bearing_ros.physics.model.Operating`'s default)."""

    @property
    def n_records(self) -> int:
        if not self.grid:
            return self.records
        return math.prod(len(v) for v in self.grid.values()) * self.repeats

    @property
    def samples(self) -> int:
        """Samples per channel of one record."""
        return int(round(self.duration_s * self.fs_hz))

    def canonical(self) -> dict[str, Any]:
        """Everything that decides the records, as plain JSON (not name, licence or text)."""
        return {"duration_s": self.duration_s, "fs_hz": self.fs_hz, "seed": self.seed,
                "conditions": list(self.conditions), "records": self.n_records,
                "repeats": self.repeats, "settle_s": self.settle_s, "bearing": self.bearing,
                "shard_records": self.shard_records, "indicators": self.indicators,
                "draws": {q: [d.kind, list(d.values)] for q, d in self.draws.items()
                          if q not in LATER_QUANTITIES or d != Draw("fixed", (DEFAULTS[q],))},
                "grid": {q: list(v) for q, v in self.grid.items()},
                "rigs": [r.canonical() for r in self.rigs],
                **({"defect_profile": list(self.profiles)} if self.profiles else {})}

    def fingerprint(self) -> str:
        """A hex digest of :meth:`canonical`: equal specs make equal records."""
        text = json.dumps(self.canonical(), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def load_spec(path: str | Path, base: str | Path | None = None) -> Spec:
    """Read and check a spec file (its rig paths relative to ``base``, default its folder).

    Raises:
        SpecError: naming the file for unreadable YAML, else see :func:`parse_spec`.
    """
    path = Path(path)
    try:
        text = path.read_text()
        data = yaml.safe_load(text)
    except OSError as exc:
        raise SpecError(f"{path}: cannot read ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        raise SpecError(f"{path}: not valid YAML{where}") from None
    try:
        return parse_spec(data, text, Path(base) if base else path.parent.resolve())
    except SpecError as exc:
        raise SpecError(f"{path}: {exc}") from None


def parse_spec(data: Any, text: str = "", base: Path | None = None) -> Spec:
    """A :class:`Spec` from a YAML mapping, every key and value checked (rig paths relative to
    ``base``, default the working directory).

    Raises:
        SpecError: for an unknown or missing key, a malformed value, an empty range, a value
            out of the model's range, or an impossible combination (``records`` with ``grid``,
            a defect of zero size on a faulty condition, records too short for the indicators).
    """
    if not isinstance(data, Mapping):
        raise SpecError("the spec must be a YAML mapping of keys to values")
    unknown = [str(k) for k in data if k not in KEYS]
    if unknown:
        raise SpecError(f"unknown key {unknown[0]!r} (known: {', '.join(KEYS)})")
    missing = [k for k in REQUIRED if k not in data]
    if missing:
        raise SpecError(f"missing key {missing[0]!r}")
    if ("records" in data) == ("grid" in data):
        raise SpecError("give either 'records' (random draws) or 'grid' (every combination)")
    if "repeats" in data and "grid" not in data:
        raise SpecError("'repeats' goes with 'grid' (random specs give 'records')")
    duration = _number("duration_s", data["duration_s"], positive=True)
    fs_hz = _number("fs_hz", data["fs_hz"], positive=True)
    check_value("fs_hz", fs_hz)
    settle = _number("settle_s", data.get("settle_s", DEFAULT_SETTLE_S), positive=False)
    seed = _integer("seed", data["seed"], low=0)
    bearing = str(data.get("bearing", DEFAULT_BEARING))
    try:
        geometry = get_bearing(bearing)
    except BearingError as exc:
        raise SpecError(f"bearing: {exc}") from None
    conditions = _conditions(data["conditions"])
    grid = _grid(data.get("grid"), conditions) if "grid" in data else {}
    rigs = _rigs(data["rig"], base) if "rig" in data else ()
    profiles = _profiles(data["defect_profile"]) if "defect_profile" in data else ()
    for q in STRUCTURE_QUANTITIES if rigs else RIG_QUANTITIES:
        if q in data or q in grid:
            raise SpecError(f"{q}: the rig file sets the structure (leave {q} out or drop "
                            "'rig')" if rigs else f"{q}: scales a rig file's part, give a 'rig'")
    draws = {}
    for q in QUANTITIES:
        if q in data and q in grid:
            raise SpecError(f"{q}: given both on the grid and as a value")
        if q not in grid:
            draws[q] = _draw(q, data[q]) if q in data else Draw("fixed", (DEFAULTS[q],))
    records = _integer("records", data["records"], low=1, high=MAX_RECORDS) \
        if "records" in data else 0
    repeats = _integer("repeats", data.get("repeats", 1), low=1, high=MAX_RECORDS)
    samples = int(round(duration * fs_hz))
    if samples < 16:
        raise SpecError(f"duration_s * fs_hz gives {samples} samples, need at least 16")
    shard = data.get("shard_records")
    shard = _integer("shard_records", shard, low=1, high=100_000) if shard is not None \
        else BLOCK_RECORDS * max(1, round(SHARD_SAMPLES / samples / BLOCK_RECORDS))
    if shard * samples >= 2 ** 31:
        raise SpecError(f"shard_records {shard} x {samples} samples is too large a shard "
                        f"(at most {2 ** 31 // samples - 1} records of this length)")
    indicators = data.get("indicators", True)
    if not isinstance(indicators, bool):
        raise SpecError(f"indicators: expected true or false, got {indicators!r}")
    spec = Spec(duration, fs_hz, seed, conditions, draws, grid, records, repeats, settle, bearing,
                shard, indicators, str(data.get("name", "")),
                str(data.get("license", DEFAULT_LICENSE)), text, rigs, str(base or ""),
                profiles)
    for rig in rigs:
        try:
            check_factors(rig, {q: bounds(spec, q)[1] for q in RIG_QUANTITIES})
        except ValueError as exc:
            raise SpecError(str(exc)) from None
    if spec.n_records > MAX_RECORDS:
        raise SpecError(f"the grid gives {spec.n_records} records, at most {MAX_RECORDS}")
    _check_combination(spec, geometry)
    return spec


def bounds(spec: Spec, quantity: str) -> tuple[float, float]:
    """Smallest and largest value ``quantity`` takes in ``spec``."""
    if quantity in spec.grid:
        return min(spec.grid[quantity]), max(spec.grid[quantity])
    return spec.draws[quantity].bounds()


def _check_combination(spec: Spec, geometry: Any) -> None:
    faulty = [c for c in _all_conditions(spec) if c != "normal"]
    for q in ("defect_width_mm", "defect_depth_mm"):
        if faulty and bounds(spec, q)[0] <= 0:
            raise SpecError(f"{q} reaches 0 but the conditions hold {faulty[0]!r}: a faulty "
                            "record needs a defect")
    low, high = bounds(spec, "rpm")
    ratio_low, ratio_high = bounds(spec, "rpm_end_ratio")
    for end in (low * ratio_low, high * ratio_high):
        refusal = ANALYSED_RPM.refusal(end, echo=False)
        if refusal:
            raise SpecError(f"rpm_end_ratio: takes the speed at a record's end to {end:g} rpm, "
                            f"which {refusal}")
    if spec.indicators:
        rpm = low * min(1.0, ratio_low)
        need = min_duration_s(fault_frequencies(geometry, rpm), DiagnosticsConfig())
        if spec.duration_s < need:
            raise SpecError(f"duration_s {spec.duration_s:g} is too short for the indicators at "
                            f"{rpm:g} rpm: need at least {need:.3g} s (or indicators: false)")


def _all_conditions(spec: Spec) -> tuple[str, ...]:
    return tuple(spec.grid.get("condition", spec.conditions))


def _number(key: str, value: Any, *, positive: bool, signed: bool = False) -> float:
    """``value`` as a float: finite, and positive or non-negative (``signed``: either sign, for a
    quantity whose range is signed, which :func:`check_value` then judges)."""
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            raise SpecError(f"{key}: expected a number, got {value!r}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SpecError(f"{key}: expected a finite number, got {value!r}")
    if (value < 0 and not signed) or (positive and value <= 0):
        raise SpecError(f"{key}: must be {'positive' if positive else 'non-negative'}, "
                        f"got {value!r}")
    return float(value)


def _integer(key: str, value: Any, *, low: int, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise SpecError(f"{key}: expected an integer, got {value!r}")
    if value < low or (high is not None and value > high):
        top = f" and {high}" if high is not None else ""
        raise SpecError(f"{key}: must lie between {low}{top}, got {value}")
    return value


def _conditions(value: Any) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value:
        raise SpecError(f"conditions: expected a non-empty list of {', '.join(CONDITIONS)}")
    for c in value:
        if c not in CONDITIONS:
            raise SpecError(f"conditions: unknown condition {c!r} (known: "
                            f"{', '.join(CONDITIONS)})")
    if len(set(value)) != len(value):
        raise SpecError("conditions: a condition is listed twice")
    return tuple(value)


def check_value(quantity: str, value: float) -> None:
    """Refuse a value the model cannot take for ``quantity``: every quantity's range is
    :data:`bearing_ros.limits.LIMITS` (the speed :data:`~bearing_ros.limits.ANALYSED_RPM`: each
    record's indicators need a turning shaft).

    Raises:
        SpecError: naming the quantity and its allowed range.
    """
    refusal = (ANALYSED_RPM if quantity == "rpm" else LIMITS[quantity]).refusal(value)
    if refusal:
        raise SpecError(f"{quantity}: {refusal}")


def _rigs(value: Any, base: Path | None) -> tuple[RigFile, ...]:
    if isinstance(value, Mapping):
        if set(value) != {"choice"} or not isinstance(value["choice"], list) \
                or not value["choice"]:
            raise SpecError("rig: expected a rig file or {choice: [file, ...]}")
        names = value["choice"]
    else:
        names = [value]
    if not all(isinstance(n, str) and n for n in names):
        raise SpecError("rig: a rig file is named by its path or its name in config/rigs")
    try:
        rigs = tuple(load_rig(n, base) for n in names)
    except ValueError as exc:
        raise SpecError(f"rig: {exc}") from None
    if len({r.name for r in rigs}) != len(rigs):
        raise SpecError("rig: a rig file is listed twice")
    return rigs


def _profiles(value: Any) -> tuple[str, ...]:
    if isinstance(value, str):
        names: Any = [value]
    else:
        names = value.get("choice") if isinstance(value, Mapping) and set(value) == {"choice"} \
            else None
    if not isinstance(names, list) or not names or not all(n in DEFECT_PROFILES for n in names):
        raise SpecError(f"defect_profile: expected one of {', '.join(DEFECT_PROFILES)} or "
                        f"{{choice: [{', '.join(DEFECT_PROFILES)}]}}, got {value!r}")
    if len(set(names)) != len(names):
        raise SpecError("defect_profile: a profile is listed twice")
    return tuple(names)


def _draw(quantity: str, value: Any) -> Draw:
    signed = LIMITS[quantity].low < 0
    if isinstance(value, Mapping):
        if set(value) != {"choice"}:
            raise SpecError(f"{quantity}: a mapping must be {{choice: [a, b, ...]}}, got keys "
                            f"{', '.join(map(str, value))}")
        values = value["choice"]
        if not isinstance(values, list) or not values:
            raise SpecError(f"{quantity}: choice needs a non-empty list of values")
        draw = Draw("choice", tuple(_number(quantity, v, positive=False, signed=signed)
                                    for v in values))
    elif isinstance(value, list):
        if len(value) != 2:
            raise SpecError(f"{quantity}: a list is a [low, high] range (two numbers); to draw "
                            "from a list of values write {choice: [a, b, ...]}")
        low, high = (_number(quantity, v, positive=False, signed=signed) for v in value)
        if not low < high:
            raise SpecError(f"{quantity}: empty range [{low:g}, {high:g}] (low must be below "
                            "high; a fixed value is one number)")
        draw = Draw("uniform", (low, high))
    else:
        draw = Draw("fixed", (_number(quantity, value, positive=False, signed=signed),))
    for v in draw.bounds():
        check_value(quantity, v)
    return draw


def _grid(value: Any, conditions: tuple[str, ...]) -> dict[str, tuple]:
    if not isinstance(value, Mapping) or not value:
        raise SpecError("grid: expected a mapping of quantities to lists of values")
    for q in value:
        if q not in QUANTITIES:
            raise SpecError(f"grid: unknown quantity {q!r} (known: {', '.join(QUANTITIES)})")
    axes: dict[str, tuple] = {"condition": conditions}
    for q in QUANTITIES:
        if q not in value:
            continue
        values = value[q]
        if not isinstance(values, list) or not values:
            raise SpecError(f"grid: {q} needs a non-empty list of values")
        if len(values) > MAX_GRID_VALUES:
            raise SpecError(f"grid: {q} has {len(values)} values, at most {MAX_GRID_VALUES}")
        numbers = tuple(_number(f"grid: {q}", v, positive=False, signed=LIMITS[q].low < 0)
                        for v in values)
        if len(set(numbers)) != len(numbers):
            raise SpecError(f"grid: {q} lists a value twice")
        for v in numbers:
            check_value(q, v)
        axes[q] = numbers
    return axes


def check_dtype(dtype: str) -> str:
    """``float32`` or ``float64``, else a one-line :class:`SpecError`."""
    if dtype not in DTYPES:
        raise SpecError(f"dtype must be one of {', '.join(DTYPES)}, got {dtype!r}")
    return dtype


def dump_spec(spec: Spec) -> str:
    """The spec as YAML in the spec format (:func:`parse_spec` of it gives an equal spec)."""
    data: dict[str, Any] = {"duration_s": spec.duration_s, "fs_hz": spec.fs_hz, "seed": spec.seed,
                            "conditions": list(spec.conditions)}
    if spec.grid:
        data["grid"] = {q: list(v) for q, v in spec.grid.items() if q != "condition"}
        data["repeats"] = spec.repeats
    else:
        data["records"] = spec.records
    data.update(settle_s=spec.settle_s, bearing=spec.bearing, shard_records=spec.shard_records,
                indicators=spec.indicators, license=spec.license)
    if spec.name:
        data["name"] = spec.name
    if spec.rigs:
        paths = [r.path for r in spec.rigs]
        data["rig"] = paths[0] if len(paths) == 1 else {"choice": paths}
    if spec.profiles:
        data["defect_profile"] = spec.profiles[0] if len(spec.profiles) == 1 else \
            {"choice": list(spec.profiles)}
    for q, d in spec.draws.items():
        if d.values != (DEFAULTS[q],) or d.kind != "fixed":
            data[q] = {"fixed": d.values[0], "uniform": list(d.values),
                       "choice": {"choice": list(d.values)}}[d.kind]
    return yaml.safe_dump(data, sort_keys=False)
