"""The spall's kinematics: the ball's drop over it (step or geometric profile) and its rate, and
the pass phase's breakpoints (spall edges, pass boundaries, a geometric spall's centre and floor
edges), where the kernels split their steps."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .params import P_ARC_RADIUS, P_BALL_RADIUS, P_DEPTH, P_FLOOR, P_GEOMETRIC, P_HALF_ANGLE


@nb.njit(cache=True, fastmath=True, inline="always")
def spall_drop(phase: float, p: np.ndarray) -> float:
    """Drop of the ball over the spall at pass phase ``phase``, m: the depth (step profile) or
    the ball centre's path over the edges (geometric; the model's ``spall_drop``)."""
    if p[P_GEOMETRIC] == 0.0:
        return p[P_DEPTH]
    u = p[P_ARC_RADIUS] * (p[P_HALF_ANGLE] - abs(phase))
    if u <= 0.0:
        return 0.0
    r = p[P_BALL_RADIUS]
    return min(r - math.sqrt(max(r * r - u * u, 0.0)), p[P_DEPTH])


@nb.njit(cache=True, fastmath=True, inline="always")
def spall_drop_rate(phase: float, rate: float, p: np.ndarray) -> float:
    """Time derivative of :func:`spall_drop` at phase speed ``rate``, m/s."""
    if p[P_GEOMETRIC] == 0.0 or abs(phase) < p[P_FLOOR]:
        return 0.0
    u = p[P_ARC_RADIUS] * (p[P_HALF_ANGLE] - abs(phase))
    r = p[P_BALL_RADIUS]
    if u <= 0.0 or u >= r:
        return 0.0
    return -math.copysign(p[P_ARC_RADIUS], phase) * u / math.sqrt(r * r - u * u) * rate



@nb.njit(cache=True, fastmath=True, inline="always")
def next_breakpoint(phase: float, rate: float, half: float, depth: float,
                    pitch: float, floor: float) -> float:
    """The pass phase of the next spall edge (+/- half), pass boundary (+/- pitch/2; pitch the
    phase's period) or, for a geometric spall (``floor`` >= 0), its centre and +/- floor."""
    edges = depth > 0.0 and half > 0.0
    if rate > 0.0:
        best = 0.5 * pitch
        if edges:
            if phase < -half:
                best = -half
            elif floor >= 0.0 and phase < -floor:
                best = -floor
            elif floor >= 0.0 and phase < 0.0:
                best = 0.0
            elif floor > 0.0 and phase < floor:
                best = floor
            elif phase < half:
                best = half
        return best
    best = -0.5 * pitch
    if edges:
        if phase > half:
            best = half
        elif floor >= 0.0 and phase > floor:
            best = floor
        elif floor >= 0.0 and phase > 0.0:
            best = 0.0
        elif floor > 0.0 and phase > -floor:
            best = -floor
        elif phase > -half:
            best = -half
    return best



@nb.njit(cache=True, fastmath=True)
def clear_steps(phase: float, rate: float, half: float, depth: float, pitch: float,
                floor: float, h: float) -> int:
    """Whole steps h before the step that holds the next breakpoint (one early when in doubt)."""
    if rate == 0.0:
        return 1 << 62
    steps = (next_breakpoint(phase, rate, half, depth, pitch, floor) - phase) / rate / h
    return int(min(steps - 1e-3, 1e18))
