"""Baseline calibration (issue 11): a record of the rig at a known clearance carries the rig's
gain and transfer to later records of it, so their clearance is estimated relative to it.

The rig of these tests is not the model: its sensor reads 30 % high and its housing damping is
1.5 times the paper's, so every check here compares with what the estimator did not calibrate.
"""

from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np
import pytest

from bearing_ros.analysis import estimator
from bearing_ros.analysis.monitor import RollingMonitor
from bearing_ros.physics.bearing import get_bearing
from bearing_ros.physics.model import Operating, Structure, make_model
from bearing_ros.physics.rig import noise_generator, sensor_output

from monitor_support import FS, LOAD_N, NOISE_RMS, RPM, coarse_calibrator, default_calibrator

B6206 = get_bearing("6206")
GAIN = 1.3
RIG = replace(Structure(), housing_damping_ns_per_m=1.5 * Structure().housing_damping_ns_per_m)


def rig_record(condition: str, clearance_um: float, seed: int, duration_s: float = 2.0
               ) -> np.ndarray:
    """Y of ``GAIN * a + noise`` of the rig, after 0.6 s of settling."""
    from bearing_ros.physics.integrator import simulate

    model = make_model(B6206, Operating(condition=condition, clearance_um=clearance_um), RIG)
    a = simulate(model, duration_s + 0.6, FS, seed=seed)[1, int(0.6 * FS):]
    return sensor_output(a, GAIN, NOISE_RMS, noise_generator(seed))


def judge(x: np.ndarray, calibrator=None, **kwargs) -> estimator.HealthReport:
    """The report on ``x`` at the default point, with :func:`coarse_calibrator` unless told."""
    return estimator.assess_record(x, FS, B6206, RPM, LOAD_N, noise_rms=NOISE_RMS,
                                   calibrator=calibrator or coarse_calibrator(), **kwargs)[1]


def width(report: estimator.HealthReport) -> float:
    return report.clearance_um_high - report.clearance_um_low


@pytest.mark.parametrize("condition, truth", [("outer", 47.5), ("inner", 67.5)])
def test_a_baseline_of_the_same_rig_weights_the_draws_and_stays_honest(condition,
                                                                       truth) -> None:
    """A faulty baseline singles out the draws that explain it (the spall width and the gain
    mostly); a later record judged with those weights is honest and no wider than without."""
    baseline = judge(rig_record(condition, 12.5, 31), baseline_clearance_um=12.5).baseline
    assert baseline is not None and baseline.condition == condition
    assert baseline.ess < 0.5 * baseline.weights.size  # it identifies something
    assert baseline.weights.sum() == pytest.approx(1.0)
    assert abs(baseline.width_mm - Operating.defect_width_mm) <= 0.15
    alone, relative = judge(rig_record(condition, truth, 32)), \
        judge(rig_record(condition, truth, 32), baseline=baseline)
    assert relative.clearance_um_low <= truth <= relative.clearance_um_high
    assert width(relative) <= width(alone) + 1.0
    assert relative.fault == alone.fault == condition  # the fault call does not change


@pytest.mark.slow  # the default settings' 32 draws (see monitor_support)
def test_a_baseline_from_an_iso_class_is_less_sure_than_a_measured_one() -> None:
    x, calibrator = rig_record("outer", 12.5, 31), default_calibrator()
    clearance, sd = estimator.class_clearance("CN", B6206)
    assert (clearance, sd) == pytest.approx((12.5, 15.0 / math.sqrt(12)))
    measured = judge(x, calibrator, baseline_clearance_um=12.5).baseline
    assumed = judge(x, calibrator, baseline_clearance_um=clearance,
                    baseline_clearance_sd_um=sd).baseline
    assert assumed.ess >= measured.ess - 1e-9
    loose = judge(rig_record("outer", 47.5, 32), calibrator, baseline=assumed)
    assert loose.clearance_um_low <= 47.5 <= loose.clearance_um_high


def test_a_baseline_carries_to_another_condition_and_point_but_not_another_rig() -> None:
    """The draws are the same at every point and condition: a healthy baseline weights the
    draws of an outer-race record at another load too; a baseline of another rig (other draws)
    is not used, with a note."""
    baseline = judge(rig_record("normal", 20.0, 31), baseline_clearance_um=20.0).baseline
    outer = rig_record("outer", 47.5, 32)
    report = judge(outer, baseline=baseline)
    assert not any("without it" in r for r in report.reasons) or \
        any("outside the interval" in r for r in report.reasons)
    assert report.clearance_um_low <= 47.5 <= report.clearance_um_high
    other = replace(baseline, draws_key="another rig")
    assert not other.applies_at(small_point(), coarse_calibrator().settings)
    assert baseline.applies_at(small_point(), coarse_calibrator().settings)
    assert baseline.applies_at(replace(small_point(), load_n=800.0, rpm=1200.0),
                               coarse_calibrator().settings)
    elsewhere = judge(outer, baseline=other)
    assert elsewhere.clearance_um == judge(outer).clearance_um
    assert any("another rig" in r for r in elsewhere.reasons)


@pytest.mark.parametrize("clearance, error", [
    (400.0, "outside the calibrated range"), (-1.0, "non-negative"), (math.nan, "finite")])
def test_a_baseline_that_cannot_be_one_is_refused_in_one_line(clearance, error) -> None:
    with pytest.raises(ValueError, match=error):
        judge(rig_record("outer", 12.5, 31), baseline_clearance_um=clearance)


def test_a_ball_fault_gets_an_honest_clearance() -> None:
    """Ball faults have banks like the races (``BANKED_CONDITIONS``): a ball record of this rig
    off the model (gain, housing damping) is judged with an interval that holds its clearance
    (the model's own records: a self-consistency check)."""
    report = judge(rig_record("ball", 47.5, 33))
    assert report.fault == "ball", report.reasons
    assert report.clearance_um_low <= 47.5 <= report.clearance_um_high, report
    assert report.clearance_um_high - report.clearance_um_low < 150.0  # it says something


def test_a_ball_fault_cannot_be_a_baseline() -> None:
    report = judge(rig_record("outer", 12.5, 31))
    ball = replace(report, fault="ball")
    with pytest.raises(ValueError, match="judged ball"):
        estimator.fit_baseline(ball, report.features, small_point(), coarse_calibrator(), 12.5)


def small_point():
    """The operating point ``judge`` takes its records at."""
    return estimator.OperatingPoint(B6206, RPM, LOAD_N, FS, noise_rms=NOISE_RMS)


@pytest.mark.parametrize("text, expected", [
    ("12.5", (12.5, 0.0, "measured")), (" CN ", (12.5, 15.0 / math.sqrt(12), "ISO class CN "
                                                                            "assumed")),
    ("", None)])
def test_a_baseline_is_given_as_a_clearance_or_a_class(text, expected) -> None:
    got = estimator.baseline_clearance(text, B6206)
    if expected is None:
        assert got is None
    else:
        assert got[:2] == pytest.approx(expected[:2]) and got[2] == expected[2]


@pytest.mark.parametrize("text, error", [("C9", "no ISO class 'C9'"), ("-3", "non-negative"),
                                         ("nan", "finite"), ("big", "no ISO class")])
def test_a_bad_baseline_text_is_refused(text, error) -> None:
    with pytest.raises(ValueError, match=error):
        estimator.baseline_clearance(text, B6206)
    with pytest.raises(ValueError, match="needs the bearing"):
        estimator.baseline_clearance("CN", None)


def test_the_monitor_marks_the_next_window_and_keeps_the_old_baseline_on_refusal() -> None:
    monitor = RollingMonitor(FS, B6206, RPM, LOAD_N, 1.0, 0.5, noise_rms=NOISE_RMS,
                             calibrator=coarse_calibrator(), structure=Structure())
    monitor.mark_baseline(12.5, source="measured")
    pushed = monitor.push(rig_record("outer", 12.5, 31, duration_s=1.0))
    first = pushed.reports
    assert len(first) == 1 and first[0].baseline is not None
    assert any(r.startswith("baseline set (measured): 12.5 um, outer") for r in first[0].reasons)
    kept = monitor.baseline
    assert pushed.changes and pushed.changes[-1].startswith("baseline set")
    assert not pushed.notices
    monitor.mark_baseline(400.0)  # beyond the calibration: the model refuses that window
    worn = rig_record("outer", 47.5, 32, duration_s=2.0)  # later: a stream of its own
    pushed = monitor.push(worn[:int(FS)], first_sample=int(100 * FS))
    refused = pushed.reports
    assert any(r.startswith("baseline refused") for r in refused[0].reasons)
    assert pushed.notices and pushed.notices[-1].startswith("baseline refused")
    assert not pushed.changes
    assert monitor.baseline is kept
    later = monitor.push(worn[int(FS):], first_sample=int(101 * FS)).reports
    assert later and all(r.baseline is None for r in later)  # only the marked window carries it
    for r in later:  # relative to the baseline: honest (research issue 22: a baseline at 1 m/s^2
        # of noise singles out few rig draws, so the interval stays about as wide as without)
        assert math.isnan(r.clearance_um) or r.clearance_um_low <= 47.5 <= r.clearance_um_high
    with pytest.raises(ValueError):
        monitor.mark_baseline(math.inf)
    monitor.drop_baseline()
    assert monitor.baseline is None


def test_the_stream_core_marks_the_baseline_and_names_it_in_every_later_update() -> None:
    """``StreamMonitor.set_baseline`` as the node calls it: a class with no bearing known yet (no
    metadata, no fallback) is refused; a number marks the first judged window, the change says
    so, later updates name the baseline; ``""`` drops it."""
    from bearing_ros.analysis.status import Events
    from bearing_ros.analysis.stream_facts import MonitorSettings, StreamFacts
    from bearing_ros.analysis.stream_monitor import StreamMonitor
    from bearing_ros.io.stream import Chunk

    with pytest.raises(ValueError, match="needs the bearing"):
        StreamMonitor().set_baseline("CN")
    monitor = StreamMonitor(MonitorSettings(hop_s=0.5), coarse_calibrator(),
                            fallback=StreamFacts(FS, B6206, RPM, LOAD_N, NOISE_RMS))
    monitor.set_baseline("12.5")
    x = rig_record("outer", 12.5, 31, duration_s=1.5)
    n = int(0.1 * FS)
    events = Events()
    for k in range(x.size // n):
        monitor.arrived()
        events += monitor.chunk(Chunk(k * n, k, np.vstack([x[k * n:(k + 1) * n]] * 2)))
    updates = events.updates
    assert len(updates) == 2
    assert updates[0].report.baseline is not None and updates[1].report.baseline is None
    assert all(u.baseline.startswith("12.5 um, outer") for u in updates)
    assert any(line.startswith("baseline set (measured)") for line in events.changes)
    assert not events.notices  # a baseline set is no trouble
    monitor.set_baseline("")
    assert monitor.baseline is None


def test_analyze_takes_a_baseline_record_or_log_for_a_record_and_a_log(tmp_path, capsys,
                                                                   monkeypatch) -> None:
    """``bearing-ros analyze FILE --baseline BASE --baseline-clearance-um C`` (or an ISO class),
    in-process with the coarse calibration: a record and a log of the worn rig, each estimated
    relative to the rig's baseline record, and to a log of it (its first window, as a live
    monitor marks it); a missing clearance, a clearance without a baseline, a baseline the model
    refuses and broken files are one-line errors."""
    import json

    from bearing_ros import cli
    from bearing_ros.commands import analyze
    from bearing_ros.io import stream
    from test_analyze_meta import write_log

    monkeypatch.setattr(analyze, "calibrator_from_args", lambda args: coarse_calibrator())
    base, rec, log = tmp_path / "base.npz", tmp_path / "rec.npz", tmp_path / "rec.mcap"
    np.savez(base, accel_m_s2=np.vstack([rig_record("outer", 12.5, 31)] * 2))
    base_log = tmp_path / "base.mcap"
    write_log(base_log, stream.StreamMeta.create(FS, B6206, Operating(condition="outer"),
                                                 noise_rms=NOISE_RMS, stream_id="b"),
              np.vstack([rig_record("outer", 12.5, 31)] * 2))
    worn = rig_record("outer", 47.5, 32)
    np.savez(rec, accel_m_s2=np.vstack([worn, worn]))
    write_log(log, stream.StreamMeta.create(FS, B6206, Operating(condition="outer"),
                                            noise_rms=NOISE_RMS, stream_id="a"),
              np.vstack([worn, worn]))
    common = ["--fs", str(FS), "--rpm", str(RPM), "--noise-rms", str(NOISE_RMS)]
    for target in (rec, log):  # the log states what common says; the baseline record does not
        assert cli.main(["analyze", str(target), *common, "--json", "--baseline", str(base),
                         "--baseline-clearance-um", "12.5"]) == 0
        data = json.loads(capsys.readouterr().out)
        assert re.match(r"12\.5 um, outer, spall 0\.\d\d mm, rig draws [\d.]+ of "
                        f"{coarse_calibrator().settings.draws} effective",
                        data["baseline"]), data["baseline"]
        reports = data.get("updates", [data])
        assert all(r["clearance_um_low"] <= 47.5 <= r["clearance_um_high"] for r in reports)
    assert cli.main(["analyze", str(rec), *common, "--json", "--baseline", str(base),
                     "--baseline-iso-class", "CN"]) == 0
    assert json.loads(capsys.readouterr().out)["baseline"].startswith("12.5 +/- 4.3 um")
    for given, described in ((["--baseline-clearance-um", "12.5"], "12.5 um, outer"),
                             (["--baseline-iso-class", "CN"], "12.5 +/- 4.3 um, outer")):
        assert cli.main(["analyze", str(rec), *common, "--json", "--baseline", str(base_log),
                         *given]) == 0
        data = json.loads(capsys.readouterr().out)
        assert data["baseline"].startswith(described), data["baseline"]
        assert data["clearance_um_low"] <= 47.5 <= data["clearance_um_high"], data
    saved = tmp_path / "kept.json"  # as the monitor keeps it (baseline_file)
    estimator.assess_record(np.vstack([rig_record("outer", 12.5, 31)] * 2)[1], FS, B6206, RPM,
                            LOAD_N, noise_rms=NOISE_RMS, calibrator=coarse_calibrator(),
                            baseline_clearance_um=12.5)[1].baseline.save(saved)
    assert cli.main(["analyze", str(rec), *common, "--json", "--baseline", str(saved)]) == 0
    kept = json.loads(capsys.readouterr().out)
    assert kept["baseline"].startswith("12.5 um, outer") and \
        kept["clearance_um_low"] <= 47.5 <= kept["clearance_um_high"]
    (tmp_path / "broken.json").write_text("{")
    for args, error in (
            (["--baseline", str(base)], "--baseline needs its clearance"),
            (["--baseline-clearance-um", "12.5"], "--baseline-clearance-um needs --baseline"),
            (["--baseline", str(base_log), "--baseline-clearance-um", "300"],
             "base.mcap: baseline refused, the one in force kept: baseline clearance 300 um "
             "outside the calibrated range"),
            (["--baseline", str(tmp_path / "none.mcap"), "--baseline-clearance-um", "12.5"],
             "none.mcap: no such file"),
            (["--baseline", str(base), "--baseline-iso-class", "C7"], "no ISO class 'C7'"),
            (["--baseline", str(saved), "--baseline-clearance-um", "3"], "holds its clearance"),
            (["--baseline", str(tmp_path / "broken.json")], "broken.json: not a baseline"),
            (["--baseline", str(tmp_path / "none.json")], "none.json: No such file")):
        assert cli.main(["analyze", str(rec), *common, *args]) == 2
        err = capsys.readouterr().err.strip()
        assert error in err and "\n" not in err, err


def test_a_baseline_survives_json_and_a_broken_one_is_refused() -> None:
    from bearing_ros.analysis.calibration import Baseline

    baseline = judge(rig_record("outer", 12.5, 31), baseline_clearance_um=12.5).baseline
    again = Baseline.from_json(baseline.to_json())
    record = rig_record("outer", 47.5, 32)
    a, b = judge(record, baseline=baseline), judge(record, baseline=again)
    assert (a.clearance_um, a.clearance_um_low, a.clearance_um_high) == \
        (b.clearance_um, b.clearance_um_low, b.clearance_um_high)
    assert again.describe() == baseline.describe()
    assert again.applies_at(small_point(), coarse_calibrator().settings)
    healthy = judge(rig_record("normal", 12.5, 31), baseline_clearance_um=12.5).baseline
    assert math.isnan(Baseline.from_json(healthy.to_json()).width_mm)
    import json

    text = baseline.to_json()
    nan = json.loads(text)
    nan["weights"][0] = math.nan
    for broken, error in ((text[:40], "not a baseline"), ("{}", "format None"),
                          (text.replace('"weights": [', '"weights": [[1.0], '), "wrong shape"),
                          (json.dumps(nan), "weights must be finite")):
        with pytest.raises(ValueError, match=error):
            Baseline.from_json(broken)


# --- the baseline file (issue 25): values checked on load, only a baseline file replaced --------

def made_baseline(**changes):
    """A baseline of plausible values, without a simulation."""
    from bearing_ros.analysis.calibration import Baseline

    values = dict(weights=np.full(32, 1 / 32), condition="outer", clearance_um=12.5,
                  clearance_sd_um=0.0, width_mm=0.8, reduced_cost=1.1, ess=32.0, draws_key="")
    values.update(changes)
    return Baseline(**values)


BAD_VALUES = [
    ({"weights": np.full(32, 1e300)}, "weights must be finite, >= 0 and sum to 1"),
    ({"weights": np.r_[-1.0, np.full(31, 2 / 31)]}, "weights must be finite, >= 0"),
    ({"ess": math.nan}, "ess must be finite"),
    ({"clearance_um": 1e308}, "clearance_um must lie in [0, 500] um, got 1e+308"),
    ({"clearance_um": -3.0}, "clearance_um must lie in [0, 500] um"),
    ({"clearance_um": math.nan}, "clearance_um must lie in"),
    ({"clearance_sd_um": -1.0}, "clearance_sd_um must lie in [0, 500], got -1"),
    ({"clearance_sd_um": math.nan}, "clearance_sd_um must lie in"),
    ({"width_mm": 40.0}, "width_mm must lie in [0, 5] mm"),
    ({"reduced_cost": -2.0}, "reduced_cost must be finite and >= 0"),
    ({"reduced_cost": math.inf}, "reduced_cost must be finite"),
]


@pytest.mark.parametrize("changes, words", BAD_VALUES)
def test_a_baseline_file_with_values_no_baseline_has_is_refused_naming_it(tmp_path, capsys,
                                                                          changes,
                                                                          words) -> None:
    """Offsets of 1e300 crashed the monitor's start and ``analyze`` (an overflow in the level
    ratio); a clearance of 1e308, negative or NaN values were taken. Now each is one line naming
    the file: ``analyze`` exits 2, :meth:`Baseline.load` raises ValueError."""
    import json

    from bearing_ros import cli
    from bearing_ros.analysis.calibration import Baseline
    from bearing_ros.analysis.calibration.baseline import FIELDS

    good = made_baseline()
    assert good.refusal() is None and set(json.loads(good.to_json())) == set(FIELDS)
    bad = tmp_path / "bad.json"
    bad.write_text(made_baseline(**changes).to_json())
    with pytest.raises(ValueError, match=re.escape(f"{bad}: not a baseline ({words}")):
        Baseline.load(bad)
    record = tmp_path / "rec.npy"
    np.save(record, np.zeros(100))
    assert cli.main(["analyze", str(record), "--fs", str(FS), "--rpm", str(RPM), "--baseline",
                     str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"bearing-ros analyze: error: {bad}: not a baseline (") and \
        words in err and "\n" not in err, err


def test_only_a_baseline_file_is_overwritten_or_removed(tmp_path) -> None:
    """The monitor's ``baseline_file`` named a user's file that is no baseline: it was logged as
    not loaded, then overwritten when a baseline was set (a link was replaced). Now a user's
    file and a link are kept, the refusal naming them; a baseline file (even one of refused
    values) is replaced, a missing one written, and only a baseline file is removed."""
    from bearing_ros.analysis.calibration import Baseline

    user, target, link = tmp_path / "notes.json", tmp_path / "target.json", tmp_path / "link.json"
    user.write_text('{"format": 1, "mine": true}')
    target.write_text(made_baseline().to_json())
    link.symlink_to(target)
    before = {p: p.read_bytes() for p in (user, target)}
    baseline = made_baseline(clearance_um=20.0)
    for path, why in ((user, "not a baseline file"), (link, "a symbolic link"),
                      (tmp_path, "not a file")):
        with pytest.raises(ValueError, match=f"{re.escape(str(path))}: {why}; not overwritten"):
            baseline.save(path)
        with pytest.raises(ValueError, match=f"{why}; not removed"):
            Baseline.remove(path)
    assert {p: p.read_bytes() for p in (user, target)} == before and link.is_symlink()
    kept = tmp_path / "kept.json"
    baseline.save(kept)
    refused_values = tmp_path / "old.json"
    refused_values.write_text(made_baseline(clearance_um=1e308).to_json())
    baseline.save(refused_values)
    assert Baseline.load(kept).clearance_um == Baseline.load(refused_values).clearance_um == 20.0
    Baseline.remove(kept)
    Baseline.remove(kept)  # none there: nothing to do
    assert not kept.exists()


def test_the_monitor_node_keeps_a_users_file_and_starts_without_a_bad_baseline(tmp_path) -> None:
    """The node's ``baseline_file`` handling (run on a stand-in for the node, no DDS): a file of
    refused values is logged by name and the node starts without it (a crash before); a
    baseline set later is not written over a user's file or a link, which the log names, and is
    written once the file is gone."""
    import types

    from bearing_ros.analysis.calibration import Baseline
    from bearing_ros.nodes.monitor import MonitorNode

    logged: list[tuple[str, str]] = []
    logger = types.SimpleNamespace(**{level: (lambda m, lv=level: logged.append((lv, m)))
                                      for level in ("info", "warning", "error")})
    bad = tmp_path / "bad.json"
    bad.write_text(made_baseline(weights=np.full(32, 1e300)).to_json())
    node = types.SimpleNamespace(_baseline_file=bad, _core=types.SimpleNamespace(baseline=None),
                                 get_logger=lambda: logger, _kept=None)
    assert MonitorNode._load_baseline(node) is None and node._core.baseline is None
    assert logged[-1][0] == "error"
    assert f"{bad}: not a baseline (weights must be finite" in logged[-1][1]
    target = tmp_path / "target.txt"
    target.write_text("a user's notes")
    for path in (tmp_path / "notes.txt", tmp_path / "link.json"):
        if path.name == "link.json":
            path.symlink_to(target)
        else:
            path.write_text("a user's notes")
        node._baseline_file, node._kept = path, None
        node._core.baseline = made_baseline()
        MonitorNode._keep_baseline(node)
        assert logged[-1][0] == "error" and "not overwritten" in logged[-1][1] and \
            str(path) in logged[-1][1]
        assert path.read_text() == "a user's notes" and node._kept is None
    assert target.read_text() == "a user's notes"
    node._baseline_file = tmp_path / "kept.json"
    MonitorNode._keep_baseline(node)
    assert node._kept is node._core.baseline and Baseline.load(node._baseline_file).condition \
        == "outer"
