"""The rig's terms inside the scalar kernel: the race surface profile in every ball's deflection
and the bearing force on the housing as an output (:mod:`bearing_ros.physics.rig`).

The scalar kernel takes one more argument, ``rig``: ``None`` for the paper's model, or the tuple
``(table, balls, aux)`` of a rig with a surface or with structural modes. The calls below are
numba overloads dispatched on its *type*: for ``None`` each compiles to exactly the expression
the plain kernel had (a depth, a zero rate, nothing), so the plain kernel is the same compiled
arithmetic as before (tested bit for bit) and pays nothing, while the tuple compiles a separate
variant of the kernel, only when a rig that needs it is simulated. (A run-time flag instead was
measured 6 % slower and not bit-identical: ``fastmath`` contracts differently around it.)

The tuple:

* ``table`` (2, nt + 1) float64: the radial profile of the outer race (row 0, fixed to the
  housing) and of the inner race (row 1, turning with the shaft), m, positive where the race
  stands proud (the ball is pressed deeper), at the angles ``2 pi k / nt`` of the race; column
  nt repeats column 0. nt = 0 (a (2, 1) table): no surface, only the force output.
* ``balls`` (:data:`N_BALL_ROWS`, N_b) float64: per ball the profile under it at the start
  (``B_R0``) and the end (``B_R1``) of the current fine step, m, whether ``B_R1`` was read at
  the last step (``B_FRESH``, 1.0 or 0.0), and its offset from its nominal place where it reads
  the profiles (``B_OFFSET``, rad, constant: :func:`~bearing_ros.physics.surface.ball_offsets`).
* ``aux`` (:data:`N_AUX`,) float64: the bound ``max|r_o| + max|r_i|`` (``A_BOUND``, m) and the
  bearing force on the housing at the current step's start, static load removed (``A_FX``,
  ``A_FY``, N).

**The profile term.** Ball i at angle phi_i touches the outer race at phi_i and the inner race
at phi_i - theta_s, and reads both ``d_i`` (``B_OFFSET``) further on, so its deflection gains
``r_i = r_o(phi_i + d_i) + r_in(phi_i + d_i - theta_s)`` (delta_i = ... - c/2 - depth + r_i,
linear interpolation in the table). The profile is read once
per fine step at the step's end (its start is the last step's end) and taken linear in time
within the step, so the RK stages see a smooth forcing and the method keeps its order: the
forcing is the profile sampled at the fine rate with a first-order hold (-0.3 % at 2 kHz, -2 %
at 5 kHz at 76.8 kHz: the hold's sinc squared). Only balls that can reach contact within the
step are read (their deflection without the profile above minus the bound and the step's motion
with a margin; the others get 0).

**The force output.** ``F = (-m_s x_s'', -m_s y_s'' - F_load) + (0, F_load)``, the balls' force on
the housing less the static load, taken from the first RK stage of the step's first piece: no
extra evaluation. It goes to rows 2-3 of the kernel's output.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numba import types
from numba.extending import overload

from .params import (F_COS, F_EPS, F_SIN, F_THETA_C, F_THETA_S, P_H, P_HALF_CLEARANCE, P_MS,
                     P_OMEGA_CAGE, P_OMEGA_SHAFT, P_SLIP_CAGE)

B_R0 = 0
"""Row of ``balls``: the profile under each ball at the start of the fine step, m."""
B_R1 = 1
"""Row of ``balls``: the profile under each ball at the end of the fine step, m."""
B_FRESH = 2
"""Row of ``balls``: 1.0 where ``B_R1`` was read at the last step (it becomes the next start)."""
B_OFFSET = 3
"""Row of ``balls``: the ball's offset from its nominal place 2 pi i / N_b, rad (constant)."""
N_BALL_ROWS = 4
"""Rows of ``balls``."""
A_BOUND = 0
"""Slot of ``aux``: max|r_o| + max|r_in|, m (how far the profile can move a deflection)."""
A_FX = 1
"""Slot of ``aux``: x bearing force on the housing at the step's start, N."""
A_FY = 2
"""Slot of ``aux``: y bearing force on the housing at the step's start, static load removed, N."""
N_AUX = 3
"""Slots of ``aux``."""
REACH_MARGIN = 4.0
"""A ball is read when its deflection without the profile is above ``-(bound + REACH_MARGIN h
(|v_rel| + |omega_c| |r_rel|))``: the step's motion four times over."""
_TWO_PI = 2.0 * math.pi


def surface_step(table, balls, aux, y, fstate, p, offsets):  # pragma: no cover (overloaded)
    """Read the profile under every ball that can reach contact at the end of the coming fine
    step (its start: the last step's end, or read now); no-op for ``table`` None."""


def rig_table(rig):  # pragma: no cover
    """The ``table`` array of ``rig`` (None for None)."""


def rig_balls(rig):  # pragma: no cover
    """The ``balls`` array of ``rig`` (None for None): the kernels read it, not the tuple,
    inside their loops (taking an array out of a tuple costs a reference count each time)."""


def rig_aux(rig):  # pragma: no cover
    """The ``aux`` array of ``rig`` (None for None)."""


def ball_depth(balls, i, spall, depth, u):  # pragma: no cover
    """The depth ball i loses, m: the spall's ``depth`` if it is the ``spall`` ball (else 0),
    less the surface profile under it at the fraction ``u`` of the fine step (``balls`` the
    rig's, or None)."""


def depth_rate(balls, i, p):  # pragma: no cover
    """Time derivative of :func:`ball_depth`'s profile part, m/s (0 for ``balls`` None)."""


def keep_force(aux, k, p, first):  # pragma: no cover
    """Keep the bearing force of the RK stage derivatives ``k[0]`` in ``aux`` when ``first``
    (the step's first piece); no-op for ``aux`` None."""


def put_force(aux, out, j):  # pragma: no cover
    """``out[2:4, j]`` = the kept bearing force; no-op for ``aux`` None."""


def _is_none(rig) -> bool:
    return isinstance(rig, (types.NoneType, types.Omitted))


@nb.njit(cache=True, fastmath=True, inline="always")
def profile_at(table: np.ndarray, row: int, angle: float, scale: float) -> float:
    """Race profile of ``row`` at ``angle`` (rad, any value), m: linear interpolation between
    the table's points (``scale`` = nt / 2 pi)."""
    # np.floor, not math.floor: numba's math.floor returns an int, which cost a conversion to
    # int64 and back per read (the same value, one dependent conversion pair less)
    angle -= _TWO_PI * np.floor(angle * (1.0 / _TWO_PI))
    u = angle * scale
    nt = table.shape[1] - 1
    k = min(int(u), nt - 1)
    t = u - k
    return table[row, k] + t * (table[row, k + 1] - table[row, k])


@nb.njit(cache=True, fastmath=True, inline="always")  # a call per fine step cost the variant 25 %
def _surface_step(table: np.ndarray, balls: np.ndarray, aux: np.ndarray, y: np.ndarray,
                  fstate: np.ndarray, p: np.ndarray, offsets: np.ndarray) -> None:
    # One exit (nt = 0 runs no ball): with an early return the three arrays' reference counts
    # (numba's, for the inlined arguments) were not pruned, three calls per fine step that cost
    # the variant about 10 % of its CPU.
    nt = table.shape[1] - 1
    h = p[P_H]
    om_c = p[P_OMEGA_CAGE] + fstate[F_EPS] * p[P_SLIP_CAGE]
    rx, ry = y[0] - y[2], y[1] - y[3]
    reach = aux[A_BOUND] + REACH_MARGIN * h * (abs(y[6] - y[8]) + abs(y[7] - y[9])
                                               + abs(om_c) * (abs(rx) + abs(ry))) + 1e-12
    th_c, th_s = fstate[F_THETA_C], fstate[F_THETA_S]
    th_c1, th_s1 = th_c + om_c * h, th_s + p[P_OMEGA_SHAFT] * h
    c, s = fstate[F_COS], fstate[F_SIN]
    hc = p[P_HALF_CLEARANCE]
    n_balls = offsets.shape[1]
    pitch = _TWO_PI / n_balls
    scale = nt / _TWO_PI
    for i in range(n_balls if nt >= 1 else 0):
        co, so = offsets[0, i], offsets[1, i]  # the contact line, as contact.rotate turns it
        if rx * (c * co - s * so) + ry * (s * co + c * so) - hc < -reach:
            balls[B_R0, i] = 0.0
            balls[B_R1, i] = 0.0
            balls[B_FRESH, i] = 0.0
            continue
        off = pitch * i + balls[B_OFFSET, i]
        if balls[B_FRESH, i] > 0.0:
            balls[B_R0, i] = balls[B_R1, i]
        else:
            balls[B_R0, i] = (profile_at(table, 0, th_c + off, scale)
                              + profile_at(table, 1, th_c + off - th_s, scale))
        balls[B_R1, i] = (profile_at(table, 0, th_c1 + off, scale)
                          + profile_at(table, 1, th_c1 + off - th_s1, scale))
        balls[B_FRESH, i] = 1.0


@overload(surface_step, inline="always", jit_options={"fastmath": True})
def _ov_surface_step(table, balls, aux, y, fstate, p, offsets):
    if _is_none(table):
        def none(table, balls, aux, y, fstate, p, offsets):
            pass
        return none

    def impl(table, balls, aux, y, fstate, p, offsets):
        _surface_step(table, balls, aux, y, fstate, p, offsets)
    return impl


@overload(rig_table, inline="always")
def _ov_rig_table(rig):
    if _is_none(rig):
        return lambda rig: None
    return lambda rig: rig[0]


@overload(rig_balls, inline="always")
def _ov_rig_balls(rig):
    if _is_none(rig):
        return lambda rig: None
    return lambda rig: rig[1]


@overload(rig_aux, inline="always")
def _ov_rig_aux(rig):
    if _is_none(rig):
        return lambda rig: None
    return lambda rig: rig[2]


@overload(ball_depth, inline="always", jit_options={"fastmath": True})
def _ov_ball_depth(balls, i, spall, depth, u):
    if _is_none(balls):
        def none(balls, i, spall, depth, u):
            if i == spall:
                return depth
            return 0.0
        return none

    def impl(balls, i, spall, depth, u):
        r = balls[B_R0, i] + u * (balls[B_R1, i] - balls[B_R0, i])
        if i == spall:
            return depth - r
        return -r
    return impl


@overload(depth_rate, inline="always", jit_options={"fastmath": True})
def _ov_depth_rate(balls, i, p):
    if _is_none(balls):
        def none(balls, i, p):
            return 0.0
        return none

    def impl(balls, i, p):
        return (balls[B_R0, i] - balls[B_R1, i]) / p[P_H]
    return impl


@overload(keep_force, inline="always", jit_options={"fastmath": True})
def _ov_keep_force(aux, k, p, first):
    if _is_none(aux):
        def none(aux, k, p, first):
            pass
        return none

    def impl(aux, k, p, first):
        if first:  # F = -m_s x_s'' (the load's reaction is the static part of y)
            aux[A_FX] = -p[P_MS] * k[0, 6]
            aux[A_FY] = -p[P_MS] * k[0, 7]
    return impl


@overload(put_force, inline="always", jit_options={"fastmath": True})
def _ov_put_force(aux, out, j):
    if _is_none(aux):
        def none(aux, out, j):
            pass
        return none

    def impl(aux, out, j):
        out[2, j] = aux[A_FX]
        out[3, j] = aux[A_FY]
    return impl
