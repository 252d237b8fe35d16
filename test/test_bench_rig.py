"""``bearing-ros bench-rig`` (issue 21's bench, :mod:`bearing_ros.bench.rig`): its metrics against
closed forms, the command end to end on a tiny folder of synthesised records, and (slow) on the
shared data: every row present, the healthy CWRU targets met; the other targets printed, not
asserted (the fitted rigs do not meet them, docs/rig.md)."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from bearing_ros import cli
from bearing_ros.analysis.rigfit import welch_psd
from bearing_ros.bench.rig import (BENCHES, band_limited, judged, log_spectral_distance,
                                   rms_kurtosis, spall_width_mm)
from bearing_ros.config import config_dir
from bearing_ros.io.records import STANDARD_GRAVITY
from bearing_ros.physics.bearing import get_bearing
from bearing_ros.physics.integrator import simulate
from bearing_ros.physics.model import Operating, make_model
from bearing_ros.physics.rig import load_rig_file

FS = 12000.0


def test_rms_and_kurtosis_of_a_sine_and_of_gaussian_noise() -> None:
    t = np.arange(120000) / FS
    rms, kurt = rms_kurtosis(2.0 * np.sin(2 * np.pi * 1000.0 * t))
    assert rms == pytest.approx(math.sqrt(2.0), rel=1e-9)
    assert kurt == pytest.approx(1.5, rel=1e-9)
    rms, kurt = rms_kurtosis(np.random.default_rng(1).normal(0.0, 0.3, 400000))
    assert rms == pytest.approx(0.3, rel=0.01)
    assert kurt == pytest.approx(3.0, abs=0.05)  # its standard error: sqrt(24 / n) = 0.008
    assert rms_kurtosis(np.zeros(10)) == (0.0, 0.0)


def test_band_limiting_keeps_the_band_and_removes_the_rest() -> None:
    t = np.arange(36000) / FS
    inside, outside = np.sin(2 * np.pi * 1000.0 * t), 3.0 * np.sin(2 * np.pi * 100.0 * t)
    y = band_limited(inside + outside + 5.0, FS, (200.0, 5000.0))
    assert np.max(np.abs(y - inside)) < 1e-9


def test_log_spectral_distance_of_a_signal_and_twice_itself_is_6_dB() -> None:
    x = np.random.default_rng(2).standard_normal(36000)
    f, p = welch_psd(x, FS)
    _, p2 = welch_psd(2.0 * x, FS)
    for smooth in (0.0, 200.0):
        assert log_spectral_distance(p2, p, f, (100.0, 5000.0), smooth) == \
            pytest.approx(20 * math.log10(2.0), abs=1e-9)  # 6.02 dB
    assert log_spectral_distance(p, p, f, (100.0, 5000.0), 200.0) == 0.0


def test_judging_each_kind_of_target() -> None:
    assert judged("rms", 1.5) and judged("rms", 1 / 1.5) and judged("rms", 1.0)
    assert not judged("rms", 1.51) and not judged("rms", 0.66)
    assert judged("healthy_rms", 1.3) and not judged("healthy_rms", 1.31)
    assert judged("line_ratio", 1 / 3) and not judged("line_ratio", 3.1)
    assert judged("kurtogram_centre", -0.25) and not judged("kurtogram_centre", 0.26)
    assert judged("lsd_db", 3.0) and not judged("lsd_db", 3.01)
    assert judged("call", "outer", "outer") and not judged("call", "none", "outer")
    assert judged("rms", None) is None


def test_the_spall_width_of_each_manifest_form() -> None:
    b = get_bearing("6205")
    assert spall_width_mm("0.007 in @6", "outer", b) == pytest.approx(0.1778)
    assert spall_width_mm("0.014 in, outer race at 6:00", "outer", b) == pytest.approx(0.3556)
    text = "moderate: fault area spans 5 deg of raceway circumference (README)"
    assert spall_width_mm(text, "outer", b) == pytest.approx(5 / 360 * math.pi * 46.98, rel=1e-3)
    assert spall_width_mm(text, "inner", b) == pytest.approx(5 / 360 * math.pi * 31.1, rel=1e-3)
    with pytest.raises(ValueError, match="states no width"):
        spall_width_mm("n/a", "outer", b)


COLUMNS = ("file,record,condition,faulted_bearing,channel,fault_size,fs_hz,rpm,load,bearing,"
           "balls,ball_diameter_mm,pitch_diameter_mm,contact_angle_deg,units,samples,note")


def _record(condition: str, fs: float, seed: int) -> np.ndarray:
    """1.2 s of the CWRU rig itself, in g: a healthy one or a 0.007 in outer spall."""
    rig = load_rig_file(config_dir() / "rigs" / "cwru_drive_end.yaml")
    op = Operating(rpm=1797.0, load_n=400.0, clearance_um=10.0, condition=condition,
                   defect_width_mm=0.1778, defect_depth_mm=0.2794, defect_profile="geometric")
    y = simulate(make_model("6205", op, rig.structure), 1.2, fs, seed=seed, cage_slip=0.01,
                 realism=rig.realism)[1]
    return y / STANDARD_GRAVITY


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A cwru/ folder with a manifest like the shared one and two synthesised records, 97 at
    24 kHz (resampled by the bench) and 130; the bench's other records absent."""
    root = tmp_path_factory.mktemp("data")
    folder = root / "cwru"
    folder.mkdir()
    rows = [("cwru_97_Normal_0_DE.npy", "97", "normal", "none", "n/a", 24000.0),
            ("cwru_130_OR007at6_0_DE.npy", "130", "outer", "drive end", "0.007 in @6", FS)]
    with open(folder / "manifest.csv", "w", newline="") as fh:
        fh.write(COLUMNS + "\n")
        out = csv.writer(fh)
        for i, (file, rec, cond, faulted, size, fs) in enumerate(rows):
            x = _record(cond, fs, 7 + i)
            np.save(folder / file, x)
            out.writerow([file, rec, cond, faulted, "DE", size, f"{fs:g}", "1797", "0 hp",
                          "6205", 9, 7.94, 39.04, 0.0, "g", x.size, ""])
    return root


def _bench(capsys, *argv: str) -> tuple[int, str, str]:
    status = cli.main(["bench-rig", *argv])
    got = capsys.readouterr()
    return status, got.out, got.err


def test_the_command_on_a_tiny_folder(capsys, tiny, tmp_path) -> None:
    argv = ("--data", str(tiny), "--seconds", "1", "--workers", "1", "--json")
    status, out, err = _bench(capsys, *argv)
    assert status == 0, err
    rep = json.loads(out)
    assert [(r["bench"], r["record"]) for r in rep["rows"]] == [("cwru", "97"), ("cwru", "130")]
    healthy, outer = rep["rows"]
    assert set(healthy["metrics"]) == {"healthy_rms", "lsd_db", "call"}
    assert set(outer["metrics"]) == {"rms", "kurtosis", "kurtogram_centre", "line_ratio", "call"}
    assert outer["spall_width_mm"] == pytest.approx(0.1778) and healthy["fs_hz"] == FS
    for row in rep["rows"]:
        assert not row["error"]
        for m in row["metrics"].values():
            assert set(m) == {"value", "target", "met"} and m["met"] in (True, False)
        assert row["real"]["call"] in ("none", "outer", "inner", "ball", "unknown")
    # the rig against its own records: the same levels, within the healthy target
    assert healthy["metrics"]["healthy_rms"]["met"], healthy["metrics"]
    assert rep["summary"]["all"]["measured"] == 8
    assert sum(v["met"] for k, v in rep["summary"].items() if k != "all") == \
        rep["summary"]["all"]["met"]
    for name in ("197", "234", "105", "169", "209"):  # named, each on one line
        assert any(f"record {name} is not in" in m for m in rep["missing"]), name
    assert any(m.startswith("hit_sm_sq:") and "manifest.csv" in m for m in rep["missing"])
    assert err.count("bench-rig: ") == len(rep["missing"])
    status, again, _ = _bench(capsys, *argv)  # fixed seeds: the same numbers
    assert json.loads(again)["rows"] == rep["rows"]
    figure = tmp_path / "overlay.png"
    status, table, err = _bench(capsys, *argv[:-1], "--figure", str(figure))
    assert status == 0 and "healthy_rms x" in table and "met: " in table
    assert "skipped: cwru: record 197 is not in" in table and err == ""  # listed once
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_record_shorter_than_compared_is_a_row_naming_it(capsys, tiny) -> None:
    status, out, err = _bench(capsys, "--data", str(tiny), "--seconds", "2", "--workers", "1")
    assert status == 0, err
    assert "130             outer     1797  not judged: " in out
    assert "cwru_130_OR007at6_0_DE.npy: holds 1.20 s, less than the 2 s compared" in out


def test_nothing_to_bench_is_one_line_and_status_2(capsys, tmp_path) -> None:
    status, out, err = _bench(capsys, "--data", str(tmp_path))
    assert status == 2 and out == ""
    assert err.strip().splitlines()[-1] == \
        f"bearing-ros bench-rig: error: {tmp_path}: none of the bench's records found"
    status, _, err = _bench(capsys, "--data", str(tmp_path), "--figure", "x.pdf")
    assert status == 2 and "give NAME.png" in err


@pytest.mark.slow
def test_the_shared_records(cwru_dir, tmp_path) -> None:
    """Every bench row present and judged (about 10 s on 2 cores); the healthy CWRU targets
    are met; every other target's state is printed."""
    done = subprocess.run([sys.executable, "-m", "bearing_ros.cli", "bench-rig", "--json",
                           "--data", str(cwru_dir.parent), "--figure",
                           str(tmp_path / "overlay.png")],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    rep = json.loads(done.stdout)
    rows = {(r["bench"], r["record"]): r for r in rep["rows"]}
    hit = (cwru_dir.parent / "hit_sm" / "manifest.csv").is_file()
    expected = {(b.name, name) for b in BENCHES if b.name == "cwru" or hit
                for name in (*b.healthy, *b.faults)}
    assert set(rows) == expected and not any(r["error"] for r in rows.values())
    assert (tmp_path / "overlay.png").stat().st_size > 10000
    healthy = rows[("cwru", "97")]["metrics"]
    assert healthy["healthy_rms"]["met"] and healthy["lsd_db"]["met"], healthy
    for (bench, record), r in rows.items():
        unmet = [f"{m} {v['value']}" for m, v in r["metrics"].items() if v["met"] is False]
        print(f"{bench} {record}: not met: {', '.join(unmet) or 'none'}")
    print("met:", rep["summary"])
