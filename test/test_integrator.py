"""The compiled integrator against the SciPy reference, its filter against SciPy, its streaming
contract (chunking, seeds, live changes) and the simulate command.

The reference (:func:`bearing_ros.physics.reference.solve_reference`, an independent plain-NumPy
right-hand side under ``solve_ivp``) is sampled on the integrator's fine grid and passed through
the same decimation filter, which is itself checked against ``scipy.signal.lfilter``.
"""

from __future__ import annotations

import json
import math
import os
import threading
from dataclasses import replace

import numpy as np
import pytest
from scipy import signal

from bearing_ros import cli
from bearing_ros.physics.batch import case_seed, simulate_batch
from bearing_ros.physics.decimation import (decimate, decimate_from_start, decimation_filter,
                                            oversample_for)
from bearing_ros.physics.integrator import (GROWTH_UPDATE_S, MAX_CAGE_SLIP, StreamingSimulator,
                                            simulate)
from bearing_ros.physics.kernels import LOCKSTEP_LANES, integrate, lockstep
from bearing_ros.physics.model import CONDITIONS, Operating, defect_edge_times, make_model
from bearing_ros.physics.reference import solve_reference
from bearing_ros.physics.speed import SpeedProfile

FS = 25600.0
M = oversample_for(FS)
REF_RTOL = 1e-8  # 1e-9 moves the reference by 2e-8 relative RMS (outer, inner): far below TOLERANCE
# Measured errors (relative RMS over 0.04 s, this grid): 0.06-0.16 % (inner race, 60 um, X the
# largest); the target is 0.2 %.
TOLERANCE = 2e-3


def relative_rms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2) / np.mean(b**2)))


def filtered_reference(model, duration_s: float, **kwargs) -> np.ndarray:
    ref = solve_reference(model, duration_s, FS * M, rtol=REF_RTOL, **kwargs)
    return decimate_from_start(ref.accel, M)


def assert_matches_reference(model) -> None:
    """0.04 s of the compiled integrator within :data:`TOLERANCE` of the reference, X and Y."""
    ref = filtered_reference(model, 0.04)
    fast = simulate(model, 0.04, FS)[:, :ref.shape[1]]
    assert relative_rms(fast[0], ref[0]) < TOLERANCE
    assert relative_rms(fast[1], ref[1]) < TOLERANCE


# --- the decimation filter --------------------------------------------------------------------

@pytest.mark.parametrize("oversample", [3, 10])
def test_decimation_filter_is_scipys_kaiser_design(oversample: int) -> None:
    nyquist = oversample / 2  # in units of fs
    numtaps, beta = signal.kaiserord(80.0, (0.5 - 0.4) / nyquist)
    expected = signal.firwin(numtaps | 1, 0.45 / nyquist, window=("kaiser", beta))
    np.testing.assert_allclose(decimation_filter(oversample), expected, rtol=0, atol=1e-15)


def test_decimation_filter_response() -> None:
    taps = decimation_filter(M)
    assert taps.size % 2 == 1 and np.allclose(taps, taps[::-1])  # linear phase, integer delay
    freqs = np.linspace(0, M / 2, 4001)  # in units of fs
    _, h = signal.freqz(taps, worN=freqs, fs=M)
    gain = np.abs(h)
    assert abs(gain[0] - 1) < 1e-9
    assert np.max(np.abs(gain[freqs <= 0.4] - 1)) < 1e-3  # pass band flat to 0.4 fs
    assert np.max(gain[freqs >= 0.5]) < 10 ** (-79 / 20)  # nothing above fs/2 aliases back


def test_decimate_equals_scipy_lfilter() -> None:
    taps = decimation_filter(M)
    x = np.random.default_rng(1).standard_normal((2, 5000))
    n = (x.shape[1] - taps.size) // M + 1
    expected = signal.lfilter(taps, 1.0, x, axis=1)[:, taps.size - 1::M][:, :n]
    np.testing.assert_allclose(decimate(x, taps, M, n), expected, rtol=0, atol=1e-12)


# --- against the reference --------------------------------------------------------------------

REFERENCE_DEFAULT_SUITE = ((1500.0, 20.0),)
"""The (rpm, clearance_um) of each condition checked in the default tier (each case costs a
reference solve, about 5 s); the rest run with -m slow."""


@pytest.mark.parametrize("condition, rpm, clearance_um", [
    pytest.param(c, rpm, um, marks=() if (rpm, um) in REFERENCE_DEFAULT_SUITE else pytest.mark.slow)
    for c in CONDITIONS for rpm in (1500.0, 900.0) for um in (20.0, 60.0)])
def test_matches_reference(condition: str, rpm: float, clearance_um: float) -> None:
    model = make_model(operating=Operating(condition=condition, rpm=rpm,
                                           clearance_um=clearance_um))
    assert_matches_reference(model)


@pytest.mark.parametrize("condition, depth_mm", [
    ("outer", 0.1), pytest.param("inner", 0.1, marks=pytest.mark.slow),
    pytest.param("ball", 0.1, marks=pytest.mark.slow),
    pytest.param("outer", 0.008, marks=pytest.mark.slow)])
def test_geometric_spall_matches_reference(condition: str, depth_mm: float) -> None:
    """The geometric profile (the drop follows the ball over the edges; 0.008 mm: the floor in
    reach) against the reference, whose drop is the model's closed form at every instant."""
    model = make_model(operating=Operating(condition=condition, defect_profile="geometric",
                                           defect_depth_mm=depth_mm))
    assert_matches_reference(model)


def test_ball_defect_enters_at_the_closed_form_times() -> None:
    """The kernel's ball spall (stepped one fine step at a time) is over a race exactly between
    the closed-form entry and exit times of ball spin and cage (model.defect_edge_times), on the
    ball the cage carries."""
    model = make_model(operating=Operating(condition="ball"))
    kernel = StreamingSimulator(model, FS).kernel
    h = kernel.step_s
    steps = int(round(0.03 / h))
    out, slips = np.empty((2, 1)), np.zeros(1)
    over = np.empty(steps, dtype=int)
    for j in range(steps):
        integrate(kernel, slips, False, out)
        over[j] = kernel.spall_ball  # state at t = (j + 1) h
    edges = defect_edge_times(model, 0.0, steps * h)
    assert edges.size >= 6
    t = (np.arange(steps) + 1) * h
    inside = np.zeros(steps, dtype=bool)
    for start, stop in zip(edges[0::2], edges[1::2]):
        inside |= (t >= start) & (t < stop)
    assert set(over[inside]) == {model.defect_ball} and set(over[~inside]) == {-1}


def test_ball_impacts_follow_the_load_zone() -> None:
    """The cage carries the defective ball round once per 1 / FTF: its impacts are strong in the
    load zone and vanish on the unloaded side."""
    model = make_model(operating=Operating(condition="ball"))
    accel = simulate(model, 0.11, FS)[1]
    quiet = simulate(make_model(), 0.11, FS)[1]
    loaded, unloaded = [], []
    for start in defect_edge_times(model, 0.0, 0.108)[0::2]:
        k = int(start * FS)
        burst = np.max(np.abs(accel[k:k + 26] - quiet[k:k + 26]))  # 1 ms after the entry
        phi = model.ball_angles(start)[model.defect_ball]
        off = abs(np.angle(np.exp(1j * (phi + np.pi / 2))))  # from the load line, rad
        (loaded if off < np.radians(30) else unloaded if off > np.radians(120) else []).append(
            burst)
    assert loaded and unloaded
    assert min(loaded) > 20 * max(unloaded)


@pytest.mark.parametrize("condition, angle_deg", [
    pytest.param("outer", 60.0, marks=pytest.mark.slow),
    pytest.param("inner", 120.0, marks=pytest.mark.slow)])
def test_spall_off_the_load_zone_matches_reference(condition: str, angle_deg: float) -> None:
    """A race spall at ``defect_angle_deg`` from the load-zone centre (no clearance: at 60 deg a
    ball still carries a third of the bottom one's load there) against the reference."""
    model = make_model(operating=Operating(condition=condition, clearance_um=0.0,
                                           defect_angle_deg=angle_deg))
    assert_matches_reference(model)


def test_outer_spall_impacts_follow_stribecks_load_distribution() -> None:
    """Closed form: without clearance a ball at psi from the load line is compressed by
    delta_max cos(psi), so it carries Q_max cos(psi)^1.5 (Stribeck), none beyond 90 deg; a spall
    deeper than that compression unloads the ball entering it, so the vibration it adds (sensor
    y) scales about as cos(psi)^1.5 of its position: measured over 0.1 s, 0.809 at 30 deg
    against 0.806, 0.308 and 0.344 at +60 and -60 deg against 0.354 (the response is not quite
    linear in the lost force), where a force cos(psi) would give 0.5 and its vertical part alone
    0.18. With clearance the balls beyond the load zone touch nothing: a spall there adds
    nothing."""
    def added(angle_deg: float, clearance_um: float) -> float:
        op = Operating(condition="outer", clearance_um=clearance_um, defect_angle_deg=angle_deg)
        quiet = simulate(make_model(operating=Operating(clearance_um=clearance_um)), 0.1, FS)[1]
        return float(np.std(simulate(make_model(operating=op), 0.1, FS)[1] - quiet))

    bottom = added(0.0, 0.0)
    for angle in (30.0, 60.0, -60.0):
        assert added(angle, 0.0) / bottom == pytest.approx(math.cos(math.radians(angle)) ** 1.5,
                                                           rel=0.2)
    assert added(90.0, 0.0) < 1e-3 * bottom
    assert added(180.0, 20.0) < 1e-6 * added(0.0, 20.0)


# --- varying speed ----------------------------------------------------------------------------

@pytest.mark.parametrize("condition, profile", [
    pytest.param("outer", "0:900,0.04:1800", marks=pytest.mark.slow),
    pytest.param("inner", "0:1800,0.01:1800,0.03:900", marks=pytest.mark.slow),
    ("ball", "0:1200,0.04:1800"),
    pytest.param("normal", "0:1500,0.02:600", marks=pytest.mark.slow)])
def test_varying_speed_matches_reference(condition: str, profile: str) -> None:
    """Run-ups and coast-downs (a factor 2 in 20-40 ms, far steeper than a machine's) against
    the reference with the same profile; a constant-speed run is 100 % off it."""
    prof = SpeedProfile.parse(profile)
    model = make_model(operating=Operating(condition=condition, rpm=prof.rpm[-1]))
    ref = filtered_reference(model, 0.04, rpm_profile=(prof.times_s, prof.rpm))
    fast = simulate(model, 0.04, FS, rpm_profile=prof)[:, :ref.shape[1]]
    assert relative_rms(fast[0], ref[0]) < TOLERANCE
    assert relative_rms(fast[1], ref[1]) < TOLERANCE
    steady = make_model(operating=Operating(condition=condition, rpm=prof.rpm[0]))
    assert relative_rms(simulate(steady, 0.04, FS)[1, :ref.shape[1]], ref[1]) > 0.5


def test_speed_profile_means_are_the_closed_form_integral() -> None:
    """The step means of the profile (midpoints, pieces between knots) sum to the reference's
    closed-form shaft angle at every step end, steps holding knots included."""
    from bearing_ros.physics.reference import shaft_angle_function

    prof = SpeedProfile((0.0, 0.013, 0.013, 0.021, 0.0302), (900.0, 1500.0, 700.0, 700.0, 1800.0))
    h = 1 / (FS * M)
    means = prof.mean_speeds(0.0, h, 4000)
    theta = shaft_angle_function(prof.times_s, prof.rpm)
    ends = np.cumsum(means) * h
    exact = np.array([theta((j + 1) * h) for j in range(4000)])
    assert np.max(np.abs(ends - exact)) < 1e-12 * exact[-1]
    assert prof.constant_over(0.014, 0.02) == 700.0 and prof.constant_over(0.02, 0.03) is None
    assert prof.constant_over(0.031, 10.0) == 1800.0


def test_constant_profile_is_the_constant_speed_path() -> None:
    model = make_model(operating=Operating(condition="inner"))
    plain = simulate(model, 0.02, FS)
    np.testing.assert_array_equal(simulate(model, 0.02, FS, rpm_profile=SpeedProfile.constant(
        1500.0)), plain)
    knots = simulate(model, 0.02, FS, rpm_profile=SpeedProfile.parse("0:1500,0.001:1500"))
    np.testing.assert_array_equal(knots, plain)
    # constant at another speed than the model's: the varying path, the same physics
    other = simulate(make_model(operating=Operating(condition="inner", rpm=1200.0)), 0.02, FS,
                     rpm_profile=SpeedProfile.constant(1500.0))
    assert np.max(np.abs(other - plain)) <= 1e-9 * np.max(np.abs(plain))


def test_live_ramp_is_the_profile_of_the_ramp() -> None:
    """set_operating(rpm, rpm_ramp_s) ramps from the integrator's time: the stream equals one
    built with that profile, chunked or not, and its speed channel follows the ramp."""
    model = make_model(operating=Operating(condition="outer", rpm=900.0))
    live = StreamingSimulator(model, FS, seed=3, cage_slip=0.01)
    first = live.next(300)
    switch = live.integrator_time
    live.set_operating(Operating(condition="outer", rpm=1800.0), rpm_ramp_s=0.02)
    parts = [first] + [live.next(n) for n in (1, 400, 323, 900)]
    profile = SpeedProfile((0.0, switch, switch + 0.02), (900.0, 900.0, 1800.0))
    assert live.rpm_profile == profile
    whole = StreamingSimulator(make_model(operating=Operating(condition="outer", rpm=1800.0)),
                               FS, seed=3, cage_slip=0.01, rpm_profile=profile).next(1924)
    chunked = np.concatenate(parts, axis=1)
    assert np.max(np.abs(chunked - whole)) <= 1e-9 * np.max(np.abs(whole))
    speed = live.speed_rpm(0, 1924)
    t = np.arange(1924) / FS
    np.testing.assert_allclose(speed, np.clip(900 + 45000 * (t - switch), 900, 1800), rtol=1e-12)
    with pytest.raises(ValueError, match="rpm_ramp_s must lie in"):
        live.set_operating(Operating(rpm=1000.0), rpm_ramp_s=-1.0)
    assert live.model.operating.rpm == 1800.0


# --- a growing spall --------------------------------------------------------------------------

def test_growing_spall_widens_on_a_fixed_grid() -> None:
    """The width grows by the rate per hour from the start, put in force every GROWTH_UPDATE_S
    whatever the chunking (the chunked stream equals the one-shot one bit for bit), kept by a
    load change and restarted by a new width; it stops at the largest width the model takes."""
    model = make_model(operating=Operating(condition="ball"))
    options = dict(defect_growth_mm_per_h=720.0, seed=1, cage_slip=0.01)
    whole = StreamingSimulator(model, FS, **options).next(7000)
    sim = StreamingSimulator(model, FS, **options)
    chunked = np.concatenate([sim.next(k) for k in (1, 1000, 3001, 7, 2991)], axis=1)
    np.testing.assert_array_equal(chunked, whole)
    last_update = np.floor(sim.integrator_time / GROWTH_UPDATE_S) * GROWTH_UPDATE_S
    assert sim.model.operating.defect_width_mm == pytest.approx(0.8 + 0.2 * last_update, abs=1e-12)
    assert sim.model.defect_depth > make_model(operating=model.operating).defect_depth
    grown = sim.model.operating.defect_width_mm
    sim.set_defect_growth(0.0)
    sim.next(3000)
    assert sim.model.operating.defect_width_mm == grown
    fast = StreamingSimulator(model, FS, defect_growth_mm_per_h=1000.0)
    fast.set_operating(Operating(condition="ball", defect_width_mm=4.99))
    fast.next(int(0.2 * FS))
    assert fast.model.operating.defect_width_mm == fast.max_width_mm == 5.0
    with pytest.raises(ValueError, match="defect_growth_mm_per_h must lie in"):
        StreamingSimulator(model, FS, defect_growth_mm_per_h=-1.0)


# --- streaming contract -----------------------------------------------------------------------

def test_chunked_equals_one_shot() -> None:
    model = make_model(operating=Operating(condition="inner"))
    options = dict(noise_rms=0.3, seed=7, cage_slip=0.015)
    whole = StreamingSimulator(model, FS, **options).next(3000)
    sim = StreamingSimulator(model, FS, **options)
    sizes = [0, 1, 2, 517, 0, 1000, 3, 1477]
    parts = [sim.next(n) for n in sizes]
    assert sim.samples_emitted == 3000 and sim.t == pytest.approx(3000 / FS)
    chunked = np.concatenate(parts, axis=1)
    assert chunked.shape == whole.shape == (2, 3000)
    assert np.max(np.abs(chunked - whole)) <= 1e-9 * np.max(np.abs(whole))


def test_seeds_reproduce_and_differ() -> None:
    model = make_model(operating=Operating(condition="outer"))
    run = lambda **kw: simulate(model, 0.1, FS, **kw)  # noqa: E731
    clean = run()
    noisy = run(noise_rms=2.0, seed=3)
    np.testing.assert_array_equal(noisy, run(noise_rms=2.0, seed=3))
    assert not np.allclose(noisy, run(noise_rms=2.0, seed=4))
    noise = noisy - clean  # noise and slip use separate streams: no slip, clean + noise
    assert np.std(noise) == pytest.approx(2.0, rel=0.03)
    slipped = run(cage_slip=0.02, seed=3)
    np.testing.assert_array_equal(slipped, run(cage_slip=0.02, seed=3))
    assert not np.allclose(slipped, run(cage_slip=0.02, seed=5))
    assert relative_rms(slipped, clean) > 0.05  # the impacts moved


def test_cage_slip_varies_impact_spacing() -> None:
    """Outer-race impacts come every 1/BPFO; slip of +/-2 % per pass scatters the intervals."""
    model = make_model(operating=Operating(condition="outer"))
    period = 2 * np.pi / (model.n_balls * model.omega_cage)
    spread = []
    for slip in (0.0, 0.02):
        accel = simulate(model, 0.5, FS, cage_slip=slip, seed=11)[1]
        envelope = np.abs(signal.hilbert(accel - accel.mean()))
        peaks, _ = signal.find_peaks(envelope, height=0.5 * envelope.max(),
                                     distance=int(0.5 * FS * period))
        intervals = np.diff(peaks) / FS
        assert np.mean(intervals) == pytest.approx(period, rel=0.02)
        spread.append(np.std(intervals) / period)
    assert spread[0] < 0.003 and 0.005 < spread[1] < 0.03  # uniform +/-2 %: 1.15 % expected


def test_live_change_takes_effect_at_next_chunk() -> None:
    model = make_model()
    changed = Operating(load_n=2400.0, clearance_um=35.0, condition="outer")
    a = StreamingSimulator(model, FS)
    b = StreamingSimulator(model, FS)
    first = a.next(1280)
    np.testing.assert_array_equal(first, b.next(1280))
    switch_time, switch_state = a.integrator_time, a.state
    a.set_operating(changed)
    assert a.model.operating == changed and a.samples_emitted == 1280
    after = a.next(1280)
    assert relative_rms(after, b.next(1280)) > 0.5  # the change shows in this very chunk
    # The physical transient: the reference from the switch state under the new conditions,
    # through the same filter; compare the outputs whose filter window lies after the switch.
    ref = solve_reference(a.model, 0.04, FS * M, y0=switch_state, t0=switch_time, rtol=REF_RTOL)
    delay = (decimation_filter(M).size - 1) // 2
    first_clean = -(-(round(switch_time * FS * M) + delay) // M)  # first output fully after
    offset = first_clean * M - delay - round(switch_time * FS * M)
    ref_out = decimate(ref.accel[:, offset:], decimation_filter(M), M,
                       (ref.accel.shape[1] - offset - 2 * delay - 1) // M + 1)
    ours = after[:, first_clean - 1280:][:, :ref_out.shape[1]]
    assert ours.shape[1] > 800
    assert relative_rms(ours[0], ref_out[0]) < TOLERANCE
    assert relative_rms(ours[1], ref_out[1]) < TOLERANCE


def test_live_spall_move_out_of_the_load_zone_silences_it() -> None:
    """``set_operating`` with a new ``defect_angle_deg``: the spall moves at the next chunk; at
    180 deg with clearance no ball reaches it, so once the last impact's ringing has died
    (0.1 s) the stream is the healthy bearing's."""
    op = Operating(condition="outer", clearance_um=20.0)
    a = StreamingSimulator(make_model(operating=op), FS)
    healthy = StreamingSimulator(make_model(operating=Operating(clearance_um=20.0)), FS)
    loud = a.next(2560)[1]
    healthy.next(2560)
    a.set_operating(replace(op, defect_angle_deg=180.0))
    a.next(2560)
    healthy.next(2560)
    quiet, reference = a.next(2560)[1], healthy.next(2560)[1]
    assert np.std(quiet) < 1e-3 * np.std(loud)
    assert np.std(quiet - reference) < 1e-3 * np.std(reference)


def test_batch_equals_single_stream() -> None:
    models = [make_model(operating=Operating(condition=c, clearance_um=u))
              for c, u in zip(CONDITIONS, (10.0, 25.0, 40.0, 15.0), strict=True)]
    models.append(make_model(operating=Operating(condition="outer", rpm=1200.0)))
    models.append(make_model(operating=Operating(condition="inner", defect_profile="geometric")))
    for slip in (0.0, 0.01):  # lock-step blocks without slip, case by case with it
        batch = simulate_batch(models, 0.05, FS, settle_s=0.01, noise_rms=0.5, seed=21,
                               cage_slip=slip)
        assert batch.shape == (len(models), 2, 1280)
        for k, model in enumerate(models):
            single = simulate(model, 0.05, FS, settle_s=0.01, noise_rms=0.5,
                              seed=case_seed(21, k), cage_slip=slip)
            assert np.max(np.abs(batch[k] - single)) <= 1e-7 * np.max(np.abs(single))


def test_batch_keeps_one_thread_pool(monkeypatch) -> None:
    """Every batch call runs on the same pool, a thread per usable core; a forked child (another
    pid) gets its own."""
    from bearing_ros.physics import batch

    assert batch.usable_cores() == len(os.sched_getaffinity(0))
    models = [make_model()] * (LOCKSTEP_LANES + 1)  # two lock-step blocks: two tasks

    def pool_threads() -> set[threading.Thread]:
        return {t for t in threading.enumerate() if t.name.startswith("bearing_ros-batch")}

    simulate_batch(models, 0.002, FS)
    first = pool_threads()
    simulate_batch(models, 0.002, FS)
    second = pool_threads()
    if batch.usable_cores() > 1:
        assert first and first <= second and len(second) <= batch.usable_cores()
    else:
        assert not second  # one core: the tasks run inline
    pool = batch.executor()
    assert batch.executor() is pool
    monkeypatch.setattr(os, "getpid", lambda: -1)
    assert batch.executor() is not pool


def test_lockstep_refuses_cases_that_cannot_share_a_block() -> None:
    fast, slow = (StreamingSimulator(make_model(operating=Operating(rpm=rpm))).kernel
                  for rpm in (1500.0, 900.0))
    geometric = StreamingSimulator(make_model(operating=Operating(
        condition="outer", defect_profile="geometric"))).kernel
    assert fast.lockstep_capable and not geometric.lockstep_capable
    for states in ([], [fast] * (LOCKSTEP_LANES + 1), [fast, slow], [fast, geometric]):
        with pytest.raises(ValueError):
            lockstep(states, 3)


def test_low_output_rate_keeps_the_fine_step() -> None:
    assert oversample_for(25600.0) == 3 and oversample_for(8000.0) == 10
    model = make_model(operating=Operating(condition="outer"))
    low = simulate(model, 0.04, 8000.0)
    ref = solve_reference(model, 0.04, 8000.0 * 10, rtol=REF_RTOL)
    expected = decimate_from_start(ref.accel, 10)
    assert relative_rms(low[0, :expected.shape[1]], expected[0]) < TOLERANCE


@pytest.mark.parametrize("call", [
    lambda m: StreamingSimulator(m, 0.0),
    lambda m: StreamingSimulator(m, float("nan")),
    lambda m: StreamingSimulator(m, noise_rms=-1.0),
    lambda m: StreamingSimulator(m, cage_slip=MAX_CAGE_SLIP * 1.5),
    lambda m: StreamingSimulator(m, seed=-2),
    lambda m: StreamingSimulator("6206"),
    lambda m: StreamingSimulator(m).next(-1),
    lambda m: StreamingSimulator(m).next(2.5),
    lambda m: StreamingSimulator(m).set_operating({"load_n": 10}),
    lambda m: simulate(m, -1.0),
    lambda m: simulate(m, 0.1, settle_s=float("inf")),
    lambda m: simulate_batch([], 0.1),
])
def test_bad_arguments_raise(call) -> None:
    with pytest.raises(ValueError):
        call(make_model())


def test_rejected_change_leaves_the_stream_alone() -> None:
    model = make_model(operating=Operating(condition="outer"))
    sim, twin = StreamingSimulator(model, FS), StreamingSimulator(model, FS)
    np.testing.assert_array_equal(sim.next(300), twin.next(300))
    with pytest.raises(ValueError):
        sim.set_operating("load_n=2000")
    assert sim.model is model and sim.samples_emitted == 300
    np.testing.assert_array_equal(sim.next(300), twin.next(300))


# --- the simulate command ---------------------------------------------------------------------

def test_simulate_command_writes_npz_and_csv(tmp_path) -> None:
    npz, csv = tmp_path / "run.npz", tmp_path / "run.csv"
    common = ["simulate", "--condition", "outer", "--clearance-um", "30", "--duration-s", "0.05",
              "--seed", "4", "--noise-rms", "0.2"]
    assert cli.main(common + ["-o", str(npz)]) == 0
    assert cli.main(common + ["-o", str(csv)]) == 0
    data = np.load(npz)
    meta = json.loads(str(data["meta_json"]))
    assert data["accel_m_s2"].shape == (2, 1280) and float(data["fs_hz"]) == FS
    assert meta["operating"]["condition"] == "outer" and meta["operating"]["clearance_um"] == 30
    assert meta["bearing"]["name"] == "6206" and meta["units"]["accel"] == "m/s^2"
    table = np.loadtxt(csv, delimiter=",", skiprows=2)
    np.testing.assert_allclose(table[:, 1:3].T, data["accel_m_s2"], rtol=1e-8, atol=1e-9)
    assert np.all(table[:, 3] == 1500.0) and np.all(data["speed_rpm"] == 1500.0)
    model = make_model(operating=Operating(condition="outer", clearance_um=30.0))
    np.testing.assert_array_equal(data["accel_m_s2"],
                                  simulate(model, 0.05, FS, seed=4, noise_rms=0.2))


@pytest.mark.parametrize("fs", ["12000", "1000"])
def test_simulate_command_takes_low_rates(tmp_path, fs) -> None:
    """CWRU's 12 kHz and the 1 kHz floor: the fine step stays at least 76.8 kHz."""
    out = tmp_path / "low.npz"
    assert cli.main(["simulate", "--fs", fs, "--duration-s", "0.1", "-o", str(out)]) == 0
    data = np.load(out)
    assert data["accel_m_s2"].shape == (2, round(0.1 * float(fs)))
    assert np.all(np.isfinite(data["accel_m_s2"])) and np.std(data["accel_m_s2"][1]) > 0
    assert oversample_for(float(fs)) * float(fs) >= 76800.0


def test_simulate_command_writes_the_speed_of_a_profile(tmp_path) -> None:
    out = tmp_path / "ramp.npz"
    assert cli.main(["simulate", "--condition", "ball", "--rpm-profile", "0:900,0.05:1800",
                     "--duration-s", "0.04", "--settle-s", "0.02", "-o", str(out)]) == 0
    data = np.load(out)
    meta = json.loads(str(data["meta_json"]))
    assert meta["rpm_profile"] == "0:900,0.05:1800" and meta["operating"]["rpm"] == 1800
    t = 0.02 + np.arange(1024) / FS
    np.testing.assert_allclose(data["speed_rpm"], np.minimum(900 + 18000 * t, 1800), rtol=1e-12)
    expected = simulate(make_model(operating=Operating(condition="ball", rpm=1800.0)), 0.04, FS,
                        settle_s=0.02, rpm_profile=SpeedProfile.parse("0:900,0.05:1800"))
    np.testing.assert_array_equal(data["accel_m_s2"], expected)


@pytest.mark.parametrize("argv", [
    ["--load-n", "-3"], ["--fs", "0"], ["--duration-s", "0"], ["--condition", "outer",
                                                               "--cage-slip", "0.9"],
    ["--rpm-profile", "0:900,1:30000"], ["--rpm-profile", "1:900,0.5:1000"],
    ["--rpm-profile", "0:900;1:1000"]])
def test_simulate_command_rejects_bad_values(tmp_path, capsys, argv) -> None:
    out = tmp_path / "x.npz"
    assert cli.main(["simulate", *argv, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("bearing-ros simulate: error:") and "\n" not in err
    assert not out.exists()


def test_simulate_command_rejects_unknown_format(tmp_path, capsys) -> None:
    assert cli.main(["simulate", "-o", str(tmp_path / "x.wav")]) == 2
    assert "must end in .npz or .csv" in capsys.readouterr().err


def test_runge_kutta_tableau_is_order_six() -> None:
    """Butcher's conditions for the bushy trees (sum b c^(q-1) = 1/q), the row sums, and the zero
    pattern the written-out kernels rely on."""
    from bearing_ros.physics.kernels import rk
    a, b, c = rk.RK_A, rk.RK_B, rk.RK_C
    for q in range(1, 7):
        assert b @ c ** (q - 1) == pytest.approx(1 / q, abs=1e-14)
    assert b @ a @ c == pytest.approx(1 / 6, abs=1e-14)
    assert np.allclose(np.triu(a), 0) and b[1] == 0
    assert all(a[i, j] == 0 for i, j in rk.RK_ZEROS)
    assert np.count_nonzero(np.tril(a, -1)) == 21 - len(rk.RK_ZEROS)
