"""Issue 20's fault decision: the statistics of the comb test in closed form, the false-alarm rate
on noise, the input check (a stated sample rate or speed the signal contradicts) and the turn-1
records at the stated speed and +/-3 %."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from bearing_ros.analysis.diagnostics import analyze
from bearing_ros.analysis.lines import LN2, LineField, chi2_log10_tail, families, normalised
from bearing_ros.physics.bearing import fault_frequencies, get_bearing

B6205 = get_bearing("6205")
RPM = 1797.0


@pytest.mark.parametrize("dof", [2, 4, 10, 16, 40])
def test_chi2_tail_is_scipys(dof: int) -> None:
    for x in (0.1, 1.0, 5.0, 30.0, 200.0, 600.0):
        expected = stats.chi2.logsf(x, dof) / math.log(10)
        assert chi2_log10_tail(x, dof) == pytest.approx(expected, rel=1e-9, abs=1e-12)
    assert chi2_log10_tail(0.0, dof) == 0.0
    # where scipy's tail underflows (-inf) the closed form goes on
    far = chi2_log10_tail(5000.0, dof)
    assert math.isfinite(far) and far < chi2_log10_tail(600.0, dof) - 900


def test_normalised_power_of_gaussian_noise_is_exp1() -> None:
    rng = np.random.default_rng(20)
    x = rng.standard_normal(2 ** 17)
    p = np.abs(np.fft.rfft(x)) ** 2
    q = normalised(p[1:-1], 400)
    assert q.mean() == pytest.approx(1.0, abs=0.03)  # the median of Exp(1) is ln 2
    for t, rel in ((1.0, 0.05), (3.0, 0.08), (6.0, 0.3)):  # (the running median's own error
        assert (q > t).mean() == pytest.approx(math.exp(-t), rel=rel)  # fattens the far tail)
    assert LN2 == pytest.approx(math.log(2))


def test_line_population_threshold_scale_and_tail_row_by_row() -> None:
    """The rows' populations, made at once, are each row's own: the threshold is the (k+1)-th
    largest line, the scale the median excess of the top k over ln 2 (k even in one row, odd in
    the other), the tail the empirical share and beyond the threshold the exponential; in a row
    of zeros every bin is a line (the share of lines at least 0 is 1)."""
    rng = np.random.default_rng(23)
    q = rng.exponential(size=(3, 4000))
    q[1, 1000:2500] *= 4.0
    q[2] = 0.0
    masked = np.zeros(4000, dtype=bool)
    masked[::9] = True
    field = LineField(q, 1.0, 20.0, 3400.0, masked)
    qm = np.where(masked, 0.0, q)
    parities = set()
    for b in range(2):
        seg = qm[b, field.lo - 1:field.ends[b] + 1]
        vals = seg[1:-1]
        s = np.sort(vals[(vals >= seg[:-2]) & (vals >= seg[2:])])
        k = min(max(5, round(0.01 * s.size)), s.size - 1)
        parities.add(k % 2)
        assert field.q_t[b] == s[-k - 1]
        assert field.beta[b] == max(1.0, float(np.median(s[-k:] - s[-k - 1])) / LN2)
        probe = np.array([0.0, s[s.size // 2], s[-k - 1], s[-1], 2 * s[-1]])
        emp = np.maximum(s.size - np.searchsorted(s, probe), 1) / (field.ends[b] - field.lo)
        pot = k / (field.ends[b] - field.lo) * np.exp(-(probe - s[-k - 1]) / field.beta[b])
        want = np.where(probe > s[-k - 1], np.minimum(pot, emp), emp)
        got = field.tail(np.array([probe, probe, probe]))[b]
        assert np.array_equal(got, want)
    assert parities == {0, 1}
    assert np.array_equal(field.tail(np.zeros((3, 2)))[2], np.ones(2))


def test_comb_false_alarms_on_exp1_spectra_stay_below_their_level() -> None:
    rng = np.random.default_rng(21)
    nom = fault_frequencies(B6205, RPM)
    fam = families(nom)["outer"]
    df, n = 0.25, 8000
    hits = 0
    trials = 300
    for _ in range(trials):
        q = rng.exponential(size=n)
        field = LineField(q, df, 0.5 * nom.bpfo_hz, 3 * 8 * nom.bpfo_hz)
        c = field.comb("outer", fam.multiples, fam.f0_hz, 0.935, 1.065, odd_tail=0.01,
                       index=fam.h)[0]
        hits += c.log10_p <= math.log10(0.05)
    assert hits / trials <= 0.05 + 3 * math.sqrt(0.05 * 0.95 / trials)


def test_no_fault_call_on_gaussian_noise_windows() -> None:
    rng = np.random.default_rng(22)
    calls = [analyze(rng.standard_normal(12000), 12000.0, B6205, RPM).decision.fault
             for _ in range(30)]
    # alpha = 1e-3 per judgement: 30 windows expect 0.03 false alarms
    assert sum(c != "none" for c in calls) <= 1, calls


# --- real records ---------------------------------------------------------------------------------

TURN1 = {"130": ("cwru_130_OR007at6_0_DE.npy", 12000.0, {"outer"}),
         "105": ("cwru_105_IR007_0_DE.npy", 12000.0, {"inner"}),
         "97": ("cwru_97_Normal_0_DE.npy", 48000.0, {"none"}),
         "118": ("cwru_118_B007_0_DE.npy", 12000.0, {"none", "ball"})}  # not a race fault


@pytest.mark.parametrize("record", sorted(TURN1))
@pytest.mark.parametrize("factor", [1.0, 1.03, 0.97])
def test_turn1_records_keep_their_call_at_the_stated_speed_and_3_percent_off(
        cwru_dir, record: str, factor: float) -> None:
    name, fs, expected = TURN1[record]
    d = analyze(np.load(cwru_dir / name), fs, B6205, RPM * factor).decision
    assert d.fault in expected, d.summary
    assert d.inputs == "ok" and d.speed_measured  # CWRU's shaft lines are there
    # the measured speed is the record's, whatever was stated (CWRU runs 0.1 % off)
    assert d.speed_factor * factor == pytest.approx(0.999, abs=0.003)


@pytest.mark.parametrize("record, fs, factor, fault, why", [
    ("130", 48000.0, 1.0, "unknown", "at 4x it"),
    ("130", 24000.0, 1.0, "unknown", "at 2x it; outer lines fit that speed"),
    ("130", 12000.0, 1.1, "unknown", "at 0.908x it"),
    ("130", 12000.0, 0.9, "unknown", "at 1.11x it"),
    ("130", 12000.0, 1.5, "unknown", "at 0.666x it"),
    ("105", 48000.0, 1.0, "unknown", "at 4x it"),
    ("105", 12000.0, 1.2, "unknown", "at 0.833x it"),
    ("97", 12000.0, 1.0, "none", ""),  # a healthy record: no family at either speed
])
def test_a_sample_rate_or_speed_the_signal_contradicts_is_reported(
        cwru_dir, record: str, fs: float, factor: float, fault: str, why: str) -> None:
    name = TURN1[record][0]
    d = analyze(np.load(cwru_dir / name), fs, B6205, RPM * factor).decision
    assert d.fault == fault, (d.inputs, d.summary)
    if why:
        assert d.contradicted and why in d.inputs, d.inputs
        assert "check the sample rate and the speed" in d.inputs
    else:
        assert not d.contradicted
