"""Order tracking: shaft angle from a speed channel, a tacho or a tracked line (closed forms);
the envelope order spectrum diagnosing run-ups and coast-downs that the time domain misses.

The fault signals are closed-form impulse trains (:mod:`bearing_ros.bench.signals`), independent
of the 6-DOF model: self-consistency checks of the diagnosis, not accuracy.
"""

from __future__ import annotations

import numpy as np
import pytest

from bearing_ros.analysis import order
from bearing_ros.analysis.diagnostics import analyze
from bearing_ros.analysis.rolling import RollingAnalyzer
from bearing_ros.analysis.spectra import band_envelope
from bearing_ros.bench.signals import fault_orders, fault_signal, ramp
from bearing_ros.physics.bearing import fault_frequencies, get_bearing

FS = 25600.0
B6206 = get_bearing("6206")


def ramp_angle(f0: float, f1: float, duration_s: float, t: np.ndarray) -> np.ndarray:
    """Closed-form shaft angle of a linear ramp from f0 to f1 rev/s over duration_s, rev."""
    return f0 * t + 0.5 * (f1 - f0) / duration_s * t * t


def test_angle_from_speed_is_the_ramps_closed_form() -> None:
    speed = ramp(900.0, 1800.0, 4.0, FS)
    t = np.arange(speed.size) / FS
    duration = (speed.size - 1) / FS
    exact = ramp_angle(15.0, 30.0, duration, t)
    np.testing.assert_allclose(order.angle_from_speed(speed, FS), exact, atol=1e-9)
    assert order.speed_variation(speed) == pytest.approx(1.0)


def test_tacho_pulses_give_the_angle() -> None:
    duration, f0, f1 = 4.0, 15.0, 30.0
    t = np.arange(int(duration * FS)) / FS
    exact = ramp_angle(f0, f1, duration, t)
    # a square tacho, 2 pulses per revolution, sampled
    tacho = (np.mod(2 * exact, 1.0) < 0.5).astype(float)
    pulses = order.tacho_pulse_times(tacho, FS)
    a = (f1 - f0) / duration  # pulse k at angle k / 2: solve f0 t + a t^2 / 2 = k / 2
    k = np.arange(1, pulses.size + 1)
    truth = (-f0 + np.sqrt(f0 * f0 + a * k)) / a
    np.testing.assert_allclose(pulses, truth, atol=1.0 / FS)
    angle = order.angle_from_tacho(pulses, t, pulses_per_rev=2) + 0.5  # first pulse at 1/2 rev
    inside = (t > pulses[0]) & (t < pulses[-1])
    assert np.max(np.abs(angle[inside] - exact[inside])) < 2e-3
    with pytest.raises(ValueError, match="at least 3"):
        order.angle_from_tacho(pulses[:2], t)


def test_tacholess_tracking_follows_a_line_through_a_run_up() -> None:
    duration = 4.0
    speed = ramp(900.0, 1800.0, duration, FS)
    angle = order.angle_from_speed(speed, FS)
    rng = np.random.default_rng(3)
    x = np.sin(2 * np.pi * 1.0 * angle) + 0.5 * rng.standard_normal(speed.size)
    tracked = order.track_speed(x, FS, 1.0, (12.0, 33.0), frame_s=0.5)
    inner = slice(int(0.3 * FS), int(3.7 * FS))  # away from the held ends
    assert np.max(np.abs(tracked[inner] / speed[inner] - 1)) < 0.01


def test_resampled_sinusoid_of_an_order_is_a_line() -> None:
    speed = ramp(1800.0, 900.0, 4.0, FS)
    angle = order.angle_from_speed(speed, FS)
    y = np.cos(2 * np.pi * 3.7 * angle)
    resampled, revs = order.resample_to_angle(y, angle, 64)
    amp = np.abs(np.fft.rfft(resampled)) / resampled.size * 2
    orders = np.fft.rfftfreq(resampled.size, 1 / 64)
    assert orders[int(np.argmax(amp))] == pytest.approx(3.7, abs=1.0 / revs)
    assert amp.max() > 0.9


@pytest.mark.parametrize("condition, fault", [("outer", "outer"), ("inner", "inner"),
                                              ("ball", "ball"), ("normal", "none")])
@pytest.mark.parametrize("rpm0, rpm1", [(900.0, 1800.0), (1800.0, 900.0)])
def test_run_ups_and_coast_downs_are_diagnosed_in_the_order_domain(
        condition: str, fault: str, rpm0: float, rpm1: float) -> None:
    speed = ramp(rpm0, rpm1, 4.0, FS)
    x = fault_signal(condition, B6206, speed, FS, seed=7)
    a = analyze(x, FS, B6206, 0.5 * (rpm0 + rpm1), shaft_hz=speed)
    assert a.order_tracked
    assert a.decision.fault == fault
    assert a.features["shaft_hz_measured"] == pytest.approx(speed.mean(), rel=2e-3)
    if condition != "normal":  # at one nominal speed the lines smear over a factor 2
        assert analyze(x, FS, B6206, 0.5 * (rpm0 + rpm1)).decision.fault != fault


def test_steady_speed_channel_stays_in_the_time_domain_at_the_measured_speed() -> None:
    speed = np.full(int(2 * FS), 1512.0 / 60)  # 0.8 % off the operator's 1500 rpm
    x = fault_signal("outer", B6206, speed, FS, seed=2)
    a = analyze(x, FS, B6206, 1500.0, shaft_hz=speed)
    assert not a.order_tracked and a.decision.fault == "outer"
    assert a.fault_hz.bpfo_hz == pytest.approx(fault_frequencies(B6206, 1512.0).bpfo_hz,
                                               rel=1e-3)


def test_tacholess_from_a_fault_line_diagnoses_a_run_up() -> None:
    # no speed channel: the BPFO line of the squared envelope, followed through the run-up
    speed = ramp(900.0, 1800.0, 4.0, FS)
    x = fault_signal("outer", B6206, speed, FS, seed=5)
    env, fs_env = band_envelope(x, FS, (5000.0, 9000.0))
    q = fault_orders(B6206)["outer"]
    tracked = order.track_speed(env, fs_env, q, (0.9 * q * 15.0, 1.1 * q * 30.0))
    shaft = np.interp(np.arange(x.size) / FS, np.arange(env.size) / fs_env, tracked)
    assert np.median(np.abs(shaft / speed - 1)) < 0.01
    a = analyze(x, FS, B6206, 1350.0, shaft_hz=shaft)
    assert a.order_tracked and a.decision.fault == "outer"


def test_rolling_windows_of_a_coast_down_are_order_tracked() -> None:
    speed = ramp(1800.0, 900.0, 4.0, FS)
    x = fault_signal("inner", B6206, speed, FS, seed=9)
    ra = RollingAnalyzer(FS, B6206, 1350.0, window_s=1.0, hop_s=0.5)
    out = []
    for i in range(0, x.size, 2560):  # 0.1 s chunks, speed beside the samples
        out += ra.push(x[i:i + 2560], first_sample=i, shaft_hz=speed[i:i + 2560])
    assert len(out) == 7 and all(a.order_tracked for a in out)
    assert [a.decision.fault for a in out] == ["inner"] * 7
    # the same window as one batch analysis
    last = analyze(x[-int(FS):], FS, B6206, 1350.0, ra.config, shaft_hz=speed[-int(FS):])
    assert out[-1].features["bpfi_ratio"] == pytest.approx(last.features["bpfi_ratio"], rel=1e-9)


@pytest.mark.parametrize("speed, message", [
    (np.full(100, 25.0), "one value per sample"),
    (np.r_[np.full(51199, 25.0), np.nan], "NaN"),
    (np.r_[np.full(51199, 25.0), -1.0], "positive"),
])
def test_bad_speed_channels_raise_one_line(speed: np.ndarray, message: str) -> None:
    x = np.random.default_rng(0).standard_normal(51200)
    with pytest.raises(ValueError, match=message) as info:
        analyze(x, FS, B6206, 1500.0, shaft_hz=speed)
    assert "\n" not in str(info.value)


MFPT = {"balls": 8, "ball_diameter_mm": 5.969, "pitch_diameter_mm": 31.623,
        "contact_angle_deg": 0.0}
"""The MFPT challenge's bearing (NICE: 8 rolling elements of 0.235 in on a 1.245 in pitch)."""


@pytest.mark.parametrize("condition", ["outer", "inner", "ball"])
def test_another_bearing_is_diagnosed_at_steady_and_varying_speed(condition: str) -> None:
    from bearing_ros.physics.bearing import bearing_from_mapping

    bearing = bearing_from_mapping("mfpt", MFPT)
    steady = np.full(int(2 * FS), 1500.0 / 60)
    a = analyze(fault_signal(condition, bearing, steady, FS, seed=1), FS, bearing, 1500.0)
    assert a.decision.fault == condition
    speed = ramp(1800.0, 900.0, 4.0, FS)
    b = analyze(fault_signal(condition, bearing, speed, FS, seed=2), FS, bearing, 1350.0,
                shaft_hz=speed)
    assert b.order_tracked and b.decision.fault == condition
