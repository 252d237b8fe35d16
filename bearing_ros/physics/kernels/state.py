"""A case's kernel state (:class:`KernelState`) and the calls that advance it: :func:`integrate`
(one case, the scalar kernel) and :func:`lockstep` (a block of cases, the lock-step kernel)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..model import N_STATE, SPIN_ANGLE0, Model, static_equilibrium
from .block import LOCKSTEP_LANES, integrate_block
from .params import (F_COS, F_EPS, F_PHASE, F_SIN, F_THETA_C, F_THETA_S, I_EPS_NEXT, I_EVENTS,
                     I_FLAGS, I_IN_SPALL, I_NEAREST, N_FSTATE, N_ISTATE, N_PARAMS, P_GEOMETRIC,
                     P_H, P_NEAREST_STEP, P_OMEGA_CAGE, P_OMEGA_REL, P_PERIOD, P_REL_RATIO,
                     ball_offsets, parameters)
from .rk import STAGES
from .scalar import integrate_case, integrate_rig_case, refresh_contact_flags, set_speeds
from .surface import A_BOUND, B_OFFSET, N_AUX, N_BALL_ROWS

_NO_SPEEDS = np.empty(0)


@dataclass(eq=False)
class KernelState:
    """The arrays the kernels read and advance for one case (changed in place by every call).

    Attributes:
        y: (12,) float64, the mechanical state in :mod:`~bearing_ros.physics.model`'s order:
            displacements of shaft, housing and sensor (x_s, y_s, x_h, y_h, x_r, y_r), m, then
            their velocities, m/s.
        fstate: (N_FSTATE,) float64, the angles and the current slip (the ``F_*`` slots of
            :mod:`~.params`: cage and shaft angles, pass phase, slip eps, cos and sin of the cage
            angle).
        istate: (N_ISTATE,) int64, the spall's ball and the counters (the ``I_*`` slots: the
            ball nearest the spall, whether it is over it, the next unused slip value, the
            contact events so far, the contact-damping flags).
        p: (N_PARAMS,) float64, the parameters, SI (the ``P_*`` slots, built by
            :func:`~.params.parameters`; varying speed changes the speeds in it).
        offsets: (2, N_b) float64, cos and sin of the ball offsets 2 pi i / N_b around the cage.
        rig: None (the paper's model: the plain kernel), or the arrays of the rig's surface
            and force output (:func:`rig_arrays`; the kernel's rig variant, :mod:`.surface`).
    """

    y: np.ndarray
    fstate: np.ndarray
    istate: np.ndarray
    p: np.ndarray
    offsets: np.ndarray
    rig: tuple | None = None

    @classmethod
    def at_equilibrium(cls, model: Model, step_s: float, slip: float = 0.0,
                       rig: tuple | None = None) -> KernelState:
        """A case at its static equilibrium at t = 0 (cage and shaft angles 0), stepping by
        ``step_s`` (s) with cage slip ``slip`` on its first pass; ``rig``: see the class (the
        equilibrium is the model's, without the surface)."""
        state = cls(y=static_equilibrium(model), fstate=np.zeros(N_FSTATE),
                    istate=np.zeros(N_ISTATE, dtype=np.int64),
                    p=np.zeros(N_PARAMS),  # no model before: install() finds no ball spall
                    offsets=ball_offsets(model.n_balls), rig=rig)
        state.fstate[F_EPS] = slip
        state.fstate[F_COS], state.fstate[F_SIN] = 1.0, 0.0
        state.install(model, step_s)
        return state

    def install(self, model: Model, step_s: float) -> None:
        """Point the kernel at ``model`` (same bearing) from now on: parameters, spall phase and
        contact flags; the mechanical state and the angles stay."""
        was_ball = self.p[P_PERIOD] > 0 and self.p[P_NEAREST_STEP] == 0
        self.p = parameters(model, step_s)
        if model.defect_ball >= 0:
            # a ball spall keeps spinning through a change; a new one starts at SPIN_ANGLE0
            phase = self.fstate[F_PHASE] if was_ball else \
                (SPIN_ANGLE0 + math.pi / 2) % math.pi - math.pi / 2
            self.istate[I_NEAREST] = model.defect_ball
        else:
            theta_c, theta_s = self.fstate[F_THETA_C], self.fstate[F_THETA_S]
            spall_angle = model.defect_angle + (theta_s if model.operating.condition == "inner"
                                                else 0.0)
            pitch = 2 * math.pi / model.n_balls
            psi = theta_c - spall_angle
            phase = (psi + pitch / 2) % pitch - pitch / 2
            self.istate[I_NEAREST] = int(round((phase - psi) / pitch)) % model.n_balls
        self.fstate[F_PHASE] = phase
        self.istate[I_IN_SPALL] = int(model.defect_depth > 0
                                      and abs(phase) < model.defect_half_angle)
        self.istate[I_FLAGS] = refresh_contact_flags(self.y, self.fstate, self.istate, self.p,
                                                     self.offsets,
                                                     None if self.rig is None else self.rig[1],
                                                     1.0)

    def set_speed(self, omega_shaft: float) -> None:
        """Set the shaft speed (rad/s) and the speeds that follow from it (after a varying-speed
        run has left those of its last step)."""
        set_speeds(self.p, omega_shaft)

    @property
    def step_s(self) -> float:
        """The fine step h, s."""
        return float(self.p[P_H])

    @property
    def lockstep_capable(self) -> bool:
        """Whether this case may run in a :func:`lockstep` block: not a geometric spall (whose
        drop changes within a step, which the block's per-step depth cannot follow), not a rig
        (the block has no rig variant)."""
        return self.p[P_GEOMETRIC] == 0.0 and self.rig is None

    @property
    def lockstep_group(self) -> tuple[int, float, float]:
        """Ball count, cage speed (rad/s) and step (s): cases without cage slip that agree in
        these can share a :func:`lockstep` block."""
        return self.offsets.shape[1], float(self.p[P_OMEGA_CAGE]), self.step_s

    @property
    def spall_ball(self) -> int:
        """Index of the ball over the spall now (a ball spall: against either race), else -1."""
        return int(self.istate[I_NEAREST]) if self.istate[I_IN_SPALL] else -1

    @property
    def contact_events(self) -> int:
        """Contact-damping switches located so far."""
        return int(self.istate[I_EVENTS])

    def take_used_slips(self) -> int:
        """How many values of the slip buffer the kernel has taken since the last call; the next
        :func:`integrate` then reads the buffer from its start again."""
        used = int(self.istate[I_EPS_NEXT])
        self.istate[I_EPS_NEXT] = 0
        return used

    def passes(self, steps: int, omega_shaft: float | None = None) -> float:
        """Passes (periods of the pass phase: one ball pitch of cage rotation relative to a race
        spall, half a spin of a ball spall) in ``steps`` fine steps at the slip-free phase speed
        (that of the shaft speed ``omega_shaft``, rad/s, when given)."""
        rate = self.p[P_OMEGA_REL] if omega_shaft is None else self.p[P_REL_RATIO] * omega_shaft
        return abs(rate) * steps * self.p[P_H] / self.p[P_PERIOD]


def integrate(state: KernelState, slips: np.ndarray, slip_on: bool, out: np.ndarray,
              speeds: np.ndarray | None = None) -> None:
    """Advance ``state`` by ``out.shape[1]`` fine steps; ``out[:, j]`` gets the sensor
    acceleration (X_r'', Y_r''), m/s^2, at the start of step j, and with a rig
    (:attr:`KernelState.rig`) rows 2-3 the bearing force on the housing then, static load
    removed, N (``out`` has 2 rows, or 4 with a rig). With ``slip_on`` every pass boundary takes
    the next value of ``slips`` (from index ``state.istate`` keeps). With ``speeds``
    (``out.shape[1]`` shaft speeds, rad/s, each the mean over its step) the speed varies step by
    step and the state's speeds are those of the last step afterwards."""
    if out.shape[0] != (2 if state.rig is None else 4):
        raise ValueError(f"out must have {2 if state.rig is None else 4} rows, got "
                         f"{out.shape[0]}")
    if speeds is None:
        speeds = _NO_SPEEDS
    elif speeds.shape != (out.shape[1],):
        raise ValueError(f"speeds must hold one value per step ({out.shape[1]}), "
                         f"got shape {speeds.shape}")
    if state.rig is None:
        integrate_case(state.y, state.fstate, state.istate, state.p, state.offsets, slips,
                       slip_on, speeds, out, None)
        return
    integrate_rig_case(state.y, state.fstate, state.istate, state.p, state.offsets, slips,
                       slip_on, speeds, out, *state.rig, np.empty(N_STATE), np.empty(N_STATE),
                       np.empty((STAGES, N_STATE)), np.empty((STAGES, 2)),
                       np.empty((STAGES, 2)), np.empty(STAGES))


def rig_arrays(table: np.ndarray | None, n_balls: int,
               ball_offsets: np.ndarray | None = None) -> tuple:
    """The kernel's rig tuple (:mod:`.surface`) for the race profiles ``table`` ((2, nt + 1),
    m: outer and inner race at the angles 2 pi k / nt, the last column repeating the first), or
    None: no surface, the force output alone; ``ball_offsets`` (n_balls,), rad: where each ball
    reads them beyond its nominal place (None: there)."""
    if table is None:
        table = np.zeros((2, 1))
    table = np.ascontiguousarray(table, dtype=np.float64)
    if table.ndim != 2 or table.shape[0] != 2 or table.shape[1] == 2:
        raise ValueError(f"a surface table is (2, nt + 1) with nt >= 2, got {table.shape}")
    aux = np.zeros(N_AUX)
    aux[A_BOUND] = np.abs(table[0]).max() + np.abs(table[1]).max()
    balls = np.zeros((N_BALL_ROWS, n_balls))
    if ball_offsets is not None:
        balls[B_OFFSET] = ball_offsets
    return table, balls, aux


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
    integrate_block(y, fstate, istate, p, states[0].offsets, out)
    for j, s in enumerate(states):
        s.y[:], s.fstate[:], s.istate[:] = y[j], fstate[j], istate[j]
    return out[:len(states)]
