"""The lock-step kernel: a block of ``LOCKSTEP_LANES`` cases advanced together, vectorised over
the cases (:func:`integrate_block`); a case whose step holds an event is redone alone by the
scalar kernel."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..model import N_STATE
from .contact import accelerations, ball_force, deflection_of, rotate, sensor_acceleration
from .params import (F_COS, F_PHASE, F_SIN, F_THETA_C, F_THETA_S, I_FLAGS, I_IN_SPALL, I_NEAREST,
                     P_C, P_CH, P_CR, P_DEPTH, P_FLOOR, P_H, P_HALF_ANGLE, P_HALF_CLEARANCE,
                     P_INV_MH, P_INV_MR, P_INV_MS, P_K, P_KH, P_KR, P_LOAD, P_OMEGA_CAGE,
                     P_OMEGA_REL, P_OMEGA_SHAFT, P_PERIOD, P_REACTION)
from .rk import RK_A, RK_B, STAGES, stage_rotations
from .scalar import integrate_case
from .spall import clear_steps

LOCKSTEP_LANES = 16
"""Cases per lock-step block (one kernel call on one core; groups are padded to a multiple).
A constant, so that the compiled loops over the cases have a known trip count: measured 110 ns
per case and fine step against 141 ns with the count at run time."""
_RESYNC_STEPS = 1024
"""Exact cos/sin of the block's shared cage angle this often, fine steps."""


@nb.njit(cache=True, fastmath=True, nogil=True)
def integrate_block(y: np.ndarray, fstate: np.ndarray, istate: np.ndarray, p: np.ndarray,
                    offsets: np.ndarray, out: np.ndarray) -> None:
    """:func:`~.scalar.integrate_case` for a block of cases in lock-step, vectorised over the cases.

    All cases share the cage speed and angle, the step and the ball count, and have no slip
    (the caller checks). Every fine step is first taken for all cases at once (state laid out
    (component, case) so the inner loops run over cases in SIMD, branch-free, the ball angles
    shared); a case whose step holds a spall edge or pass boundary, or whose contact flags the
    step would change, is then redone from the saved state by the scalar
    :func:`~.scalar.integrate_case` for that one step, with its breakpoint split and event
    location.
    """
    n_cases = LOCKSTEP_LANES  # a compile-time trip count: the case loops vectorise fully
    if y.shape[0] != n_cases:
        raise ValueError("a lock-step block holds exactly LOCKSTEP_LANES cases")
    n_balls = offsets.shape[1]
    h = p[0, P_H]
    omega = p[0, P_OMEGA_CAGE]
    omega_s = p[0, P_OMEGA_SHAFT]
    prm = np.ascontiguousarray(p.T)
    state = np.ascontiguousarray(y.T)
    saved = np.empty_like(state)
    stage = np.empty_like(state)
    k = np.zeros((STAGES, N_STATE, n_cases))
    fx = np.empty(n_cases)
    fy = np.empty(n_cases)
    rel = np.empty((4, n_cases))
    depth = np.zeros((n_balls, n_cases))  # the spall's depth on the ball over it, else 0
    damped = np.zeros((n_balls, n_cases))  # 1.0 where the ball's contact damping is on
    redo = np.zeros(n_cases, dtype=np.bool_)
    clear = np.empty(n_cases, dtype=np.int64)  # whole steps before the one with a breakpoint
    active = np.empty(n_balls, dtype=np.int64)
    one = np.empty((2, 1))
    no_slips = np.zeros(1)
    rot = np.empty((STAGES, 2))
    stage_rotations(omega, h, rot)
    c, s = fstate[0, F_COS], fstate[0, F_SIN]
    theta, theta_s = fstate[0, F_THETA_C], fstate[0, F_THETA_S]
    for b in range(n_cases):
        for i in range(n_balls):
            damped[i, b] = (istate[b, I_FLAGS] >> i) & 1
        if istate[b, I_IN_SPALL]:
            depth[istate[b, I_NEAREST], b] = prm[P_DEPTH, b]
        clear[b] = clear_steps(fstate[b, F_PHASE], prm[P_OMEGA_REL, b], prm[P_HALF_ANGLE, b],
                               prm[P_DEPTH, b], prm[P_PERIOD, b], prm[P_FLOOR, b], h)
    for j in range(out.shape[2]):
        for b in range(n_cases):
            out[b, 0, j], out[b, 1, j] = sensor_acceleration(
                state[2, b], state[3, b], state[4, b], state[5, b], state[8, b], state[9, b],
                state[10, b], state[11, b], prm[P_KR, b], prm[P_CR, b], prm[P_INV_MR, b])
        for b in range(n_cases):
            redo[b] = clear[b] <= 0
        for q in range(N_STATE):
            for b in range(n_cases):
                saved[q, b] = state[q, b]
        # Balls no case can touch during this step are skipped (a ball with delta < 0 now has
        # its damping off, or the last step would have been redone): the bound moves delta by
        # at most the relative velocity and acceleration over the stages, with ample margin.
        v_max = 0.0
        a_max = 0.0
        r_max = 0.0
        for b in range(n_cases):
            v_max = max(v_max, abs(state[6, b] - state[8, b]) + abs(state[7, b] - state[9, b]))
            a_max = max(a_max, abs(k[STAGES - 1, 6, b] - k[STAGES - 1, 8, b])
                        + abs(k[STAGES - 1, 7, b] - k[STAGES - 1, 9, b]))
            r_max = max(r_max, abs(state[0, b] - state[2, b]) + abs(state[1, b] - state[3, b]))
        margin = 8.0 * (h * v_max + h * h * a_max + h * abs(omega) * r_max) + 1e-9
        n_active = 0
        for i in range(n_balls):
            ci, si = rotate(c, s, offsets[0, i], offsets[1, i])
            reach = -1.0
            for b in range(n_cases):
                reach = max(reach, deflection_of(state[0, b] - state[2, b],
                                                 state[1, b] - state[3, b], ci, si,
                                                 prm[P_HALF_CLEARANCE, b], depth[i, b]))
            if j == 0 or reach > -margin:
                active[n_active] = i
                n_active += 1
        for st in range(STAGES):
            # one fused pass per stage over the tableau's non-zero entries
            a0, a1, a2 = h * RK_A[st, 0], h * RK_A[st, 1], h * RK_A[st, 2]
            a3, a4, a5 = h * RK_A[st, 3], h * RK_A[st, 4], h * RK_A[st, 5]
            for q in range(N_STATE):
                if st == 0:
                    for b in range(n_cases):
                        stage[q, b] = state[q, b]
                elif st == 1:
                    for b in range(n_cases):
                        stage[q, b] = state[q, b] + a0 * k[0, q, b]
                elif st == 2:
                    for b in range(n_cases):
                        stage[q, b] = state[q, b] + a1 * k[1, q, b]
                elif st == 3:
                    for b in range(n_cases):
                        stage[q, b] = (state[q, b] + a0 * k[0, q, b] + a1 * k[1, q, b]
                                       + a2 * k[2, q, b])
                elif st == 4:
                    for b in range(n_cases):
                        stage[q, b] = (state[q, b] + a0 * k[0, q, b] + a1 * k[1, q, b]
                                       + a2 * k[2, q, b] + a3 * k[3, q, b])
                elif st == 5:
                    for b in range(n_cases):
                        stage[q, b] = (state[q, b] + a1 * k[1, q, b] + a2 * k[2, q, b]
                                       + a3 * k[3, q, b] + a4 * k[4, q, b])
                else:
                    for b in range(n_cases):
                        stage[q, b] = (state[q, b] + a0 * k[0, q, b] + a1 * k[1, q, b]
                                       + a2 * k[2, q, b] + a3 * k[3, q, b] + a5 * k[5, q, b])
            cs, sn = rotate(c, s, rot[st, 0], rot[st, 1])
            for b in range(n_cases):
                rel[0, b] = stage[0, b] - stage[2, b]
                rel[1, b] = stage[1, b] - stage[3, b]
                rel[2, b] = stage[6, b] - stage[8, b]
                rel[3, b] = stage[7, b] - stage[9, b]
                fx[b] = 0.0
                fy[b] = 0.0
            for a_i in range(n_active):
                i = active[a_i]
                ci, si = rotate(cs, sn, offsets[0, i], offsets[1, i])
                for b in range(n_cases):
                    qx, qy = ball_force(rel[0, b], rel[1, b], rel[2, b], rel[3, b], ci, si,
                                        prm[P_HALF_CLEARANCE, b], depth[i, b], prm[P_K, b],
                                        prm[P_C, b], damped[i, b])
                    fx[b] += qx
                    fy[b] += qy
            for q in range(6):  # kept out of the loop below, which then vectorises
                for b in range(n_cases):
                    k[st, q, b] = stage[6 + q, b]
            for b in range(n_cases):
                (k[st, 6, b], k[st, 7, b], k[st, 8, b], k[st, 9, b], k[st, 10, b],
                 k[st, 11, b]) = accelerations(
                    stage[2, b], stage[3, b], stage[4, b], stage[5, b], stage[8, b], stage[9, b],
                    stage[10, b], stage[11, b], fx[b], fy[b], prm[P_LOAD, b], prm[P_KH, b],
                    prm[P_CH, b], prm[P_KR, b], prm[P_CR, b], prm[P_INV_MS, b], prm[P_INV_MH, b],
                    prm[P_INV_MR, b], prm[P_REACTION, b])
        b0, b2, b3 = h * RK_B[0], h * RK_B[2], h * RK_B[3]  # RK_B[1] is 0
        b4, b5, b6 = h * RK_B[4], h * RK_B[5], h * RK_B[6]
        for q in range(N_STATE):
            for b in range(n_cases):
                state[q, b] += (b0 * k[0, q, b] + b2 * k[2, q, b] + b3 * k[3, q, b]
                                + b4 * k[4, q, b] + b5 * k[5, q, b] + b6 * k[6, q, b])
        c1, s1 = rotate(c, s, rot[STAGES - 1, 0], rot[STAGES - 1, 1])
        for a_i in range(n_active):  # a skipped ball stayed out of contact
            i = active[a_i]
            ci, si = rotate(c1, s1, offsets[0, i], offsets[1, i])
            for b in range(n_cases):
                d = deflection_of(state[0, b] - state[2, b], state[1, b] - state[3, b], ci, si,
                                  prm[P_HALF_CLEARANCE, b], depth[i, b])
                redo[b] |= (d > 0.0) != (damped[i, b] > 0.5)
        for b in range(n_cases):
            if not redo[b]:
                fstate[b, F_PHASE] += prm[P_OMEGA_REL, b] * h
                clear[b] -= 1
                continue
            fstate[b, F_COS], fstate[b, F_SIN] = c, s
            fstate[b, F_THETA_C], fstate[b, F_THETA_S] = theta, theta_s
            case_y = saved[:, b].copy()
            # A literal False: integrate_case compiles apart from a lone run's (slip_on typed
            # bool), about 45 s more CPU on a cold cache. Typed bool instead (tried 2026-12-25),
            # a record differed by 1e-13 between a Dask worker and the test process, both
            # loading every kernel from the cache: the block's linked copy and the lone run's
            # share a symbol, and presumably a redo runs whichever the process loaded first.
            integrate_case(case_y, fstate[b], istate[b], p[b], offsets, no_slips, False,
                           no_slips[:0], one, None)
            state[:, b] = case_y
            for i in range(n_balls):
                damped[i, b] = (istate[b, I_FLAGS] >> i) & 1
                depth[i, b] = 0.0
            if istate[b, I_IN_SPALL]:
                depth[istate[b, I_NEAREST], b] = prm[P_DEPTH, b]
            clear[b] = clear_steps(fstate[b, F_PHASE], prm[P_OMEGA_REL, b], prm[P_HALF_ANGLE, b],
                                   prm[P_DEPTH, b], prm[P_PERIOD, b], prm[P_FLOOR, b], h)
        theta += omega * h
        if theta >= 2 * math.pi:
            theta -= 2 * math.pi
        theta_s += omega_s * h
        if theta_s >= 2 * math.pi:
            theta_s -= 2 * math.pi
        c, s = c1, s1
        if j % _RESYNC_STEPS == _RESYNC_STEPS - 1:
            c, s = math.cos(theta), math.sin(theta)
    for b in range(n_cases):
        y[b, :] = state[:, b]
        fstate[b, F_COS], fstate[b, F_SIN] = c, s
        fstate[b, F_THETA_C], fstate[b, F_THETA_S] = theta, theta_s
