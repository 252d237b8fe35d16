"""What the rig may be off in: the prior over rigs, and the bank of draws from it.

A rig is never the model exactly. :data:`PRIOR` lists the quantities a real rig may differ in
from the one stated (:class:`Coordinate`: a name and a range), and :func:`draw_rigs` draws the
*bank*: ``M`` rigs from that prior (the stated rig first), the same draws at every operating point
and condition (a fixed seed), so that a baseline's posterior over the draws applies everywhere
(:mod:`~.baseline`).

A coordinate is generic: ``sensor_gain`` (the output is ``gain x acceleration + noise``,
:func:`bearing_ros.physics.rig.sensor_output`), ``load_n`` (the true load over the stated one),
``defect_width_mm`` or any numeric field of :class:`~bearing_ros.physics.model.Structure` (a rig
file's parameter: a mode, a source, a damping), relative (``low``/``high`` factors of the stated
value) or absolute (values). :func:`apply_draw` makes the model and gain of one draw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Sequence

import numpy as np

from ...physics.model import Operating, Structure

STRUCTURE_FIELDS: frozenset[str] = frozenset(f.name for f in fields(Structure))
OPERATING_FIELDS: frozenset[str] = frozenset(("load_n", "defect_width_mm", "defect_depth_mm"))


@dataclass(frozen=True)
class Coordinate:
    """One quantity the rig may be off in, uniform (or log-uniform) over ``[low, high]``.

    Attributes:
        name: ``sensor_gain``, ``load_n``, ``defect_width_mm``, ``defect_depth_mm`` or a
            numeric :class:`~bearing_ros.physics.model.Structure` field.
        low, high: the range: factors of the stated value (``relative``) or values.
        log: log-uniform (a ratio such as a gain or a damping), else uniform.
        relative: ``low``/``high`` are factors of the stated value.
    """

    name: str
    low: float
    high: float
    log: bool = False
    relative: bool = True

    def __post_init__(self) -> None:
        if self.name != "sensor_gain" and self.name not in STRUCTURE_FIELDS | OPERATING_FIELDS:
            raise ValueError(f"prior coordinate {self.name!r}: not sensor_gain, "
                             f"{', '.join(sorted(OPERATING_FIELDS))} or a structure field")
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low < self.high):
            raise ValueError(f"prior coordinate {self.name}: low < high needed, got "
                             f"{self.low:g}, {self.high:g}")
        if self.log and self.low <= 0:
            raise ValueError(f"prior coordinate {self.name}: a log-uniform range must be "
                             f"positive, got {self.low:g}")

    def draw(self, u: float) -> float:
        """The value (factor or absolute) at quantile ``u`` of the prior."""
        if self.log:
            return float(self.low * (self.high / self.low) ** u)
        return float(self.low + (self.high - self.low) * u)

    def stated(self, point_value: float) -> float:
        """This coordinate's value for the stated rig: factor 1, or the stated value."""
        return 1.0 if self.relative else float(point_value)


PRIOR: tuple[Coordinate, ...] = (
    Coordinate("sensor_gain", 0.5, 2.0, log=True),
    Coordinate("housing_damping_ns_per_m", 0.5, 2.0, log=True),
    Coordinate("contact_damping_ratio", 0.05, 0.2, log=True, relative=False),
    Coordinate("housing_mass_kg", 0.8, 1.2),
    Coordinate("load_n", 0.9, 1.1),
    Coordinate("defect_width_mm", 0.5, 1.2, relative=False),
)
"""The issue's grid of rigs off the model: gain x0.5-2, housing damping x0.5-2, contact damping
ratio 0.05-0.2 (about the paper's 0.1, i.e. x/÷ 2), housing mass +/-20 %, the stated load off by
+/-10 %, spall width 0.5-1.2 mm."""

DRAWS = 32
"""Rigs in the bank (the stated one and 31 drawn). Measured (research issue 22): 32 draws with a
kernel of 0.6 of their spread are honest in 96 % of 288 off-model cases."""
DRAW_SEED = 22


def stated_draw(prior: Sequence[Coordinate], structure: Structure) -> np.ndarray:
    """The stated rig as a draw (D,): factors 1; the absolute coordinates at ``structure``'s
    values and the model's default spall (not a point's stated spall, so that the draws are the
    same at every operating point)."""
    default = Operating()
    return np.array([c.stated(getattr(default if c.name in OPERATING_FIELDS else structure,
                                      c.name, 1.0)) for c in prior])


def draw_rigs(prior: Sequence[Coordinate], count: int, seed: int,
              structure: Structure = Structure()) -> np.ndarray:
    """``count`` draws (count, D): the stated rig (:func:`stated_draw`) and ``count - 1`` from
    the prior."""
    rng = np.random.default_rng(seed)
    out = [stated_draw(prior, structure)]
    while len(out) < count:
        out.append(np.array([c.draw(rng.uniform()) for c in prior]))
    return np.array(out[:count])


def apply_draw(prior: Sequence[Coordinate], draw: np.ndarray, operating: Operating,
               structure: Structure) -> tuple[Operating, Structure, float]:
    """The operating conditions, structure and sensor gain of one draw of the stated ones."""
    op_changes: dict[str, float] = {}
    st_changes: dict[str, float] = {}
    gain = 1.0
    for c, v in zip(prior, draw):
        if c.name == "sensor_gain":
            gain = float(v)  # the stated gain is 1: a factor and a value are the same
            continue
        target = op_changes if c.name in OPERATING_FIELDS else st_changes
        stated = getattr(operating if c.name in OPERATING_FIELDS else structure, c.name)
        target[c.name] = float(stated * v) if c.relative else float(v)
    return replace(operating, **op_changes), replace(structure, **st_changes), gain
