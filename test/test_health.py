"""Clearance estimate, calibration cache, health rules and the rolling monitor.

The inversion is checked on synthetic curves with known truth; the whole chain on records of the
6-DOF model whose seeds, start times and clearances (between the calibration's nodes) differ from
the calibration's.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from bearing_ros.analysis import calibration as cal
from bearing_ros.analysis import estimator, health_rules
from bearing_ros.analysis.calibration import store
from bearing_ros.analysis.diagnostics import feature_names
from bearing_ros.analysis.monitor import RollingMonitor
from bearing_ros.physics.bearing import get_bearing

from monitor_support import (FS, LOAD_N, NOISE_RMS, RPM, coarse_surface_calibrator, simulated,
                             coarse_calibrator)

B6206 = get_bearing("6206")
POINT = cal.OperatingPoint(B6206, RPM, LOAD_N, FS, noise_rms=NOISE_RMS)


# --- inversion on a synthetic bank --------------------------------------------------------------

def test_inversion_of_linear_curves_is_unbiased_and_covers() -> None:
    """One draw, linear curves: the posterior median is unbiased, the interval covers."""
    rng = np.random.default_rng(7)
    nodes = np.arange(0.0, 151.0, 10.0)
    slope = np.array([0.02, 0.3, -0.05, 0.001, -4.0])      # per um
    offset = np.array([1.0, 10.0, 8.0, 0.5, 1500.0])
    sigma = np.array([0.05, 0.6, 0.1, 0.004, 20.0])         # each alone resolves 2.5-5 um
    windows = offset + slope * nodes[None, :, None, None] + \
        sigma * rng.standard_normal((2, nodes.size, 30, 5))
    bank = cal.Bank.from_windows("outer", nodes, windows)
    mixture = cal.Mixture([(bank, 1.0, 1.0)], np.arange(0.0, 150.1, 1.0), 1, 0.6, 15.0)
    assert sum(mixture.weights_at(50.0).values()) == pytest.approx(1.0)
    errors, covered = [], 0
    for truth in rng.uniform(10, 90, 200):
        est = estimator.estimate_clearance(offset + slope * truth
                                           + sigma * rng.standard_normal(5), mixture)
        if math.isfinite(est.clearance_um):  # else the guard (best chi2 above 15): the bank's
            errors.append(est.clearance_um - truth)  # nodes are 10 um apart, and between two
            covered += est.low_um <= truth <= est.high_um  # a record looks like either node:
    assert len(errors) >= 160  # curves sharper than that spacing are refused in between (13 %)
    assert abs(np.mean(errors)) < 1.0
    assert np.std(errors) < 4.0
    assert covered / len(errors) >= 0.9


# --- calibration cache ----------------------------------------------------------------------------

def test_calibration_is_cached_in_memory_and_on_disk(tmp_path) -> None:
    settings = cal.CalibrationSettings(clearances_um=(0.0, 30.0, 60.0), draws=2)
    point = cal.OperatingPoint(B6206, RPM, LOAD_N, FS, window_s=0.25)
    first = cal.Calibrator(settings, store.DiskStore(tmp_path), surface=None)
    bank = first.bank(point, "outer")
    assert first.bank(point, "outer") is bank and first.simulations == 1
    files = list((tmp_path / "calibration").glob("*.npz"))
    assert len(files) == 1
    second = cal.Calibrator(settings, store.DiskStore(tmp_path), surface=None)
    assert second.ready(point, ("outer",)) and not second.ready(point, ("inner",))
    again = second.bank(point, "outer")
    assert second.simulations == 0
    np.testing.assert_array_equal(again.mu, bank.mu)
    other = cal.calibration_key(cal.OperatingPoint(B6206, RPM, 800.0, FS, window_s=0.25), "outer",
                                settings)
    assert other != cal.calibration_key(point, "outer", settings)


def test_processes_started_together_calibrate_a_point_once(tmp_path) -> None:
    """Two processes sharing the disk cache: one simulates the bank, the other waits and reads
    it."""
    script = (
        "import sys\n"
        "from bearing_ros.analysis import calibration as cal\n"
        "from bearing_ros.analysis.calibration import store\n"
        "from bearing_ros.physics.bearing import get_bearing\n"
        "settings = cal.CalibrationSettings(clearances_um=(0.0, 30.0, 60.0), draws=2)\n"
        f"point = cal.OperatingPoint(get_bearing('6206'), {RPM!r}, {LOAD_N!r}, {FS!r}, "
        "window_s=0.25)\n"
        "c = cal.Calibrator(settings, store.DiskStore(sys.argv[1]), surface=None)\n"
        "c.bank(point, 'outer')\n"
        "print(c.simulations)\n")
    procs = [subprocess.Popen([sys.executable, "-c", script, str(tmp_path)], stdout=subprocess.PIPE,
                              text=True) for _ in range(2)]
    counts = [int(p.communicate(timeout=300)[0].strip()) for p in procs]
    assert all(p.returncode == 0 for p in procs)
    assert sorted(counts) == [0, 1]


def test_cache_dir_is_the_user_cache_never_the_repo(monkeypatch, tmp_path) -> None:
    monkeypatch.delenv("BEARING_ROS_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert store.default_cache_dir() == tmp_path / "bearing_ros"
    monkeypatch.setenv("BEARING_ROS_CACHE", "")
    assert store.default_cache_dir() is None


# --- health rules ---------------------------------------------------------------------------------

# ISO 5753-1, 24 < d <= 30 mm (the 6206's 30 mm bore): C2 1-11, CN 5-20, C3 13-28, C4 23-41,
# C5 30-53 um.
@pytest.mark.parametrize("clearance, expected", [
    (0.0, "below C2"), (8.0, "C2/CN"), (15.0, "CN/C3"), (25.0, "C3/C4"), (45.0, "C5"),
    (60.0, "beyond C5"), (math.nan, "unknown")])
def test_iso_class(clearance: float, expected: str) -> None:
    assert health_rules.iso_class(clearance, B6206) == expected


@pytest.mark.parametrize("low, high, expected", [
    (40.0, 42.0, "C4/C5"), (31.0, 40.0, "C4/C5"), (45.0, 50.0, "C5"), (0.0, 93.5,
                                                                        "below C2 to beyond C5"),
    (12.0, 25.0, "CN to C4"), (55.0, 70.0, "beyond C5")])
def test_the_iso_class_of_an_interval_is_every_class_it_reaches(low, high, expected) -> None:
    """The demo printed "C4/C5" for 41 um [0, 93.5]: the interval, not the point, says which
    classes the bearing may be in."""
    assert health_rules.iso_class((low + high) / 2, B6206, low, high) == expected


@pytest.mark.parametrize("fault, confidence, clearance, level", [
    ("none", 0.99, 15.0, "OK"),
    ("none", 0.99, 25.0, "WARN"),      # above CN (20 um)
    ("none", 0.99, 60.0, "ERROR"),     # beyond C5 (53 um)
    ("outer", 0.95, 15.0, "ERROR"),
    ("inner", 0.5, 15.0, "WARN"),      # race fault, low confidence
    ("ball", 0.99, math.nan, "WARN"),
    ("unknown", 0.7, math.nan, "WARN"),
])
def test_health_rules(fault: str, confidence: float, clearance: float, level: str) -> None:
    assert health_rules.health_level(fault, confidence, clearance, B6206)[0] == level


@pytest.mark.parametrize("clearance, low, high, level, note", [
    (93.5, 0.0, 129.5, "OK", True),     # the healthy 60 um bearing: no alarm, a note
    (70.0, 55.0, 90.0, "ERROR", False),  # the whole interval beyond C5 (53 um)
    (40.0, 22.0, 60.0, "WARN", True),    # the whole interval above CN (20 um), reaching C5
    (25.0, 10.0, 40.0, "OK", False),
])
def test_the_clearance_level_follows_the_interval(clearance, low, high, level, note) -> None:
    got, reasons = health_rules.health_level("none", 0.99, clearance, B6206, low, high)
    assert got == level
    assert any("may be beyond C5" in r for r in reasons) == note


# --- the whole chain on simulated records ---------------------------------------------------------

@pytest.mark.parametrize("condition, clearance", [
    ("outer", 17.5), ("outer", 62.5), ("inner", 17.5), ("inner", 62.5),
    ("normal", 12.5), ("normal", 62.5)])
def test_simulated_records(condition: str, clearance: float) -> None:
    x = simulated(condition, clearance)
    analysis, report = estimator.assess_record(x, FS, B6206, RPM, LOAD_N, noise_rms=NOISE_RMS,
                                       calibrator=coarse_calibrator())
    assert report.fault == {"normal": "none"}.get(condition, condition)
    if condition != "normal":
        assert report.fault_confidence > 0.8 and report.health == "ERROR"
        # judged over the rig prior (gain, damping, mass, load, spall width): honest, not tight
        # (bearing-ros bench-monitor --carry measures it)
        assert report.clearance_um_low <= clearance <= report.clearance_um_high
        assert report.clearance_um_high - report.clearance_um_low < 150.0  # not the whole range
        assert report.spall_width_mm_low <= 0.8 <= report.spall_width_mm_high
    else:  # the healthy estimate is coarse; it must still be a finite, ordered interval
        assert report.clearance_um_low <= report.clearance_um <= report.clearance_um_high


def test_varying_compliance_is_not_an_outer_race_fault() -> None:
    # a healthy bearing at 62.5 um shows ball-pass lines; the healthy model explains them
    _, report = estimator.assess_record(simulated("normal", 62.5), FS, B6206, RPM, LOAD_N,
                                noise_rms=NOISE_RMS, calibrator=coarse_calibrator())
    assert report.line_fault in ("outer", "unknown")
    assert report.fault == "none"
    assert any("varying compliance" in r for r in report.reasons)


def test_report_json_has_the_documented_fields() -> None:
    _, report = estimator.assess_record(simulated("inner", 17.5), FS, B6206, RPM, LOAD_N,
                                noise_rms=NOISE_RMS, calibrator=coarse_calibrator(),
                                use_model=False)
    data = report.to_dict()
    assert tuple(data) == estimator.REPORT_FIELDS
    assert tuple(data["features"]) == feature_names()
    assert data["fault"] == "inner" and data["clearance_um"] is None
    assert data["iso_class"] == "unknown"
    json.dumps(data, allow_nan=False)


def test_rolling_monitor_follows_the_stream() -> None:
    x = simulated("outer", 37.5)
    monitor = RollingMonitor(FS, "6206", RPM, LOAD_N, noise_rms=NOISE_RMS,
                               calibrator=coarse_calibrator())
    reports = []
    for i in range(0, x.size, 2560):  # 0.1 s chunks, as the simulator node sends them
        reports += monitor.push(x[i:i + 2560], first_sample=i).reports
    assert [r.end_sample for r in reports] == [25600 + k * 6400 for k in range(5)]
    for r in reports:
        assert r.fault == "outer"
        assert r.clearance_um_low <= 37.5 <= r.clearance_um_high
    with pytest.raises(ValueError, match="cannot change"):
        monitor.set_operating(clearance_um=10.0)
    monitor.set_operating(rpm=1600.0)  # a new speed restarts the window
    assert monitor.push(x[:6400]).reports == []
    assert monitor.point.rpm == 1600.0


def test_a_live_load_change_is_followed_without_a_gap() -> None:
    """After ``set_operating(load_n=...)`` the windows that still hold samples of the old load
    get no clearance; the first window wholly after the change is judged at the new load from
    the surface (nothing simulated)."""
    x = simulated("outer", 37.5, 3.0)
    monitor = RollingMonitor(FS, "6206", RPM, LOAD_N, noise_rms=NOISE_RMS,
                             calibrator=coarse_surface_calibrator())
    before = monitor.push(x[:25600]).reports
    assert len(before) == 1 and before[0].clearance_um_low <= 37.5
    monitor.set_operating(load_n=2400.0)
    after = monitor.push(x[25600:]).reports
    straddling = [r for r in after if r.end_sample - 25600 < 25600]
    clear = [r for r in after if r.end_sample - 25600 >= 25600]
    assert straddling and all(math.isnan(r.clearance_um) for r in straddling)
    assert all("change of the operating point" in " ".join(r.reasons) for r in straddling)
    assert clear and clear[0].end_sample - 25600 <= 2 * 25600  # within 2 windows
    assert math.isfinite(clear[0].clearance_um)
    assert monitor.calibrator.simulations == 0


@pytest.mark.slow
def test_healthy_records_over_the_datasets_ranges() -> None:
    """Issue 20: healthy records at 900-1800 rpm, 800-3200 N and 0-100 um with the default
    calibration (the model's own rig: a self-consistency check): none called a fault (the
    target is <= 1 %; the lines alone call some, which the varying-compliance check tells)."""
    from bearing_ros.bench.monitor import run_healthy

    summary = run_healthy(B6206, cal.Calibrator(store=store.open_store()))
    assert summary["normal_cases"] == 36
    assert summary["false_alarms"] == 0, summary["fault_wrong"]


@pytest.mark.slow
def test_accuracy_grid() -> None:
    """The self-consistency grid with the default calibration (minutes, banks made on demand:
    the grid's noise is not the surface's): every fault right, >= 95 % of true values inside
    the interval. (The MAE is the rig prior's: 20-30 um, bearing-ros bench-monitor --carry.)"""
    from bearing_ros.bench.monitor import run_grid

    summary = run_grid(B6206, cal.Calibrator(store=store.open_store()))
    assert summary["fault_accuracy"] == 1.0, summary["fault_wrong"]
    for condition in ("outer", "inner"):
        assert summary[f"coverage_{condition}"] >= 0.95
