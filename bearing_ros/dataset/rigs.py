"""Rig files in a dataset spec, and domain randomisation of a rig's own sources and chain.

A spec's ``rig`` names one rig file (``rig: cwru_drive_end``) or several, one drawn per record
(``rig: {choice: [cwru_drive_end, my_rig.yaml]}``); a name is a path relative to the spec's
folder, else a file of ``config/rigs/`` (``.yaml`` may be left out). A record of a rig takes the
rig's structure (so a spec with ``rig`` sets none of the structure quantities), its sensor gain
times the spec's ``sensor_gain``, and its sources and chain (:class:`~bearing_ros.physics.rig.
Realism`) with the factors of :data:`RIG_QUANTITIES` applied, each drawn per record like any
quantity (fixed, ``[low, high]`` or ``{choice: [...]}``, default 1, ranges in
:data:`bearing_ros.limits.LIMITS`):

- ``mode_freq_scale``: every mode's frequency times it (the structure's resonances move);
- ``mode_zeta_scale``: every mode's damping ratio times it (sharper or blunter impacts);
- ``mode_gain_scale``: every mode's participation times it (the bearing's force reaches the
  sensor louder or softer, against the DAQ noise and the tones);
- ``surface_scale``: the races' waviness and roughness times it (the healthy bearing's own
  background);
- ``tone_scale``: every tone's amplitude times it (the rig's other machines' lines);
- ``daq_noise_scale``: the DAQ's noise density times it (the sensor's floor);
- ``spacing_scale``: the balls' spacing error (``surface.spacing_deg``) times it (how far the
  healthy bearing's envelope is from repeating at the ball pass; added later, so its variate
  comes last: :data:`LATER_RIG_QUANTITIES`).

A factor on a rig that lacks the part (no modes, no tones) changes nothing. The rig file's name
and every drawn factor are columns of the manifest.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Mapping

from ..config import config_dir
from ..limits import LIMITS
from ..physics.rig import Realism, Rig, limit_name, load_rig_file

RIG_QUANTITIES: tuple[str, ...] = ("mode_freq_scale", "mode_zeta_scale", "mode_gain_scale",
                                   "surface_scale", "tone_scale", "daq_noise_scale",
                                   "spacing_scale")
"""The factors on a rig's sources and chain a spec may fix or draw (see the module)."""
LATER_RIG_QUANTITIES: tuple[str, ...] = ("spacing_scale",)
"""The factors added after the spec's first release (drawn after every other quantity:
:data:`~bearing_ros.dataset.spec.LATER_QUANTITIES`)."""
RIG_DEFAULTS: dict[str, float] = {q: 1.0 for q in RIG_QUANTITIES}
SCALED: dict[str, tuple[tuple[str, str], ...]] = {
    "mode_freq_scale": (("modes", "f_hz"),),
    "mode_zeta_scale": (("modes", "zeta"),),
    "mode_gain_scale": (("modes", "participation_m_s2_per_n"),),
    "surface_scale": (("surface", "waviness_um"), ("surface", "roughness_um")),
    "tone_scale": (("tones", "amp_m_s2"),),
    "daq_noise_scale": (("daq", "noise_m_s2_per_rthz"),),
    "spacing_scale": (("surface", "spacing_deg"),),
}
"""The rig-file fields (section, key) each factor multiplies."""


@dataclass(frozen=True)
class RigFile:
    """A rig file a spec names: ``name`` (the file's name, as the manifest records it), the
    path it was read from and its :class:`~bearing_ros.physics.rig.Rig`."""

    name: str
    path: str
    rig: Rig

    def canonical(self) -> dict[str, Any]:
        """What decides its records: the file's name and content (not where it lies)."""
        return {"name": self.name, "rig": json.loads(json.dumps(self.rig.as_dict()))}


def resolve(name: str, base: Path | None) -> Path:
    """The file ``name`` stands for: relative to ``base`` (the spec's folder), else in
    ``config/rigs/`` (with or without ``.yaml``).

    Raises:
        ValueError: naming where it looked.
    """
    given = Path(name)
    tries = [given] if given.is_absolute() else [(base or Path.cwd()) / given]
    if not given.is_absolute() and len(given.parts) == 1:
        rigs = config_dir() / "rigs"
        tries += [rigs / name, rigs / f"{name}.yaml"]
    for path in tries:
        if path.is_file():
            return path
    raise ValueError(f"no rig file {name!r} (looked in {', '.join(str(p) for p in tries)})")


def load_rig(name: str, base: Path | None) -> RigFile:
    """The :class:`RigFile` of ``name`` (see :func:`resolve`).

    Raises:
        ValueError: one line, for a file not found, unreadable or not a valid rig file.
    """
    path = resolve(name, base)
    return RigFile(path.name, str(path), load_rig_file(path))


def scaled_realism(realism: Realism, factors: Mapping[str, float]) -> Realism:
    """``realism`` with every field of :data:`SCALED` multiplied by its factor."""
    parts: dict[str, Any] = {}
    for q, targets in SCALED.items():
        k = float(factors.get(q, 1.0))
        if k == 1.0:
            continue
        for section, key in targets:
            part = parts.get(section, getattr(realism, section))
            if isinstance(part, tuple):
                parts[section] = tuple(replace(p, **{key: getattr(p, key) * k}) for p in part)
            else:
                parts[section] = replace(part, **{key: getattr(part, key) * k})
    return replace(realism, **parts) if parts else realism


def check_factors(rig: RigFile, highs: Mapping[str, float]) -> None:
    """Refuse factors that take a field of ``rig`` out of its range at their largest value
    (``highs``: factor -> largest value drawn).

    Raises:
        ValueError: naming the factor, the rig file and the field.
    """
    r = scaled_realism(rig.rig.realism, highs)
    for q, targets in SCALED.items():
        for section, key in targets:
            part = getattr(r, section)
            for item in part if isinstance(part, tuple) else (part,):
                # a participation's sign is the sensor's side: its size is what the range bounds
                reason = LIMITS[limit_name(section, key)].refusal(abs(getattr(item, key)))
                if reason:
                    raise ValueError(f"{q}: {highs[q]:g} takes {section}.{key} of {rig.name} "
                                     f"out of range ({reason})")


def realism_on(rig: Rig) -> bool:
    """Whether a record of ``rig`` needs the streaming simulator (any source or chain on: the
    batch integrator has no rig variant)."""
    return rig.realism != Realism()
