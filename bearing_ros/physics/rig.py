"""The rig as data: the structure of :class:`~bearing_ros.physics.model.Structure` and the
sensor's gain, read from a YAML structure file.

A structure file is one flat mapping whose keys are the fields of
:class:`~bearing_ros.physics.model.Structure` and ``sensor_gain``; a key it leaves out keeps the
default (the paper's rig, gain 1)::

    housing_damping_ns_per_m: 1879.24   # twice the paper's
    sensor_gain: 0.9                    # the accelerometer reads 10 % low

``bearing-ros simulate --structure-file`` and the simulator node (``structure_file``) simulate the
rig the file describes; ``bearing-ros analyze --structure-file`` and the monitor node take it as
the rig they *assume* (curves simulated with its structure, samples divided by its gain). The
ranges are :data:`bearing_ros.limits.LIMITS`; an unknown key or a value out of range is one line
naming the file and the key.

**The gain.** A sensor whose sensitivity is ``g`` times its nominal one records
``g * a + noise`` (:func:`sensor_output`; ``a`` the simulated acceleration, the noise white at the
output, as in the datasets of :mod:`bearing_ros.dataset.shard`): the RMS scales with ``g``, the
other indicators only through the signal-to-noise ratio.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..config import load_yaml
from ..limits import LIMITS, shown
from .model import Structure

STRUCTURE_KEYS: tuple[str, ...] = tuple(f.name for f in fields(Structure))
SWITCHES: tuple[str, ...] = ("paper_housing",)
"""The keys that take true or false (the others are numbers with a range in LIMITS)."""
RIG_KEYS: tuple[str, ...] = (*STRUCTURE_KEYS, "sensor_gain")
"""The keys a structure file may hold."""


@dataclass(frozen=True)
class Rig:
    """A test rig: its structure and the gain of its sensor.

    Attributes:
        structure: masses, stiffnesses and damping.
        sensor_gain: the sensor's sensitivity over its nominal one (1: as specified).
    """

    structure: Structure = Structure()
    sensor_gain: float = 1.0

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
        unknown = [k for k in data if k not in RIG_KEYS]
        if unknown:
            raise ValueError(f"unknown key {shown(str(unknown[0]))} (a structure file takes "
                             f"{', '.join(RIG_KEYS)})")
        for key, value in data.items():
            if key in SWITCHES:
                if not isinstance(value, bool):
                    raise ValueError(f"{key} must be true or false")
            else:  # the value not echoed: a file's text stays out of logs
                LIMITS[key].check(key, value, echo=False)
        values = {k: v if k in SWITCHES else float(v) for k, v in data.items()}
        gain = values.pop("sensor_gain", 1.0)
        return cls(Structure(**values), gain)

    def as_dict(self) -> dict[str, float | bool]:
        """The file's mapping, every key."""
        return {**{k: getattr(self.structure, k) for k in STRUCTURE_KEYS},
                "sensor_gain": self.sensor_gain}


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
        raise ValueError(f"{shown(str(path), False)}: a structure file is a mapping of "
                         f"{', '.join(RIG_KEYS)}")
    try:
        return Rig.from_mapping(data)
    except ValueError as exc:
        raise ValueError(f"{shown(str(path), False)}: {exc}") from None
