"""The rig's sources in the simulator (:class:`bearing_ros.physics.rig.Realism`): the kernel's rig
variant (the race surface, the bearing force output) against the SciPy reference, the profiles
against their specification, the whole stream's chunking contract, and the plain model left as
it was."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy import signal

from bearing_ros.physics.decimation import decimate_from_start, oversample_for
from bearing_ros.physics.integrator import StreamingSimulator, simulate
from bearing_ros.physics.kernels import KernelState, integrate, rig_arrays
from bearing_ros.physics.model import Operating, make_model, static_equilibrium
from bearing_ros.physics.reference import bearing_force_at, solve_reference
from bearing_ros.physics.rig import (Daq, MachineForce, Mode, Realism, ShaftForces, Surface,
                                     Tone)
from bearing_ros.physics.surface import INNER, OUTER, ball_offsets, kernel_table, race_profiles

FS = 25600.0
M = oversample_for(FS)
SURFACE = Surface(waviness_um=0.1, roughness_um=0.03, waves_split=20, waves_max=300, seed=7)
SPACED = Surface(waviness_um=0.1, roughness_um=0.03, waves_split=20, waves_max=300, seed=7,
                 spacing_deg=0.5)
TOLERANCE = 2e-3  # relative RMS, as test_integrator's against the reference
SURFACE_TOLERANCE = 3e-2
"""With a surface: the kernel's first-order hold of the profile at the fine rate (76.8 kHz)
costs sinc^2(f / f_fine) of the amplitude: 0.3 % at 2 kHz, 2 % at 5 kHz, 3-4 % at the paper's
sensor resonance (6.8-8.9 kHz), where a healthy bearing's surface vibration rings (measured: 2.0 %
relative RMS over 0.02 s, healthy 6206; 0.35 % on an outer-race fault, whose impacts dominate)."""


def relative_rms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2) / np.mean(b**2)))


def test_race_profiles_have_their_rms_and_waves() -> None:
    profiles = race_profiles(SURFACE)
    assert not np.array_equal(profiles[OUTER], profiles[INNER])  # drawn apart
    np.testing.assert_array_equal(profiles, race_profiles(SURFACE))  # the seed fixes them
    for race in (OUTER, INNER):
        amp = np.abs(np.fft.rfft(profiles[race])) * 2 / profiles.shape[1]
        waviness = np.sqrt(np.sum(amp[2:20] ** 2) / 2)
        roughness = np.sqrt(np.sum(amp[20:301] ** 2) / 2)
        assert waviness == pytest.approx(0.1e-6, rel=1e-9)
        assert roughness == pytest.approx(0.03e-6, rel=1e-9)
        assert np.sum(amp[:2] ** 2) + np.sum(amp[301:] ** 2) < 1e-30


@pytest.mark.parametrize("condition, surface, tolerance", [
    ("outer", None, TOLERANCE),
    pytest.param("normal", SURFACE, SURFACE_TOLERANCE, marks=pytest.mark.slow),
    pytest.param("normal", SPACED, SURFACE_TOLERANCE, marks=pytest.mark.slow)],
    ids=["force only", "surface", "surface, balls off their places"])
def test_rig_kernel_matches_the_reference(condition: str, surface: Surface | None,
                                          tolerance: float) -> None:
    """The rig variant's sensor rows (with the surface in every deflection) and its bearing
    force rows against the reference's, whose profile is read at every evaluation's exact
    angle (the kernel holds it linear within a fine step). Healthy with a surface: the
    vibration is the surface's alone (the plain healthy bearing is near silent)."""
    model = make_model(operating=Operating(condition=condition))
    profiles = None if surface is None else race_profiles(surface)
    offsets = None if surface is None else ball_offsets(surface, model.n_balls)
    state = KernelState.at_equilibrium(model, 1 / (FS * M), 0.0, rig_arrays(
        None if profiles is None else kernel_table(profiles), model.n_balls, offsets))
    steps = int(0.02 * FS * M)
    fine = np.empty((4, steps))
    integrate(state, np.zeros(1), False, fine)
    ref = solve_reference(model, 0.02, FS * M, rtol=1e-9, surface=profiles,
                          ball_offsets=offsets)
    static = bearing_force_at(0.0, static_equilibrium(model), model, None)
    force = np.stack([bearing_force_at(t, y, model, None, surface=profiles,
                                       ball_offsets=offsets) - static
                      for t, y in zip(ref.t, ref.state.T)], axis=1)
    for ours, theirs in ((fine[:2], ref.accel), (fine[2:], force)):
        a, b = decimate_from_start(ours, M), decimate_from_start(theirs, M)
        assert relative_rms(a[0], b[0]) < tolerance
        assert relative_rms(a[1], b[1]) < tolerance
    assert np.abs(force).max() > 1  # a force worth comparing


def test_ball_offsets_have_their_rms_no_mean_and_come_from_the_seed() -> None:
    d = ball_offsets(SPACED, 9)
    assert np.sqrt(np.mean(d * d)) == pytest.approx(np.radians(0.5), rel=1e-12)
    assert abs(d.mean()) < 1e-15 and np.unique(d).size == 9
    np.testing.assert_array_equal(d, ball_offsets(SPACED, 9))
    assert not np.array_equal(d, ball_offsets(replace(SPACED, seed=8), 9))
    np.testing.assert_array_equal(ball_offsets(SURFACE, 9), np.zeros(9))


def outer_race_force(spacing_deg: float, fs_hz: float, seconds: float) -> tuple:
    """The y bearing force (N, at ``fs_hz``) of a healthy 6205 whose outer race alone has a
    profile (waves 2-100), its balls ``spacing_deg`` RMS off their places; and the model."""
    model = make_model("6205", Operating(rpm=1797, load_n=400, clearance_um=10))
    surface = Surface(waviness_um=0.1, roughness_um=0.03, waves_max=100, seed=3,
                      spacing_deg=spacing_deg)
    profiles = race_profiles(surface)
    profiles[INNER] = 0.0
    state = KernelState.at_equilibrium(model, 1 / fs_hz, 0.0, rig_arrays(
        kernel_table(profiles), model.n_balls, ball_offsets(surface, model.n_balls)))
    out = np.empty((4, int(seconds * fs_hz)))
    integrate(state, np.zeros(1), False, out)
    return out[3], model


def test_balls_off_their_places_break_the_ball_pass_period_of_a_race_profile() -> None:
    """An outer race's profile is fixed in space and the nominal ball places repeat every
    pitch of cage rotation, so with exact spacing the force it makes repeats after one ball
    pass; with each ball off its place by its own offset it repeats only after a whole turn of
    the cage (both after the structure's transient, 0.1 s)."""
    fs = 102400.0
    repeat = {}
    for spacing in (0.0, 0.5):
        force, model = outer_race_force(spacing, fs, 0.35)
        t = np.arange(force.size) / fs
        cage_turn = 2 * np.pi / model.omega_cage
        late = t >= 0.1
        for name, period in (("pass", cage_turn / model.n_balls), ("turn", cage_turn)):
            later = np.interp(t[late] + period, t, force)
            keep = t[late] + period < t[-1]
            repeat[spacing, name] = relative_rms(later[keep], force[late][keep])
    assert repeat[0.0, "pass"] < 0.02 and repeat[0.0, "turn"] < 0.02
    assert repeat[0.5, "turn"] < 0.02 and repeat[0.5, "pass"] > 0.2, repeat


FULL = Realism(surface=SURFACE, shaft_forces=ShaftForces(2e-4, 1.0, 10.0),
               machine=MachineForce(0.01), modes=(Mode(3000.0, 0.02, 0.05),
                                                  Mode(5200.0, 0.03, -0.02)),
               tones=(Tone(159.0, 0.05, 1.0),), daq=Daq(2e-3, 50.0, 1e-4), cage_slip=0.01)


def test_every_chunking_of_a_rig_stream_is_the_one_shot_stream() -> None:
    model = make_model("6205", Operating(rpm=1797, load_n=400, clearance_um=10,
                                         condition="outer", defect_width_mm=0.178))
    one = simulate(model, 0.05, 12000.0, seed=3, realism=FULL, sensor_gain=2.0)
    sim = StreamingSimulator(model, 12000.0, seed=3, realism=FULL, sensor_gain=2.0)
    parts = [sim.next(n) for n in (1, 7, 64, 128, 400)]
    np.testing.assert_allclose(np.concatenate(parts, axis=1), one, rtol=0, atol=1e-12)
    assert np.std(one) > 0.1 and np.isfinite(one).all()


def test_a_healthy_rig_bearing_is_not_silent_and_its_vibration_is_linear_in_the_surface() -> None:
    """The paper's healthy bearing is silent above the shaft's lines; with a surface it vibrates,
    its power above 200 Hz scaling as the amplitude squared (the research measured 16.0 for x4)."""
    model = make_model("6205", Operating(rpm=1797, load_n=400, clearance_um=10))
    powers = []
    for k in (1.0, 4.0):
        surface = Surface(waviness_um=0.1 * k, roughness_um=0.03 * k, waves_max=300, seed=1)
        out = simulate(model, 0.5, 12000.0, settle_s=0.05, realism=Realism(surface=surface))
        f, p = signal.welch(out[1], 12000.0, nperseg=1024)
        powers.append(p[(f > 200) & (f < 4500)].sum())
    plain = simulate(model, 0.5, 12000.0, settle_s=0.05)
    f, p = signal.welch(plain[1], 12000.0, nperseg=1024)
    assert p[(f > 200) & (f < 4500)].sum() < 1e-3 * powers[0]
    assert powers[1] / powers[0] == pytest.approx(16.0, rel=0.1)


def test_realism_off_is_the_plain_model() -> None:
    model = make_model(operating=Operating(condition="inner"))
    plain = simulate(model, 0.02, FS, seed=2, cage_slip=0.01)
    np.testing.assert_array_equal(simulate(model, 0.02, FS, seed=2, cage_slip=0.01,
                                           realism=Realism()), plain)
    assert StreamingSimulator(model, FS, realism=Realism()).kernel.rig is None


def test_the_rigs_cage_slip_holds_when_the_stream_sets_none() -> None:
    model = make_model(operating=Operating(condition="outer"))
    rig = simulate(model, 0.05, FS, seed=2, realism=Realism(cage_slip=0.02))
    np.testing.assert_array_equal(rig, simulate(model, 0.05, FS, seed=2, cage_slip=0.02))


def test_bad_realism_is_refused() -> None:
    with pytest.raises(ValueError, match="need modes"):
        Realism(machine=MachineForce(0.1))
    with pytest.raises(ValueError, match="realism must be"):
        StreamingSimulator(make_model(), FS, realism={"modes": []})
