"""The health rules: the ISO class a clearance interval reaches and a window's health level.

Pure Python, no ROS; clearances in micrometres. :func:`health_level` gives the level of one
window from its fault call and its clearance (:mod:`~bearing_ros.analysis.estimator`'s report);
:class:`~bearing_ros.analysis.health.HealthFilter` filters those levels into the published one.

**Health rules** (:func:`health_level`): the clearance's level follows its interval, not the
point (research issue 22: the point rule raised 50 false ERRORs in 288 off-model cases, the
interval rule none):

- ``ERROR``: an outer or inner race fault with confidence >= :data:`HIGH_CONFIDENCE`, or the
  whole clearance interval beyond the largest C5 clearance of the bearing's bore.
- ``WARN``: any other fault call (a race fault with lower confidence, ``ball``, ``unknown``), or
  the whole interval above the upper limit of the nominal class (CN).
- ``OK``: otherwise; an interval that reaches beyond C5 is noted ("may be beyond C5").
"""

from __future__ import annotations

import math

from ..physics.bearing import Bearing, clearance_classes, clearance_table

HIGH_CONFIDENCE = 0.8
"""Fault confidence from which a race fault is an ERROR."""

NOMINAL_CLASS = "CN"
"""The ISO class a new bearing is assumed to have."""

HEALTH_LEVELS: tuple[str, ...] = ("OK", "WARN", "ERROR")


def iso_class(clearance_um: float, bearing: Bearing, low_um: float | None = None,
              high_um: float | None = None) -> str:
    """The ISO 5753-1 class(es) of a clearance, joined by ``/`` where classes overlap; given its
    interval ``[low_um, high_um]``, every class the interval reaches, as ``A/B`` for two and
    ``A to B`` for more (``below C2 to beyond C5``: the interval says nothing of the class)."""
    if not math.isfinite(clearance_um):
        return "unknown"
    if low_um is None or high_um is None or not (math.isfinite(low_um)
                                                  and math.isfinite(high_um)):
        return "/".join(clearance_classes(clearance_um, bearing.bore))
    table = clearance_table(bearing.bore)
    order = ["below C2", *table, "beyond C5"]
    reached = set(clearance_classes(low_um, bearing.bore)) \
        | set(clearance_classes(high_um, bearing.bore)) \
        | {c for c, (lo, hi) in table.items() if lo <= high_um and hi >= low_um}
    names = [c for c in order if c in reached]
    return "/".join(names) if len(names) <= 2 else f"{names[0]} to {names[-1]}"


def health_level(fault: str, confidence: float, clearance_um: float, bearing: Bearing,
                 low_um: float | None = None, high_um: float | None = None
                 ) -> tuple[str, list[str]]:
    """OK / WARN / ERROR and the reasons, by the rules of the module docstring: the clearance by
    its interval ``[low_um, high_um]`` (None: the point alone, an interval of no width)."""
    reasons: list[str] = []
    level = 0
    table = clearance_table(bearing.bore)
    if fault in ("outer", "inner"):
        strong = confidence >= HIGH_CONFIDENCE
        level = max(level, 2 if strong else 1)
        reasons.append(f"{fault} race fault (confidence {confidence:.2f})")
    elif fault in ("ball", "unknown"):
        level = max(level, 1)
        reasons.append(f"fault {fault} (confidence {confidence:.2f})")
    if math.isfinite(clearance_um):
        low = clearance_um if low_um is None or not math.isfinite(low_um) else low_um
        high = clearance_um if high_um is None or not math.isfinite(high_um) else high_um
        top = max(hi for _, hi in table.values())
        nominal = table[NOMINAL_CLASS][1] if NOMINAL_CLASS in table else math.inf
        if low > top:
            level = 2
            reasons.append(f"clearance beyond C5: {clearance_um:.1f} um, the whole interval "
                           f"above {top:g} um")
        elif low > nominal:
            level = max(level, 1)
            reasons.append(f"clearance above {NOMINAL_CLASS}: {clearance_um:.1f} um, the whole "
                           f"interval above {nominal:g} um")
        if high > top and low <= top:
            reasons.append(f"clearance may be beyond C5 (interval reaches {high:g} um)")
    return HEALTH_LEVELS[level], reasons
