"""The grid of the paper's parameter study (``bearing-ros sweep``): its axes as typed on the
command line, their defaults, and :class:`Grid`, which checks them against the shared ranges
(:data:`bearing_ros.limits.LIMITS`) and lists the cases.

Apart from :mod:`.sweep` (which simulates and analyses the cases) so that the command line can
say the defaults in its help without loading the analysis.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from ..limits import ANALYSED_RPM, LIMITS
from ..physics.model import CONDITIONS, Operating

REFERENCE = Operating()
"""The paper's reference point (Fig. 4): the default operating conditions."""

PAPER_CONDITIONS = ("normal", "outer", "inner")
"""The paper's conditions, the study's default (``ball`` may be asked for)."""
DEFAULT_AXES = {"clearance_um": "0:100:10", "load_n": "800:4800:800", "rpm": "500,1000,1500",
                "condition": ",".join(PAPER_CONDITIONS)}
"""The paper's grid, as typed on the command line (594 cases)."""
QUICK_AXES = {"clearance_um": "0:100:20", "load_n": "1600,4000", "rpm": "1500",
              "condition": ",".join(PAPER_CONDITIONS)}
"""A small grid holding the reference point, for a smoke run (36 cases)."""
DEFAULT_DURATION_S, DEFAULT_SETTLE_S = 1.0, 0.2
"""Analysed record per case and the start-up transient discarded before it, s."""
QUICK_DURATION_S, QUICK_SETTLE_S = 0.5, 0.05
MAX_AXIS_VALUES = 1000
"""Most values one grid axis may hold."""

_NUMBER = r"\s*[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?\s*"


def parse_axis(text: str, name: str) -> tuple[float, ...]:
    """Values of one numeric grid axis from ``start:stop:step`` (stop included) or ``a,b,c``.

    ``name`` is an :class:`~bearing_ros.physics.model.Operating` field (``clearance_um``,
    ``load_n``, ``rpm``); every value must lie in its range of :data:`~bearing_ros.limits.LIMITS`
    (the speed in :data:`~bearing_ros.limits.ANALYSED_RPM`: the fault lines need one). Values
    come back sorted, without repeats.

    Raises:
        ValueError: naming the axis, for malformed text, a non-positive step, stop < start, more
            than :data:`MAX_AXIS_VALUES` values or a value out of range.
    """
    label = "--" + name.replace("_", "-")
    text = text.strip()
    if re.fullmatch(f"{_NUMBER}:{_NUMBER}:{_NUMBER}", text):
        start, stop, step = (float(v) for v in text.split(":"))
        if not step > 0:
            raise ValueError(f"{label} {text!r}: the step must be positive")
        if stop < start:
            raise ValueError(f"{label} {text!r}: stop is below start")
        count = int(math.floor((stop - start) / step * (1 + 1e-12) + 1e-9)) + 1
        if count > MAX_AXIS_VALUES:
            raise ValueError(f"{label} {text!r}: {count} values, at most {MAX_AXIS_VALUES}")
        values = [round(start + i * step, 9) for i in range(count)]
    elif re.fullmatch(f"{_NUMBER}(?:,{_NUMBER})*", text):
        values = [float(v) for v in text.split(",")]
    else:
        raise ValueError(f"{label} {text!r}: expected start:stop:step or a comma-separated list "
                         "of numbers")
    values = sorted(set(values))
    if len(values) > MAX_AXIS_VALUES:
        raise ValueError(f"{label}: {len(values)} values, at most {MAX_AXIS_VALUES}")
    limit = ANALYSED_RPM if name == "rpm" else LIMITS[name]
    for value in values:
        refusal = limit.refusal(value)
        if refusal:
            raise ValueError(f"{label} {text!r}: {refusal}")
    return tuple(values)


def parse_conditions(text: str) -> tuple[str, ...]:
    """Conditions from ``normal,outer,inner,ball`` (any non-empty subset, in :data:`CONDITIONS`
    order).

    Raises:
        ValueError: for an empty list or an unknown condition.
    """
    names = [part.strip() for part in text.split(",")]
    unknown = [n for n in names if n not in CONDITIONS]
    if not text.strip() or unknown:
        raise ValueError(f"--condition {text!r}: expected a comma-separated subset of "
                         f"{','.join(CONDITIONS)}")
    return tuple(c for c in CONDITIONS if c in names)


@dataclass(frozen=True)
class Grid:
    """The study's axes (sorted values) and the defect shared by every defective case.

    Attributes:
        clearance_um: diametral clearances, um.
        load_n: radial loads, N.
        rpm: shaft speeds, rev/min.
        conditions: subset of :data:`~bearing_ros.physics.model.CONDITIONS`.
        defect_width_mm, defect_depth_mm: the spall, mm (defaults of
            :class:`~bearing_ros.physics.model.Operating`).
    """

    clearance_um: tuple[float, ...]
    load_n: tuple[float, ...]
    rpm: tuple[float, ...]
    conditions: tuple[str, ...]
    defect_width_mm: float = REFERENCE.defect_width_mm
    defect_depth_mm: float = REFERENCE.defect_depth_mm

    @classmethod
    def parse(cls, axes: Mapping[str, str]) -> "Grid":
        """A grid from command-line texts keyed like :data:`DEFAULT_AXES`.

        Raises:
            ValueError: see :func:`parse_axis` and :func:`parse_conditions`.
        """
        return cls(parse_axis(axes["clearance_um"], "clearance_um"),
                   parse_axis(axes["load_n"], "load_n"), parse_axis(axes["rpm"], "rpm"),
                   parse_conditions(axes["condition"]))

    def cases(self) -> list[Operating]:
        """Every case, ordered by condition, speed, load and clearance (clearance fastest)."""
        return [Operating(rpm=r, load_n=f, clearance_um=c, condition=cond,
                          defect_width_mm=self.defect_width_mm,
                          defect_depth_mm=self.defect_depth_mm)
                for cond in self.conditions for r in self.rpm for f in self.load_n
                for c in self.clearance_um]

    def __len__(self) -> int:
        return len(self.conditions) * len(self.rpm) * len(self.load_n) * len(self.clearance_um)

    def reference(self) -> tuple[float, float, float]:
        """The grid point nearest the paper's reference (rpm, load_n, clearance_um), per axis."""
        def nearest(values: Sequence[float], target: float) -> float:
            return min(values, key=lambda v: abs(v - target))
        return (nearest(self.rpm, REFERENCE.rpm), nearest(self.load_n, REFERENCE.load_n),
                nearest(self.clearance_um, REFERENCE.clearance_um))

    def as_dict(self) -> dict[str, Any]:
        return {"clearance_um": list(self.clearance_um), "load_n": list(self.load_n),
                "rpm": list(self.rpm), "conditions": list(self.conditions),
                "defect_width_mm": self.defect_width_mm, "defect_depth_mm": self.defect_depth_mm}
