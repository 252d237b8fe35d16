"""The scalar kernel: one case advanced fine step by fine step (:func:`integrate_case`).

Each step is split at the pass phase's breakpoints (:mod:`.spall`); each piece is taken by
:func:`_advance`, which locates the contact events (a ball's deflection crossing zero, where its
damping switches) and redoes the step up to the first one.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..model import N_STATE
from .contact import crossing, deflection, deflection_of, rotate, sensor_acceleration
from .params import (F_COS, F_EPS, F_PHASE, F_SIN, F_THETA_C, F_THETA_S, I_EPS_NEXT, I_EVENTS,
                     I_FLAGS, I_IN_SPALL, I_NEAREST, P_CAGE_RATIO, P_CR, P_DEPTH, P_FLOOR,
                     P_GEOMETRIC, P_H, P_HALF_ANGLE, P_HALF_CLEARANCE, P_INV_MR, P_KR,
                     P_NEAREST_STEP, P_OMEGA_CAGE, P_OMEGA_REL, P_OMEGA_SHAFT, P_PERIOD,
                     P_REL_RATIO, P_SLIP_CAGE, P_SLIP_RATIO)
from .rk import RK_C, STAGES, rk_step, stage_rotations
from .spall import next_breakpoint, spall_drop, spall_drop_rate
from .surface import (ball_depth, depth_rate, keep_force, put_force, rig_aux, rig_balls,
                      rig_table, surface_step)

_MAX_EVENTS_PER_STEP = 64
"""Most contact events :func:`_advance` locates in one step (more: chatter, left to the next)."""


@nb.njit(cache=True, fastmath=True, inline="always")
def _advance(y: np.ndarray, fstate: np.ndarray, istate: np.ndarray, flags: int,
             p: np.ndarray, offsets: np.ndarray, tau: float, rot_full: np.ndarray,
             y0: np.ndarray, tmp: np.ndarray, k: np.ndarray, rot: np.ndarray,
             depths: np.ndarray, balls: np.ndarray | None, aux: np.ndarray | None,
             u_step: float) -> int:
    """Advance by tau with constant kinematics and no spall edge inside, locating contact events.

    ``rot_full`` holds the stage rotations for tau == h at the current cage speed. The cage's
    (cos, sin) is carried by these rotations and re-synchronised with the angle at breakpoints.
    ``balls``, ``aux``: None, or the rig's surface under the balls and its force output
    (:mod:`.surface`), this piece starting at the fraction ``u_step`` of the fine step.
    """
    omega = p[P_OMEGA_CAGE] + fstate[F_EPS] * p[P_SLIP_CAGE]
    spall = istate[I_NEAREST] if istate[I_IN_SPALL] else -1
    prate = p[P_OMEGA_REL] * (1.0 + fstate[F_EPS])
    geometric = p[P_GEOMETRIC] > 0.0 and spall >= 0
    c0, s0 = fstate[F_COS], fstate[F_SIN]
    c1, s1 = c0, s0
    done = 0.0
    length = tau
    switch = -1  # ball whose damping switches at the end of the current (redone) step
    for it in range(_MAX_EVENTS_PER_STEP):
        for q in range(N_STATE):
            y0[q] = y[q]
        ph0 = 0.0
        if geometric:  # the drop at each stage's phase (the last stage is the step's end)
            ph0 = fstate[F_PHASE] + prate * done
            for j in range(STAGES):
                depths[j] = spall_drop(ph0 + prate * RK_C[j] * length, p)
        if length == p[P_H]:
            for j in range(STAGES):
                rot[j, 0], rot[j, 1] = rot_full[j, 0], rot_full[j, 1]
        else:
            stage_rotations(omega, length, rot)
        u0 = u_step + done / p[P_H]
        u1 = u_step + (done + length) / p[P_H]
        rk_step(y, c0, s0, length, rot, p, flags, spall, geometric, depths, offsets, k, tmp,
                balls, u0, u1 - u0)
        keep_force(aux, k, p, it == 0 and u_step == 0.0)  # the step's start: its first stage
        end_depth = depths[STAGES - 1] if geometric else p[P_DEPTH]
        c1, s1 = rotate(c0, s0, rot[STAGES - 1, 0], rot[STAGES - 1, 1])  # last stage: c = 1
        if switch >= 0:  # reached a located crossing: switch that ball, go on from there
            flags ^= 1 << switch
            istate[I_EVENTS] += 1
            switch = -1
            done += length
            length = tau - done
            c0, s0 = c1, s1
            if length <= 0.0:
                break
            continue
        # cheap pass first (no rates, no branches): does any ball disagree with its flag?
        rx, ry, hc = y[0] - y[2], y[1] - y[3], p[P_HALF_CLEARANCE]
        disagree = 0
        for i in range(offsets.shape[1]):
            ci, si = rotate(c1, s1, offsets[0, i], offsets[1, i])
            d = deflection_of(rx, ry, ci, si, hc, ball_depth(balls, i, spall, end_depth, u1))
            disagree += (d > 0.0) != ((flags >> i) & 1)
        if disagree == 0 or it >= _MAX_EVENTS_PER_STEP - 2:  # chatter: leave it to next step
            break
        first = 2.0
        for i in range(offsets.shape[1]):
            co, so = offsets[0, i], offsets[1, i]
            depth = ball_depth(balls, i, spall, end_depth, u1)
            d1, r1 = deflection(y, c1, s1, omega, p[P_HALF_CLEARANCE], depth, co, so)
            if (d1 > 0.0) != ((flags >> i) & 1):
                d0, r0 = deflection(y0, c0, s0, omega, p[P_HALF_CLEARANCE],
                                    ball_depth(balls, i, spall,
                                               depths[0] if geometric else p[P_DEPTH], u0),
                                    co, so)
                r0 -= depth_rate(balls, i, p)
                r1 -= depth_rate(balls, i, p)
                if geometric and i == spall:  # the drop moves too
                    r0 -= spall_drop_rate(ph0, prate, p)
                    r1 -= spall_drop_rate(ph0 + prate * length, prate, p)
                u = crossing(d0, r0, d1, r1, length)
                if u < first:
                    first = u
                    switch = i
        if switch < 0:
            break
        # redo the step only up to the first crossing
        for q in range(N_STATE):
            y[q] = y0[q]
        length = first * length
    fstate[F_COS], fstate[F_SIN] = c1, s1
    theta = fstate[F_THETA_C] + omega * tau
    fstate[F_THETA_C] = theta - 2 * math.pi if theta >= 2 * math.pi else theta
    theta_s = fstate[F_THETA_S] + p[P_OMEGA_SHAFT] * tau
    fstate[F_THETA_S] = theta_s - 2 * math.pi if theta_s >= 2 * math.pi else theta_s
    fstate[F_PHASE] += p[P_OMEGA_REL] * (1.0 + fstate[F_EPS]) * tau
    return flags


@nb.njit(cache=True, fastmath=True, inline="always")
def refresh_contact_flags(y: np.ndarray, fstate: np.ndarray, istate: np.ndarray,
                          p: np.ndarray, offsets: np.ndarray, balls: np.ndarray | None,
                          u: float) -> int:
    """Contact-damping flags (bit i: ball i) of the current state: on where delta_i > 0 (with
    the rig's surface under the balls, ``balls``, at the fraction ``u`` of the fine step,
    :mod:`.surface`)."""
    spall = istate[I_NEAREST] if istate[I_IN_SPALL] else -1
    flags = 0
    for i in range(offsets.shape[1]):
        depth = ball_depth(balls, i, spall,
                           spall_drop(fstate[F_PHASE], p) if i == spall else 0.0, u)
        d, _ = deflection(y, fstate[F_COS], fstate[F_SIN], 0.0, p[P_HALF_CLEARANCE], depth,
                          offsets[0, i], offsets[1, i])
        if d > 0.0:
            flags |= 1 << i
    return flags


@nb.njit(cache=True, fastmath=True, inline="always")
def set_speeds(p: np.ndarray, omega_shaft: float) -> None:
    """Set the shaft speed (rad/s) and the cage, phase and slip speeds that follow from it."""
    p[P_OMEGA_SHAFT] = omega_shaft
    p[P_OMEGA_CAGE] = omega_shaft * p[P_CAGE_RATIO]
    p[P_OMEGA_REL] = omega_shaft * p[P_REL_RATIO]
    p[P_SLIP_CAGE] = omega_shaft * p[P_SLIP_RATIO]


@nb.njit(cache=True, fastmath=True, inline="always")
def _steps(y: np.ndarray, fstate: np.ndarray, istate: np.ndarray, p: np.ndarray,
           offsets: np.ndarray, slips: np.ndarray, slip_on: bool, speeds: np.ndarray,
           out: np.ndarray, table: np.ndarray | None, balls: np.ndarray | None,
           aux: np.ndarray | None, y0: np.ndarray, tmp: np.ndarray, k: np.ndarray,
           rot: np.ndarray, rot_full: np.ndarray, depths: np.ndarray) -> None:
    """The fine steps of :func:`integrate_case` (its arguments; the rig's arrays apart, the
    scratch arrays given)."""
    h = p[P_H]
    n_balls = offsets.shape[1]
    varying = speeds.shape[0] > 0
    omega_now = p[P_OMEGA_CAGE] + fstate[F_EPS] * p[P_SLIP_CAGE]
    stage_rotations(omega_now, h, rot_full)
    flags = istate[I_FLAGS]
    period = p[P_PERIOD]
    nearest_step = int(p[P_NEAREST_STEP])
    for j in range(out.shape[1]):
        out[0, j], out[1, j] = sensor_acceleration(y[2], y[3], y[4], y[5], y[8], y[9], y[10],
                                                   y[11], p[P_KR], p[P_CR], p[P_INV_MR])
        if varying:
            set_speeds(p, speeds[j])
            stage_rotations(p[P_OMEGA_CAGE] + fstate[F_EPS] * p[P_SLIP_CAGE], h, rot_full)
        surface_step(table, balls, aux, y, fstate, p, offsets)
        left = h
        while left > 0.0:
            rate = p[P_OMEGA_REL] * (1.0 + fstate[F_EPS])
            tau = left
            target = 0.0
            hit = False
            if rate != 0.0:
                target = next_breakpoint(fstate[F_PHASE], rate, p[P_HALF_ANGLE], p[P_DEPTH],
                                         period, p[P_FLOOR])
                t_hit = (target - fstate[F_PHASE]) / rate
                if t_hit < left:
                    tau = t_hit
                    hit = True
            if tau > 0.0:
                flags = _advance(y, fstate, istate, flags, p, offsets, tau, rot_full, y0, tmp,
                                 k, rot, depths, balls, aux, (h - left) / h)
            left -= tau
            if not hit:
                break
            # at a breakpoint: snap the phase onto it and update the spall/slip state
            fstate[F_PHASE] = target
            if abs(target) == 0.5 * period:
                fstate[F_PHASE] = -target
                istate[I_NEAREST] = (istate[I_NEAREST] + (-nearest_step if rate > 0.0
                                                          else nearest_step)) % n_balls
                if slip_on:
                    fstate[F_EPS] = slips[istate[I_EPS_NEXT]]
                    istate[I_EPS_NEXT] += 1
                    stage_rotations(p[P_OMEGA_CAGE] + fstate[F_EPS] * p[P_SLIP_CAGE], h, rot_full)
            fstate[F_COS], fstate[F_SIN] = math.cos(fstate[F_THETA_C]), math.sin(fstate[F_THETA_C])
            phase = fstate[F_PHASE]
            half = p[P_HALF_ANGLE]
            inside = (-half <= phase < half) if rate > 0.0 else (-half < phase <= half)
            istate[I_IN_SPALL] = 1 if (inside and p[P_DEPTH] > 0.0) else 0
            flags = refresh_contact_flags(y, fstate, istate, p, offsets, balls, (h - left) / h)
        put_force(aux, out, j)
    istate[I_FLAGS] = flags


@nb.njit(cache=True, fastmath=True, nogil=True)
def integrate_case(y: np.ndarray, fstate: np.ndarray, istate: np.ndarray,
                   p: np.ndarray, offsets: np.ndarray, slips: np.ndarray, slip_on: bool,
                   speeds: np.ndarray, out: np.ndarray, rig: tuple | None) -> None:
    """Fill out[:, j] with the sensor acceleration at successive fine steps, advancing the state.

    Sample j is the acceleration of the state at the start of fine step j; the state then moves
    on by h, split at the spall edges and (with slip) at the pass boundaries. With ``speeds``
    (one shaft speed per step, rad/s: the step's mean speed, so that the angles at the ends of
    the steps are the speed's exact integral) every step first sets the speeds from it, left in
    ``p`` at the end; empty ``speeds``: the speeds of ``p`` throughout. ``rig`` None: the paper's
    model; else the rig's surface in the deflections and the bearing force on the housing in
    ``out[2:4]`` (:mod:`.surface`; ``out`` then has four rows).
    """
    y0 = np.empty(N_STATE)
    tmp = np.empty(N_STATE)
    k = np.empty((STAGES, N_STATE))
    rot = np.empty((STAGES, 2))
    rot_full = np.empty((STAGES, 2))
    depths = np.empty(STAGES)  # a geometric spall ball's drop at each stage (see _advance)
    _steps(y, fstate, istate, p, offsets, slips, slip_on, speeds, out, rig_table(rig),
           rig_balls(rig), rig_aux(rig), y0, tmp, k, rot, rot_full, depths)


@nb.njit(cache=True, fastmath=True, nogil=True, _nrt=False)
def integrate_rig_case(y: np.ndarray, fstate: np.ndarray, istate: np.ndarray, p: np.ndarray,
                       offsets: np.ndarray, slips: np.ndarray, slip_on: bool,
                       speeds: np.ndarray, out: np.ndarray, table: np.ndarray,
                       balls: np.ndarray, aux: np.ndarray, y0: np.ndarray, tmp: np.ndarray,
                       k: np.ndarray, rot: np.ndarray, rot_full: np.ndarray,
                       depths: np.ndarray) -> None:
    """:func:`integrate_case` with a rig (its tuple's arrays apart), compiled without numba's
    reference counting (``_nrt=False``): inlined, the kernel's helpers took and released a
    reference to each of their 13 array arguments at every fine step (26 atomic operations, about
    a seventh of the kernel's CPU). Nothing here may allocate, so the caller gives the scratch
    arrays (:func:`integrate_case` allocates: y0, tmp (N_STATE,), k (STAGES, N_STATE), rot and
    rot_full (STAGES, 2), depths (STAGES,)). The plain kernel keeps its reference counts: without
    them LLVM orders its fastmath arithmetic differently (1e-14 relative), and the paper's model
    stays bit for bit what it was."""
    _steps(y, fstate, istate, p, offsets, slips, slip_on, speeds, out, table, balls, aux, y0, tmp,
           k, rot, rot_full, depths)
