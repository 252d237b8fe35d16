"""The 6-DOF model: static equilibrium, linearisation and the SciPy reference solver."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from bearing_ros.physics.model import (Operating, Structure, bearing_force, defect_edge_angles,
                                       defect_edge_times, make_model, mass_stiffness_damping,
                                       natural_frequencies, static_equilibrium)
from bearing_ros.physics.reference import rhs, solve_reference


@pytest.mark.parametrize("clearance_um, load_n", [(0.0, 800.0), (20.0, 1600.0), (100.0, 4800.0)])
def test_static_equilibrium_balances_forces(clearance_um: float, load_n: float) -> None:
    model = make_model(operating=Operating(clearance_um=clearance_um, load_n=load_n))
    y = static_equilibrium(model)
    rel = y[0:2] - y[2:4]
    # Independent force balance: shaft load carried by the balls, housing spring carries it all.
    phi = model.ball_angles(0.0)
    delta = rel[0] * np.cos(phi) + rel[1] * np.sin(phi) - model.clearance / 2
    q = model.k_contact * np.clip(delta, 0, None) ** 1.5
    assert q @ np.sin(phi) == pytest.approx(-load_n, rel=1e-9)
    assert abs(q @ np.cos(phi)) < 1e-9 * load_n
    k_h = model.structure.housing_stiffness_n_per_m
    assert y[3] == pytest.approx(-load_n / k_h, rel=1e-12)
    assert np.allclose(y[4:6], y[2:4]) and not y[6:].any()
    # The shaft sinks by at least half the clearance: the balls take no load before contact.
    assert -rel[1] > model.clearance / 2
    # Every acceleration of the reference right-hand side vanishes at equilibrium.
    acc = rhs(0.0, y, model, np.zeros(model.n_balls))[6:]
    assert np.abs(acc).max() < 1e-6


def test_single_ball_contact_is_hertzian() -> None:
    """Pushing the shaft onto one ball only gives the Hertz law K delta^1.5 along its line."""
    model = make_model(operating=Operating(clearance_um=40.0))
    phi0 = model.ball_angles(0.0)[0]  # ball 1 at 0 rad: push the shaft along +x only
    delta = 2e-6
    rel = np.array([model.clearance / 2 + delta, 0.0])
    force = bearing_force(model, rel, np.zeros(2), 0.0)
    assert phi0 == 0.0
    # balls at +-40 deg stay free: (c/2 + delta) cos(40 deg) - c/2 < 0 for c = 40 um
    assert force[0] == pytest.approx(model.k_contact * delta**1.5, rel=1e-12)
    assert abs(force[1]) < 1e-9


def test_contact_damping_follows_eq_11() -> None:
    model = make_model(structure=Structure(contact_damping_ratio=0.07))
    expected = 2 * 0.07 * np.sqrt(model.bearing.ball_mass * model.k_contact)
    assert model.c_contact == pytest.approx(expected)


def test_free_decay_reproduces_linearised_natural_frequencies() -> None:
    """A small free decay (speed 0) of the nonlinear reference follows the linearised system.

    The linear solution exp(A t) y0 is an independent oracle built from the Jacobian; the spectral
    peaks of the decay sit at the eigenfrequencies.
    """
    model = make_model(operating=Operating(rpm=0.0))
    y_eq = static_equilibrium(model)
    mass, stiffness, damping = mass_stiffness_damping(model, y_eq)
    m_inv = np.linalg.inv(mass)
    a = np.block([[np.zeros((6, 6)), np.eye(6)], [-m_inv @ stiffness, -m_inv @ damping]])
    dy = np.zeros(12)
    dy[6:8], dy[8:10], dy[10] = 1e-4, -1e-4, 2e-4  # m/s kicks: shaft, housing, sensor
    fs = 200_000.0
    sol = solve_reference(model, 0.02, fs, y0=y_eq + dy)
    step = expm(a / fs)
    lin = np.empty((12, sol.t.size))
    x = dy.copy()
    for k in range(sol.t.size):
        lin[:, k] = x
        x = step @ x
    dev = sol.state - y_eq[:, None]
    rel_err = np.sqrt(((dev - lin) ** 2).sum(axis=1) / (lin**2).sum(axis=1))
    assert rel_err.max() < 2e-3

    freqs, zetas = natural_frequencies(model, y_eq)
    assert freqs.size == 6 and np.all(zetas > 0)
    n_fft = 2**20
    grid = np.fft.rfftfreq(n_fft, 1 / fs)

    def peak(signal: np.ndarray, low: float) -> float:
        spec = np.abs(np.fft.rfft(signal * np.hanning(signal.size), n_fft))
        spec[grid < low] = 0
        return float(grid[np.argmax(spec)])

    assert peak(dev[0], 200) == pytest.approx(freqs[0], rel=5e-3)   # shaft x mode
    assert peak(dev[1], 200) == pytest.approx(freqs[1], rel=5e-3)   # shaft y mode
    assert peak(dev[5], 3000) == pytest.approx(freqs[3], rel=5e-3)  # housing/sensor y mode


@pytest.mark.parametrize("condition, rate", [("outer", "bpfo"), ("inner", "bpfi")])
def test_defect_edges_repeat_at_the_fault_frequency(condition: str, rate: str) -> None:
    from bearing_ros.physics.bearing import fault_frequencies

    model = make_model(operating=Operating(condition=condition, rpm=1500))
    edges = defect_edge_times(model, 0.0, 0.5)
    entries, exits = edges[0::2], edges[1::2]
    f = getattr(fault_frequencies(model.bearing, 1500), f"{rate}_hz")
    assert np.allclose(np.diff(entries), 1 / f, rtol=1e-9)
    race = model.bearing.outer_raceway if condition == "outer" else model.bearing.inner_raceway
    dwell = (0.8e-3 / (race / 2)) / abs(model.omega_cage - model.defect_omega)
    assert np.allclose(exits - entries, dwell, rtol=1e-9)


@pytest.mark.parametrize("condition", ["outer", "inner"])
def test_spall_sits_at_its_angle_from_the_load_zone(condition: str) -> None:
    """``defect_angle_deg`` a: the spall's centre at phi = -90 + a deg at t = 0 (the inner race's
    turning with the shaft from there), and its first edge where a ball first reaches it."""
    a = math.radians(55.0)  # no ball inside the spall at t = 0: the first edge is an entry
    model = make_model(operating=Operating(condition=condition, defect_angle_deg=55.0))
    centre = -math.pi / 2 + a
    half = model.defect_half_angle
    loss = model.defect_loss_at(np.array([centre, centre + 1.5 * half, -math.pi / 2]), 0.0)
    assert loss.tolist() == [model.defect_depth, 0.0, 0.0]
    turned = 0.3  # shaft angle, rad
    moved = centre + (turned if condition == "inner" else 0.0)
    assert model.defect_loss_at(np.array([moved]), turned)[0] == model.defect_depth
    # ball i sits at 2 pi i / N + cage_ratio theta: the first to reach the spall's near edge
    rate = model.cage_ratio - (1.0 if condition == "inner" else 0.0)
    balls = 2 * np.pi * np.arange(model.n_balls) / model.n_balls
    edge = centre - half if rate > 0 else centre + half
    first = np.min(((edge - balls) / rate) % (2 * np.pi / abs(rate)))
    assert defect_edge_angles(model, 0.0, 10.0)[0] == pytest.approx(first, rel=1e-12)


def test_spall_angle_out_of_range_is_refused() -> None:
    with pytest.raises(ValueError, match="defect_angle_deg must lie in \\[-180, 180\\] deg"):
        Operating(condition="outer", defect_angle_deg=200.0)


@pytest.mark.slow  # 10 s: 0.1 s of the reference at rtol 1e-8
def test_reference_outer_defect_impacts_at_bpfo() -> None:
    """The sensor response of an outer-race defect has its envelope line at BPFO."""
    from scipy.signal import hilbert

    model = make_model(operating=Operating(condition="outer"))
    sol = solve_reference(model, 0.1, 25600.0, rtol=1e-8, atol=1e-13)
    env = np.abs(hilbert(sol.accel[1])) ** 2
    env -= env.mean()
    spec = np.abs(np.fft.rfft(env, 2**16))
    grid = np.fft.rfftfreq(2**16, 1 / 25600.0)
    band = (grid > 20) & (grid < 200)
    assert grid[band][np.argmax(spec[band])] == pytest.approx(89.78, abs=1.0)


def test_ball_defect_edges_follow_the_spin_and_the_cage() -> None:
    """A ball spall meets a race every half spin (1 / (2 BSF)), outer and inner in turn, for
    W / (ball radius) of spin angle; its ball is the one the cage carries."""
    from bearing_ros.physics.bearing import fault_frequencies
    from bearing_ros.physics.model import SPIN_ANGLE0

    model = make_model(operating=Operating(condition="ball", rpm=1500))
    f = fault_frequencies(model.bearing, 1500)
    edges = defect_edge_times(model, 0.0, 0.5)
    entries, exits = edges[0::2], edges[1::2]
    assert np.allclose(np.diff(entries), 1 / (2 * f.bsf_hz), rtol=1e-9)
    dwell = (0.8e-3 / (model.bearing.ball_diameter / 2)) / (2 * np.pi * f.bsf_hz)
    assert np.allclose(exits - entries, dwell, rtol=1e-9)
    chi = SPIN_ANGLE0 + 2 * np.pi * f.bsf_hz * (entries + exits) / 2  # at mid-contact
    race = np.round(chi / np.pi).astype(int) % 2  # 0: outer race, 1: inner race
    assert np.all(np.diff(race) != 0)  # alternate
    # the loss falls on the defective ball alone, inside the contacts only
    mid, between = (entries[0] + exits[0]) / 2, (exits[0] + entries[1]) / 2
    loss = model.defect_loss(model.ball_angles(mid), mid)
    assert np.count_nonzero(loss) == 1 and loss[model.defect_ball] == model.defect_depth
    assert not model.defect_loss(model.ball_angles(between), between).any()
    # the defective ball starts nearest the load-zone centre (-90 deg) and turns with the cage
    start = model.ball_angles(0.0)[model.defect_ball]
    assert abs(np.angle(np.exp(1j * (start + np.pi / 2)))) <= np.pi / model.n_balls
    assert model.defect_depth * 1e6 == pytest.approx(16.90, abs=0.005)  # same ball-in-spall drop


@pytest.mark.parametrize("condition", ["outer", "inner", "ball"])
def test_geometric_spall_drop_and_breakpoints(condition: str) -> None:
    """The geometric drop rises from 0 at the edges to the step's depth at the centre (capped by
    a shallow floor), and the breakpoints add the centre and the floor's edges."""
    deep = make_model(operating=Operating(condition=condition, defect_profile="geometric"))
    step = make_model(operating=Operating(condition=condition))
    half = deep.defect_half_angle
    assert deep.spall_drop(0.0) == pytest.approx(step.defect_depth, rel=1e-12)
    assert deep.spall_drop(half) == 0.0 and deep.defect_floor_half_angle == 0.0
    rel = np.linspace(-half, half, 101)
    assert np.all(deep.spall_drop(rel) <= step.defect_depth + 1e-18)
    passes = len(defect_edge_times(step, 0.0, 0.2)) / 2  # entry and exit
    assert len(defect_edge_times(deep, 0.0, 0.2)) == 3 * passes  # and the centre
    shallow = make_model(operating=Operating(condition=condition, defect_profile="geometric",
                                             defect_depth_mm=0.008))
    floor = shallow.defect_floor_half_angle
    assert 0 < floor < half and shallow.spall_drop(floor) == pytest.approx(8e-6, rel=1e-9)
    assert np.all(shallow.spall_drop(np.linspace(-floor, floor, 11)) == 8e-6)
    assert len(defect_edge_times(shallow, 0.0, 0.2)) == 5 * passes  # and the floor's edges
    with pytest.raises(ValueError, match="defect_profile must be one of step, geometric"):
        Operating(defect_profile="round")
