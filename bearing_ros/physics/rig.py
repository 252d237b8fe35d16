"""The rig as data: the structure of :class:`~bearing_ros.physics.model.Structure`, the sensor's
gain and the rig's own vibration sources and measurement chain (:class:`Realism`), read from a
YAML structure file (a *rig file*; ``config/rigs/`` holds the shipped ones).

A structure file is one mapping. Its flat keys are the fields of
:class:`~bearing_ros.physics.model.Structure` and ``sensor_gain``; its sections describe what a
real rig adds to the paper's bearing (each off when left out; ``config/rigs/paper.yaml`` is the
paper's rig, every section off)::

    housing_damping_ns_per_m: 1879.24   # twice the paper's
    sensor_gain: 0.9                    # the accelerometer reads 10 % low
    surface: {waviness_um: 0.1, roughness_um: 0.03, waves_split: 20, waves_max: 1000, seed: 1,
              spacing_deg: 0.4}
    shaft_forces: {unbalance_kg_m: 2.0e-5, misalignment_n: 1.0, misalignment_phase_deg: 0}
    machine: {force_n_per_rthz: 0.01}
    modes:                               # housing to sensor, summed (needed by the forces)
      - {f_hz: 3300, zeta: 0.02, participation_m_s2_per_n: 0.05}
    tones: [{f_hz: 4144, amp_m_s2: 0.5, width_hz: 2}]
    daq: {noise_m_s2_per_rthz: 2.4e-3, clip_m_s2: 490, lsb_m_s2: 0.0}
    jitter: {cage_slip: 0.01}
    fitted_on: {...}                     # what rig fit read (kept, not simulated)
    not_identified: [...]                # what it could not fix (kept, not simulated)

The equations of each section are in docs/rig.md; in short: ``surface`` is a random radial
profile of each race in every ball's deflection (:mod:`~bearing_ros.physics.surface`, in the
kernel); ``shaft_forces`` (1x unbalance ``m e w^2``, 2x misalignment), ``machine`` (white force
noise) and the bearing's own force on the housing reach the sensor through the ``modes``
(accelerance ``sum r s^2 / (s^2 + 2 zeta w s + w^2)``); ``tones`` are narrow lines at the sensor;
``daq`` adds white sensor noise before the anti-alias filter, clips and quantises
(:mod:`~bearing_ros.physics.chain`); ``jitter`` is the random cage slip of
:class:`~bearing_ros.physics.integrator.StreamingSimulator`. With ``modes`` the output is the
modal response to the bearing force (the model's own sensor mass is not read); without them the
model's sensor acceleration, as before.

``bearing-ros simulate --structure-file`` and the simulator node (``structure_file``) simulate
the rig the file describes; ``analyze --structure-file`` and the monitor take it as the rig they
*assume* (curves simulated with its structure, samples divided by its gain; its sources and
chain are not yet in the calibration's curves). The
ranges are :data:`bearing_ros.limits.LIMITS`; an unknown key or a value out of range is one line
naming the file and the key (not the value).

**The gain.** A sensor whose sensitivity is ``g`` times its nominal one records
``g * a + noise`` (:func:`sensor_output`; ``a`` the simulated acceleration): the RMS scales with
``g``, the other indicators only through the signal-to-noise ratio. The ``daq`` numbers are what
the record shows (after the gain); the chain refers them to the acceleration by dividing by
``g``, so that ``g`` times the stream is the DAQ's record.
"""

from __future__ import annotations

import json
from dataclasses import MISSING, dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..config import load_yaml
from ..limits import LIMITS, shown, shown_path
from .model import Structure

STRUCTURE_KEYS: tuple[str, ...] = tuple(f.name for f in fields(Structure))
SWITCHES: tuple[str, ...] = ("paper_housing",)
"""The keys that take true or false (the others are numbers with a range in LIMITS)."""
RIG_KEYS: tuple[str, ...] = (*STRUCTURE_KEYS, "sensor_gain")
"""The flat keys a structure file may hold."""
MAX_MODES = 32
MAX_TONES = 64


@dataclass(frozen=True)
class Surface:
    """Race waviness and roughness: a random radial profile of each race (both alike, drawn
    apart), flat in amplitude over its wave numbers, random phases from ``seed``.

    Attributes:
        waviness_um: RMS of the waves 2 .. ``waves_split`` - 1, um.
        roughness_um: RMS of the waves ``waves_split`` .. ``waves_max``, um.
        waves_split, waves_max: wave numbers per turn of the race.
        seed: the profile's seed (a rig's bearing has one surface, whatever the stream's seed).
        spacing_deg: RMS of each ball's offset from its nominal place in the cage (the play of
            its pocket), deg, one offset per ball drawn from ``seed``; it moves where the ball
            reads the race profiles (:func:`~bearing_ros.physics.surface.ball_offsets`).
    """

    waviness_um: float = 0.0
    roughness_um: float = 0.0
    waves_split: int = 20
    waves_max: int = 1000
    seed: int = 0
    spacing_deg: float = 0.0

    @property
    def on(self) -> bool:
        return self.waviness_um > 0 or self.roughness_um > 0


@dataclass(frozen=True)
class ShaftForces:
    """Forces the shaft puts through the bearing, superposed on the bearing force.

    Attributes:
        unbalance_kg_m: m e, kg m: the force m e w^2 turning with the shaft (1x).
        misalignment_n: amplitude of the force at twice the shaft angle (2x), N.
        misalignment_phase_deg: its phase at shaft angle 0, deg.
    """

    unbalance_kg_m: float = 0.0
    misalignment_n: float = 0.0
    misalignment_phase_deg: float = 0.0

    @property
    def on(self) -> bool:
        return self.unbalance_kg_m > 0 or self.misalignment_n > 0


@dataclass(frozen=True)
class MachineForce:
    """Broadband force of the rest of the machine on the housing: white, one-sided amplitude
    spectral density ``force_n_per_rthz`` (N/sqrt(Hz)) up to the output's Nyquist rate, through
    the DAQ's anti-alias filter, on each axis apart."""

    force_n_per_rthz: float = 0.0

    @property
    def on(self) -> bool:
        return self.force_n_per_rthz > 0


@dataclass(frozen=True)
class Mode:
    """A structural mode between the housing and the sensor: accelerance
    ``r s^2 / (s^2 + 2 zeta w s + w^2)``, w = 2 pi ``f_hz``, r = ``participation_m_s2_per_n``
    ((m/s^2)/N at high frequency; signed: the sensor is not at the driving point)."""

    f_hz: float
    zeta: float
    participation_m_s2_per_n: float


@dataclass(frozen=True)
class Tone:
    """A line at the sensor: ``amp_m_s2 cos(2 pi f_hz t + phi(t))``, its phase a random walk
    whose line has the full width ``width_hz`` at half power (0: a pure tone)."""

    f_hz: float
    amp_m_s2: float
    width_hz: float = 0.0


@dataclass(frozen=True)
class Daq:
    """The measurement chain after the sensor, in the record's units (m/s^2 after the gain).

    Attributes:
        noise_m_s2_per_rthz: white sensor noise (one-sided amplitude spectral density) added
            before the anti-alias filter, m/s^2/sqrt(Hz) (0: none).
        clip_m_s2: the range; outputs beyond +/- it are clipped (0: no clipping).
        lsb_m_s2: the quantisation step (0: none).
    """

    noise_m_s2_per_rthz: float = 0.0
    clip_m_s2: float = 0.0
    lsb_m_s2: float = 0.0

    @property
    def on(self) -> bool:
        return self.noise_m_s2_per_rthz > 0 or self.clip_m_s2 > 0 or self.lsb_m_s2 > 0


@dataclass(frozen=True)
class Realism:
    """What a real rig adds to the paper's bearing (every part off: the paper's rig).

    Attributes:
        surface: race waviness and roughness (in the kernel).
        shaft_forces, machine: forces through the ``modes`` (which they need).
        modes: the structure between the bearing and the sensor (empty: the model's sensor).
        tones: lines at the sensor.
        daq: sensor noise, clipping, quantisation.
        cage_slip: random cage slip per ball pass (impact-timing jitter), used by a stream whose
            own ``cage_slip`` is 0.
    """

    surface: Surface = Surface()
    shaft_forces: ShaftForces = ShaftForces()
    machine: MachineForce = MachineForce()
    modes: tuple[Mode, ...] = ()
    tones: tuple[Tone, ...] = ()
    daq: Daq = Daq()
    cage_slip: float = 0.0

    def __post_init__(self) -> None:
        if (self.shaft_forces.on or self.machine.on) and not self.modes:
            raise ValueError("shaft_forces and machine need modes (the path from a force to "
                             "the sensor)")

    @property
    def kernel_rig(self) -> bool:
        """Whether the kernel's rig variant runs: a surface, or modes (which read the bearing
        force the variant returns)."""
        return self.surface.on or bool(self.modes)

    @property
    def chain_on(self) -> bool:
        """Whether the output goes through :class:`~bearing_ros.physics.chain.OutputChain`."""
        return bool(self.modes or self.tones) or self.daq.on


SECTIONS: dict[str, type] = {"surface": Surface, "shaft_forces": ShaftForces,
                             "machine": MachineForce, "daq": Daq}
"""The sections that are one mapping, by key."""
LISTS: dict[str, tuple[type, int]] = {"modes": (Mode, MAX_MODES), "tones": (Tone, MAX_TONES)}
"""The sections that are lists of mappings, by key (item class, most items)."""
PROVENANCE = ("fitted_on", "not_identified")
"""Sections kept as written and not simulated: what a fit read and what it could not fix."""
SECTION_KEYS: tuple[str, ...] = (*SECTIONS, *LISTS, "jitter", *PROVENANCE)
"""The sections a structure file may hold."""


def limit_name(section: str, key: str) -> str:
    """The :data:`~bearing_ros.limits.LIMITS` entry of ``key`` in ``section``."""
    return "cage_slip" if section == "jitter" else f"{section}.{key}"


@dataclass(frozen=True)
class Rig:
    """A test rig: its structure, the gain of its sensor, its sources and chain.

    Attributes:
        structure: masses, stiffnesses and damping.
        sensor_gain: the sensor's sensitivity over its nominal one (1: as specified).
        realism: the rig's own sources and measurement chain (default: none, the paper's).
        fitted_on: what a fit read (JSON text of the file's mapping; '' when not fitted).
        not_identified: what the fit could not fix, one line each.
    """

    structure: Structure = Structure()
    sensor_gain: float = 1.0
    realism: Realism = Realism()
    fitted_on: str = ""
    not_identified: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        for name in STRUCTURE_KEYS:
            if name not in SWITCHES:
                LIMITS[name].check(name, getattr(self.structure, name))
        LIMITS["sensor_gain"].check("sensor_gain", self.sensor_gain)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> "Rig":
        """A rig from a structure file's mapping (missing keys: defaults).

        Raises:
            ValueError: one line naming the key, for an unknown key or a value out of range.
        """
        unknown = [k for k in data if k not in RIG_KEYS and k not in SECTION_KEYS]
        if unknown:
            raise ValueError(f"unknown key {shown(str(unknown[0]))} (a structure file takes "
                             f"{', '.join(RIG_KEYS)} and the sections "
                             f"{', '.join(SECTION_KEYS)})")
        for key, value in data.items():
            if key in SWITCHES:
                if not isinstance(value, bool):
                    raise ValueError(f"{key} must be true or false")
            elif key in RIG_KEYS:  # the value not echoed: a file's text stays out of logs
                LIMITS[key].check(key, value, echo=False)
        values = {k: v if k in SWITCHES else float(v) for k, v in data.items() if k in RIG_KEYS}
        gain = values.pop("sensor_gain", 1.0)
        return cls(Structure(**values), gain, _realism(data), _fitted_on(data.get("fitted_on")),
                   _not_identified(data.get("not_identified")))

    def as_dict(self) -> dict[str, Any]:
        """The file's mapping: every flat key, and the sections that are on or written."""
        out: dict[str, Any] = {**{k: getattr(self.structure, k) for k in STRUCTURE_KEYS},
                               "sensor_gain": self.sensor_gain}
        r = self.realism
        for key in SECTIONS:
            part = getattr(r, key)
            if part != type(part)():
                out[key] = _plain(part)
        for key in LISTS:
            if getattr(r, key):
                out[key] = [_plain(item) for item in getattr(r, key)]
        if r.cage_slip:
            out["jitter"] = {"cage_slip": r.cage_slip}
        if self.fitted_on:
            out["fitted_on"] = json.loads(self.fitted_on)
        if self.not_identified:
            out["not_identified"] = list(self.not_identified)
        return out


def _plain(part: Any) -> dict[str, Any]:
    return {f.name: getattr(part, f.name) for f in fields(part)}


def _number(section: str, key: str, value: Any, where: str | None = None) -> float | int:
    """``value`` of ``key`` in ``section`` if its limit takes it; else one line naming the key
    (as ``where``, default ``section.key``) and the range, not quoting the value."""
    limit = LIMITS[limit_name(section, key)]
    if limit.refusal(value) is not None:
        kind = "a whole number" if limit.integer else "a number"
        raise ValueError(f"{where or f'{section}.{key}'} must be {kind} in {limit.interval()}")
    return int(value) if limit.integer else float(value)


def _part(cls: type, section: str, data: Any, where: str | None = None) -> Any:
    """One section's dataclass from its mapping (``where``: how the messages name it, default
    ``section``)."""
    where = where or section
    names = [f.name for f in fields(cls)]
    if not isinstance(data, Mapping):
        raise ValueError(f"{where} must be a mapping of {', '.join(names)}")
    unknown = [str(k) for k in data if k not in names]
    if unknown:
        raise ValueError(f"unknown key {where}.{unknown[0]} (it takes {', '.join(names)})")
    missing = [f.name for f in fields(cls) if f.default is MISSING and f.name not in data]
    if missing:
        raise ValueError(f"{where} needs {missing[0]}")
    return cls(**{k: _number(section, k, v, f"{where}.{k}") for k, v in data.items()})


def _realism(data: Mapping[str, Any]) -> Realism:
    parts: dict[str, Any] = {key: _part(cls, key, data[key]) for key, cls in SECTIONS.items()
                             if key in data}
    for key, (cls, most) in LISTS.items():
        if key not in data:
            continue
        items = data[key]
        if not isinstance(items, list) or len(items) > most:
            raise ValueError(f"{key} must be a list of at most {most} mappings")
        parts[key] = tuple(_part(cls, key, item, f"{key}[{i}]") for i, item in enumerate(items))
    surface = parts.get("surface")
    if surface is not None and not surface.waves_split <= surface.waves_max:
        raise ValueError("surface.waves_split must not exceed surface.waves_max")
    if surface is not None and surface.waves_split <= 2 and surface.waviness_um > 0:
        raise ValueError("surface.waviness_um needs waves below surface.waves_split (> 2)")
    if "jitter" in data:
        jitter = data["jitter"]
        if not isinstance(jitter, Mapping) or set(jitter) - {"cage_slip"}:
            raise ValueError("jitter must be a mapping of cage_slip")
        parts["cage_slip"] = _number("jitter", "cage_slip", jitter.get("cage_slip", 0.0))
    return Realism(**parts)


def _fitted_on(value: Any) -> str:
    if value is None:
        return ""
    if not isinstance(value, Mapping):
        raise ValueError("fitted_on must be a mapping")
    try:
        return json.dumps(value, sort_keys=True)
    except (TypeError, ValueError):
        raise ValueError("fitted_on must hold plain values (numbers, text, lists)") from None


def _not_identified(value: Any) -> tuple[str, ...]:
    if value is None:
        return ()
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ValueError("not_identified must be a list of lines of text")
    return tuple(value)


NOISE_STREAM = 1
"""Second entropy word of the output noise, ``SeedSequence((seed, NOISE_STREAM))``: a stream
apart from the integrator's."""


def noise_generator(seed: int | None) -> np.random.Generator:
    """The output noise's generator for ``seed`` (None: fresh entropy)."""
    return np.random.default_rng(None if seed is None else
                                 np.random.SeedSequence((int(seed), NOISE_STREAM)))


def sensor_output(a: np.ndarray, sensor_gain: float, noise_rms: float,
                  rng: np.random.Generator) -> np.ndarray:
    """``sensor_gain * a`` plus white noise of RMS ``noise_rms`` (m/s^2) drawn from ``rng``."""
    out = sensor_gain * a
    if noise_rms > 0:
        out = out + noise_rms * rng.standard_normal(a.shape)
    return out


def load_rig_file(path: str | Path | None) -> Rig:
    """The rig of a structure file (see the module docstring); no path (``None`` or ``""``, as
    the parameters and options say it): the paper's rig, gain 1.

    Raises:
        ValueError: one line naming the file (and the key) when it is unreadable, not a mapping,
            holds an unknown key or a value out of range.
    """
    if not path:
        return Rig()
    data = load_yaml(path)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ValueError(f"{shown_path(path)}: a structure file is a mapping of "
                         f"{', '.join(RIG_KEYS)} and its sections")
    try:
        return Rig.from_mapping(data)
    except ValueError as exc:
        raise ValueError(f"{shown_path(path)}: {exc}") from None
