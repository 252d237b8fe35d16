"""Butcher's 7-stage explicit Runge-Kutta method of order 6 (Butcher 1964; Hairer, Norsett &
Wanner, Solving ODEs I, sec. II.5): the tableau and one step of one case, the tableau's non-zero
entries written out."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..model import N_STATE
from .contact import contact_force, derivative, rotate
from .params import R_DEPTH, rhs_scalars

RK_A = np.array([
    [0, 0, 0, 0, 0, 0, 0],
    [1 / 3, 0, 0, 0, 0, 0, 0],
    [0, 2 / 3, 0, 0, 0, 0, 0],
    [1 / 12, 1 / 3, -1 / 12, 0, 0, 0, 0],
    [-1 / 16, 9 / 8, -3 / 16, -3 / 8, 0, 0, 0],
    [0, 9 / 8, -3 / 8, -3 / 4, 1 / 2, 0, 0],
    [9 / 44, -9 / 11, 63 / 44, 18 / 11, 0, -16 / 11, 0],
])
"""The tableau's stage coefficients a_ij (below the diagonal: an explicit method)."""
RK_B = np.array([11 / 120, 0, 27 / 40, 27 / 40, -4 / 15, -4 / 15, 11 / 120])
"""The weights b_j of the stages."""
RK_C = RK_A.sum(axis=1)
"""The stages' times as fractions of the step (the row sums of ``RK_A``)."""
STAGES = 7
"""Stages of the method."""
RK_ZEROS = ((2, 0), (5, 0), (6, 4))
"""Below-diagonal entries of ``RK_A`` that are zero (``RK_B[1]`` is zero too): the written-out
stage sums in :func:`rk_step` and :func:`~.block.integrate_block` skip them."""


@nb.njit(cache=True, fastmath=True, inline="always")
def _stage(c0: float, s0: float, rot: np.ndarray, j: int, rhs: tuple, flags: int,
           spall: int, depth: float, offsets: np.ndarray, tmp: np.ndarray,
           out: np.ndarray, balls: np.ndarray | None, u: float) -> None:
    """Derivative ``out`` (row j) of the stage state ``tmp`` with the cage turned to stage j (the
    spall ball's drop ``depth``, m; the parameters ``rhs``, :func:`~.params.rhs_scalars`; the
    rig's surface under the balls at the fraction ``u`` of the fine step, :mod:`.surface`)."""
    c, s = rotate(c0, s0, rot[j, 0], rot[j, 1])
    fx, fy = contact_force(tmp, c, s, rhs, flags, spall, depth, offsets, balls, u)
    derivative(tmp, fx, fy, rhs, out, j)


@nb.njit(cache=True, fastmath=True, inline="always")
def rk_step(y: np.ndarray, c0: float, s0: float, tau: float, rot: np.ndarray, p: np.ndarray,
            flags: int, spall: int, geometric: bool, depths: np.ndarray, offsets: np.ndarray,
            k: np.ndarray, tmp: np.ndarray, balls: np.ndarray | None, u0: float,
            du: float) -> None:
    """One step of length tau of Butcher's RK6 in place: the tableau's non-zero entries
    (``RK_ZEROS`` lists the others) written out, so that nothing is multiplied by zero.

    The cage starts at angle (c0, s0); ``rot[j] = (cos, sin)(omega c_j tau)`` turns it to stage j.
    ``geometric``: a geometric spall, whose drop at stage j is ``depths[j]`` (m; else the step
    depth of ``p``). ``balls``: None, or the rig's surface under the balls (:mod:`.surface`), the
    step spanning the fractions ``u0`` to ``u0 + du`` of the fine step.
    """
    rhs = rhs_scalars(p)
    a = RK_A
    _stage(c0, s0, rot, 0, rhs, flags, spall, depths[0] if geometric else rhs[R_DEPTH], offsets,
           y, k, balls, u0 + RK_C[0] * du)
    for q in range(N_STATE):
        tmp[q] = y[q] + tau * a[1, 0] * k[0, q]
    _stage(c0, s0, rot, 1, rhs, flags, spall, depths[1] if geometric else rhs[R_DEPTH], offsets,
           tmp, k, balls, u0 + RK_C[1] * du)
    for q in range(N_STATE):
        tmp[q] = y[q] + tau * a[2, 1] * k[1, q]
    _stage(c0, s0, rot, 2, rhs, flags, spall, depths[2] if geometric else rhs[R_DEPTH], offsets,
           tmp, k, balls, u0 + RK_C[2] * du)
    for q in range(N_STATE):
        tmp[q] = y[q] + tau * (a[3, 0] * k[0, q] + a[3, 1] * k[1, q] + a[3, 2] * k[2, q])
    _stage(c0, s0, rot, 3, rhs, flags, spall, depths[3] if geometric else rhs[R_DEPTH], offsets,
           tmp, k, balls, u0 + RK_C[3] * du)
    for q in range(N_STATE):
        tmp[q] = y[q] + tau * (a[4, 0] * k[0, q] + a[4, 1] * k[1, q] + a[4, 2] * k[2, q]
                               + a[4, 3] * k[3, q])
    _stage(c0, s0, rot, 4, rhs, flags, spall, depths[4] if geometric else rhs[R_DEPTH], offsets,
           tmp, k, balls, u0 + RK_C[4] * du)
    for q in range(N_STATE):
        tmp[q] = y[q] + tau * (a[5, 1] * k[1, q] + a[5, 2] * k[2, q] + a[5, 3] * k[3, q]
                               + a[5, 4] * k[4, q])
    _stage(c0, s0, rot, 5, rhs, flags, spall, depths[5] if geometric else rhs[R_DEPTH], offsets,
           tmp, k, balls, u0 + RK_C[5] * du)
    for q in range(N_STATE):
        tmp[q] = y[q] + tau * (a[6, 0] * k[0, q] + a[6, 1] * k[1, q] + a[6, 2] * k[2, q]
                               + a[6, 3] * k[3, q] + a[6, 5] * k[5, q])
    _stage(c0, s0, rot, 6, rhs, flags, spall, depths[6] if geometric else rhs[R_DEPTH], offsets,
           tmp, k, balls, u0 + RK_C[6] * du)
    b = RK_B
    for q in range(N_STATE):
        y[q] += tau * (b[0] * k[0, q] + b[2] * k[2, q] + b[3] * k[3, q] + b[4] * k[4, q]
                       + b[5] * k[5, q] + b[6] * k[6, q])


@nb.njit(cache=True, fastmath=True, inline="always")
def stage_rotations(omega: float, tau: float, rot: np.ndarray) -> None:
    """``rot[j] = (cos, sin)(omega c_j tau)``: the cage's turn from a step's start to stage j
    at cage speed ``omega`` (rad/s) in a step of ``tau`` (s)."""
    for j in range(STAGES):
        rot[j, 0] = math.cos(omega * RK_C[j] * tau)
        rot[j, 1] = math.sin(omega * RK_C[j] * tau)
