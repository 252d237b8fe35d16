"""Reference solution of the 6-DOF model with SciPy's ``solve_ivp``: the oracle.

Deliberately plain: the right-hand side reads the equations of :mod:`bearing_ros.physics.model` as
written, with NumPy, and the integration is split at the defect edges so that the adaptive
Runge-Kutta method never steps across a jump of the right-hand side. Slow (tens of times slower
than real time) and only meant to check faster integrators against.

With a race surface (``surface``: the profiles of
:func:`~bearing_ros.physics.surface.race_profiles`) every ball's deflection gains the profile
under it, ``r_o(phi_i + d_i) + r_in(phi_i + d_i - theta_s)`` (``d_i`` the ball's offset,
``ball_offsets``), read from the same table the kernel reads
(:func:`~bearing_ros.physics.surface.profile_at`), at the exact angles of every evaluation (the
kernel holds it linear in time within a fine step).

At varying speed (``rpm_profile``) the shaft angle is this module's own closed form of the
piecewise-linear speed (trapezoids up to the knot, a quadratic after it), the defect edges the
model's edge angles turned into times by root finding on it, and the integration is also split
at the knots.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from .model import (Model, contact_forces, defect_edge_angles, defect_edge_times,
                    sensor_acceleration, static_equilibrium)
from .surface import INNER, OUTER, profile_at


def shaft_angle_function(times_s: np.ndarray, rpm: np.ndarray) -> Callable[[float], float]:
    """theta_s(t), rad: the integral from 0 of the speed linear between the knots
    ``(times_s, rpm)`` (s, rev/min) and constant outside them."""
    knots = np.concatenate([[0.0], np.asarray(times_s, float)])
    speed = np.concatenate([[rpm[0]], np.asarray(rpm, float)]) * np.pi / 30  # rad/s
    area = np.concatenate([[0.0], np.cumsum(np.diff(knots) * (speed[:-1] + speed[1:]) / 2)])

    def theta(t: float) -> float:
        k = int(np.searchsorted(knots, t, "right")) - 1
        if k >= knots.size - 1:
            return float(area[-1] + speed[-1] * (t - knots[-1]))
        dt = t - knots[k]
        slope = (speed[k + 1] - speed[k]) / (knots[k + 1] - knots[k])
        return float(area[k] + speed[k] * dt + slope * dt * dt / 2)

    return theta


def rhs(t: float, y: np.ndarray, model: Model, loss: np.ndarray | None,
        cage_angle0: float = 0.0,
        shaft_angle: Callable[[float], float] | None = None,
        surface: np.ndarray | None = None, ball_offsets: np.ndarray | None = None
        ) -> np.ndarray:
    """dy/dt of the 12-state model with the defect losses ``loss`` (m, per ball) held fixed
    (None: the model's losses at t); the shaft turned by ``shaft_angle(t)`` (default: the
    model's constant speed); the race profiles ``surface`` (2, nt) in the deflections, each ball
    reading them ``ball_offsets`` (rad, per ball; None: 0) beyond its place."""
    m_s, m_h, m_r = model.masses
    s = model.structure
    f = bearing_force_at(t, y, model, loss, cage_angle0, shaft_angle, surface, ball_offsets)
    xh, xr = y[2:4], y[4:6]
    vs, vh, vr = y[6:8], y[8:10], y[10:12]
    sensor = s.sensor_stiffness_n_per_m * (xh - xr) + s.sensor_damping_ns_per_m * (vh - vr)
    acc_s = (-f - np.array([0.0, model.load])) / m_s
    acc_h = (f - s.housing_stiffness_n_per_m * xh - s.housing_damping_ns_per_m * vh
             - s.housing_reaction * sensor) / m_h
    acc_r = sensor / m_r
    return np.concatenate([vs, vh, vr, acc_s, acc_h, acc_r])


def bearing_force_at(t: float, y: np.ndarray, model: Model, loss: np.ndarray | None,
                     cage_angle0: float = 0.0,
                     shaft_angle: Callable[[float], float] | None = None,
                     surface: np.ndarray | None = None,
                     ball_offsets: np.ndarray | None = None) -> np.ndarray:
    """The balls' force on the housing (2,), N, of state ``y`` at time t (the arguments of
    :func:`rhs`)."""
    theta = model.omega_shaft * t if shaft_angle is None else shaft_angle(t)
    phi = model.ball_angles_at(theta, cage_angle0)
    if loss is None:  # a geometric spall: the drop follows the ball through the segment
        loss = model.defect_loss_at(phi, theta)
    if surface is not None:
        read = phi if ball_offsets is None else phi + ball_offsets
        loss = loss - profile_at(surface, OUTER, read) - profile_at(surface, INNER, read - theta)
    q = contact_forces(model, y[0:2] - y[2:4], y[6:8] - y[8:10], phi, loss)
    return np.array([q @ np.cos(phi), q @ np.sin(phi)])


@dataclass(frozen=True)
class ReferenceSolution:
    """Samples of the reference solution.

    Attributes:
        t: sample times, s.
        state: states at those times, (12, n), SI.
        accel: sensor acceleration (X_r'', Y_r''), (2, n), m/s^2, instantaneous (not filtered).
        rhs_evaluations: right-hand-side calls made.
    """

    t: np.ndarray
    state: np.ndarray
    accel: np.ndarray
    rhs_evaluations: int


def solve_reference(model: Model, duration_s: float, fs_hz: float,
                    y0: np.ndarray | None = None, method: str = "DOP853",
                    rtol: float = 1e-10, atol: float = 1e-15, t0: float = 0.0,
                    rpm_profile: tuple[np.ndarray, np.ndarray] | None = None,
                    surface: np.ndarray | None = None,
                    ball_offsets: np.ndarray | None = None) -> ReferenceSolution:
    """Integrate from ``y0`` at time ``t0`` (default: static equilibrium, t0 = 0), sample at fs_hz.

    Samples are taken at t_k = t0 + k / fs_hz, k = 0 .. round(duration_s * fs_hz) - 1, from each
    segment's dense output. ``atol`` is in metres and m/s (displacements are ~1e-5 m). Ball and
    spall angles are those of absolute time t (``model.ball_angles(t)``), so a run from t0 > 0
    continues one that started at 0 at the same speed. ``rpm_profile``: knot times (s) and
    speeds (rev/min) of a piecewise-linear speed from t = 0 (the model's speed is then unused).
    ``surface``: the race profiles (2, nt), m (:func:`~bearing_ros.physics.surface.race_profiles`),
    read by each ball ``ball_offsets`` (rad; :func:`~bearing_ros.physics.surface.ball_offsets`)
    beyond its place.
    """
    if y0 is None:
        y0 = static_equilibrium(model, t0)
    n = int(round(duration_s * fs_hz))
    t_samples = t0 + np.arange(n) / fs_hz
    t_end = t0 + n / fs_hz
    if rpm_profile is None:
        theta = None
        cuts = defect_edge_times(model, t0, t_end)
    else:
        theta = shaft_angle_function(*rpm_profile)
        knots = np.asarray(rpm_profile[0], float)
        cuts = [knots[(knots > t0) & (knots < t_end)]]
        for angle in defect_edge_angles(model, theta(t0), theta(t_end)):
            cuts.append([brentq(lambda t, a: theta(t) - a, t0, t_end, args=(angle,), xtol=1e-15,
                                rtol=1e-15)])
        cuts = np.sort(np.concatenate(cuts))
    edges = np.concatenate([[t0], cuts, [t_end]])
    states = np.empty((12, n))
    y = np.asarray(y0, dtype=float)
    evaluations = 0
    for ta, tb in zip(edges[:-1], edges[1:]):
        if tb <= ta:
            continue
        mid = 0.5 * (ta + tb)
        mid_angle = model.omega_shaft * mid if theta is None else theta(mid)
        loss = None if model.geometric else \
            model.defect_loss_at(model.ball_angles_at(mid_angle), mid_angle)
        sol = solve_ivp(rhs, (ta, tb), y, method=method, rtol=rtol, atol=atol,
                        dense_output=True, args=(model, loss, 0.0, theta, surface, ball_offsets))
        if not sol.success:
            raise RuntimeError(f"reference solver failed on [{ta}, {tb}]: {sol.message}")
        evaluations += sol.nfev
        inside = (t_samples >= ta) & (t_samples < tb)
        if inside.any():
            states[:, inside] = sol.sol(t_samples[inside])
        y = sol.y[:, -1]
    return ReferenceSolution(t_samples, states, sensor_acceleration(model, states), evaluations)
