"""The nuisance-aware clearance estimate (issue 11): what the rig may be off in widens the
interval instead of moving a tight one; the fault call does not see the sensor gain; the spall
width is estimated with the clearance; curves keep their nuisance columns in the store."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bearing_ros.analysis import calibration as cal
from bearing_ros.analysis import estimator
from bearing_ros.analysis.calibration import store
from bearing_ros.physics.bearing import get_bearing
from bearing_ros.physics.model import Operating, make_model
from bearing_ros.physics.rig import noise_generator, sensor_output

from monitor_support import (FS, LOAD_N, NOISE_RMS, RPM, simulated, small_calibrator,
                             stated_width_calibrator)

B6206 = get_bearing("6206")


def _features(vector: np.ndarray) -> dict[str, float]:
    out = dict(zip(cal.CLEARANCE_INDICATORS, (float(v) for v in vector)))
    out["rms"] = math.exp(out["rms"])
    return out


def test_a_nuisance_column_widens_the_interval_to_cover_a_shifted_window() -> None:
    """Synthetic linear curves; a nuisance moves every indicator the way +20 um would. A window
    of the nuisance at +2 sigma and 40 um: a tight wrong interval without the column, the truth
    inside with it."""
    rng = np.random.default_rng(3)
    nodes = np.arange(0.0, 101.0, 5.0)
    slope = np.array([0.02, 0.3, -0.05, 0.001, -4.0])
    offset = np.array([1.0, 10.0, 8.0, 0.5, 1500.0])
    sigma = np.array([0.05, 0.6, 0.1, 0.004, 20.0])
    windows = offset + slope * nodes[:, None, None] + sigma * rng.standard_normal((21, 30, 5))
    column = np.tile((10.0 * slope)[None, :, None], (21, 1, 1))  # per sigma: 10 um's worth
    plain = cal.Curve.from_windows("outer", nodes, windows, 0.5)
    aware = cal.Curve.from_windows("outer", nodes, windows, 0.5, column, ("x+",))
    window = _features(offset + slope * 40.0 + 2 * column[0, :, 0])
    tight = estimator.estimate_clearance(window, plain)
    honest = estimator.estimate_clearance(window, aware)
    assert not tight.low_um <= 40.0 <= tight.high_um
    assert honest.low_um <= 40.0 <= honest.high_um
    assert honest.high_um - honest.low_um > tight.high_um - tight.low_um


def test_curves_keep_their_nuisance_columns_in_the_store(tmp_path) -> None:
    settings = cal.CalibrationSettings(clearances_um=(0.0, 30.0, 60.0), windows=2,
                                       nuisances=(cal.Nuisance("load_n", 1.1),))
    point = cal.OperatingPoint(B6206, RPM, LOAD_N, FS, window_s=0.25)
    curve = cal.Calibrator(settings, store.DiskStore(tmp_path)).curve(point, "outer")
    assert curve.nuisances == ("load_n+", "load_n-") and curve.fine_jac.shape[2] == 2
    assert np.abs(curve.fine_jac).max() > 0
    again = cal.Calibrator(settings, store.DiskStore(tmp_path))
    loaded = again.curve(point, "outer")
    assert again.simulations == 0
    np.testing.assert_array_equal(loaded.fine_jac, curve.fine_jac)
    features = _features(curve.fine_mean[40])
    for a, b in zip(loaded.cost(features, True), curve.cost(features, True)):
        np.testing.assert_allclose(a, b)
    bare = cal.calibration_key(point, "outer", cal.CalibrationSettings(nuisances=()))
    assert bare != cal.calibration_key(point, "outer", cal.CalibrationSettings())


def _record(model, gain: float, seed: int) -> np.ndarray:
    """Y of ``gain * a + noise`` (the project's sensor), 2 s after 0.6 s."""
    from bearing_ros.physics.integrator import simulate

    a = simulate(model, 2.6, FS, seed=seed)[1, int(0.6 * FS):]
    return sensor_output(a, gain, NOISE_RMS, noise_generator(seed))


@pytest.mark.parametrize("condition, clearance", [("outer", 27.5), ("inner", 47.5),
                                                  ("normal", 62.5)])
def test_the_fault_call_does_not_see_the_gain(condition, clearance) -> None:
    model = make_model("6206", Operating(condition=condition, clearance_um=clearance))
    reports = [estimator.assess_record(_record(model, gain, 21), FS, B6206, RPM, LOAD_N,
                                       noise_rms=NOISE_RMS, calibrator=small_calibrator())[1]
               for gain in (1.0, 0.5, 2.0)]
    assert [r.fault for r in reports] == [{"normal": "none"}.get(condition, condition)] * 3
    # the gain is unknown by default: the clearance comes from gain-free indicators alone
    if condition != "normal":
        for r in reports:
            assert not math.isfinite(r.clearance_um) or \
                r.clearance_um_low <= clearance <= r.clearance_um_high
    assert reports[0].weights["rms"] == 0.0
    assert sum(reports[0].weights.values()) == pytest.approx(1.0)


def test_the_clearance_without_noise_does_not_see_the_gain() -> None:
    x = simulated("outer", 27.5)  # gain x (acceleration + noise): every indicator but rms alike
    reports = [estimator.assess_record(gain * x, FS, B6206, RPM, LOAD_N, noise_rms=NOISE_RMS,
                                       calibrator=small_calibrator())[1] for gain in (0.5, 2.0)]
    assert reports[0].clearance_um == reports[1].clearance_um
    assert reports[0].clearance_um_high == reports[1].clearance_um_high


def test_the_issue_cases_are_honest() -> None:
    """The issue's records (true 30 um outer race): a sensor 10 % low or high, doubled housing
    damping; today's estimate was 2.5 [0, 11], 63 [48, 79.5], 12.5 [10, 15.5] um."""
    bearing = get_bearing("6206")
    base = make_model(bearing, Operating(condition="outer", clearance_um=30.0))
    s = base.structure
    damped = make_model(bearing, base.operating,
                        type(s)(**{**s.__dict__,
                                   "housing_damping_ns_per_m": 2 * s.housing_damping_ns_per_m}))
    for model, gain in ((base, 0.9), (base, 1.1), (damped, 1.0)):
        x = _record(model, gain, 5)
        _, report = estimator.assess_record(x, FS, bearing, RPM, LOAD_N, noise_rms=NOISE_RMS,
                                            calibrator=small_calibrator())
        assert report.fault == "outer"
        assert not math.isfinite(report.clearance_um) or \
            report.clearance_um_low <= 30.0 <= report.clearance_um_high


def test_the_spall_width_is_estimated_with_the_clearance() -> None:
    """A 1.0 mm spall where 0.8 mm is stated (1.0 mm is one of the test calibration's widths)."""
    from bearing_ros.physics.integrator import simulate

    model = make_model("6206", Operating(condition="outer", clearance_um=37.5,
                                         defect_width_mm=1.0))
    x = simulate(model, 2.6, FS, noise_rms=NOISE_RMS, seed=12)[1, int(0.6 * FS):]
    _, report = estimator.assess_record(x, FS, B6206, RPM, LOAD_N, noise_rms=NOISE_RMS,
                                        calibrator=small_calibrator())
    assert report.spall_width_mm_low <= 1.0 <= report.spall_width_mm_high
    assert abs(report.spall_width_mm - 1.0) <= 0.1
    assert report.spall_width_mm_high - report.spall_width_mm_low <= 0.3  # of 0.8 searched
    assert report.clearance_um_low <= 37.5 <= report.clearance_um_high
    assert report.to_dict()["spall_width_mm"] == report.spall_width_mm


def test_the_surface_searches_the_widths_around_the_stated_one() -> None:
    point = cal.OperatingPoint(B6206, RPM, LOAD_N, FS, defect_width_mm=0.3,
                               noise_rms=NOISE_RMS)
    calibrator = cal.Calibrator()  # the default offsets: every 0.1 mm to +/-0.4 mm
    assert calibrator.widths_mm(point, "outer") == pytest.approx([0.1, 0.2, 0.3, 0.4, 0.5,
                                                                   0.6, 0.7])
    assert calibrator.widths_mm(point, "normal") == []


def test_the_mismatch_grid_plan_and_summary() -> None:
    from bearing_ros.bench import monitor as bench

    truths = bench.mismatch_truths(combined=3)
    groups = [g for g, _ in truths]
    assert groups[0] == "self_consistent" and groups.count("combined") == 3
    assert sum(g == "sensor_gain" for g in groups) == len(bench.MISMATCH_AXES["sensor_gain"])
    for _, truth in truths:
        assert set(truth) == set(bench.NOMINAL_TRUTH)
        for axis, (low, high, _) in bench.MISMATCH_RANGES.items():
            assert low <= truth[axis] <= high
    assert all(c % 5 for c in bench.MISMATCH_CLEARANCE_UM)  # off the 5 um nodes
    row = dict(condition="outer", clearance_um=30.0, truth=(("defect_width_mm", 0.7),),
               group="x", fault="outer", model_fit=1.0)
    cases = [bench.MismatchCase(**row, estimate_um=e, low_um=lo, high_um=hi, width_mm=w)
             for e, lo, hi, w in ((31.0, 20.0, 40.0, 0.75), (*(math.nan,) * 3, 0.7),
                                  (60.0, 50.0, 70.0, 1.0))]
    summary = bench.mismatch_summary(cases)
    assert summary["honest"] == pytest.approx(2 / 3) and summary["answered"] == pytest.approx(2 / 3)
    assert summary["mae_um"] == pytest.approx(15.5) and summary["interval_width_um"] == 20.0
    assert summary["spall_mae_mm"] == pytest.approx(0.175)
    assert summary["spall_within_0.1mm"] == pytest.approx(0.5)


@pytest.mark.slow
def test_mismatch_grid() -> None:
    """The issue-11 grid with the default calibration (minutes), the issue's targets: honest in
    >= 95 % of cases without and with a baseline; where only the gain is off by <= 10 %, >= 80 %
    answered with MAE <= 8 um without one; with a baseline of the same rig >= 80 % answered,
    MAE <= 5 um and the spall width within 0.1 mm (on average, and in >= 90 % of the answered).
    """
    from bearing_ros.bench.monitor import run_mismatch

    result = run_mismatch(B6206, cal.Calibrator(store=store.open_store()))
    without, with_ = result["groups_without_baseline"], result["groups_with_baseline"]
    assert without["all"]["honest"] >= 0.95 and with_["all"]["honest"] >= 0.95
    assert without["gain_within_10pct"]["answered"] >= 0.8
    assert without["gain_within_10pct"]["mae_um"] <= 8.0
    assert with_["all"]["answered"] >= 0.8 and with_["all"]["mae_um"] <= 5.0
    assert with_["all"]["spall_mae_mm"] <= 0.1 and with_["all"]["spall_within_0.1mm"] >= 0.9


@pytest.mark.slow  # a real record's own calibration point (30 s at load 7)
def test_a_real_outer_race_fault_is_not_explained_by_varying_compliance(cwru_dir) -> None:
    """CWRU record 130 (outer race, a rig the model does not describe): the healthy curve,
    marginalised over the nuisances, must not turn its call into "none" (it did with the
    healthy-fit bound of 25), and no clearance is consistent with it."""
    x = np.load(cwru_dir / "cwru_130_OR007at6_0_DE.npy") * 9.80665
    _, report = estimator.assess_record(x, 12000.0, get_bearing("6205"), 1797.0,
                                        calibrator=stated_width_calibrator())
    assert report.fault == "outer" and report.fault_confidence > 0.9
    assert not math.isfinite(report.clearance_um)
