"""``bearing-ros bench-real`` and its reader (:mod:`bearing_ros.io.labelled`) on a folder laid
out as ../shared/data's, made here: records that are not the model's (white noise; a train of
resonance bursts at the BPFO or BPFI of a 6205, a closed-form fault signal), and manifest rows
that are broken in each way a user's may be."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bearing_ros.bench.real import judge_folders, report, tables
from bearing_ros.cli import main
from bearing_ros.io.labelled import read_folder, role_of
from bearing_ros.physics.bearing import bearing_from_mapping, fault_frequencies

FS, RPM, T = 12000.0, 1797.0, 2.0
GEOMETRY = "6205,9,7.94,39.04,0.0"
HEADER = ("file,record,condition,faulted_bearing,channel,fs_hz,rpm,bearing,balls,"
          "ball_diameter_mm,pitch_diameter_mm,contact_angle_deg,units,note\n")


def bursts(rate_hz: float, seed: int, modulation_hz: float = 0.0) -> np.ndarray:
    """Decaying 3 kHz bursts (600 1/s) every ``1 / rate_hz`` s, amplitude-modulated at
    ``modulation_hz`` (the load zone an inner-race spall turns through), in white noise."""
    t = np.arange(int(FS * T)) / FS
    x = np.zeros(t.size)
    for t0 in np.arange(0.001, T, 1.0 / rate_hz):
        d = t[t >= t0] - t0
        x[t >= t0] += np.exp(-600.0 * d) * np.sin(2 * np.pi * 3000.0 * d)
    if modulation_hz:
        x *= 1.0 + 0.8 * np.cos(2 * np.pi * modulation_hz * t)
    return x + 0.5 * np.random.default_rng(seed).normal(size=t.size)


@pytest.fixture
def folder(tmp_path) -> Path:
    f = fault_frequencies(bearing_from_mapping("6205", {
        "balls": 9, "ball_diameter_mm": 7.94, "pitch_diameter_mm": 39.04,
        "contact_angle_deg": 0.0}), RPM)
    d = tmp_path / "rig"
    d.mkdir()
    np.save(d / "normal.npy", np.random.default_rng(1).normal(size=int(FS * T)))
    np.save(d / "outer.npy", bursts(f.bpfo_hz, 2))
    np.save(d / "inner.npy", bursts(f.bpfi_hz, 3, f.fr_hz))
    np.save(d / "outer_fe.npy", bursts(f.bpfo_hz, 4))
    rows = [
        f"normal.npy,n1,normal,none,DE,{FS},{RPM},{GEOMETRY},g,",          # line 2
        f"outer.npy,o1,outer,drive end,DE,{FS},{RPM},{GEOMETRY},g,",       # 3
        f"inner.npy,i1,inner,drive end,DE,{FS},{RPM},{GEOMETRY},g,",       # 4
        f"outer_fe.npy,o1,outer,drive end,FE,{FS},{RPM},{GEOMETRY},g,",    # 5: the other sensor
        f"gone.npy,g1,outer,drive end,DE,{FS},{RPM},{GEOMETRY},g,",        # 6: no such file
        f"outer.npy,x1,cracked,drive end,DE,{FS},{RPM},{GEOMETRY},g,",     # 7: no such condition
        f"outer.npy,x2,outer,drive end,DE,{FS},fast,{GEOMETRY},g,",        # 8: rpm not a number
        f"../outer.npy,x3,outer,drive end,DE,{FS},{RPM},{GEOMETRY},g,",    # 9: outside the folder
        f"outer.npy,x4,outer,drive end,DE,{FS},{RPM},{GEOMETRY},g,,extra",  # 10: a field too many
        f"outer.npy,x5,outer,drive end,DE,{FS},{RPM},6205,9,7.94,3.0,0.0,g,",  # 11: bad geometry
        f"normal.npy,skip,normal,none,DE,{FS},{RPM},{GEOMETRY},g,",        # 12: excluded
    ]
    (d / "manifest.csv").write_text(HEADER + "\n".join(rows) + "\n")
    return d


def test_bad_rows_are_named_by_line_and_the_rest_is_read(folder) -> None:
    records, problems = read_folder(folder, exclude=["rig:skip"])
    assert [r.line for r in records] == [2, 3, 4, 5, 6, 12]
    assert [p.line for p in problems] == [7, 8, 9, 10, 11]
    text = [str(p) for p in problems]
    assert all(t.startswith(f"{folder / 'manifest.csv'}:") for t in text)
    assert "condition 'cracked'" in text[0] and "rpm is not a number" in text[1]
    assert "outside the folder" in text[2] and "more fields" in text[3]
    assert [r.role for r in records] == ["target"] * 3 + ["cross", "target", "excluded"]


def test_the_other_bearings_sensor_is_a_cross_record() -> None:
    assert role_of("outer", "fan end", "DE") == "cross"
    assert role_of("outer", "drive end", "de") == "target"
    assert role_of("outer", "non-drive end", "vertical") == "target"
    assert role_of("normal", "none", "FE") == "target"


def test_records_are_called_and_tabled(folder) -> None:
    judged, problems = judge_folders([folder], [1.03, 0.97], exclude=["skip"])
    rep = report(judged, problems, [1.03, 0.97], "faulted")
    by = {(t["role"], t["condition"]): t for t in rep["tables"]}
    assert set(by) == {("target", c) for c in ("normal", "outer", "inner")}
    assert by[("target", "normal")]["calls"]["none"] == 1
    assert by[("target", "normal")]["false_alarms"] == 0
    assert (by[("target", "outer")]["n"], by[("target", "outer")]["right"]) == (1, 1)
    assert by[("target", "inner")]["right"] == 1
    assert by[("target", "outer")]["kept"] == {"+3%": 1, "-3%": 1}
    assert by[("target", "outer")]["other_fault"] == {"+3%": 0, "-3%": 0}
    assert any(p.endswith("gone.npy: no such file") for p in rep["problems"])
    assert rep["excluded"] == ["rig:skip:DE"]
    cross = tables(judged, ("cross",))
    assert [(t["condition"], t["calls"]["outer"]) for t in cross] == [("outer", 1)]


def test_the_command(folder, capsys) -> None:
    assert main(["bench-real", str(folder), "--workers", "2", "--json",
                 "--channel-policy", "all"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert [t["role"] for t in rep["tables"]] == ["target"] * 3 + ["cross"]
    assert len(rep["problems"]) == 6
    assert main(["bench-real", str(folder)]) == 0
    out = capsys.readouterr().out
    assert "false alarms on normal records: 0 of 2" in out
    assert f"problem: {folder / 'manifest.csv'}:7: condition 'cracked'" in out


def test_a_folder_without_a_manifest_is_one_line(tmp_path, capsys) -> None:
    assert main(["bench-real", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no manifest.csv" in err
    assert main(["bench-real", str(tmp_path), "--rpm-off", "0"]) == 2


def test_with_the_model_records_in_g_are_judged_and_others_not(folder, monkeypatch) -> None:
    """--model: the monitor's call (here on the coarse bank) beside the lines' for records in g;
    a record whose units are not stated has no call with the model."""
    import bearing_ros.bench.real as real
    from monitor_support import coarse_calibrator

    monkeypatch.setattr(real, "_calibrator", lambda model: coarse_calibrator())
    text = (folder / "manifest.csv").read_text().splitlines()
    keep = [HEADER.strip()] + [text[2], text[3].replace(",g,", ",not stated,")]
    (folder / "manifest.csv").write_text("\n".join(keep) + "\n")
    judged, problems = real.judge_folders([folder], model=real.ModelSettings())
    assert problems == [] and not any(j.error for j in judged)
    calls = {j.record.record: j.calls for j in judged}
    assert set(calls["o1"]) == {"stated", "model"}
    assert calls["o1"]["model"].fault == "outer"
    assert set(calls["i1"]) == {"stated"}
    rep = real.report(judged, problems, [], "faulted")
    assert [(t["condition"], t["n"]) for t in rep["model_tables"]] == [("outer", 1)]
    assert "with the model (at the stated speed):" in real.text(rep)


def test_holdout_chooses_the_most_right_then_the_defaults(folder) -> None:
    from bearing_ros.bench.holdout import GRID, choose, settings

    records, _ = read_folder(folder)
    outer = next(r for r in records if r.condition == "outer" and r.role == "target")
    default = (3, 0.5, 1.5)
    assert set(GRID) == {"bands", "impact_depth", "depth_ratio"} and default in settings()
    flat = {s: "none" for s in settings()}
    assert choose([(outer, flat)]) == default  # all equal: the defaults
    better = (6, 0.3, 3.0)
    assert choose([(outer, {**flat, better: "outer"})]) == better


def test_holdout_leaves_each_rig_out(folder, tmp_path, capsys) -> None:
    other = tmp_path / "other"
    other.mkdir()
    for name in ("normal.npy", "outer.npy"):
        (other / name).write_bytes((folder / name).read_bytes())
    lines = (folder / "manifest.csv").read_text().splitlines()
    (other / "manifest.csv").write_text("\n".join([lines[0], lines[1], lines[2]]) + "\n")
    assert main(["bench-real", str(folder), str(other), "--holdout", "--json",
                 "--workers", "1"]) == 0
    rows = json.loads(capsys.readouterr().out)["holdout"]
    assert [(h["held_out"], h["trained_on"]) for h in rows] == [("other", ["rig"]),
                                                                ("rig", ["other"])]
    assert rows[0]["conditions"]["outer"] == {"n": 1, "right_chosen": 1, "right_default": 1}
    assert rows[1]["train_n"] == 2 and set(rows[1]["conditions"]) == {"normal", "outer", "inner"}
