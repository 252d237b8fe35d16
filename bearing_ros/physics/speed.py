"""A shaft speed that varies with time: :class:`SpeedProfile`, piecewise linear in time.

The integrator (:mod:`bearing_ros.physics.integrator`) takes from it, for every fine step, the
step's mean shaft speed (the closed-form integral of the profile over the step divided by the
step), so that the shaft and cage angles at the ends of the steps are the exact integral of the
speed; the output samples carry the instantaneous speed (:meth:`SpeedProfile.rpm_at`). Plain
NumPy; the reference solver (:mod:`bearing_ros.physics.reference`) reads only the knots.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..limits import LIMITS, shown

RPM_TO_RAD_S = 2 * math.pi / 60.0
"""rev/min to rad/s."""


@dataclass(frozen=True)
class SpeedProfile:
    """Shaft speed, rev/min, linear between knots ``(times_s[k], rpm[k])`` and constant before the
    first and after the last. Times never decrease; two knots at one time are a step.

    Attributes:
        times_s: knot times, s (1-D, non-decreasing, finite).
        rpm: speeds at the knots, rev/min (each in ``LIMITS['rpm']``).

    Raises:
        ValueError: (one line) for mismatched, empty, decreasing or out-of-range knots.
    """

    times_s: tuple[float, ...]
    rpm: tuple[float, ...]

    def __post_init__(self) -> None:
        times = tuple(float(t) for t in self.times_s)
        speeds = tuple(float(r) for r in self.rpm)
        object.__setattr__(self, "times_s", times)
        object.__setattr__(self, "rpm", speeds)
        if not times or len(times) != len(speeds):
            raise ValueError("a speed profile needs one speed per knot time, and at least one")
        if not all(math.isfinite(t) and t >= 0 for t in times):
            raise ValueError(f"speed profile times must be finite and >= 0 s, got {shown(times)}")
        if any(b < a for a, b in zip(times, times[1:])):
            raise ValueError(f"speed profile times must not decrease, got {shown(times)}")
        for r in speeds:
            LIMITS["rpm"].check("speed profile rpm", r)

    @classmethod
    def constant(cls, rpm: float) -> SpeedProfile:
        """The speed ``rpm`` at all times."""
        return cls((0.0,), (rpm,))

    @classmethod
    def parse(cls, text: str) -> SpeedProfile:
        """``T1:RPM1,T2:RPM2,...`` (s and rev/min, times strictly increasing).

        Raises:
            ValueError: one line naming what is wrong.
        """
        times, speeds = [], []
        for part in text.split(","):
            t, sep, r = part.partition(":")
            try:
                if not sep:
                    raise ValueError
                times.append(float(t))
                speeds.append(float(r))
            except ValueError:
                raise ValueError(f"expected T:RPM pairs separated by commas (e.g. "
                                 f"0:900,4:1800), got {shown(part.strip())}") from None
        if any(b <= a for a, b in zip(times, times[1:])):
            raise ValueError(f"the times must increase, got {shown(tuple(times))}")
        return cls(tuple(times), tuple(speeds))

    def rpm_at(self, t: np.ndarray | float) -> np.ndarray:
        """Instantaneous speed at times ``t`` (s), rev/min."""
        return np.interp(t, self.times_s, self.rpm)

    def constant_over(self, t0: float, t1: float) -> float | None:
        """The speed (rev/min) when it is one constant over [t0, t1], else None."""
        times = np.asarray(self.times_s)
        lo, hi = np.searchsorted(times, t0, "right"), np.searchsorted(times, t1, "left")
        inside = self.rpm[max(lo - 1, 0):min(hi + 1, len(self.rpm))]
        return inside[0] if min(inside) == max(inside) else None

    def mean_speeds(self, t0: float, h: float, steps: int) -> np.ndarray:
        """Mean shaft speed over each step [t0 + j h, t0 + (j + 1) h], j < steps, rad/s.

        The speed is linear inside a step without a knot, so its mean is the speed at the step's
        midpoint; a step holding knots is summed piece by piece between them.
        """
        start = t0 + h * np.arange(steps)
        out = self.rpm_at(start + h / 2)
        times = np.asarray(self.times_s)
        for knot in np.unique(times[(times > t0) & (times < t0 + h * steps)]):
            j = int((knot - t0) // h)
            a, b = start[j], start[j] + h
            cuts = np.concatenate([[a], times[(times > a) & (times < b)], [b]])
            # a step at a knot: the mean of each piece is its midpoint value on the piece's side
            mids = (cuts[:-1] + cuts[1:]) / 2
            out[j] = float(np.sum(self.rpm_at(mids) * np.diff(cuts))) / h
        return out * RPM_TO_RAD_S

    def ramp(self, t: float, rpm: float, ramp_s: float) -> SpeedProfile:
        """This profile up to ``t``, then linear from its speed at ``t`` to ``rpm`` over
        ``ramp_s`` (0: a step at ``t``), constant after."""
        keep = [(a, r) for a, r in zip(self.times_s, self.rpm) if a < t]
        now = float(self.rpm_at(t))
        knots = keep + [(t, now), (t + ramp_s, rpm)]
        return SpeedProfile(tuple(k[0] for k in knots), tuple(k[1] for k in knots))

    def shifted(self, shift_s: float) -> SpeedProfile:
        """The same speed on a clock that starts ``shift_s`` later (knots before its 0 become
        one knot at 0)."""
        knots = [(t - shift_s, r) for t, r in zip(self.times_s, self.rpm) if t > shift_s]
        knots.insert(0, (0.0, float(self.rpm_at(shift_s))))
        return SpeedProfile(tuple(k[0] for k in knots), tuple(k[1] for k in knots))

    def as_text(self) -> str:
        """``T1:RPM1,T2:RPM2,...`` (what :meth:`parse` reads)."""
        return ",".join(f"{_exact(t)}:{_exact(r)}" for t, r in zip(self.times_s, self.rpm))


def _exact(value: float) -> str:
    """The shortest text that reads back as ``value`` exactly (``900``, ``0.05``)."""
    short = f"{value:g}"
    return short if float(short) == value else repr(value)
