"""The nonlinear 6-DOF shaft-housing-sensor model of a deep-groove ball bearing.

This file is the model: its parameters, its equations, its static equilibrium and its
linearisation. It knows nothing of ROS or of any integrator; :mod:`bearing_ros.physics.reference`
solves it with SciPy and :mod:`bearing_ros.physics.integrator` with compiled code.

State (SI units), ``y = [x_s, y_s, x_h, y_h, x_r, y_r, and their six velocities]``: shaft (s),
housing (h) and sensor (r) displacements in the radial plane, m and m/s. The radial load F acts on
the shaft in -y (downwards), so the load zone is centred at phi = -90 deg.

Equations of motion::

    m_s x_s'' = - sum_i Q_i cos(phi_i)
    m_s y_s'' = - sum_i Q_i sin(phi_i) - F
    m_h x_h'' =   sum_i Q_i cos(phi_i) - K_h x_h - C_h x_h' - K_r (x_h - x_r) - C_r (x_h' - x_r')
    m_h y_h'' =   sum_i Q_i sin(phi_i) - K_h y_h - C_h y_h' - K_r (y_h - y_r) - C_r (y_h' - y_r')
    m_r x_r'' =   K_r (x_h - x_r) + C_r (x_h' - x_r')
    m_r y_r'' =   K_r (y_h - y_r) + C_r (y_h' - y_r')

**Where this departs from the paper as printed.** The housing equations above carry the sensor's
reaction ``-K_r (x_h - x_r) - C_r (x_h' - x_r')`` (Newton's third law: the mount pulls the
housing as it pulls the sensor); the paper's eqs (3)-(4) omit it. ``Structure(paper_housing=
True)`` (``paper_housing: true`` in a structure file) gives the printed form, so the paper can be
reproduced as written; the README gives both forms' RMS and kurtosis.

Ball i sits at phi_i = 2 pi (i - 1) / N_b + omega_c t (+ a slip offset, see the integrator) and
is compressed by::

    delta_i = (x_s - x_h) cos(phi_i) + (y_s - y_h) sin(phi_i) - c / 2 - beta_i Delta

where c is the diametral (ISO radial internal) clearance and beta_i = 1 while ball i is over a
defect of depth Delta. The plain ``-c/2`` form is used. The paper's ``-c/2 (1 - cos phi_i)``
form (phi measured from the load line) is the same model with the shaft coordinate shifted by c/2
along the load line (the shaft resting on the bottom ball at zero displacement): substituting
x = x' + c/2 turns one into the other, so every force, velocity and acceleration, hence the
sensor output, is identical. The contact force is Hertzian with contact damping, acting only in
contact::

    Q_i = K delta_i^1.5 + C delta_i'   if delta_i > 0, else 0,
    delta_i' = (x_s' - x_h') cos(phi_i) + (y_s' - y_h') sin(phi_i)

(the rate of approach along the contact line; the defect's depth steps are not differentiated).
C = 2 zeta sqrt(m_b K), eq. (11). Without contact damping the shaft modes, damped only through
the housing, ring for seconds after every defect impact; the default ``zeta = 0.1`` (see
:class:`Structure`) damps them to a few per cent of critical, in line with measured
ball-bearing damping.

Defects: the outer-race spall is fixed at ``defect_angle_deg`` from the load-zone centre (phi =
-90 deg + that angle; the default 0 puts it at the bottom of the load zone, 90 and 180 at CWRU's
3:00 and 12:00); the inner-race spall turns with the shaft, starting there at t = 0. Each spans
the angle W / (raceway radius) centred on its position. A spall outside the load zone meets
only the balls the load leaves in contact: with clearance, one opposite the load (180 deg) is
struck by none. Nothing here turns the load on the contacts or preloads them (the rig's
unbalance drives its modes, :mod:`~bearing_ros.physics.chain`, not the shaft), so such a spall
stays silent.

A ball spall (``condition: ball``) sits on the ball nearest the load-zone centre at t = 0
(:attr:`Model.defect_ball`), which the cage carries round (its load, hence the impacts, is
modulated at the cage frequency FTF). The ball spins relative to the cage at the ball-spin speed
omega_b = 2 pi BSF; its spin angle chi = ``SPIN_ANGLE0`` + omega_b t puts the spall against the
outer race at chi = 0 (mod 2 pi) and against the inner race at chi = pi, so it strikes the two
races alternately, 2 BSF times per second. While either contact lies on the spall (|chi - k pi|
<= W / d_b, the spall spanning the angle W / (ball radius) of the ball's surface) the ball loses
the same ball-in-spall depth Delta: its two contacts act in series along one contact line, so
either drop shortens that line by Delta.

Spall profile (``defect_profile``): ``step`` (the paper's, the default) drops the ball by Delta
over the whole spall; ``geometric`` makes the drop follow the ball centre's path over the edges
(:func:`~bearing_ros.physics.bearing.defect_depth_at`): it pivots on the leading edge, reaching
Delta at the spall centre where it meets the trailing edge (a bounded exit impact), capped by
the spall floor, with x = (arc radius) x (angle from the spall centre): the raceway radius for a
race spall, the ball radius for a ball spall.

Kinematics (:meth:`Model.ball_angles_at`, :meth:`Model.defect_loss_at`) are written in terms of
the shaft angle theta_s: the cage turns by ``cage_ratio`` theta_s, the inner-race spall with the
shaft, the ball by ``spin_ratio`` theta_s relative to the cage. At constant speed theta_s =
omega_s t; at varying speed theta_s(t) is the integral of the speed (see the integrator).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ..limits import LIMITS, Limit, shown
from .bearing import Bearing, defect_depth, defect_depth_at, fault_frequencies, get_bearing
from .hertz import STEEL_POISSON, STEEL_YOUNGS_PA, ball_stiffness

Condition = Literal["normal", "outer", "inner", "ball"]
CONDITIONS: tuple[str, ...] = ("normal", "outer", "inner", "ball")
DEFECT_PROFILES: tuple[str, ...] = ("step", "geometric")
LOAD_ZONE_ANGLE = -math.pi / 2
SPIN_ANGLE0 = -math.pi / 2
"""Spin angle chi of the defective ball at t = 0, rad: its spall faces along the cage, half way
between the outer race (chi = 0) and the inner race (chi = pi)."""
N_STATE = 12


@dataclass(frozen=True)
class Structure:
    """Lumped masses, stiffnesses and damping of the test rig (the paper's values).

    Attributes:
        shaft_mass_kg, housing_mass_kg, sensor_mass_kg: m_s, m_h, m_r.
        housing_stiffness_n_per_m, sensor_stiffness_n_per_m: K_h, K_r.
        housing_damping_ns_per_m, sensor_damping_ns_per_m: C_h, C_r.
        contact_damping_ratio: zeta of eq. (11).
        youngs_pa, poisson: elastic constants of the steel balls and rings.
        paper_housing: the housing equations as the paper prints them, without the sensor's
            reaction (see the module docstring); False: with it.
    """

    shaft_mass_kg: float = 1.32
    housing_mass_kg: float = 0.46
    sensor_mass_kg: float = 0.02
    housing_stiffness_n_per_m: float = 1.2e9
    sensor_stiffness_n_per_m: float = 4e7
    housing_damping_ns_per_m: float = 939.62
    sensor_damping_ns_per_m: float = 17.89
    contact_damping_ratio: float = 0.1
    youngs_pa: float = STEEL_YOUNGS_PA
    poisson: float = STEEL_POISSON
    paper_housing: bool = False

    @property
    def housing_reaction(self) -> float:
        """The housing's share of the sensor mount's force: 1, or 0 with :attr:`paper_housing`
        (the paper's eqs (3)-(4) as printed)."""
        return 0.0 if self.paper_housing else 1.0


@dataclass(frozen=True)
class Operating:
    """Operating and fault conditions, in the units a person types.

    Attributes:
        rpm: shaft speed, rev/min.
        load_n: radial load on the shaft, N.
        clearance_um: diametral radial internal clearance c, um.
        condition: ``normal``, ``outer`` (outer-race spall), ``inner`` (inner-race spall) or
            ``ball`` (a spall on one ball).
        defect_width_mm: spall width W in the rolling direction, mm.
        defect_depth_mm: spall depth, mm (caps the ball-in-spall drop).
        defect_profile: ``step`` (the drop over the whole spall) or ``geometric`` (the drop
            follows the ball centre's path over the edges).
        defect_angle_deg: a race spall's position from the load-zone centre, deg, in the
            direction the cage turns (inner race: at t = 0; a ball spall ignores it).
    """

    rpm: float = 1500.0
    load_n: float = 1600.0
    clearance_um: float = 20.0
    condition: Condition = "normal"
    defect_width_mm: float = 0.8
    defect_depth_mm: float = 0.1
    defect_profile: str = "step"
    defect_angle_deg: float = 0.0

    def __post_init__(self) -> None:
        for name, limit in OPERATING_LIMITS.items():
            limit.check(name, getattr(self, name))
        if self.condition not in CONDITIONS:
            raise ValueError(f"condition must be one of {', '.join(CONDITIONS)}, "
                             f"got {shown(self.condition)}")
        if self.defect_profile not in DEFECT_PROFILES:
            raise ValueError(f"defect_profile must be one of {', '.join(DEFECT_PROFILES)}, "
                             f"got {shown(self.defect_profile)}")


OPERATING_LIMITS: dict[str, Limit] = {name: LIMITS[name] for name in (
    "rpm", "load_n", "clearance_um", "defect_width_mm", "defect_depth_mm", "defect_angle_deg")}
"""The ranges of the numeric :class:`Operating` fields (:data:`bearing_ros.limits.LIMITS`)."""
OPERATING_DESCRIPTIONS: dict[str, str] = {
    **{name: OPERATING_LIMITS[name].label for name in ("rpm", "load_n", "clearance_um")},
    "condition": "bearing condition",
    **{name: OPERATING_LIMITS[name].label for name in ("defect_width_mm", "defect_depth_mm")},
    "defect_profile": "spall profile: step (drop over the whole spall) or geometric (the ball "
                      "centre's path over the edges)",
    "defect_angle_deg": OPERATING_LIMITS["defect_angle_deg"].label,
}
"""One line per :class:`Operating` field (in field order), for parameter and option help."""


@dataclass(frozen=True)
class Model:
    """The model's numbers in SI units, derived once from bearing, structure and conditions.

    Attributes:
        bearing, structure, operating: the inputs.
        n_balls: N_b.
        k_contact: K, N/m^1.5.
        c_contact: C, N s/m.
        clearance: c, m.
        load: F, N.
        omega_shaft, omega_cage: shaft and cage angular speed, rad/s.
        spin_omega: ball spin speed relative to the cage, 2 pi BSF, rad/s.
        cage_ratio, spin_ratio: cage speed and ball spin speed (relative to the cage) per unit
            shaft speed (FTF / f_r and BSF / f_r).
        defect_depth: Delta, m (0 for a normal bearing).
        defect_half_angle: half the spall's angular extent, rad: of the raceway for a race
            spall, of the ball's spin angle for a ball spall (W / d_b).
        defect_omega: angular speed of the spall, rad/s (0 outer race, omega_shaft inner race,
            0 ball: the ball spall moves with its ball).
        defect_angle: a race spall's centre at t = 0, rad (phi; LOAD_ZONE_ANGLE plus
            ``defect_angle_deg``).
        defect_ball: index of the ball carrying the spall (``ball`` condition), else -1.
        defect_arc_radius: radius turning the defect's angle into a distance along the rolling
            direction, m (raceway radius; ball radius for a ball spall; 0 for none).
        geometric: whether the spall has the ``geometric`` profile.
        defect_floor_half_angle: for the geometric profile, the angle from the spall centre
            within which the ball touches the spall floor (the drop capped), rad (0: it never
            does).
        masses: (m_s, m_h, m_r), kg.
    """

    bearing: Bearing
    structure: Structure
    operating: Operating
    n_balls: int = field(init=False)
    k_contact: float = field(init=False)
    c_contact: float = field(init=False)
    clearance: float = field(init=False)
    load: float = field(init=False)
    omega_shaft: float = field(init=False)
    omega_cage: float = field(init=False)
    defect_depth: float = field(init=False)
    defect_half_angle: float = field(init=False)
    defect_omega: float = field(init=False)
    defect_angle: float = field(init=False)
    spin_omega: float = field(init=False)
    cage_ratio: float = field(init=False)
    spin_ratio: float = field(init=False)
    defect_ball: int = field(init=False)
    defect_arc_radius: float = field(init=False)
    geometric: bool = field(init=False)
    defect_floor_half_angle: float = field(init=False)

    def __post_init__(self) -> None:
        b, s, op = self.bearing, self.structure, self.operating
        k = float(ball_stiffness(b, s.youngs_pa, s.poisson))
        freqs = fault_frequencies(b, op.rpm)
        per_rev = fault_frequencies(b, 60.0)  # f_r = 1 Hz: the ratios to the shaft speed
        omega_shaft = 2 * math.pi * freqs.fr_hz
        set_ = object.__setattr__
        set_(self, "cage_ratio", per_rev.ftf_hz)
        set_(self, "spin_ratio", per_rev.bsf_hz)
        pitch = 2 * math.pi / b.balls
        set_(self, "defect_ball", int(round((LOAD_ZONE_ANGLE % (2 * math.pi)) / pitch)) % b.balls
             if op.condition == "ball" else -1)
        set_(self, "n_balls", b.balls)
        set_(self, "k_contact", k)
        set_(self, "c_contact", 2 * s.contact_damping_ratio * math.sqrt(b.ball_mass * k))
        set_(self, "clearance", op.clearance_um * 1e-6)
        set_(self, "load", op.load_n)
        set_(self, "omega_shaft", omega_shaft)
        set_(self, "omega_cage", 2 * math.pi * freqs.ftf_hz)
        set_(self, "spin_omega", 2 * math.pi * freqs.bsf_hz)
        if op.condition == "normal":
            depth, half, omega_d, size = 0.0, 0.0, 0.0, 0.0
        else:
            depth = defect_depth(b.ball_diameter, op.defect_width_mm * 1e-3,
                                 op.defect_depth_mm * 1e-3)
            size = {"outer": b.outer_raceway, "inner": b.inner_raceway,
                    "ball": b.ball_diameter}[op.condition]
            half = op.defect_width_mm * 1e-3 / size
            omega_d = omega_shaft if op.condition == "inner" else 0.0
        geometric = op.defect_profile == "geometric" and depth > 0.0
        set_(self, "defect_arc_radius", size / 2)
        set_(self, "geometric", geometric)
        floor = 0.0
        if geometric and depth < defect_depth(b.ball_diameter, op.defect_width_mm * 1e-3,
                                              math.inf):
            # the spall floor stops the ball: where the pivoting ball reaches it, drop = depth
            r = b.ball_diameter / 2
            floor = max(0.0, half - math.sqrt(r * r - (r - depth) ** 2) / (size / 2))
        set_(self, "defect_floor_half_angle", floor)
        set_(self, "defect_depth", depth)
        set_(self, "defect_half_angle", half)
        set_(self, "defect_omega", omega_d)
        set_(self, "defect_angle", LOAD_ZONE_ANGLE + math.radians(op.defect_angle_deg))

    @property
    def masses(self) -> tuple[float, float, float]:
        s = self.structure
        return s.shaft_mass_kg, s.housing_mass_kg, s.sensor_mass_kg

    def ball_angles(self, t: float, cage_angle0: float = 0.0) -> np.ndarray:
        """Ball angles phi_i at time t at constant speed, rad (unwrapped)."""
        return self.ball_angles_at(self.omega_shaft * t, cage_angle0)

    def ball_angles_at(self, shaft_angle: float, cage_angle0: float = 0.0) -> np.ndarray:
        """Ball angles phi_i when the shaft has turned by ``shaft_angle`` since t = 0, rad."""
        i = np.arange(self.n_balls)
        return 2 * np.pi * i / self.n_balls + cage_angle0 + self.cage_ratio * shaft_angle

    def defect_loss(self, phi: np.ndarray, t: float) -> np.ndarray:
        """beta_i Delta at time t at constant speed, m (see :meth:`defect_loss_at`)."""
        return self.defect_loss_at(phi, self.omega_shaft * t)

    def defect_loss_at(self, phi: np.ndarray, shaft_angle: float) -> np.ndarray:
        """beta_i Delta: the deflection each ball (at angles ``phi``) loses over the spall when the
        shaft has turned by ``shaft_angle`` since t = 0, m."""
        loss = np.zeros_like(phi)
        if self.defect_depth == 0.0:
            return loss
        if self.defect_ball >= 0:
            chi = SPIN_ANGLE0 + self.spin_ratio * shaft_angle
            rel = (chi + np.pi / 2) % np.pi - np.pi / 2  # from the nearer race contact
            if abs(rel) <= self.defect_half_angle:
                loss[self.defect_ball] = self.spall_drop(rel)
            return loss
        spall = self.defect_angle + (shaft_angle if self.operating.condition == "inner" else 0.0)
        rel = np.angle(np.exp(1j * (phi - spall)))
        return np.where(np.abs(rel) <= self.defect_half_angle, self.spall_drop(rel), 0.0)

    def spall_drop(self, rel: np.ndarray | float) -> np.ndarray:
        """Drop of a ball at angle ``rel`` (rad) from the spall centre, inside the spall, m:
        Delta for the step profile, the ball centre's path for the geometric one."""
        if not self.geometric:
            return np.full(np.shape(rel), self.defect_depth)
        op = self.operating
        return defect_depth_at(self.bearing.ball_diameter, op.defect_width_mm * 1e-3,
                               op.defect_depth_mm * 1e-3, self.defect_arc_radius * np.asarray(rel))


def make_model(bearing: Bearing | str = "6206", operating: Operating | None = None,
               structure: Structure | None = None) -> Model:
    """Convenience constructor with the defaults (6206, paper structure, default conditions)."""
    if isinstance(bearing, str):
        bearing = get_bearing(bearing)
    return Model(bearing, structure or Structure(), operating or Operating())


def contact_forces(model: Model, rel_disp: np.ndarray, rel_vel: np.ndarray,
                   phi: np.ndarray, loss: np.ndarray) -> np.ndarray:
    """Force Q_i of every ball on the shaft-housing pair, N (0 where out of contact).

    Args:
        rel_disp: (x_s - x_h, y_s - y_h), m.
        rel_vel: (x_s' - x_h', y_s' - y_h'), m/s.
        phi: ball angles, rad.
        loss: deflection lost over a defect per ball, m.
    """
    cos, sin = np.cos(phi), np.sin(phi)
    delta = rel_disp[0] * cos + rel_disp[1] * sin - model.clearance / 2 - loss
    rate = rel_vel[0] * cos + rel_vel[1] * sin
    inside = delta > 0
    d = np.where(inside, delta, 0.0)
    return np.where(inside, model.k_contact * d**1.5 + model.c_contact * rate, 0.0)


def bearing_force(model: Model, rel_disp: np.ndarray, rel_vel: np.ndarray, t: float,
                  cage_angle0: float = 0.0) -> np.ndarray:
    """Resultant (sum Q_i cos phi_i, sum Q_i sin phi_i) the balls exert on the housing, N."""
    phi = model.ball_angles(t, cage_angle0)
    q = contact_forces(model, rel_disp, rel_vel, phi, model.defect_loss(phi, t))
    return np.array([q @ np.cos(phi), q @ np.sin(phi)])


def static_equilibrium(model: Model, t: float = 0.0, cage_angle0: float = 0.0) -> np.ndarray:
    """Equilibrium state (12,) with the balls frozen at their angles at time t.

    Solves the shaft's relative displacement for which the Hertzian ball forces carry the load F,
    then puts housing and sensor where K_h holds the transmitted force (sensor on the housing).
    """
    from scipy import optimize  # here: the command line's help reads this module

    k_h = model.structure.housing_stiffness_n_per_m
    zero = np.zeros(2)
    target = np.array([0.0, -model.load])

    def residual(rel: np.ndarray) -> np.ndarray:
        return (bearing_force(model, rel, zero, t, cage_angle0) - target) / model.load

    # Initial guess: the load shared by the two balls nearest the load line, plus c/2.
    guess_e = model.clearance / 2 + (model.load / (2 * model.k_contact)) ** (2 / 3)
    # hybr reports "xtol too small" when it cannot improve a root that is already exact to
    # round-off, so the root is judged by its residual (relative to the load), not by that flag;
    # at light load and large clearance it can stall from the first guess, so deeper and
    # shallower contact guesses follow.
    for scale in (1.0, 2.0, 4.0, 0.5):
        sol = optimize.root(residual, np.array([0.0, -(model.clearance / 2 + scale * (
            guess_e - model.clearance / 2))]), method="hybr", tol=1e-14)
        if np.max(np.abs(residual(sol.x))) <= 1e-10:
            break
    else:
        raise RuntimeError(f"static equilibrium not found: {sol.message}")
    rel = sol.x
    housing = np.array([0.0, -model.load / k_h])  # K_h y_h = sum Q_i sin(phi_i) = -F
    state = np.zeros(N_STATE)
    state[0:2] = housing + rel
    state[2:4] = housing
    state[4:6] = housing
    return state


def mass_stiffness_damping(model: Model, state: np.ndarray, t: float = 0.0,
                           cage_angle0: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Linearised M, K, C (6 x 6 each, SI) about a state, balls frozen at time t.

    Coordinates ``(x_s, y_s, x_h, y_h, x_r, y_r)``. A ball in contact contributes the tangent
    stiffness 1.5 K delta^0.5 and the damping C along its contact line n_i.
    """
    m_s, m_h, m_r = model.masses
    s = model.structure
    phi = model.ball_angles(t, cage_angle0)
    rel = state[0:2] - state[2:4]
    delta = rel[0] * np.cos(phi) + rel[1] * np.sin(phi) - model.clearance / 2 \
        - model.defect_loss(phi, t)
    kc = np.zeros((2, 2))
    cc = np.zeros((2, 2))
    for p, d in zip(phi, delta):
        if d > 0:
            n = np.array([math.cos(p), math.sin(p)])
            kc += 1.5 * model.k_contact * math.sqrt(d) * np.outer(n, n)
            cc += model.c_contact * np.outer(n, n)
    eye = np.eye(2)

    reaction = s.housing_reaction

    def assemble(contact: np.ndarray, housing: float, sensor: float) -> np.ndarray:
        out = np.zeros((6, 6))
        out[0:2, 0:2] = contact
        out[0:2, 2:4] = -contact
        out[2:4, 0:2] = -contact
        out[2:4, 2:4] = contact + (housing + reaction * sensor) * eye
        out[2:4, 4:6] = -reaction * sensor * eye
        out[4:6, 2:4] = -sensor * eye
        out[4:6, 4:6] = sensor * eye
        return out

    mass = np.diag([m_s, m_s, m_h, m_h, m_r, m_r])
    stiffness = assemble(kc, s.housing_stiffness_n_per_m, s.sensor_stiffness_n_per_m)
    damping = assemble(cc, s.housing_damping_ns_per_m, s.sensor_damping_ns_per_m)
    return mass, stiffness, damping


def natural_frequencies(model: Model, state: np.ndarray | None = None
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Damped natural frequencies (Hz, ascending) and damping ratios of the linearised model."""
    if state is None:
        state = static_equilibrium(model)
    mass, stiffness, damping = mass_stiffness_damping(model, state)
    m_inv = np.linalg.inv(mass)
    a = np.block([[np.zeros((6, 6)), np.eye(6)], [-m_inv @ stiffness, -m_inv @ damping]])
    lam = np.linalg.eigvals(a)
    lam = lam[lam.imag > 0]
    order = np.argsort(lam.imag)
    lam = lam[order]
    return lam.imag / (2 * np.pi), -lam.real / np.abs(lam)


def defect_edge_times(model: Model, t0: float, t1: float, cage_angle0: float = 0.0) -> np.ndarray:
    """Sorted times in (t0, t1) at which a ball enters or leaves the spall at constant speed, s
    (:func:`defect_edge_angles` divided by the shaft speed)."""
    if model.omega_shaft == 0.0 or t1 <= t0:
        return np.empty(0)
    w = model.omega_shaft
    return defect_edge_angles(model, w * t0, w * t1, cage_angle0) / w


def defect_edge_angles(model: Model, a0: float, a1: float, cage_angle0: float = 0.0
                       ) -> np.ndarray:
    """Sorted shaft angles in (a0, a1) at which a ball enters or leaves the spall, rad.

    Race spall: ball i's angle relative to the spall centre is
    psi_i = 2 pi i / N_b + cage_angle0 - phi_d(0) + (cage_ratio - [inner]) theta_s; an edge is
    psi_i = +/- half-angle (mod 2 pi). Ball spall: its spin angle chi = SPIN_ANGLE0 +
    spin_ratio theta_s; an edge is chi = +/- half-angle (mod pi). The right-hand side jumps
    there, so integrators split their steps at these breakpoints; a geometric spall adds the
    centre and +/- ``defect_floor_half_angle`` (the drop's slope jumps there).
    """
    if model.defect_depth == 0.0 or a1 <= a0:
        return np.empty(0)
    if model.defect_ball >= 0:
        rate, period, offsets = model.spin_ratio, np.pi, np.array([SPIN_ANGLE0])
    else:
        rate = model.cage_ratio - (1.0 if model.operating.condition == "inner" else 0.0)
        period = 2 * np.pi
        offsets = 2 * np.pi * np.arange(model.n_balls) / model.n_balls + cage_angle0 \
            - model.defect_angle
    angles = []
    edges = [-model.defect_half_angle, model.defect_half_angle]
    if model.geometric:  # the drop's slope jumps at the centre and where the floor is reached
        edges += sorted({0.0, -model.defect_floor_half_angle, model.defect_floor_half_angle})
    for edge in edges:
        # offset + rate a - edge = period k  ->  a = (edge + period k - offset) / rate
        lo, hi = sorted(((rate * a0 + offsets - edge) / period,
                         (rate * a1 + offsets - edge) / period), key=lambda a: a[0])
        for off, k_lo, k_hi in zip(offsets, np.minimum(lo, hi), np.maximum(lo, hi)):
            k = np.arange(math.ceil(k_lo), math.floor(k_hi) + 1)
            angles.append((edge + period * k - off) / rate)
    out = np.concatenate(angles) if angles else np.empty(0)
    return np.sort(out[(out > a0) & (out < a1)])


def sensor_acceleration(model: Model, state: np.ndarray) -> np.ndarray:
    """Sensor acceleration (X_r'', Y_r'') of one state (12,) or many (12, n), m/s^2."""
    s = model.structure
    k_r, c_r, m_r = s.sensor_stiffness_n_per_m, s.sensor_damping_ns_per_m, s.sensor_mass_kg
    return (k_r * (state[2:4] - state[4:6]) + c_r * (state[8:10] - state[10:12])) / m_r
