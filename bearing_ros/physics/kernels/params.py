"""The kernels' data layout, by name: the parameter vector, the float and integer state, and the
tuple of scalars the right-hand side reads.

Every slot has a module-level integer constant (``P_*`` the parameter vector ``p``, ``F_*`` the
float state, ``I_*`` the integer state, ``R_*`` the right-hand side's tuple); numba freezes such
globals into the compiled code as constants, so ``p[P_KH]`` costs what ``p[3]`` does. The
constants of each layout are unique and cover ``0 .. N_* - 1`` (tested);
:func:`parameters` sets every ``P_*`` slot exactly once.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..model import Model

MAX_BALLS = 62
"""Most balls a bearing may have (the contact-damping flags are the bits of one int64)."""

# --- the parameter vector p (float64, N_PARAMS), SI; built by parameters() ----------------------
P_MS = 0
"""Shaft mass m_s, kg (the kernels read its inverse, ``P_INV_MS``)."""
P_MH = 1
"""Housing mass m_h, kg (the kernels read ``P_INV_MH``)."""
P_MR = 2
"""Sensor mass m_r, kg (the kernels read ``P_INV_MR``)."""
P_KH = 3
"""Housing stiffness K_h, N/m."""
P_CH = 4
"""Housing damping C_h, N s/m."""
P_KR = 5
"""Sensor mount stiffness K_r, N/m."""
P_CR = 6
"""Sensor mount damping C_r, N s/m."""
P_K = 7
"""Hertzian contact stiffness K, N/m^1.5."""
P_C = 8
"""Contact damping C, N s/m."""
P_HALF_CLEARANCE = 9
"""Half the radial clearance c/2, m."""
P_LOAD = 10
"""Radial load on the shaft, N (along -y)."""
P_OMEGA_CAGE = 11
"""Cage speed, rad/s."""
P_OMEGA_REL = 12
"""Rate of the pass phase, rad/s: the cage relative to a race spall, or a ball spall's spin."""
P_OMEGA_SHAFT = 13
"""Shaft speed, rad/s."""
P_DEPTH = 14
"""Spall depth Delta, m (0: no spall)."""
P_HALF_ANGLE = 15
"""Half the spall's angular extent, rad (of the raceway, or of a ball spall's spin angle)."""
P_N_BALLS = 16
"""Ball count N_b (the kernels take it from the offsets' shape)."""
P_H = 17
"""The fine step h, s."""
P_INV_MS = 18
"""Inverse shaft mass 1/m_s, 1/kg."""
P_INV_MH = 19
"""Inverse housing mass 1/m_h, 1/kg."""
P_INV_MR = 20
"""Inverse sensor mass 1/m_r, 1/kg."""
P_PERIOD = 21
"""Period of the pass phase, rad: one ball pitch; pi for a ball spall, which meets a race every
half turn."""
P_NEAREST_STEP = 22
"""How the nearest ball moves at a period boundary: 1 (race spall), 0 (ball spall: always its
own ball)."""
P_SLIP_CAGE = 23
"""Cage speed added per unit cage slip eps, rad/s."""
P_CAGE_RATIO = 24
"""``P_OMEGA_CAGE`` per unit shaft speed (varying speed sets the three speeds from the ratios and
``P_OMEGA_SHAFT`` at every step, :func:`~bearing_ros.physics.kernels.scalar.set_speeds`)."""
P_REL_RATIO = 25
"""``P_OMEGA_REL`` per unit shaft speed."""
P_SLIP_RATIO = 26
"""``P_SLIP_CAGE`` per unit shaft speed."""
P_GEOMETRIC = 27
"""1.0 for a geometric spall, whose drop follows the pass phase, else 0.0."""
P_BALL_RADIUS = 28
"""Ball radius, m (the geometric spall's drop)."""
P_ARC_RADIUS = 29
"""Radius turning the spall's angle into a distance along the rolling direction, m (the
geometric spall's drop; the model's ``defect_arc_radius``)."""
P_FLOOR = 30
"""The geometric spall's floor half-angle, rad (its breakpoints add the centre and +/- this);
-1.0 for the step profile."""
P_REACTION = 31
"""The share of the sensor mount's force the housing feels: 1, or 0 for the paper's printed
housing equations (``Structure.paper_housing``)."""
N_PARAMS = 32
"""Slots of the parameter vector."""

# --- the float state fstate (float64, N_FSTATE) -------------------------------------------------
F_THETA_C = 0
"""Cage angle theta_c, rad in [0, 2 pi)."""
F_THETA_S = 1
"""Shaft angle theta_s, rad in [0, 2 pi)."""
F_PHASE = 2
"""Pass phase, rad: the cage angle relative to the spall reduced to [-pitch/2, pitch/2) around
the nearest ball; for a ball spall its spin angle reduced to [-pi/2, pi/2) around the nearer race
contact."""
F_EPS = 3
"""The current pass's cage slip eps (fraction of the ball-pass speed; 0 without slip)."""
F_COS = 4
"""cos theta_c (carried by rotations between breakpoints)."""
F_SIN = 5
"""sin theta_c."""
N_FSTATE = 6
"""Slots of the float state."""

# --- the integer state istate (int64, N_ISTATE) -------------------------------------------------
I_NEAREST = 0
"""Index of the ball nearest the spall (a ball spall: the spalled ball)."""
I_IN_SPALL = 1
"""1 while that ball is over the spall, else 0."""
I_EPS_NEXT = 2
"""Index of the next unused value of the slip buffer."""
I_EVENTS = 3
"""Contact events located so far."""
I_FLAGS = 4
"""Contact-damping flags: bit i set while ball i's damping is on."""
N_ISTATE = 5
"""Slots of the integer state."""

# --- the right-hand side's scalars (a tuple, rhs_scalars) ---------------------------------------
R_K = 0
"""``p[P_K]``."""
R_C = 1
"""``p[P_C]``."""
R_HALF_CLEARANCE = 2
"""``p[P_HALF_CLEARANCE]``."""
R_DEPTH = 3
"""``p[P_DEPTH]``."""
R_LOAD = 4
"""``p[P_LOAD]``."""
R_KH = 5
"""``p[P_KH]``."""
R_CH = 6
"""``p[P_CH]``."""
R_KR = 7
"""``p[P_KR]``."""
R_CR = 8
"""``p[P_CR]``."""
R_INV_MS = 9
"""``p[P_INV_MS]``."""
R_INV_MH = 10
"""``p[P_INV_MH]``."""
R_INV_MR = 11
"""``p[P_INV_MR]``."""
R_REACTION = 12
"""``p[P_REACTION]``."""
N_RHS = 13
"""Entries of the right-hand side's tuple."""


@nb.njit(cache=True, fastmath=True, inline="always")
def rhs_scalars(p: np.ndarray) -> tuple:
    """The parameters the right-hand side needs, as a tuple of scalars in ``R_*`` order (kept in
    registers, no aliasing): entry ``R_X`` is ``p[P_X]``."""
    return (p[P_K], p[P_C], p[P_HALF_CLEARANCE], p[P_DEPTH], p[P_LOAD], p[P_KH], p[P_CH], p[P_KR],
            p[P_CR], p[P_INV_MS], p[P_INV_MH], p[P_INV_MR], p[P_REACTION])


def parameters(model: Model, step_s: float) -> np.ndarray:
    """The parameter vector (N_PARAMS,) of ``model`` stepping by ``step_s`` (s).

    Each ``P_*`` slot is set once, by name (the vector starts as NaN, so a slot left out shows).
    """
    s = model.structure
    if model.defect_ball >= 0:  # the phase is the ball's spin; slip scales cage and spin alike
        rel_ratio, slip_ratio = model.spin_ratio, model.cage_ratio
        omega_rel, slip_cage = model.spin_omega, model.omega_cage
        period, nearest_step = math.pi, 0.0
    else:  # the phase is the cage relative to the spall, the slip its rate's
        rel_ratio = model.cage_ratio - (1.0 if model.operating.condition == "inner" else 0.0)
        slip_ratio = rel_ratio
        omega_rel = slip_cage = model.omega_cage - model.defect_omega
        period, nearest_step = 2 * math.pi / model.n_balls, 1.0
    ms, mh, mr = model.masses
    p = np.full(N_PARAMS, np.nan)
    p[P_MS] = ms
    p[P_MH] = mh
    p[P_MR] = mr
    p[P_KH] = s.housing_stiffness_n_per_m
    p[P_CH] = s.housing_damping_ns_per_m
    p[P_KR] = s.sensor_stiffness_n_per_m
    p[P_CR] = s.sensor_damping_ns_per_m
    p[P_INV_MS] = 1 / ms
    p[P_INV_MH] = 1 / mh
    p[P_INV_MR] = 1 / mr
    p[P_REACTION] = s.housing_reaction
    p[P_K] = model.k_contact
    p[P_C] = model.c_contact
    p[P_HALF_CLEARANCE] = model.clearance / 2
    p[P_LOAD] = model.load
    p[P_H] = step_s
    p[P_OMEGA_SHAFT] = model.omega_shaft
    p[P_OMEGA_CAGE] = model.omega_cage
    p[P_OMEGA_REL] = omega_rel
    p[P_SLIP_CAGE] = slip_cage
    p[P_CAGE_RATIO] = model.cage_ratio
    p[P_REL_RATIO] = rel_ratio
    p[P_SLIP_RATIO] = slip_ratio
    p[P_PERIOD] = period
    p[P_NEAREST_STEP] = nearest_step
    p[P_DEPTH] = model.defect_depth
    p[P_HALF_ANGLE] = model.defect_half_angle
    p[P_GEOMETRIC] = 1.0 if model.geometric else 0.0
    p[P_BALL_RADIUS] = model.bearing.ball_diameter / 2
    p[P_ARC_RADIUS] = model.defect_arc_radius
    p[P_FLOOR] = model.defect_floor_half_angle if model.geometric else -1.0
    p[P_N_BALLS] = model.n_balls
    return p


def ball_offsets(n_balls: int) -> np.ndarray:
    """(2, N_b): cos and sin of the ball offsets 2 pi i / N_b around the cage."""
    angles = 2 * np.pi * np.arange(n_balls) / n_balls
    return np.ascontiguousarray(np.stack([np.cos(angles), np.sin(angles)]))
