"""Signal processing and the fault decision, against analytic values, SciPy and real records.

The synthetic bearing signals here are built independently of the 6-DOF model: a train of
impulses at a fault frequency, each ringing a damped resonance, amplitude-modulated where the
physics says so (inner race: by the shaft rotation; ball: by the cage), plus white noise.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal, stats

from bearing_ros.analysis.decision import decide
from bearing_ros.analysis.diagnostics import analyze, feature_names
from bearing_ros.analysis.diagnostics_config import DiagnosticsConfig
from bearing_ros.analysis.indicators import Moments, indicators
from bearing_ros.analysis.kurtogram import default_resonance_band, kurtogram
from bearing_ros.analysis.evidence import Evidence, FamilyEvidence
from bearing_ros.analysis.lines import Comb
from bearing_ros.analysis.rolling import RollingAnalyzer
from bearing_ros.analysis.spectra import amplitude_spectrum, squared_envelope_spectrum
from bearing_ros.analysis.speed import KNOWN, Shaft
from bearing_ros.physics.bearing import fault_frequencies, get_bearing

FS = 12000.0
B6205 = get_bearing("6205")


def impulse_train(rate_hz: float, *, fs: float = FS, duration_s: float = 2.0,
                  resonance_hz: float = 3500.0, decay_s: float = 1e-3,
                  modulation_hz: float = 0.0, depth: float = 0.0, noise: float = 0.1,
                  mains_hz: float = 0.0, alternate: float = 1.0, seed: int = 0) -> np.ndarray:
    """Impulses at ``rate_hz`` ringing a resonance, optionally modulated, plus noise; every
    second impulse is ``alternate`` times as strong (a ball defect whose outer-race strike
    reaches the sensor better than its inner-race one)."""
    rng = np.random.default_rng(seed)
    n = int(duration_s * fs)
    t = np.arange(n) / fs
    train = np.zeros(n)
    times = np.arange(0.0, duration_s, 1.0 / rate_hz)
    weights = 1.0 + depth * np.cos(2 * np.pi * modulation_hz * times)
    weights[1::2] *= alternate
    np.add.at(train, np.minimum((times * fs).round().astype(int), n - 1), weights)
    tk = np.arange(int(6 * decay_s * fs)) / fs
    kernel = np.exp(-tk / decay_s) * np.sin(2 * np.pi * resonance_hz * tk)
    x = np.convolve(train, kernel)[:n]
    x += noise * rng.standard_normal(n)
    if mains_hz:  # mains pick-up: the resonance band's noise modulated at the mains harmonic
        x *= 1.0 + 0.9 * np.cos(2 * np.pi * mains_hz * t)
    return x


# --- spectra ------------------------------------------------------------------------------------

def test_amplitude_spectrum_equals_scipy_welch() -> None:
    rng = np.random.default_rng(1)
    x = 0.1 * rng.standard_normal(24000) + 3 * np.sin(2 * np.pi * 1000 * np.arange(24000) / FS)
    ours = amplitude_spectrum(x, FS, segment_s=0.125)
    f, p = signal.welch(x, FS, window="hann", nperseg=1500, noverlap=750, detrend="constant",
                        scaling="spectrum")
    np.testing.assert_allclose(ours.freqs_hz, f)
    # one-sided: interior bins carry twice their power, DC and Nyquist once
    np.testing.assert_allclose(ours.amplitude[1:-1], np.sqrt(2 * p[1:-1]), rtol=1e-10)
    assert ours.amplitude[-1] == pytest.approx(np.sqrt(p[-1]), rel=1e-10)
    k = int(np.argmin(abs(f - 1000)))
    assert ours.amplitude[k] == pytest.approx(3.0, rel=1e-3)  # a bin-centred sinusoid reads a


def test_squared_envelope_of_am_signal_matches_analytic_lines() -> None:
    # x = (1 + m cos wm t) cos wc t: squared envelope 1 + m^2/2 + 2 m cos wm t + m^2/2 cos 2wm t
    m, fm, fc = 0.5, 50.0, 3000.0
    t = np.arange(int(2 * FS)) / FS
    x = (1 + m * np.cos(2 * np.pi * fm * t)) * np.cos(2 * np.pi * fc * t)
    ses = squared_envelope_spectrum(x, FS, (fc - 400, fc + 400))
    at = lambda f: ses.amplitude[int(round(f / ses.resolution_hz))]  # noqa: E731
    assert ses.resolution_hz == pytest.approx(FS / t.size)
    assert at(fm) == pytest.approx(2 * m, rel=1e-3)
    assert at(2 * fm) == pytest.approx(m * m / 2, rel=1e-3)
    assert at(3 * fm) < 1e-6


def test_squared_envelope_spectrum_is_scipys_hilbert_and_zero_beyond_the_bands_width() -> None:
    """Below the band's width ``W`` the spectrum is that of ``|hilbert(x_band)|^2`` at the full
    rate (SciPy's analytic signal, an independent construction); from ``W`` on the squared
    envelope holds nothing, and the spectrum is exactly zero there, not the transform's rounding
    (whose pattern would change with the signal's unit)."""
    rng = np.random.default_rng(3)
    x = rng.standard_normal(6000)
    band = (2000.0, 3000.0)
    ses = squared_envelope_spectrum(x, FS, band)
    spec = np.fft.rfft(x - x.mean())
    f = np.fft.rfftfreq(x.size, 1 / FS)
    keep = (f >= band[0]) & (f <= band[1])
    width = int(keep.sum())
    env = np.abs(signal.hilbert(np.fft.irfft(np.where(keep, spec, 0), x.size))) ** 2
    ref = 2 * np.abs(np.fft.rfft(env - env.mean())) / env.size
    peak = ref[1:width].max()
    np.testing.assert_allclose(ses.amplitude[1:width], ref[1:width], rtol=0, atol=1e-9 * peak)
    assert ses.amplitude.size > width and not ses.amplitude[width:].any()
    assert np.abs(ref[width:]).max() < 1e-12 * peak  # (the reference's own rounding)


def test_the_analysis_reads_the_same_in_any_unit() -> None:
    """A record in g, in m/s^2 and from a sensor reading 3 times high: the same call and band,
    the same evidence and the same line ratios. (This inner-race train's 2-4 kHz band read
    3-4 kHz in g while the bins beyond a band's width held the transform's rounding.)"""
    nom = fault_frequencies(B6205, 1797)
    x = impulse_train(nom.bpfi_hz, duration_s=1.0, seed=4, noise=0.3, modulation_hz=nom.fr_hz,
                      depth=0.8)
    ref = analyze(x, FS, B6205, 1797)
    assert ref.decision.fault == "inner"
    for scale in (1 / 9.80665, 3.0):
        a = analyze(x * scale, FS, B6205, 1797)
        assert (a.decision.fault, a.band_hz) == (ref.decision.fault, ref.band_hz)
        for name, e in a.evidence.families.items():
            assert e.log10_p == pytest.approx(ref.evidence.families[name].log10_p, rel=1e-9)
        for key in ("bpfo_ratio", "bpfi_ratio", "bsf_ratio", "fr_ratio"):
            assert a.features[key] == pytest.approx(ref.features[key], rel=1e-6)


def test_kurtogram_finds_the_impulsive_band_and_zero_for_noise() -> None:
    rng = np.random.default_rng(2)
    noise = rng.standard_normal(2 ** 16)
    gaussian = kurtogram(noise, FS, level=5)
    assert max(np.abs(row).max() for row in gaussian.kurtosis) < 0.3
    x = impulse_train(107.0, resonance_hz=3800.0, decay_s=5e-4, noise=0.3, duration_s=4.0)
    low, high = kurtogram(x, FS, level=5).best(min_width_hz=300)
    assert low < 3800.0 < high


def test_a_kurtogram_within_a_range_is_the_whole_ones_cells_to_the_bit() -> None:
    """The cells inside ``within_hz`` read what the whole kurtogram reads, bit for bit (their
    own transforms); the others are not computed (NaN)."""
    x = impulse_train(107.0, resonance_hz=3800.0, decay_s=5e-4, noise=0.3, duration_s=2.0)
    whole = kurtogram(x, FS, level=5)
    part = kurtogram(x, FS, level=5, within_hz=(300.0, 0.4 * FS))
    assert part.levels == whole.levels
    computed = 0
    for li, (w, p) in enumerate(zip(whole.kurtosis, part.kurtosis)):
        for i in range(w.size):
            lo, hi = whole.band(li, i)
            if lo >= 300.0 and hi <= 0.4 * FS:
                assert p[i].tobytes() == w[i].tobytes()
                computed += 1
            else:
                assert np.isnan(p[i])
    assert computed >= 10 and np.isnan(part.kurtosis[0][0])


def test_default_resonance_band_scales_with_the_rate() -> None:
    assert default_resonance_band(12000.0) == pytest.approx((2000.0, 4800.0))
    assert default_resonance_band(25600.0)[1] < 12800.0


# --- indicators -----------------------------------------------------------------------------------

def test_moments_combine_exactly() -> None:
    rng = np.random.default_rng(3)
    x = 5.0 + rng.standard_normal(10001) ** 3
    parts = np.split(x, [17, 4000, 4001, 9000])
    m = Moments.of(parts[0])
    for p in parts[1:]:
        m = m + Moments.of(p)
    whole = Moments.of(x)
    for name in ("n", "mean", "m2", "m3", "m4", "max", "min"):
        assert getattr(m, name) == pytest.approx(getattr(whole, name), rel=1e-10)


def test_indicators_against_scipy_and_closed_forms() -> None:
    rng = np.random.default_rng(4)
    x = rng.standard_normal(48000) ** 3
    ind = indicators(Moments.of(x), amplitude_spectrum(x, FS))
    assert ind["rms"] == pytest.approx(np.std(x), rel=1e-12)
    assert ind["kurtosis"] == pytest.approx(stats.kurtosis(x, fisher=False), rel=1e-10)
    assert ind["peak"] == pytest.approx(np.max(np.abs(x - x.mean())), rel=1e-12)
    t = np.arange(48000) / FS
    sine = np.sin(2 * np.pi * 500.0 * t)
    s = indicators(Moments.of(sine), amplitude_spectrum(sine, FS), (0.0, 2000.0))
    assert s["kurtosis"] == pytest.approx(1.5, rel=1e-3)
    assert s["crest_factor"] == pytest.approx(math.sqrt(2), rel=1e-3)
    assert s["centroid_hz"] == pytest.approx(500.0, abs=2.0)
    assert s["entropy"] < 0.2
    white = rng.standard_normal(48000)
    w = indicators(Moments.of(white), amplitude_spectrum(white, FS), None)
    assert w["entropy"] > 0.95
    assert w["centroid_hz"] == pytest.approx(FS / 4, rel=0.02)


# --- fault lines and the decision -------------------------------------------------------------

RPM = 1797.0
FF = fault_frequencies(B6205, RPM)


@pytest.mark.parametrize("fault, rate, modulation", [
    ("outer", FF.bpfo_hz, 0.0),
    ("inner", FF.bpfi_hz, FF.fr_hz),
    ("ball", 2 * FF.bsf_hz, FF.ftf_hz),
])
def test_synthetic_faults_are_called(fault: str, rate: float, modulation: float) -> None:
    x = impulse_train(rate, modulation_hz=modulation, depth=0.8 if modulation else 0.0)
    a = analyze(x, FS, B6205, RPM)
    assert a.decision.fault == fault
    assert a.decision.confidence > 0.8
    assert a.features["shaft_hz_measured"] == pytest.approx(FF.fr_hz, rel=2e-3)


def test_ball_defect_seen_through_one_race_is_ball() -> None:
    # the outer-race strike reaches the sensor, the inner-race one hardly: 1x BSF and harmonics
    x = impulse_train(2 * FF.bsf_hz, modulation_hz=FF.ftf_hz, depth=0.8, alternate=0.2)
    a = analyze(x, FS, B6205, RPM)
    assert a.lines["bsf"].ratio > a.lines["bsf2"].ratio  # 1x BSF carries the evidence
    assert a.decision.fault == "ball" and a.decision.confidence > 0.8


def ball_pass_modulated_noise(m: float, duration_s: float, seed: int = 11,
                              harmonics: int = 1) -> np.ndarray:
    """White noise whose power is modulated at BPFO and its first ``harmonics`` harmonics by
    ``m`` each: the ball-pass modulation of a loaded bearing, no impacts."""
    t = np.arange(int(duration_s * FS)) / FS
    noise = np.random.default_rng(seed).standard_normal(t.size)
    return noise * np.sqrt(1 + m * sum(np.cos(2 * np.pi * h * FF.bpfo_hz * t)
                                       for h in range(1, harmonics + 1)))


def test_ball_pass_modulation_is_no_race_fault() -> None:
    x = ball_pass_modulated_noise(0.1, 8.0, harmonics=4)
    a = analyze(x, FS, B6205, RPM)
    assert a.lines["bpfo"].ratio > 6.0  # the line stands out of its background
    assert a.lines["bpfo"].depth == pytest.approx(0.1, rel=0.3)  # ... at the depth it has
    assert a.decision.scores["outer"] > 10  # its comb stands out (p < 1e-10) ...
    assert a.decision.fault == "none"  # ... without impacts
    assert "outer lines without impacts" in a.decision.summary
    # the same with an impact_depth of 0 (the comb alone) is a race call
    assert analyze(x, FS, B6205, RPM, DiagnosticsConfig(impact_depth=0.0)).decision.fault \
        == "outer"
    # one modulation line is no comb at all
    assert analyze(ball_pass_modulated_noise(0.15, 8.0), FS, B6205, RPM).decision.scores[
        "outer"] < 3


def test_ball_defect_beside_ball_pass_modulation_is_ball() -> None:
    x = impulse_train(2 * FF.bsf_hz, modulation_hz=FF.ftf_hz, depth=0.8, noise=0.0,
                      duration_s=4.0)
    x += 2.0 * x.std() * ball_pass_modulated_noise(0.4, 4.0)
    a = analyze(x, FS, B6205, RPM)
    assert a.decision.fault == "ball" and a.decision.confidence > 0.8


def test_noise_alone_is_no_fault() -> None:
    x = np.random.default_rng(5).standard_normal(int(2 * FS))
    decision = analyze(x, FS, B6205, RPM).decision
    assert decision.fault == "none"
    assert decision.confidence > 0.8


def test_speed_off_nominal_is_refined_from_the_lines() -> None:
    true_rpm = RPM * 1.012  # 1.2 % faster than the operator says
    x = impulse_train(fault_frequencies(B6205, true_rpm).bpfo_hz, duration_s=4.0)
    a = analyze(x, FS, B6205, RPM)
    assert a.decision.fault == "outer"
    assert a.features["shaft_hz_measured"] == pytest.approx(true_rpm / 60, rel=1e-3)
    assert a.lines["bpfo2"].freq_hz == pytest.approx(2 * a.fault_hz.bpfo_hz, abs=0.5)


def test_mains_line_one_percent_from_bpfi_is_not_a_fault() -> None:
    rpm = 60 * 101.0 / (FF.bpfi_hz / FF.fr_hz)  # nominal BPFI 101 Hz, 1 % above 100 Hz mains
    x = np.random.default_rng(6).standard_normal(int(4 * FS))
    x *= 1 + 0.9 * np.cos(2 * np.pi * 100.0 * np.arange(x.size) / FS)
    plain = analyze(x, FS, B6205, rpm, DiagnosticsConfig(mains_hz=()))
    assert plain.decision.fault != "none"  # without rejection the mains comb is a fault's
    a = analyze(x, FS, B6205, rpm)
    assert a.decision.fault == "none"
    assert abs(a.lines["bpfi"].freq_hz - 100.0) > 0.2


def test_inner_fault_beside_a_mains_line_is_found_at_the_real_speed() -> None:
    ratio = FF.bpfi_hz / FF.fr_hz
    nominal_rpm = 60 * 101.0 / ratio
    true_rpm = nominal_rpm * 1.006
    fr = true_rpm / 60
    x = impulse_train(ratio * fr, modulation_hz=fr, depth=0.8, mains_hz=100.0, duration_s=4.0)
    a = analyze(x, FS, B6205, nominal_rpm)
    assert a.decision.fault == "inner"
    assert a.lines["bpfi"].freq_hz == pytest.approx(ratio * fr, abs=0.3)
    assert a.features["shaft_hz_measured"] == pytest.approx(fr, rel=2e-3)


def test_feature_keys_are_the_documented_ones() -> None:
    a = analyze(impulse_train(FF.bpfo_hz), FS, B6205, RPM)
    assert tuple(a.features) == feature_names()
    for key in ("rms", "kurtosis", "crest_factor", "entropy", "centroid_hz", "shaft_hz_measured",
                "bpfo_amp", "bpfo_ratio", "bpfi_amp", "bpfi_ratio", "bsf_amp", "bsf_ratio"):
        assert key in a.features


def test_decision_rules_on_constructed_evidence() -> None:
    def evidence(shaft: Shaft = KNOWN, **fams: tuple[float, float]) -> Evidence:
        """Families as name=(log10 p, impact depth); the others far from standing out."""
        def one(name: str) -> FamilyEvidence:
            lp, depth = fams.get(name, (-0.5, 0.0))
            comb = Comb(name, 1.0, np.array([1.0]), np.ones(1), np.ones(1), 0.0, lp, 1.0)
            return FamilyEvidence(name, comb, lp, depth, 0)
        return Evidence(shaft, {n: one(n) for n in ("outer", "inner", "ball", "cage")}, FF)

    cfg = DiagnosticsConfig()
    call = lambda **kw: decide(evidence(**kw), cfg)  # noqa: E731
    assert call(outer=(-20, 1.2)).fault == "outer"
    assert call(outer=(-20, 1.2)).confidence > 0.99
    assert call(inner=(-8, 0.7)).fault == "inner"
    assert call(cage=(-6, 0.8)).fault == "ball"  # the cage carries the defective ball
    assert call(outer=(-2.9, 1.5)).fault == "none"  # p = 10^-2.9 > alpha: nothing stands out
    none = call(inner=(-9, 0.11))  # CWRU 97: a BPFI comb without impacts
    assert none.fault == "none" and "inner lines without impacts" in none.summary
    assert call(outer=(-10, 1.6), inner=(-30, 1.0)).fault == "outer"  # 1.6x deeper
    assert call(outer=(-10, 1.2), inner=(-30, 1.0)).fault == "inner"  # 20 decades more likely
    both = call(outer=(-10, 1.2), inner=(-10.5, 1.0))
    assert both.fault == "unknown" and both.family in ("outer", "inner")
    # shaft lines where the stated speed puts none, and the fault lines fit them better
    wrong = Shaft(False, 1.0, -1.0, wide_factor=4.0, wide_log10_p=-30.0)
    ev = evidence(shaft=wrong)
    ev.elsewhere = evidence(outer=(-40, 1.3)).families
    decision = decide(ev, cfg)
    assert decision.fault == "unknown" and decision.contradicted
    assert "4x" in decision.inputs and "outer lines fit that speed" in decision.inputs


# --- input checks ---------------------------------------------------------------------------------

@pytest.mark.parametrize("x, message", [
    (np.zeros((2, 24000)), "1-D"),
    (np.r_[np.ones(23999), np.nan], "NaN"),
    (np.ones(100), "too short"),
    (np.ones(24000), "constant"),
])
def test_bad_signals_raise_one_line(x: np.ndarray, message: str) -> None:
    with pytest.raises(ValueError, match=message) as info:
        analyze(x, FS, B6205, RPM)
    assert "\n" not in str(info.value)


def test_bad_config_raises() -> None:
    with pytest.raises(ValueError, match="family_slip"):
        DiagnosticsConfig(family_slip=0.0)
    with pytest.raises(ValueError, match="alpha"):
        DiagnosticsConfig(alpha=1.5)
    with pytest.raises(ValueError, match="band_hz"):
        DiagnosticsConfig(band_hz=(3000.0, 2000.0))


# --- rolling --------------------------------------------------------------------------------------

def _rolling(x: np.ndarray, chunk: int, **kw: object) -> tuple[RollingAnalyzer, list]:
    ra = RollingAnalyzer(FS, B6205, RPM, **kw)
    out = []
    for i in range(0, x.size, chunk):
        out += ra.push(x[i:i + chunk], first_sample=i)
    return ra, out


def test_rolling_equals_batch_whatever_the_chunking() -> None:
    x = impulse_train(FF.bpfi_hz, modulation_hz=FF.fr_hz, depth=0.8, duration_s=2.5)
    ra, a = _rolling(x, 1000)
    _, b = _rolling(x, 7777)
    assert len(a) == len(b) == 7  # 1 s window, 0.25 s hop, 2.5 s
    n = ra.window_samples
    for k, (ra_k, rb_k) in enumerate(zip(a, b)):
        end = n + k * ra.hop_samples
        assert ra_k.end_sample == end
        batch = analyze(x[end - n:end], FS, B6205, RPM, ra.config)
        for key, value in batch.features.items():
            assert ra_k.features[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
            assert rb_k.features[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
        assert ra_k.decision.fault == batch.decision.fault == "inner"


def test_rolling_gap_and_rate_change_restart_the_window() -> None:
    x = impulse_train(FF.bpfo_hz, duration_s=3.0)
    ra = RollingAnalyzer(FS, B6205, RPM)
    n = ra.window_samples
    assert len(ra.push(x[:n], first_sample=0)) == 1
    # a chunk that does not start where the last one ended: no result until a full new window
    assert ra.push(x[n + 3000:2 * n], first_sample=n + 3000) == []
    assert ra.gaps == 1
    assert len(ra.push(x[2 * n:2 * n + 3000], first_sample=2 * n)) == 1
    # a new sample rate: the window restarts at the new rate
    assert ra.push(np.zeros(100), fs_hz=24000.0) == []
    assert ra.gaps == 2 and ra.fs_hz == 24000.0 and ra.window_samples == 24000


def test_rolling_rejects_bad_chunks_and_carries_on() -> None:
    x = impulse_train(FF.bpfo_hz, duration_s=2.0)
    ra = RollingAnalyzer(FS, B6205, RPM)
    ra.push(x[:9000], first_sample=0)
    with pytest.raises(ValueError, match="NaN"):
        ra.push(np.full(100, np.nan), first_sample=9000)
    out = ra.push(x[9000:], first_sample=9000)
    assert [r.end_sample for r in out] == [12000, 15000, 18000, 21000, 24000]
    assert ra.gaps == 0


def test_rolling_update_keeps_the_hop_tiling() -> None:
    ra = RollingAnalyzer(25600.0, get_bearing("6206"), 1500.0)
    assert ra.hop_samples == 6400 and ra.window_samples == 25600
    assert ra.config.segment_s == pytest.approx(0.125)
    with pytest.raises(ValueError, match="whole number of hops"):
        RollingAnalyzer(FS, B6205, RPM, window_s=1.0, hop_s=0.3)


# --- real records (CWRU, 6205 at 1797 rpm, in g) -------------------------------------------------

CWRU = {"130": ("cwru_130_OR007at6_0_DE.npy", 12000.0, {"outer"}),
        "105": ("cwru_105_IR007_0_DE.npy", 12000.0, {"inner"}),
        "97": ("cwru_97_Normal_0_DE.npy", 48000.0, {"none"}),
        # a ball defect the literature judges not diagnosable: ball or none, never a race fault
        "118": ("cwru_118_B007_0_DE.npy", 12000.0, {"ball", "none"})}


@pytest.mark.parametrize("record", sorted(CWRU))
def test_cwru_records(cwru_dir, record: str) -> None:
    name, fs, expected = CWRU[record]
    x = np.load(cwru_dir / name)
    whole = analyze(x, fs, B6205, RPM)
    assert whole.decision.fault in expected
    # a race call: its comb's p far below alpha; none (97, 118: lines without impacts): how
    # far their impact depth stays below impact_depth (118's BPFO comb, a ball record's, is at
    # depth 0.36: not a confident none)
    if record == "118":
        assert whole.decision.confidence < 0.5
    else:
        assert whole.decision.confidence > (0.75 if record == "97" else 0.9)
    # every 1 s window of the monitor's stream agrees
    ra = RollingAnalyzer(fs, B6205, RPM, window_s=1.0, hop_s=0.5)
    calls = [a.decision.fault for a in ra.push(x)]
    assert len(calls) >= 8 and set(calls) <= expected


def test_cwru_ball_record_has_ball_pass_lines_without_the_depth_of_a_fault(cwru_dir) -> None:
    # what called record 118 an outer-race fault: a BPFO line far above its background over the
    # whole record, but carrying a small share of the band's power (impacts carry most of it)
    x = np.load(cwru_dir / CWRU["118"][0])
    a = analyze(x, 12000.0, B6205, RPM)
    assert a.lines["bpfo"].ratio > 6.0
    assert a.lines["bpfo"].depth < DiagnosticsConfig().impact_depth
    outer = analyze(np.load(cwru_dir / CWRU["130"][0]), 12000.0, B6205, RPM)
    assert outer.lines["bpfo"].depth > 2 * DiagnosticsConfig().impact_depth


def test_rolling_skips_a_constant_window() -> None:
    ra = RollingAnalyzer(FS, B6205, RPM)
    assert ra.push(np.zeros(int(FS))) == [] and ra.skipped == 1
    assert len(ra.push(impulse_train(FF.bpfo_hz, duration_s=1.0))) == 4


# --- the model's ball defect (self-consistency: records of the model this package simulates) -----

@pytest.mark.parametrize("rpm", [900.0, 1800.0])
def test_simulated_ball_defect_is_ball_not_a_race_fault(rpm: float) -> None:
    from bearing_ros.physics.batch import simulate_batch
    from bearing_ros.physics.model import Operating, make_model

    bearing, fs = get_bearing("6206"), 25600.0
    model = make_model(bearing, Operating(rpm=rpm, condition="ball", clearance_um=20.0))
    x = simulate_batch([model], 1.55, fs, noise_rms=1.0, seed=4)[0, 1, int(0.55 * fs):]
    a = analyze(x, fs, bearing, rpm)
    assert a.decision.fault == "ball" and a.decision.confidence > 0.9
    # the cage carries the defective ball through the load zone: bursts at FTF, whose comb
    # holds BPFO (its 9th harmonic); that BPFO line is the ball's, not an outer-race fault's
    assert a.lines["ftf"].depth > 1.0
    assert a.decision.family in ("ball", "cage")
