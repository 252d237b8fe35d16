"""The rig's output chain (:mod:`bearing_ros.physics.chain`) against independent references: the
modes against SciPy's bilinear transform and ``lfilter``, the noise floor against its closed
form, the tones and shaft forces against their amplitudes, and the chunking contract."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from bearing_ros.physics.chain import OutputChain, mode_biquad
from bearing_ros.physics.decimation import lowpass_taps
from bearing_ros.physics.rig import Daq, MachineForce, Mode, Realism, ShaftForces, Tone
from bearing_ros.physics.speed import SpeedProfile

FS = 12000.0
MODES = (Mode(440.0, 0.05, 0.35), Mode(3146.0, 0.013, -0.2), Mode(4417.0, 0.02, 0.1))


def chain(realism: Realism, seed: int = 4, gain: float = 1.0) -> OutputChain:
    return OutputChain(realism, FS, gain, seed, lowpass_taps(1))


def analog(mode: Mode, s: np.ndarray) -> np.ndarray:
    w = 2 * math.pi * mode.f_hz
    return mode.participation_m_s2_per_n * s**2 / (s**2 + 2 * mode.zeta * w * s + w * w)


@pytest.mark.parametrize("mode", MODES)
def test_mode_biquad_is_scipys_prewarped_bilinear_transform(mode: Mode) -> None:
    w = 2 * math.pi * mode.f_hz
    k = w / math.tan(w / (2 * FS))  # s = k (z - 1) / (z + 1): scipy's fs = k / 2
    b, a = signal.bilinear([mode.participation_m_s2_per_n, 0, 0], [1, 2 * mode.zeta * w, w * w],
                           fs=k / 2)
    b0, a1, a2 = mode_biquad(mode, FS)
    np.testing.assert_allclose([b0, -2 * b0, b0, 1.0, a1, a2], [*b / a[0], *a / a[0]],
                               rtol=1e-12, atol=1e-15)
    # the digital response is the analog one on the pre-warped axis, exact at the mode
    f = np.array([0.3, 0.9, 1.0, 1.1, 2.0]) * mode.f_hz
    _, h = signal.freqz([b0, -2 * b0, b0], [1, a1, a2], worN=f, fs=FS)
    np.testing.assert_allclose(h, analog(mode, 1j * k * np.tan(math.pi * f / FS)), rtol=1e-9)
    assert abs(h[2]) == pytest.approx(abs(mode.participation_m_s2_per_n) / (2 * mode.zeta),
                                      rel=1e-9)


def test_a_mode_at_or_above_nyquist_is_left_out() -> None:
    assert mode_biquad(Mode(6000.0, 0.02, 1.0), FS) is None
    assert chain(Realism(modes=(Mode(7000.0, 0.02, 1.0),)))._coef.shape == (0, 3)


def test_modal_sum_is_lfilter_of_each_mode_summed_in_any_chunking() -> None:
    rng = np.random.default_rng(1)
    force = rng.standard_normal((2, 6000))
    expected = np.zeros_like(force)
    for mode in MODES:
        b0, a1, a2 = mode_biquad(mode, FS)
        expected += signal.lfilter([b0, -2 * b0, b0], [1, a1, a2], force, axis=1)
    c = chain(Realism(modes=MODES))
    profile = SpeedProfile.constant(1797.0)
    got, first = [], 0
    for n in (1, 999, 17, 2983, 2000):
        got.append(c.run(force[:, first:first + n], first, profile))
        first += n
    np.testing.assert_allclose(np.concatenate(got, axis=1), expected, rtol=1e-10,
                               atol=1e-12 * np.abs(expected).max())


FULL = Realism(shaft_forces=ShaftForces(2e-4, 1.5, 30.0), machine=MachineForce(0.02),
               modes=MODES, tones=(Tone(159.0, 0.05, 0.0), Tone(4144.0, 0.5, 2.0)),
               daq=Daq(2.4e-3, 40.0, 1e-3))


@pytest.mark.parametrize("rpm", [SpeedProfile.constant(1797.0),
                                 SpeedProfile((0.0, 0.5), (1200.0, 1800.0))],
                         ids=["constant", "ramp"])
def test_every_chunking_gives_the_one_shot_stream(rpm: SpeedProfile) -> None:
    force = np.random.default_rng(2).standard_normal((2, 9000))
    one = chain(FULL).run(force, 0, rpm)
    c, parts, first = chain(FULL), [], 0
    for n in (1, 63, 64, 65, 1000, 7807):
        parts.append(c.run(force[:, first:first + n], first, rpm))
        first += n
    np.testing.assert_allclose(np.concatenate(parts, axis=1), one, rtol=0, atol=1e-9)
    assert not np.array_equal(one, chain(FULL, seed=5).run(force, 0, rpm))  # the seed counts


def welch(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return signal.welch(x, FS, nperseg=1024, axis=-1)


def test_sensor_noise_floor_is_its_density_below_the_anti_alias_band() -> None:
    density, gain = 2.4e-3, 2.0  # m/s^2/sqrt(Hz) in the record's units
    c = chain(Realism(daq=Daq(noise_m_s2_per_rthz=density)), gain=gain)
    out = c.run(np.zeros((2, 240000)), 0, SpeedProfile.constant(1797.0))
    f, p = welch(gain * out)  # the record: the gain times the stream
    passband = (f > 100) & (f < 0.38 * FS)
    np.testing.assert_allclose(p[:, passband].mean(axis=1), density**2, rtol=0.03)
    assert np.all(p[:, passband] < 1.5 * density**2) and np.all(p[:, passband] > 0.6 * density**2)
    stop = f > 0.49 * FS  # the DAQ filter, as a real DAQ's floor rolls off
    assert np.all(p[:, stop] < 1e-3 * density**2)


def test_machine_force_through_a_mode_is_its_accelerance_squared_times_the_density() -> None:
    mode = Mode(2000.0, 0.05, 0.5)
    density = 0.02  # N/sqrt(Hz)
    out = chain(Realism(machine=MachineForce(density), modes=(mode,))).run(
        np.zeros((2, 240000)), 0, SpeedProfile.constant(1797.0))
    f, p = welch(out)
    band = (f > 300) & (f < 4000)
    b0, a1, a2 = mode_biquad(mode, FS)
    _, h = signal.freqz([b0, -2 * b0, b0], [1, a1, a2], worN=f[band], fs=FS)
    ratio = p[:, band] / (np.abs(h) ** 2 * density**2)
    assert np.median(ratio) == pytest.approx(1.0, rel=0.05)


def test_tones_and_shaft_forces_have_their_amplitudes() -> None:
    rpm = 1800.0  # 30 Hz: 1x and 2x on bins of a 1 s window
    omega = rpm * math.pi / 30
    shaft = ShaftForces(unbalance_kg_m=1e-3, misalignment_n=2.0)
    c = chain(Realism(shaft_forces=shaft, modes=(Mode(3000.0, 0.02, 1.0),),
                      tones=(Tone(1000.0, 0.3),)))
    out = c.run(np.zeros((2, 12000)), 0, SpeedProfile.constant(rpm))
    spectrum = np.abs(np.fft.rfft(out, axis=1)) * 2 / out.shape[1]
    b0, a1, a2 = mode_biquad(Mode(3000.0, 0.02, 1.0), FS)
    _, h = signal.freqz([b0, -2 * b0, b0], [1, a1, a2], worN=[30.0, 60.0, 1000.0], fs=FS)
    np.testing.assert_allclose(spectrum[:, 30], 1e-3 * omega**2 * abs(h[0]), rtol=0.02)
    np.testing.assert_allclose(spectrum[:, 60], 2.0 * abs(h[1]), rtol=0.02)
    np.testing.assert_allclose(spectrum[:, 1000], 0.3, rtol=0.02)


def test_clipping_and_quantisation_are_in_the_records_units() -> None:
    gain = 2.0
    c = chain(Realism(daq=Daq(clip_m_s2=1.0, lsb_m_s2=0.25)), gain=gain)
    x = np.linspace(-3, 3, 601)[None].repeat(2, axis=0)
    record = gain * c.run(x, 0, SpeedProfile.constant(1797.0))
    assert record.max() == 1.0 and record.min() == -1.0
    np.testing.assert_allclose(record / 0.25, np.round(record / 0.25), atol=1e-12)
