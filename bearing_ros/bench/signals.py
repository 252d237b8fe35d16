"""Closed-form bearing fault signals at any speed profile, independent of the 6-DOF model.

A train of impacts at the fault's kinematic instants, each ringing one damped resonance, plus
white sensor noise: the classic envelope-analysis signal model (McFadden and Smith 1984). The
instants follow the shaft angle exactly (:func:`~bearing_ros.analysis.order.angle_from_speed`),
so a run-up or a coast-down moves every line with the speed while the fault orders stay fixed:

- ``outer``: one impact per BPFO / f_r of a shaft revolution, equal (the load zone is fixed).
- ``inner``: one per BPFI / f_r, weighted ``1 + m cos(2 pi theta)`` (the spall turns with the
  shaft through the load zone; theta the shaft angle in revolutions).
- ``ball``: one per 2 BSF / f_r (the defect strikes the outer and the inner race in turn),
  weighted ``1 + m cos(2 pi FTF/f_r theta)`` (the cage carries the ball through the load zone),
  every second (inner-race) strike ``inner_strike`` times as strong (a weaker path to the sensor).
- ``normal``: noise alone.

Used by the tests of the order tracking (``bench-monitor --diagnosis`` simulates the model);
they are synthetic signals, so results on them are self-consistency checks of the diagnosis, not
accuracy.
"""

from __future__ import annotations

import numpy as np

from ..analysis.order import angle_from_speed, check_speed
from ..physics.bearing import Bearing, fault_frequencies

SIGNAL_CONDITIONS = ("normal", "outer", "inner", "ball")


def fault_orders(bearing: Bearing) -> dict[str, float]:
    """Impacts per shaft revolution of each fault, and the cage order."""
    f = fault_frequencies(bearing, 60.0)  # 1 rev/s: frequencies are orders
    return {"outer": f.bpfo_hz, "inner": f.bpfi_hz, "ball": 2 * f.bsf_hz, "cage": f.ftf_hz}


def fault_signal(condition: str, bearing: Bearing, shaft_hz: np.ndarray, fs_hz: float, *,
                 impact_m_s2: float = 5.0, resonance_hz: float = 7000.0, decay_s: float = 4e-4,
                 modulation: float = 0.8, inner_strike: float = 0.5, noise_rms: float = 1.0,
                 seed: int = 0) -> np.ndarray:
    """The signal of one condition, m/s^2, one sample per value of ``shaft_hz`` (rev/s).

    ``impact_m_s2``: peak of one unit impact's ringing; ``noise_rms``: white noise, m/s^2.
    """
    if condition not in SIGNAL_CONDITIONS:
        raise ValueError(f"condition must be one of {', '.join(SIGNAL_CONDITIONS)}, got "
                         f"{condition!r}")
    speed = check_speed(shaft_hz, np.size(shaft_hz))
    n = speed.size
    rng = np.random.default_rng(seed)
    x = noise_rms * rng.standard_normal(n)
    if condition == "normal":
        return x
    angle = angle_from_speed(speed, fs_hz)
    orders = fault_orders(bearing)
    phase0 = rng.uniform()  # where the first impact falls
    k = np.arange(int(np.ceil(angle[-1] * orders[condition] + 1)))
    impact_angle = (k + phase0) / orders[condition]
    impact_angle = impact_angle[impact_angle < angle[-1]]
    weights = np.ones(impact_angle.size)
    if condition == "inner":
        weights += modulation * np.cos(2 * np.pi * impact_angle)
    elif condition == "ball":
        weights += modulation * np.cos(2 * np.pi * orders["cage"] * impact_angle)
        weights[1::2] *= inner_strike
    at = np.interp(impact_angle, angle, np.arange(n))  # sample index of each impact
    train = np.zeros(n)
    np.add.at(train, np.minimum(np.round(at).astype(int), n - 1), weights)
    tk = np.arange(int(8 * decay_s * fs_hz)) / fs_hz
    kernel = impact_m_s2 * np.exp(-tk / decay_s) * np.sin(2 * np.pi * resonance_hz * tk)
    return x + np.convolve(train, kernel)[:n]


def ramp(rpm_start: float, rpm_end: float, duration_s: float, fs_hz: float) -> np.ndarray:
    """Shaft speed of a linear run-up or coast-down, rev/s per sample."""
    n = int(round(duration_s * fs_hz))
    return np.linspace(rpm_start, rpm_end, n) / 60.0
