"""The compiled kernels of :mod:`bearing_ros.physics.integrator` and the state they advance.

The method is described in the integrator's docstring; this module holds its compiled parts
(numba, ``cache=True``, ``fastmath``, the kernels release the GIL):

* the right-hand side of :mod:`bearing_ros.physics.model`'s equations, written once as scalar
  functions inlined into every kernel (``inline="always"``): a ball's contact line (the cage
  angle turned by the ball's offset, :func:`_rotate`), its deflection (:func:`_deflection_of`),
  its contact force (:func:`_ball_force`), the sensor spring force and acceleration
  (:func:`_sensor_force`, :func:`_sensor_acceleration`) and the accelerations of shaft, housing
  and sensor (:func:`_accelerations`). They take and return scalars only: the scalar kernel
  passes one case's values, the lock-step kernel calls them per case inside its loops over the
  cases, which LLVM then vectorises;
* the scalar kernel (:func:`integrate`: RK6 steps split at the spall edges and pass boundaries,
  contact events located) and the lock-step kernel (:func:`lockstep`: a block of cases vectorised
  over the cases, a case whose step holds an event redone by the scalar kernel);
* :class:`KernelState`, the arrays one case's kernel reads and advances, and the layout of those
  arrays (the ``_MS`` ... index constants below belong to this module alone).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numba as nb
import numpy as np

from .model import LOAD_ZONE_ANGLE, N_STATE, SPIN_ANGLE0, Model, static_equilibrium

MAX_BALLS = 62
"""Most balls a bearing may have (the contact-damping flags are the bits of one int64)."""

# Butcher's 7-stage explicit Runge-Kutta method of order 6 (Butcher 1964; Hairer, Norsett &
# Wanner, Solving ODEs I, sec. II.5).
_RK_A = np.array([
    [0, 0, 0, 0, 0, 0, 0],
    [1 / 3, 0, 0, 0, 0, 0, 0],
    [0, 2 / 3, 0, 0, 0, 0, 0],
    [1 / 12, 1 / 3, -1 / 12, 0, 0, 0, 0],
    [-1 / 16, 9 / 8, -3 / 16, -3 / 8, 0, 0, 0],
    [0, 9 / 8, -3 / 8, -3 / 4, 1 / 2, 0, 0],
    [9 / 44, -9 / 11, 63 / 44, 18 / 11, 0, -16 / 11, 0],
])
_RK_B = np.array([11 / 120, 0, 27 / 40, 27 / 40, -4 / 15, -4 / 15, 11 / 120])
_RK_C = _RK_A.sum(axis=1)
_STAGES = 7
_RK_ZEROS = ((2, 0), (5, 0), (6, 4))
"""Below-diagonal entries of ``_RK_A`` that are zero (``_RK_B[1]`` is zero too): the written-out
stage sums in :func:`_rk_step` and :func:`_lockstep` skip them."""

# Layout of the kernel's parameter vector (float64), built by _parameters().
# _REACTION: the share of the sensor mount's force the housing feels (1; 0 for the paper's
# printed housing equations, Structure.paper_housing).
(_MS, _MH, _MR, _KH, _CH, _KR, _CR, _K, _C, _HALF_CLEARANCE, _LOAD, _OMEGA_CAGE, _OMEGA_REL,
 _OMEGA_SHAFT, _DEPTH, _HALF_ANGLE, _N_BALLS, _H, _INV_MS, _INV_MH, _INV_MR, _PERIOD, _NEAREST_STEP,
 _SLIP_CAGE, _CAGE_RATIO, _REL_RATIO, _SLIP_RATIO, _GEOMETRIC, _BALL_RADIUS, _ARC_RADIUS, _FLOOR,
 _REACTION, _N_PARAMS) = range(33)
# _GEOMETRIC (1.0) marks a geometric spall: the drop follows the pass phase (_BALL_RADIUS,
# _ARC_RADIUS, the model's), its breakpoints add the centre and +/- _FLOOR (-1.0: step profile).
# _OMEGA_REL is the rate of the pass phase (race spall: cage relative to the spall; ball spall:
# the ball's spin), _PERIOD the phase's period (one ball pitch; pi for a ball spall, which meets a
# race every half turn), _NEAREST_STEP how the nearest ball moves at a period boundary (1 race
# spall, 0 ball spall: always its own ball), _SLIP_CAGE the cage speed added per unit slip eps;
# the _RATIO entries are _OMEGA_CAGE, _OMEGA_REL and _SLIP_CAGE per unit shaft speed (varying
# speed sets those three, and _OMEGA_SHAFT, at every step).
# Layout of the kernel's float state: cage angle theta_c, shaft angle theta_s, pass phase p (cage
# angle relative to the spall, reduced to [-pitch/2, pitch/2) around the nearest ball; for a ball
# spall its spin angle reduced to [-pi/2, pi/2) around the nearer race contact), current slip
# eps, and cos/sin of theta_c.
_THETA_C, _THETA_S, _PHASE, _EPS, _COS, _SIN, _N_FSTATE = range(7)
# Layout of the kernel's integer state: the ball nearest the spall, whether it is over the spall,
# the index of the next unused slip value, the number of located contact events, and the
# contact-damping flags (bit i: ball i).
_NEAREST, _IN_SPALL, _EPS_NEXT, _EVENTS, _FLAGS, _N_ISTATE = range(6)
_MAX_EVENTS_PER_STEP = 64
_RESYNC_STEPS = 1024  # lock-step batch: exact cos/sin of the shared cage angle this often
_NO_SPEEDS = np.empty(0)
LOCKSTEP_LANES = 16
"""Cases per lock-step block (one kernel call on one core; groups are padded to a multiple).
A constant, so that the compiled loops over the cases have a known trip count: measured 110 ns
per case and fine step against 141 ns with the count at run time."""


def _parameters(model: Model, step_s: float) -> np.ndarray:
    s = model.structure
    p = np.zeros(_N_PARAMS)
    ball = model.defect_ball >= 0
    if ball:  # the phase is the ball's spin; slip scales cage and spin alike
        p[_REL_RATIO] = model.spin_ratio
        p[_SLIP_RATIO] = model.cage_ratio
        p[_PERIOD], p[_NEAREST_STEP] = math.pi, 0.0
    else:
        p[_REL_RATIO] = model.cage_ratio - (1.0 if model.operating.condition == "inner" else 0.0)
        p[_SLIP_RATIO] = p[_REL_RATIO]
        p[_PERIOD], p[_NEAREST_STEP] = 2 * math.pi / model.n_balls, 1.0
    p[_CAGE_RATIO] = model.cage_ratio
    p[_GEOMETRIC] = 1.0 if model.geometric else 0.0
    p[_BALL_RADIUS] = model.bearing.ball_diameter / 2
    p[_ARC_RADIUS] = model.defect_arc_radius
    p[_FLOOR] = model.defect_floor_half_angle if model.geometric else -1.0
    p[_MS], p[_MH], p[_MR] = model.masses
    p[_KH], p[_CH] = s.housing_stiffness_n_per_m, s.housing_damping_ns_per_m
    p[_KR], p[_CR] = s.sensor_stiffness_n_per_m, s.sensor_damping_ns_per_m
    p[_K], p[_C] = model.k_contact, model.c_contact
    p[_HALF_CLEARANCE] = model.clearance / 2
    p[_LOAD] = model.load
    p[_OMEGA_CAGE] = model.omega_cage
    p[_OMEGA_REL] = model.spin_omega if ball else model.omega_cage - model.defect_omega
    p[_SLIP_CAGE] = model.omega_cage if ball else p[_OMEGA_REL]
    p[_OMEGA_SHAFT] = model.omega_shaft
    p[_DEPTH] = model.defect_depth
    p[_HALF_ANGLE] = model.defect_half_angle
    p[_N_BALLS] = model.n_balls
    p[_H] = step_s
    p[_INV_MS], p[_INV_MH], p[_INV_MR] = (1 / m for m in model.masses)
    p[_REACTION] = s.housing_reaction
    return p


def _ball_offsets(n_balls: int) -> np.ndarray:
    """(2, N_b): cos and sin of the ball offsets 2 pi i / N_b around the cage."""
    angles = 2 * np.pi * np.arange(n_balls) / n_balls
    return np.ascontiguousarray(np.stack([np.cos(angles), np.sin(angles)]))


@dataclass(eq=False)
class KernelState:
    """The arrays the kernels read and advance for one case (changed in place by every call).

    Attributes:
        y: (12,) float64, the mechanical state in :mod:`~bearing_ros.physics.model`'s order:
            displacements of shaft, housing and sensor (x_s, y_s, x_h, y_h, x_r, y_r), m, then
            their velocities, m/s.
        fstate: (6,) float64: cage angle theta_c, rad in [0, 2 pi); shaft angle theta_s, rad in
            [0, 2 pi); pass phase, the cage angle relative to the spall reduced to one ball
            pitch around the nearest ball, rad in [-pitch/2, pitch/2]; the current pass's cage
            slip eps (fraction of the ball-pass speed, 0 without slip); cos and sin of theta_c
            (carried by rotations between breakpoints).
        istate: (5,) int64: index of the ball nearest the spall; 1 while that ball is over the
            spall, else 0; index of the next unused value of the slip buffer; number of contact
            events located so far; contact-damping flags (bit i set: ball i's damping is on).
        p: (32,) float64 parameters, SI: masses kg, stiffnesses N/m, damping N s/m, the contact
            stiffness N/m^1.5 and damping N s/m, half the clearance m, load N, cage, phase
            and shaft speeds rad/s, spall depth m and half angle rad, ball count, the step h s,
            inverse masses 1/kg, the phase's period rad, how the nearest ball moves per period,
            the cage speed per unit slip rad/s, the speed ratios, and the geometric spall's
            flag, ball and arc radii m and floor half-angle rad, and the housing's share of the
            sensor mount's force (1; 0: ``Structure.paper_housing``) (the layout of the module's
            ``_MS`` ... constants).
        offsets: (2, N_b) float64, cos and sin of the ball offsets 2 pi i / N_b around the cage.
    """

    y: np.ndarray
    fstate: np.ndarray
    istate: np.ndarray
    p: np.ndarray
    offsets: np.ndarray

    @classmethod
    def at_equilibrium(cls, model: Model, step_s: float, slip: float = 0.0) -> KernelState:
        """A case at its static equilibrium at t = 0 (cage and shaft angles 0), stepping by
        ``step_s`` (s) with cage slip ``slip`` on its first pass."""
        state = cls(y=static_equilibrium(model), fstate=np.zeros(_N_FSTATE),
                    istate=np.zeros(_N_ISTATE, dtype=np.int64), p=np.zeros(_N_PARAMS),
                    offsets=_ball_offsets(model.n_balls))
        state.fstate[_EPS] = slip
        state.fstate[_COS], state.fstate[_SIN] = 1.0, 0.0
        state.install(model, step_s)
        return state

    def install(self, model: Model, step_s: float) -> None:
        """Point the kernel at ``model`` (same bearing) from now on: parameters, spall phase and
        contact flags; the mechanical state and the angles stay."""
        was_ball = self.p[_PERIOD] > 0 and self.p[_NEAREST_STEP] == 0
        self.p = _parameters(model, step_s)
        if model.defect_ball >= 0:
            # a ball spall keeps spinning through a change; a new one starts at SPIN_ANGLE0
            phase = self.fstate[_PHASE] if was_ball else \
                (SPIN_ANGLE0 + math.pi / 2) % math.pi - math.pi / 2
            self.istate[_NEAREST] = model.defect_ball
        else:
            theta_c, theta_s = self.fstate[_THETA_C], self.fstate[_THETA_S]
            spall_angle = LOAD_ZONE_ANGLE + (theta_s if model.operating.condition == "inner"
                                             else 0.0)
            pitch = 2 * math.pi / model.n_balls
            psi = theta_c - spall_angle
            phase = (psi + pitch / 2) % pitch - pitch / 2
            self.istate[_NEAREST] = int(round((phase - psi) / pitch)) % model.n_balls
        self.fstate[_PHASE] = phase
        self.istate[_IN_SPALL] = int(model.defect_depth > 0
                                     and abs(phase) < model.defect_half_angle)
        self.istate[_FLAGS] = _refresh_contact_flags(self.y, self.fstate, self.istate, self.p,
                                                     self.offsets)

    def set_speed(self, omega_shaft: float) -> None:
        """Set the shaft speed (rad/s) and the speeds that follow from it (after a varying-speed
        run has left those of its last step)."""
        _set_speed(self.p, omega_shaft)

    @property
    def step_s(self) -> float:
        """The fine step h, s."""
        return float(self.p[_H])

    @property
    def lockstep_capable(self) -> bool:
        """Whether this case may run in a :func:`lockstep` block: not a geometric spall (whose
        drop changes within a step, which the block's per-step depth cannot follow)."""
        return self.p[_GEOMETRIC] == 0.0

    @property
    def lockstep_group(self) -> tuple[int, float, float]:
        """Ball count, cage speed (rad/s) and step (s): cases without cage slip that agree in
        these can share a :func:`lockstep` block."""
        return self.offsets.shape[1], float(self.p[_OMEGA_CAGE]), self.step_s

    @property
    def spall_ball(self) -> int:
        """Index of the ball over the spall now (a ball spall: against either race), else -1."""
        return int(self.istate[_NEAREST]) if self.istate[_IN_SPALL] else -1

    @property
    def contact_events(self) -> int:
        """Contact-damping switches located so far."""
        return int(self.istate[_EVENTS])

    def take_used_slips(self) -> int:
        """How many values of the slip buffer the kernel has taken since the last call; the next
        :func:`integrate` then reads the buffer from its start again."""
        used = int(self.istate[_EPS_NEXT])
        self.istate[_EPS_NEXT] = 0
        return used

    def passes(self, steps: int, omega_shaft: float | None = None) -> float:
        """Passes (periods of the pass phase: one ball pitch of cage rotation relative to a race
        spall, half a spin of a ball spall) in ``steps`` fine steps at the slip-free phase speed
        (that of the shaft speed ``omega_shaft``, rad/s, when given)."""
        rate = self.p[_OMEGA_REL] if omega_shaft is None else self.p[_REL_RATIO] * omega_shaft
        return abs(rate) * steps * self.p[_H] / self.p[_PERIOD]


def integrate(state: KernelState, slips: np.ndarray, slip_on: bool, out: np.ndarray,
              speeds: np.ndarray | None = None) -> None:
    """Advance ``state`` by ``out.shape[1]`` fine steps; ``out[:, j]`` gets the sensor
    acceleration (X_r'', Y_r''), m/s^2, at the start of step j. With ``slip_on`` every pass
    boundary takes the next value of ``slips`` (from index ``state.istate`` keeps). With
    ``speeds`` (``out.shape[1]`` shaft speeds, rad/s, each the mean over its step) the speed
    varies step by step and the state's speeds are those of the last step afterwards."""
    if speeds is None:
        speeds = _NO_SPEEDS
    elif speeds.shape != (out.shape[1],):
        raise ValueError(f"speeds must hold one value per step ({out.shape[1]}), "
                         f"got shape {speeds.shape}")
    _integrate(state.y, state.fstate, state.istate, state.p, state.offsets, slips, slip_on,
               speeds, out)


def lockstep(states: Sequence[KernelState], steps: int) -> np.ndarray:
    """:func:`integrate` for up to ``LOCKSTEP_LANES`` cases at once, vectorised over the cases:
    the sensor accelerations (len(states), 2, steps), m/s^2. The cases must share
    :attr:`KernelState.lockstep_group` and have no cage slip.

    Raises:
        ValueError: for no cases, too many, or cases that cannot share a block.
    """
    if not 0 < len(states) <= LOCKSTEP_LANES:
        raise ValueError(f"a lock-step block holds 1 to {LOCKSTEP_LANES} cases, got {len(states)}")
    if len({s.lockstep_group for s in states}) != 1:
        raise ValueError("lock-step cases must share ball count, cage speed and step")
    if any(not s.lockstep_capable for s in states):
        raise ValueError("a geometric spall runs alone (its drop follows the ball in a step)")
    lanes = list(states) + [states[-1]] * (LOCKSTEP_LANES - len(states))  # padding, dropped
    y, fstate, istate, p = (np.stack([getattr(s, name) for s in lanes])
                            for name in ("y", "fstate", "istate", "p"))
    out = np.empty((LOCKSTEP_LANES, 2, steps))
    _lockstep(y, fstate, istate, p, states[0].offsets, out)
    for j, s in enumerate(states):
        s.y[:], s.fstate[:], s.istate[:] = y[j], fstate[j], istate[j]
    return out[:len(states)]


# --- the right-hand side, written once (scalars in, scalars out) --------------------------------

@nb.njit(cache=True, fastmath=True, inline="always")
def _rotate(c: float, s: float, cr: float, sr: float) -> tuple[float, float]:
    """(cos, sin) of the angle (c, s) turned by the angle (cr, sr): a ball's contact line
    (cos phi_i, sin phi_i) from the cage angle and the ball's offset, or the cage angle of an RK
    stage from the step's start and the stage rotation."""
    return c * cr - s * sr, s * cr + c * sr


@nb.njit(cache=True, fastmath=True, inline="always")
def _deflection_of(rx: float, ry: float, ci: float, si: float, hc: float,
                   depth: float) -> float:
    """delta_i = (x_s - x_h) cos phi_i + (y_s - y_h) sin phi_i - c/2 - depth, m (rx, ry the
    shaft's displacement relative to the housing, hc = c/2, depth the spall depth under the
    ball or 0)."""
    return rx * ci + ry * si - hc - depth


@nb.njit(cache=True, fastmath=True, inline="always")
def _ball_force(rx: float, ry: float, vx: float, vy: float, ci: float, si: float, hc: float,
                depth: float, k: float, cd: float, damped: float) -> tuple[float, float]:
    """Force of one ball on the housing, (Q_i cos phi_i, Q_i sin phi_i), N.

    ``Q_i = K max(delta_i, 0)^1.5 + C delta_i'``, the damping term only where ``damped`` (its
    contact flag, 0 or 1); (vx, vy) is the shaft's velocity relative to the housing, m/s.
    """
    d = _deflection_of(rx, ry, ci, si, hc, depth)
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
def _sensor_acceleration(xh: float, yh: float, xr: float, yr: float, vxh: float, vyh: float,
                         vxr: float, vyr: float, kr: float, cr: float,
                         imr: float) -> tuple[float, float]:
    """The output, (X_r'', Y_r''), m/s^2: the sensor's acceleration (imr = 1 / m_r)."""
    return (_sensor_force(xh, xr, vxh, vxr, kr, cr) * imr,
            _sensor_force(yh, yr, vyh, vyr, kr, cr) * imr)


@nb.njit(cache=True, fastmath=True, inline="always")
def _accelerations(xh: float, yh: float, xr: float, yr: float, vxh: float, vyh: float,
                   vxr: float, vyr: float, fx: float, fy: float, load: float, kh: float,
                   ch: float, kr: float, cr: float, ims: float, imh: float, imr: float,
                   rh: float) -> tuple[float, float, float, float, float, float]:
    """(x_s'', y_s'', x_h'', y_h'', x_r'', y_r''), m/s^2, for the bearing force (fx, fy) on the
    housing, N (the equations of motion of :mod:`~bearing_ros.physics.model`); the housing
    feels ``rh`` times the sensor mount's force (1; 0: the paper's printed form)."""
    sx = _sensor_force(xh, xr, vxh, vxr, kr, cr)
    sy = _sensor_force(yh, yr, vyh, vyr, kr, cr)
    axr, ayr = _sensor_acceleration(xh, yh, xr, yr, vxh, vyh, vxr, vyr, kr, cr, imr)
    return (-fx * ims, (-fy - load) * ims, (fx - kh * xh - ch * vxh - rh * sx) * imh,
            (fy - kh * yh - ch * vyh - rh * sy) * imh, axr, ayr)


# --- the scalar kernel --------------------------------------------------------------------------

@nb.njit(cache=True, fastmath=True, inline="always")
def _scalars(p: np.ndarray) -> tuple:
    """The parameters the right-hand side needs, as scalars (kept in registers, no aliasing)."""
    return (p[_K], p[_C], p[_HALF_CLEARANCE], p[_DEPTH], p[_LOAD], p[_KH], p[_CH], p[_KR],
            p[_CR], p[_INV_MS], p[_INV_MH], p[_INV_MR], p[_REACTION])


@nb.njit(cache=True, fastmath=True, inline="always")
def _contact_force(y: np.ndarray, c: float, s: float, sp: tuple, flags: int,
                   spall: int, depth: float, offsets: np.ndarray) -> tuple[float, float]:
    """Resultant (sum Q_i cos phi_i, sum Q_i sin phi_i) on the housing, N; cage at (c, s), ball
    ``spall`` ``depth`` (m) over the spall."""
    rx = y[0] - y[2]
    ry = y[1] - y[3]
    vx = y[6] - y[8]
    vy = y[7] - y[9]
    fx = 0.0
    fy = 0.0
    for i in range(offsets.shape[1]):
        ci, si = _rotate(c, s, offsets[0, i], offsets[1, i])
        qx, qy = _ball_force(rx, ry, vx, vy, ci, si, sp[2], depth if i == spall else 0.0,
                             sp[0], sp[1], (flags >> i) & 1)
        fx += qx
        fy += qy
    return fx, fy


@nb.njit(cache=True, fastmath=True, inline="always")
def _derivative(y: np.ndarray, fx: float, fy: float, sp: tuple, out: np.ndarray,
                j: int) -> None:
    """Row j of ``out`` = dy/dt for the contact force (fx, fy) (rows, not views: no refcounts)."""
    for q in range(6):
        out[j, q] = y[6 + q]
    (out[j, 6], out[j, 7], out[j, 8], out[j, 9], out[j, 10],
     out[j, 11]) = _accelerations(y[2], y[3], y[4], y[5], y[8], y[9], y[10], y[11], fx, fy,
                                  sp[4], sp[5], sp[6], sp[7], sp[8], sp[9], sp[10], sp[11],
                                  sp[12])


@nb.njit(cache=True, fastmath=True, inline="always")
def _stage(c0: float, s0: float, rot: np.ndarray, j: int, sp: tuple, flags: int,
           spall: int, depth: float, offsets: np.ndarray, tmp: np.ndarray,
           out: np.ndarray) -> None:
    """Derivative ``out`` of the stage state ``tmp`` with the cage turned to stage j (the spall
    ball's drop ``depth``, m)."""
    c, s = _rotate(c0, s0, rot[j, 0], rot[j, 1])
    fx, fy = _contact_force(tmp, c, s, sp, flags, spall, depth, offsets)
    _derivative(tmp, fx, fy, sp, out, j)


@nb.njit(cache=True, fastmath=True, inline="always")
def _rk_step(y: np.ndarray, c0: float, s0: float, tau: float, rot: np.ndarray, p: np.ndarray,
             flags: int, spall: int, geometric: bool, depths: np.ndarray, offsets: np.ndarray,
             k: np.ndarray, tmp: np.ndarray) -> None:
    """One step of length tau of Butcher's RK6 in place: the tableau's non-zero entries
    (``_RK_ZEROS`` lists the others) written out, so that nothing is multiplied by zero.

    The cage starts at angle (c0, s0); ``rot[j] = (cos, sin)(omega c_j tau)`` turns it to stage j.
    ``geometric``: a geometric spall, whose drop at stage j is ``depths[j]`` (m; else the step
    depth of ``p``).
    """
    p = _scalars(p)
    a = _RK_A
    _stage(c0, s0, rot, 0, p, flags, spall, depths[0] if geometric else p[3], offsets,
           y, k)
    for q in range(N_STATE):
        tmp[q] = y[q] + tau * a[1, 0] * k[0, q]
    _stage(c0, s0, rot, 1, p, flags, spall, depths[1] if geometric else p[3], offsets,
           tmp, k)
    for q in range(N_STATE):
        tmp[q] = y[q] + tau * a[2, 1] * k[1, q]
    _stage(c0, s0, rot, 2, p, flags, spall, depths[2] if geometric else p[3], offsets,
           tmp, k)
    for q in range(N_STATE):
        tmp[q] = y[q] + tau * (a[3, 0] * k[0, q] + a[3, 1] * k[1, q] + a[3, 2] * k[2, q])
    _stage(c0, s0, rot, 3, p, flags, spall, depths[3] if geometric else p[3], offsets,
           tmp, k)
    for q in range(N_STATE):
        tmp[q] = y[q] + tau * (a[4, 0] * k[0, q] + a[4, 1] * k[1, q] + a[4, 2] * k[2, q]
                               + a[4, 3] * k[3, q])
    _stage(c0, s0, rot, 4, p, flags, spall, depths[4] if geometric else p[3], offsets,
           tmp, k)
    for q in range(N_STATE):
        tmp[q] = y[q] + tau * (a[5, 1] * k[1, q] + a[5, 2] * k[2, q] + a[5, 3] * k[3, q]
                               + a[5, 4] * k[4, q])
    _stage(c0, s0, rot, 5, p, flags, spall, depths[5] if geometric else p[3], offsets,
           tmp, k)
    for q in range(N_STATE):
        tmp[q] = y[q] + tau * (a[6, 0] * k[0, q] + a[6, 1] * k[1, q] + a[6, 2] * k[2, q]
                               + a[6, 3] * k[3, q] + a[6, 5] * k[5, q])
    _stage(c0, s0, rot, 6, p, flags, spall, depths[6] if geometric else p[3], offsets,
           tmp, k)
    b = _RK_B
    for q in range(N_STATE):
        y[q] += tau * (b[0] * k[0, q] + b[2] * k[2, q] + b[3] * k[3, q] + b[4] * k[4, q]
                       + b[5] * k[5, q] + b[6] * k[6, q])


@nb.njit(cache=True, fastmath=True, inline="always")
def _stage_rotations(omega: float, tau: float, rot: np.ndarray) -> None:
    for j in range(_STAGES):
        rot[j, 0] = math.cos(omega * _RK_C[j] * tau)
        rot[j, 1] = math.sin(omega * _RK_C[j] * tau)


@nb.njit(cache=True, fastmath=True, inline="always")
def _deflection(y: np.ndarray, c: float, s: float, omega: float, hc: float, depth: float,
                co: float, so: float) -> tuple[float, float]:
    """delta of a ball at offset (co, so) from the cage angle (c, s), and its full time derivative
    (including the turning of the contact line at omega). Scalars only besides y: the hot loop
    calls this per ball and array arguments would cost reference counting."""
    ci, si = _rotate(c, s, co, so)
    rx = y[0] - y[2]
    ry = y[1] - y[3]
    d = _deflection_of(rx, ry, ci, si, hc, depth)
    rate = (y[6] - y[8]) * ci + (y[7] - y[9]) * si + omega * (ry * ci - rx * si)
    return d, rate


@nb.njit(cache=True, fastmath=True)
def _crossing(d0: float, r0: float, d1: float, r1: float, tau: float) -> float:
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


@nb.njit(cache=True, fastmath=True, inline="always")
def _spall_drop(phase: float, p: np.ndarray) -> float:
    """Drop of the ball over the spall at pass phase ``phase``, m: the depth (step profile) or
    the ball centre's path over the edges (geometric; the model's ``spall_drop``)."""
    if p[_GEOMETRIC] == 0.0:
        return p[_DEPTH]
    u = p[_ARC_RADIUS] * (p[_HALF_ANGLE] - abs(phase))
    if u <= 0.0:
        return 0.0
    r = p[_BALL_RADIUS]
    return min(r - math.sqrt(max(r * r - u * u, 0.0)), p[_DEPTH])


@nb.njit(cache=True, fastmath=True, inline="always")
def _spall_drop_rate(phase: float, rate: float, p: np.ndarray) -> float:
    """Time derivative of :func:`_spall_drop` at phase speed ``rate``, m/s."""
    if p[_GEOMETRIC] == 0.0 or abs(phase) < p[_FLOOR]:
        return 0.0
    u = p[_ARC_RADIUS] * (p[_HALF_ANGLE] - abs(phase))
    r = p[_BALL_RADIUS]
    if u <= 0.0 or u >= r:
        return 0.0
    return -math.copysign(p[_ARC_RADIUS], phase) * u / math.sqrt(r * r - u * u) * rate


@nb.njit(cache=True, fastmath=True, inline="always")
def _advance(y: np.ndarray, fstate: np.ndarray, istate: np.ndarray, flags: int,
             p: np.ndarray, offsets: np.ndarray, tau: float, rot_full: np.ndarray,
             y0: np.ndarray, tmp: np.ndarray, k: np.ndarray, rot: np.ndarray,
             depths: np.ndarray) -> int:
    """Advance by tau with constant kinematics and no spall edge inside, locating contact events.

    ``rot_full`` holds the stage rotations for tau == h at the current cage speed. The cage's
    (cos, sin) is carried by these rotations and re-synchronised with the angle at breakpoints.
    """
    omega = p[_OMEGA_CAGE] + fstate[_EPS] * p[_SLIP_CAGE]
    spall = istate[_NEAREST] if istate[_IN_SPALL] else -1
    prate = p[_OMEGA_REL] * (1.0 + fstate[_EPS])
    geometric = p[_GEOMETRIC] > 0.0 and spall >= 0
    c0, s0 = fstate[_COS], fstate[_SIN]
    c1, s1 = c0, s0
    done = 0.0
    length = tau
    switch = -1  # ball whose damping switches at the end of the current (redone) step
    for it in range(_MAX_EVENTS_PER_STEP):
        for q in range(N_STATE):
            y0[q] = y[q]
        ph0 = 0.0
        if geometric:  # the drop at each stage's phase (the last stage is the step's end)
            ph0 = fstate[_PHASE] + prate * done
            for j in range(_STAGES):
                depths[j] = _spall_drop(ph0 + prate * _RK_C[j] * length, p)
        if length == p[_H]:
            for j in range(_STAGES):
                rot[j, 0], rot[j, 1] = rot_full[j, 0], rot_full[j, 1]
        else:
            _stage_rotations(omega, length, rot)
        _rk_step(y, c0, s0, length, rot, p, flags, spall, geometric, depths, offsets, k, tmp)
        end_depth = depths[_STAGES - 1] if geometric else p[_DEPTH]
        c1, s1 = _rotate(c0, s0, rot[_STAGES - 1, 0], rot[_STAGES - 1, 1])  # last stage: c = 1
        if switch >= 0:  # reached a located crossing: switch that ball, go on from there
            flags ^= 1 << switch
            istate[_EVENTS] += 1
            switch = -1
            done += length
            length = tau - done
            c0, s0 = c1, s1
            if length <= 0.0:
                break
            continue
        # cheap pass first (no rates, no branches): does any ball disagree with its flag?
        rx, ry, hc = y[0] - y[2], y[1] - y[3], p[_HALF_CLEARANCE]
        disagree = 0
        for i in range(offsets.shape[1]):
            ci, si = _rotate(c1, s1, offsets[0, i], offsets[1, i])
            d = _deflection_of(rx, ry, ci, si, hc, end_depth if i == spall else 0.0)
            disagree += (d > 0.0) != ((flags >> i) & 1)
        if disagree == 0 or it >= _MAX_EVENTS_PER_STEP - 2:  # chatter: leave it to next step
            break
        first = 2.0
        for i in range(offsets.shape[1]):
            co, so = offsets[0, i], offsets[1, i]
            depth = end_depth if i == spall else 0.0
            d1, r1 = _deflection(y, c1, s1, omega, p[_HALF_CLEARANCE], depth, co, so)
            if (d1 > 0.0) != ((flags >> i) & 1):
                d0, r0 = _deflection(y0, c0, s0, omega, p[_HALF_CLEARANCE],
                                     (depths[0] if geometric else p[_DEPTH]) if i == spall
                                     else 0.0, co, so)
                if geometric and i == spall:  # the drop moves too
                    r0 -= _spall_drop_rate(ph0, prate, p)
                    r1 -= _spall_drop_rate(ph0 + prate * length, prate, p)
                u = _crossing(d0, r0, d1, r1, length)
                if u < first:
                    first = u
                    switch = i
        if switch < 0:
            break
        # redo the step only up to the first crossing
        for q in range(N_STATE):
            y[q] = y0[q]
        length = first * length
    fstate[_COS], fstate[_SIN] = c1, s1
    theta = fstate[_THETA_C] + omega * tau
    fstate[_THETA_C] = theta - 2 * math.pi if theta >= 2 * math.pi else theta
    theta_s = fstate[_THETA_S] + p[_OMEGA_SHAFT] * tau
    fstate[_THETA_S] = theta_s - 2 * math.pi if theta_s >= 2 * math.pi else theta_s
    fstate[_PHASE] += p[_OMEGA_REL] * (1.0 + fstate[_EPS]) * tau
    return flags


@nb.njit(cache=True, fastmath=True, inline="always")
def _next_breakpoint(phase: float, rate: float, half: float, depth: float,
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


@nb.njit(cache=True, fastmath=True, inline="always")
def _refresh_contact_flags(y: np.ndarray, fstate: np.ndarray, istate: np.ndarray,
                           p: np.ndarray, offsets: np.ndarray) -> int:
    """Contact-damping flags (bit i: ball i) of the current state: on where delta_i > 0."""
    spall = istate[_NEAREST] if istate[_IN_SPALL] else -1
    flags = 0
    for i in range(offsets.shape[1]):
        depth = _spall_drop(fstate[_PHASE], p) if i == spall else 0.0
        d, _ = _deflection(y, fstate[_COS], fstate[_SIN], 0.0, p[_HALF_CLEARANCE], depth,
                           offsets[0, i], offsets[1, i])
        if d > 0.0:
            flags |= 1 << i
    return flags


@nb.njit(cache=True, fastmath=True, inline="always")
def _set_speed(p: np.ndarray, omega_shaft: float) -> None:
    """Set the shaft speed (rad/s) and the cage, phase and slip speeds that follow from it."""
    p[_OMEGA_SHAFT] = omega_shaft
    p[_OMEGA_CAGE] = omega_shaft * p[_CAGE_RATIO]
    p[_OMEGA_REL] = omega_shaft * p[_REL_RATIO]
    p[_SLIP_CAGE] = omega_shaft * p[_SLIP_RATIO]


@nb.njit(cache=True, fastmath=True, nogil=True)
def _integrate(y: np.ndarray, fstate: np.ndarray, istate: np.ndarray,
               p: np.ndarray, offsets: np.ndarray, slips: np.ndarray, slip_on: bool,
               speeds: np.ndarray, out: np.ndarray) -> None:
    """Fill out[:, j] with the sensor acceleration at successive fine steps, advancing the state.

    Sample j is the acceleration of the state at the start of fine step j; the state then moves
    on by h, split at the spall edges and (with slip) at the pass boundaries. With ``speeds``
    (one shaft speed per step, rad/s: the step's mean speed, so that the angles at the ends of
    the steps are the speed's exact integral) every step first sets the speeds from it, left in
    ``p`` at the end; empty ``speeds``: the speeds of ``p`` throughout.
    """
    h = p[_H]
    n_balls = offsets.shape[1]
    varying = speeds.shape[0] > 0
    y0 = np.empty(N_STATE)
    tmp = np.empty(N_STATE)
    k = np.empty((_STAGES, N_STATE))
    rot = np.empty((_STAGES, 2))
    rot_full = np.empty((_STAGES, 2))
    depths = np.empty(_STAGES)  # a geometric spall ball's drop at each stage (see _advance)
    omega_now = p[_OMEGA_CAGE] + fstate[_EPS] * p[_SLIP_CAGE]
    _stage_rotations(omega_now, h, rot_full)
    flags = istate[_FLAGS]
    period = p[_PERIOD]
    nearest_step = int(p[_NEAREST_STEP])
    for j in range(out.shape[1]):
        out[0, j], out[1, j] = _sensor_acceleration(y[2], y[3], y[4], y[5], y[8], y[9], y[10],
                                                    y[11], p[_KR], p[_CR], p[_INV_MR])
        if varying:
            _set_speed(p, speeds[j])
            _stage_rotations(p[_OMEGA_CAGE] + fstate[_EPS] * p[_SLIP_CAGE], h, rot_full)
        left = h
        while left > 0.0:
            rate = p[_OMEGA_REL] * (1.0 + fstate[_EPS])
            tau = left
            target = 0.0
            hit = False
            if rate != 0.0:
                target = _next_breakpoint(fstate[_PHASE], rate, p[_HALF_ANGLE], p[_DEPTH],
                                          period, p[_FLOOR])
                t_hit = (target - fstate[_PHASE]) / rate
                if t_hit < left:
                    tau = t_hit
                    hit = True
            if tau > 0.0:
                flags = _advance(y, fstate, istate, flags, p, offsets, tau, rot_full, y0, tmp,
                                 k, rot, depths)
            left -= tau
            if not hit:
                break
            # at a breakpoint: snap the phase onto it and update the spall/slip state
            fstate[_PHASE] = target
            if abs(target) == 0.5 * period:
                fstate[_PHASE] = -target
                istate[_NEAREST] = (istate[_NEAREST] + (-nearest_step if rate > 0.0
                                                        else nearest_step)) % n_balls
                if slip_on:
                    fstate[_EPS] = slips[istate[_EPS_NEXT]]
                    istate[_EPS_NEXT] += 1
                    _stage_rotations(p[_OMEGA_CAGE] + fstate[_EPS] * p[_SLIP_CAGE], h, rot_full)
            fstate[_COS], fstate[_SIN] = math.cos(fstate[_THETA_C]), math.sin(fstate[_THETA_C])
            phase = fstate[_PHASE]
            half = p[_HALF_ANGLE]
            inside = (-half <= phase < half) if rate > 0.0 else (-half < phase <= half)
            istate[_IN_SPALL] = 1 if (inside and p[_DEPTH] > 0.0) else 0
            flags = _refresh_contact_flags(y, fstate, istate, p, offsets)
    istate[_FLAGS] = flags


@nb.njit(cache=True, fastmath=True)
def _clear_steps(phase: float, rate: float, half: float, depth: float, pitch: float,
                 floor: float, h: float) -> int:
    """Whole steps h before the step that holds the next breakpoint (one early when in doubt)."""
    if rate == 0.0:
        return 1 << 62
    steps = (_next_breakpoint(phase, rate, half, depth, pitch, floor) - phase) / rate / h
    return int(min(steps - 1e-3, 1e18))


@nb.njit(cache=True, fastmath=True, nogil=True)
def _lockstep(y: np.ndarray, fstate: np.ndarray, istate: np.ndarray, p: np.ndarray,
              offsets: np.ndarray, out: np.ndarray) -> None:
    """:func:`_integrate` for a block of cases in lock-step, vectorised over the cases.

    All cases share the cage speed and angle, the step and the ball count, and have no slip
    (the caller checks). Every fine step is first taken for all cases at once (state laid out
    (component, case) so the inner loops run over cases in SIMD, branch-free, the ball angles
    shared); a case whose step holds a spall edge or pass boundary, or whose contact flags the
    step would change, is then redone from the saved state by the scalar :func:`_integrate`
    for that one step, with its breakpoint split and event location.
    """
    n_cases = LOCKSTEP_LANES  # a compile-time trip count: the case loops vectorise fully
    if y.shape[0] != n_cases:
        raise ValueError("a lock-step block holds exactly LOCKSTEP_LANES cases")
    n_balls = offsets.shape[1]
    h = p[0, _H]
    omega = p[0, _OMEGA_CAGE]
    omega_s = p[0, _OMEGA_SHAFT]
    prm = np.ascontiguousarray(p.T)
    state = np.ascontiguousarray(y.T)
    saved = np.empty_like(state)
    stage = np.empty_like(state)
    k = np.zeros((_STAGES, N_STATE, n_cases))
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
    rot = np.empty((_STAGES, 2))
    _stage_rotations(omega, h, rot)
    c, s = fstate[0, _COS], fstate[0, _SIN]
    theta, theta_s = fstate[0, _THETA_C], fstate[0, _THETA_S]
    for b in range(n_cases):
        for i in range(n_balls):
            damped[i, b] = (istate[b, _FLAGS] >> i) & 1
        if istate[b, _IN_SPALL]:
            depth[istate[b, _NEAREST], b] = prm[_DEPTH, b]
        clear[b] = _clear_steps(fstate[b, _PHASE], prm[_OMEGA_REL, b], prm[_HALF_ANGLE, b],
                                prm[_DEPTH, b], prm[_PERIOD, b], prm[_FLOOR, b], h)
    for j in range(out.shape[2]):
        for b in range(n_cases):
            out[b, 0, j], out[b, 1, j] = _sensor_acceleration(
                state[2, b], state[3, b], state[4, b], state[5, b], state[8, b], state[9, b],
                state[10, b], state[11, b], prm[_KR, b], prm[_CR, b], prm[_INV_MR, b])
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
            a_max = max(a_max, abs(k[_STAGES - 1, 6, b] - k[_STAGES - 1, 8, b])
                        + abs(k[_STAGES - 1, 7, b] - k[_STAGES - 1, 9, b]))
            r_max = max(r_max, abs(state[0, b] - state[2, b]) + abs(state[1, b] - state[3, b]))
        margin = 8.0 * (h * v_max + h * h * a_max + h * abs(omega) * r_max) + 1e-9
        n_active = 0
        for i in range(n_balls):
            ci, si = _rotate(c, s, offsets[0, i], offsets[1, i])
            reach = -1.0
            for b in range(n_cases):
                reach = max(reach, _deflection_of(state[0, b] - state[2, b],
                                                  state[1, b] - state[3, b], ci, si,
                                                  prm[_HALF_CLEARANCE, b], depth[i, b]))
            if j == 0 or reach > -margin:
                active[n_active] = i
                n_active += 1
        for st in range(_STAGES):
            # one fused pass per stage over the tableau's non-zero entries
            a0, a1, a2 = h * _RK_A[st, 0], h * _RK_A[st, 1], h * _RK_A[st, 2]
            a3, a4, a5 = h * _RK_A[st, 3], h * _RK_A[st, 4], h * _RK_A[st, 5]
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
            cs, sn = _rotate(c, s, rot[st, 0], rot[st, 1])
            for b in range(n_cases):
                rel[0, b] = stage[0, b] - stage[2, b]
                rel[1, b] = stage[1, b] - stage[3, b]
                rel[2, b] = stage[6, b] - stage[8, b]
                rel[3, b] = stage[7, b] - stage[9, b]
                fx[b] = 0.0
                fy[b] = 0.0
            for a_i in range(n_active):
                i = active[a_i]
                ci, si = _rotate(cs, sn, offsets[0, i], offsets[1, i])
                for b in range(n_cases):
                    qx, qy = _ball_force(rel[0, b], rel[1, b], rel[2, b], rel[3, b], ci, si,
                                         prm[_HALF_CLEARANCE, b], depth[i, b], prm[_K, b],
                                         prm[_C, b], damped[i, b])
                    fx[b] += qx
                    fy[b] += qy
            for q in range(6):  # kept out of the loop below, which then vectorises
                for b in range(n_cases):
                    k[st, q, b] = stage[6 + q, b]
            for b in range(n_cases):
                (k[st, 6, b], k[st, 7, b], k[st, 8, b], k[st, 9, b], k[st, 10, b],
                 k[st, 11, b]) = _accelerations(
                    stage[2, b], stage[3, b], stage[4, b], stage[5, b], stage[8, b], stage[9, b],
                    stage[10, b], stage[11, b], fx[b], fy[b], prm[_LOAD, b], prm[_KH, b],
                    prm[_CH, b], prm[_KR, b], prm[_CR, b], prm[_INV_MS, b], prm[_INV_MH, b],
                    prm[_INV_MR, b], prm[_REACTION, b])
        b0, b2, b3 = h * _RK_B[0], h * _RK_B[2], h * _RK_B[3]  # _RK_B[1] is 0
        b4, b5, b6 = h * _RK_B[4], h * _RK_B[5], h * _RK_B[6]
        for q in range(N_STATE):
            for b in range(n_cases):
                state[q, b] += (b0 * k[0, q, b] + b2 * k[2, q, b] + b3 * k[3, q, b]
                                + b4 * k[4, q, b] + b5 * k[5, q, b] + b6 * k[6, q, b])
        c1, s1 = _rotate(c, s, rot[_STAGES - 1, 0], rot[_STAGES - 1, 1])
        for a_i in range(n_active):  # a skipped ball stayed out of contact
            i = active[a_i]
            ci, si = _rotate(c1, s1, offsets[0, i], offsets[1, i])
            for b in range(n_cases):
                d = _deflection_of(state[0, b] - state[2, b], state[1, b] - state[3, b], ci, si,
                                   prm[_HALF_CLEARANCE, b], depth[i, b])
                redo[b] |= (d > 0.0) != (damped[i, b] > 0.5)
        for b in range(n_cases):
            if not redo[b]:
                fstate[b, _PHASE] += prm[_OMEGA_REL, b] * h
                clear[b] -= 1
                continue
            fstate[b, _COS], fstate[b, _SIN] = c, s
            fstate[b, _THETA_C], fstate[b, _THETA_S] = theta, theta_s
            case_y = saved[:, b].copy()
            _integrate(case_y, fstate[b], istate[b], p[b], offsets, no_slips, False, no_slips[:0],
                       one)
            state[:, b] = case_y
            for i in range(n_balls):
                damped[i, b] = (istate[b, _FLAGS] >> i) & 1
                depth[i, b] = 0.0
            if istate[b, _IN_SPALL]:
                depth[istate[b, _NEAREST], b] = prm[_DEPTH, b]
            clear[b] = _clear_steps(fstate[b, _PHASE], prm[_OMEGA_REL, b], prm[_HALF_ANGLE, b],
                                    prm[_DEPTH, b], prm[_PERIOD, b], prm[_FLOOR, b], h)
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
        fstate[b, _COS], fstate[b, _SIN] = c, s
        fstate[b, _THETA_C], fstate[b, _THETA_S] = theta, theta_s
