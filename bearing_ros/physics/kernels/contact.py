"""The right-hand side, written once as scalar functions (scalars in, scalars out): a ball's
contact line, deflection and force, the sensor's spring force and acceleration, the accelerations
of shaft, housing and sensor; the resultant over the balls and the derivative of the state; a
ball's deflection rate and the crossing time of a contact event.

All are ``inline="always"`` (but :func:`crossing`): the scalar kernel calls them for one case,
the lock-step kernel per case inside its loops over the cases, which LLVM then vectorises.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .surface import ball_depth
from .params import (R_C, R_CH, R_CR, R_HALF_CLEARANCE, R_INV_MH, R_INV_MR, R_INV_MS, R_K, R_KH,
                     R_KR, R_LOAD, R_REACTION)


@nb.njit(cache=True, fastmath=True, inline="always")
def rotate(c: float, s: float, cr: float, sr: float) -> tuple[float, float]:
    """(cos, sin) of the angle (c, s) turned by the angle (cr, sr): a ball's contact line
    (cos phi_i, sin phi_i) from the cage angle and the ball's offset, or the cage angle of an RK
    stage from the step's start and the stage rotation."""
    return c * cr - s * sr, s * cr + c * sr


@nb.njit(cache=True, fastmath=True, inline="always")
def deflection_of(rx: float, ry: float, ci: float, si: float, hc: float,
                  depth: float) -> float:
    """delta_i = (x_s - x_h) cos phi_i + (y_s - y_h) sin phi_i - c/2 - depth, m (rx, ry the
    shaft's displacement relative to the housing, hc = c/2, depth the spall depth under the
    ball or 0)."""
    return rx * ci + ry * si - hc - depth


@nb.njit(cache=True, fastmath=True, inline="always")
def ball_force(rx: float, ry: float, vx: float, vy: float, ci: float, si: float, hc: float,
               depth: float, k: float, cd: float, damped: float) -> tuple[float, float]:
    """Force of one ball on the housing, (Q_i cos phi_i, Q_i sin phi_i), N.

    ``Q_i = K max(delta_i, 0)^1.5 + C delta_i'``, the damping term only where ``damped`` (its
    contact flag, 0 or 1); (vx, vy) is the shaft's velocity relative to the housing, m/s.
    """
    d = deflection_of(rx, ry, ci, si, hc, depth)
    q = 0.0
    if d > 0.0:
        q = k * d * math.sqrt(d)
    if damped:
        q += cd * (vx * ci + vy * si)
    return q * ci, q * si


@nb.njit(cache=True, fastmath=True, inline="always")
def _sensor_force(xh: float, xr: float, vh: float, vr: float, kr: float, cr: float) -> float:
    """Force of the sensor mount on the sensor along one axis, K_r (x_h - x_r) + C_r (x_h' -
    x_r'), N (the housing feels its opposite)."""
    return kr * (xh - xr) + cr * (vh - vr)


@nb.njit(cache=True, fastmath=True, inline="always")
def sensor_acceleration(xh: float, yh: float, xr: float, yr: float, vxh: float, vyh: float,
                        vxr: float, vyr: float, kr: float, cr: float,
                        imr: float) -> tuple[float, float]:
    """The output, (X_r'', Y_r''), m/s^2: the sensor's acceleration (imr = 1 / m_r)."""
    return (_sensor_force(xh, xr, vxh, vxr, kr, cr) * imr,
            _sensor_force(yh, yr, vyh, vyr, kr, cr) * imr)


@nb.njit(cache=True, fastmath=True, inline="always")
def accelerations(xh: float, yh: float, xr: float, yr: float, vxh: float, vyh: float,
                  vxr: float, vyr: float, fx: float, fy: float, load: float, kh: float,
                  ch: float, kr: float, cr: float, ims: float, imh: float, imr: float,
                  rh: float) -> tuple[float, float, float, float, float, float]:
    """(x_s'', y_s'', x_h'', y_h'', x_r'', y_r''), m/s^2, for the bearing force (fx, fy) on the
    housing, N (the equations of motion of :mod:`~bearing_ros.physics.model`); the housing
    feels ``rh`` times the sensor mount's force (1; 0: the paper's printed form)."""
    sx = _sensor_force(xh, xr, vxh, vxr, kr, cr)
    sy = _sensor_force(yh, yr, vyh, vyr, kr, cr)
    axr, ayr = sensor_acceleration(xh, yh, xr, yr, vxh, vyh, vxr, vyr, kr, cr, imr)
    return (-fx * ims, (-fy - load) * ims, (fx - kh * xh - ch * vxh - rh * sx) * imh,
            (fy - kh * yh - ch * vyh - rh * sy) * imh, axr, ayr)


@nb.njit(cache=True, fastmath=True, inline="always")
def contact_force(y: np.ndarray, c: float, s: float, rhs: tuple, flags: int,
                  spall: int, depth: float, offsets: np.ndarray, balls: np.ndarray | None,
                  u: float) -> tuple[float, float]:
    """Resultant (sum Q_i cos phi_i, sum Q_i sin phi_i) on the housing, N; cage at (c, s), ball
    ``spall`` ``depth`` (m) over the spall, the parameters ``rhs`` (:func:`~.params.rhs_scalars`);
    ``balls`` None, or the rig's surface profile under the balls, at the fraction ``u`` of the
    fine step (:mod:`.surface`).
    """
    rx = y[0] - y[2]
    ry = y[1] - y[3]
    vx = y[6] - y[8]
    vy = y[7] - y[9]
    fx = 0.0
    fy = 0.0
    for i in range(offsets.shape[1]):
        ci, si = rotate(c, s, offsets[0, i], offsets[1, i])
        qx, qy = ball_force(rx, ry, vx, vy, ci, si, rhs[R_HALF_CLEARANCE],
                            ball_depth(balls, i, spall, depth, u), rhs[R_K], rhs[R_C],
                            (flags >> i) & 1)
        fx += qx
        fy += qy
    return fx, fy


@nb.njit(cache=True, fastmath=True, inline="always")
def derivative(y: np.ndarray, fx: float, fy: float, rhs: tuple, out: np.ndarray,
               j: int) -> None:
    """Row j of ``out`` = dy/dt for the contact force (fx, fy) and the parameters ``rhs``
    (:func:`~.params.rhs_scalars`) (rows, not views: no refcounts)."""
    for q in range(6):
        out[j, q] = y[6 + q]
    (out[j, 6], out[j, 7], out[j, 8], out[j, 9], out[j, 10],
     out[j, 11]) = accelerations(y[2], y[3], y[4], y[5], y[8], y[9], y[10], y[11], fx, fy,
                                 rhs[R_LOAD], rhs[R_KH], rhs[R_CH], rhs[R_KR], rhs[R_CR],
                                 rhs[R_INV_MS], rhs[R_INV_MH], rhs[R_INV_MR], rhs[R_REACTION])


@nb.njit(cache=True, fastmath=True, inline="always")
def deflection(y: np.ndarray, c: float, s: float, omega: float, hc: float, depth: float,
               co: float, so: float) -> tuple[float, float]:
    """delta of a ball at offset (co, so) from the cage angle (c, s), and its full time derivative
    (including the turning of the contact line at omega). Scalars only besides y: the hot loop
    calls this per ball and array arguments would cost reference counting."""
    ci, si = rotate(c, s, co, so)
    rx = y[0] - y[2]
    ry = y[1] - y[3]
    d = deflection_of(rx, ry, ci, si, hc, depth)
    rate = (y[6] - y[8]) * ci + (y[7] - y[9]) * si + omega * (ry * ci - rx * si)
    return d, rate


@nb.njit(cache=True, fastmath=True)
def crossing(d0: float, r0: float, d1: float, r1: float, tau: float) -> float:
    """First root in (0, 1] of the cubic Hermite interpolant of delta, as a fraction of tau."""
    lo, hi = 0.0, 1.0
    positive_end = d1 > 0.0
    for _ in range(48):
        u = 0.5 * (lo + hi)
        u2 = u * u
        u3 = u2 * u
        v = ((2 * u3 - 3 * u2 + 1) * d0 + (u3 - 2 * u2 + u) * tau * r0
             + (3 * u2 - 2 * u3) * d1 + (u3 - u2) * tau * r1)
        if (v > 0.0) == positive_end:
            hi = u
        else:
            lo = u
    return hi
