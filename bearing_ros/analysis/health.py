"""Health with hysteresis: the level a monitor publishes from the levels of its windows.

Pure Python, no ROS. The fault call and the clearance each give a level per window
(:func:`~bearing_ros.analysis.health_rules.health_level`); the published level is the higher of
two filtered levels. The clearance level is the interval's: it rises at once when the estimate's
whole 95 % interval lies beyond a class limit and falls at once when the whole interval lies
below it (the point estimate alone never raises it); otherwise a level moves only when the last
``hysteresis_updates`` windows all put it on the same side, and then to the level all of them
support. The fault level moves
only that way (a fault call has no interval).
"""

from __future__ import annotations

import math
from collections import deque

from ..physics.bearing import Bearing
from .estimator import HealthReport
from .health_rules import HEALTH_LEVELS, health_level


class _Level:
    """One filtered level (an index into HEALTH_LEVELS) and the raw levels of recent windows."""

    def __init__(self, updates: int) -> None:
        self.level = 0
        self.recent: deque[int] = deque(maxlen=updates)

    def step(self, raw: int | None, sure_low: int = 0, sure_high: int = 2) -> None:
        """One window's raw level (None: no say) and the bounds it is certain of."""
        if raw is None:
            self.recent.clear()
            return
        self.recent.append(raw)
        if sure_low > self.level:
            self.level = sure_low
        elif sure_high < self.level:
            self.level = sure_high
        elif len(self.recent) == self.recent.maxlen:
            if min(self.recent) > self.level:
                self.level = min(self.recent)
            elif max(self.recent) < self.level:
                self.level = max(self.recent)

    def pending(self) -> int:
        """How many of the latest windows in a row put the level elsewhere."""
        count = 0
        for raw in reversed(self.recent):
            if raw == self.level:
                break
            count += 1
        return count


class HealthFilter:
    """OK / WARN / ERROR with hysteresis (the rule: see the module docstring).

    Args:
        updates: windows that must agree before a level moves without the interval's say
            (:attr:`~bearing_ros.analysis.stream_facts.MonitorSettings.hysteresis_updates`).
    """

    def __init__(self, updates: int) -> None:
        self.updates = updates
        self.reset()

    def reset(self) -> None:
        self._fault = _Level(self.updates)
        self._clearance = _Level(self.updates)

    def __call__(self, report: HealthReport, bearing: Bearing) -> tuple[str, str]:
        """The filtered level of a window's report and a note when it differs from the window's
        own level (``""`` otherwise)."""
        fault_level, _ = health_level(report.fault, report.fault_confidence, math.nan, bearing)
        self._fault.step(HEALTH_LEVELS.index(fault_level))
        if math.isfinite(report.clearance_um):
            def rank(c: float) -> int:
                return HEALTH_LEVELS.index(health_level("none", 0.0, c, bearing)[0])

            low = rank(report.clearance_um_low)  # the interval's level, not the point's
            self._clearance.step(low, low, rank(report.clearance_um_high))
        else:
            self._clearance.step(None)
        level = HEALTH_LEVELS[max(self._fault.level, self._clearance.level)]
        if level == report.health:
            return level, ""
        waiting = max(self._fault.pending(), self._clearance.pending())
        return level, (f"{level} held: the window says {report.health} ({waiting} of "
                       f"{self.updates} windows in a row)")
