"""The parameter study: grid parsing, rank correlations, and a --quick run end to end."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from bearing_ros.analysis.diagnostics import analyze
from bearing_ros.cli import main
from bearing_ros.physics.bearing import fault_frequencies, get_bearing
from bearing_ros.physics.integrator import simulate
from bearing_ros.physics.model import Operating, make_model
from bearing_ros.study.figures import FIGURES
from bearing_ros.study.grid import PAPER_CONDITIONS, QUICK_AXES, Grid, parse_axis, parse_conditions
from bearing_ros.study.sweep import (TRACKED, columns, indicator_ranking, other_definitions,
                                     run_sweep, spearman_summary, sweep_config)

# --- grid ---------------------------------------------------------------------------------------

def test_range_includes_stop_without_float_drift() -> None:
    assert parse_axis("0:100:10", "clearance_um") == tuple(float(v) for v in range(0, 101, 10))
    values = parse_axis("0:1:0.1", "clearance_um")
    assert len(values) == 11 and values[3] == 0.3 and values[-1] == 1.0
    assert parse_axis("800:4800:800", "load_n") == (800.0, 1600.0, 2400.0, 3200.0, 4000.0, 4800.0)
    assert parse_axis("5:12:5", "clearance_um") == (5.0, 10.0)  # stop not on the step


def test_lists_are_sorted_and_deduplicated() -> None:
    assert parse_axis("1500, 500,1000,500", "rpm") == (500.0, 1000.0, 1500.0)
    assert parse_axis("1600", "load_n") == (1600.0,)
    assert parse_axis("2.5e1", "clearance_um") == (25.0,)


@pytest.mark.parametrize("text, name, words", [
    ("0:100:0", "clearance_um", "step must be positive"),
    ("0:100:-10", "clearance_um", "step must be positive"),
    ("100:0:10", "clearance_um", "stop is below start"),
    ("0:100", "clearance_um", "expected start:stop:step"),
    ("ten,20", "clearance_um", "expected start:stop:step"),
    ("", "load_n", "expected start:stop:step"),
    ("nan", "rpm", "expected start:stop:step"),
    ("-10:10:10", "clearance_um", "must lie in [0, 500] um, got -10"),
    ("0:600:100", "clearance_um", "must lie in [0, 500] um, got 600"),
    ("0,1600", "load_n", "must lie in (0, 100000] N, got 0"),
    ("0,500", "rpm", "must lie in (0, 20000] rev/min, got 0 (the analysis needs a turning"),
    ("0:500:0.1", "clearance_um", "at most 1000"),
])
def test_bad_axes_are_refused_naming_the_option(text: str, name: str, words: str) -> None:
    with pytest.raises(ValueError) as err:
        parse_axis(text, name)
    message = str(err.value)
    assert message.startswith("--" + name.replace("_", "-")) and words in message
    assert "\n" not in message and "Operating(" not in message


def test_conditions() -> None:
    assert parse_conditions("inner, normal") == ("normal", "inner")
    assert parse_conditions("ball,outer") == ("outer", "ball")
    for bad in ("", "outer,broken", "normal,,inner"):
        with pytest.raises(ValueError, match="--condition"):
            parse_conditions(bad)


def test_grid_cases_cover_the_product_once() -> None:
    grid = Grid.parse({"clearance_um": "0:20:10", "load_n": "800,1600", "rpm": "1000,1500",
                       "condition": "normal,inner"})
    keys = [(op.condition, op.rpm, op.load_n, op.clearance_um) for op in grid.cases()]
    assert len(grid) == len(keys) == len(set(keys)) == 3 * 2 * 2 * 2
    assert grid.reference() == (1500.0, 1600.0, 20.0)
    far = Grid((95.0, 40.0), (5000.0,), (700.0,), ("outer",))
    assert far.reference() == (700.0, 5000.0, 40.0)


# --- rank correlation ---------------------------------------------------------------------------

def _rows(values_by_load: dict[float, list[float]], clearances: list[float]) -> list[dict]:
    return [{"condition": "outer", "rpm": 1500.0, "load_n": load, "clearance_um": c, "rms": v}
            for load, values in values_by_load.items() for c, v in zip(clearances, values)]


def test_spearman_against_the_textbook_formula() -> None:
    # Clearances given out of order on purpose. Ranks of the values over clearance 0 .. 40:
    # (1, 2, 3, 5, 4): rho = 1 - 6 sum d^2 / (n (n^2 - 1)) = 1 - 6 * 2 / 120 = 0.9.
    clearances = [20.0, 0.0, 40.0, 10.0, 30.0]
    rows = _rows({800.0: [3.0, 1.0, 4.0, 2.0, 5.0],          # rho 0.9
                  1600.0: [80.0, 100.0, 60.0, 90.0, 70.0],   # strictly falling: rho -1
                  2400.0: [3.0] * 5},                        # constant: undefined
                 clearances)
    entry = spearman_summary(rows, ["rms"])["conditions"]["outer"]["rms"]
    rhos = [p["rho"] for p in entry["points"]]
    assert rhos[0] == pytest.approx(0.9) and rhos[1] == pytest.approx(-1.0) and rhos[2] is None
    assert entry["n_points"] == 3 and entry["n_undefined"] == 1
    assert entry["mean_rho"] == pytest.approx((0.9 - 1.0 + 0.0) / 3)
    assert entry["mean_abs_rho"] == pytest.approx(1.9 / 3)
    assert entry["min_rho"] == pytest.approx(-1.0) and entry["max_rho"] == pytest.approx(0.9)
    assert entry["strong_share"] == pytest.approx(2 / 3)


def test_too_few_clearances_give_no_correlation() -> None:
    rows = _rows({800.0: [1.0, 2.0]}, [0.0, 10.0])
    assert spearman_summary(rows, ["rms"])["conditions"] == {}


def test_ranking_prefers_consistent_direction() -> None:
    rising = [1.0, 2.0, 3.0, 4.0]
    rows = [{**r, "kurtosis": r["rms"] * (1 if r["load_n"] == 800.0 else -1)}
            for r in _rows({800.0: rising, 1600.0: rising}, [0.0, 10.0, 20.0, 30.0])]
    summary = spearman_summary(rows, ["rms", "kurtosis"])
    # kurtosis rises at one load and falls at the other: |rho| = 1 at both, |mean rho| = 0.
    assert summary["conditions"]["outer"]["kurtosis"]["mean_abs_rho"] == pytest.approx(1.0)
    ranking = indicator_ranking(summary)
    assert [name for name, _ in ranking["outer"]] == ["rms", "kurtosis"]
    assert ranking["outer"][0][1] == pytest.approx(1.0)
    assert ranking["outer"][1][1] == pytest.approx(0.0)
    assert summary["domains"]["outer"]["time"]["indicator"] == "rms"


# --- the run ------------------------------------------------------------------------------------

def test_the_other_definitions_against_closed_forms() -> None:
    """An AM tone ``(1 + m cos(2 pi f_o t)) cos(2 pi f_c t)``, f_o the BPFO, f_c inside the
    sweep's band: its envelope ``1 + m cos`` has the BPFO line m in the plain envelope spectrum
    (the squared envelope's is 2m); the full-band centroid of a carrier with two sidebands of
    m/2 is f_c, and the 0-2 kHz centroid knows nothing of it."""
    fs, m, fc, f_o = 25600.0, 0.3, 7000.0, 90.0  # 2 s: the line on a bin, no scalloping
    bearing = get_bearing("6206")
    rpm = 1500.0 * f_o / fault_frequencies(bearing, 1500.0).bpfo_hz
    t = np.arange(int(2 * fs)) / fs
    x = (1 + m * np.cos(2 * np.pi * f_o * t)) * np.cos(2 * np.pi * fc * t)
    config = sweep_config(fs)
    squared = analyze(x, fs, bearing, rpm, config)
    got = other_definitions(x, fs, squared, bearing, rpm, config)
    assert got["plain_envelope_bpfo_amp"] == pytest.approx(m, rel=0.05)
    assert got["plain_envelope_bpfi_amp"] < 0.01 * m
    assert got["centroid_full_hz"] == pytest.approx(fc, rel=0.01)
    assert squared.features["bpfo_amp"] == pytest.approx(2 * m, rel=0.05)


def test_sweep_record_is_the_integrators_settled_stream() -> None:
    """The analysed record is simulate()'s vertical axis after the same settling time."""
    grid = Grid((20.0,), (1600.0,), (1500.0,), ("outer",))
    result = run_sweep(grid, get_bearing("6206"), duration_s=0.3, settle_s=0.03)
    expected = simulate(make_model(operating=Operating(condition="outer")), 0.3,
                        settle_s=0.03)[1]
    assert np.allclose(result.reference_signals["outer"], expected, rtol=0, atol=1e-9 *
                       np.abs(expected).max())
    assert result.rows[0]["rms"] == pytest.approx(expected.std(), rel=1e-9)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int]:
    out = tmp_path_factory.mktemp("sweep") / "out"
    return out, main(["sweep", "--quick", "-o", str(out)])


def test_quick_run_writes_every_case_and_column(quick_run: tuple[Path, int]) -> None:
    out, code = quick_run
    assert code == 0
    with open(out / "sweep.csv", newline="") as fh:
        reader = csv.DictReader(fh)
        assert reader.fieldnames == columns()
        rows = list(reader)
    grid = Grid.parse(QUICK_AXES)
    keys = {(r["condition"], float(r["rpm"]), float(r["load_n"]), float(r["clearance_um"]))
            for r in rows}
    assert len(rows) == len(keys) == len(grid) == 36
    assert keys == {(op.condition, op.rpm, op.load_n, op.clearance_um) for op in grid.cases()}
    for row in rows:
        numbers = [float(v) for k, v in row.items() if k not in ("condition", "fault")]
        assert all(math.isfinite(v) for v in numbers), row
    # A spall makes the bearing ring far harder than the smooth one at the same point.
    rms = {(r["condition"], r["load_n"], r["clearance_um"]): float(r["rms"]) for r in rows}
    for (cond, load, clearance), value in rms.items():
        if cond != "normal":
            assert value > 100 * rms[("normal", load, clearance)]
    assert {r["fault"] for r in rows if r["condition"] == "inner"} == {"inner"}


def test_quick_run_summary_and_figures(quick_run: tuple[Path, int]) -> None:
    out, code = quick_run
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["cases"] == 36 and summary["grid"]["conditions"] == list(PAPER_CONDITIONS)
    per = summary["spearman"]["conditions"]
    assert list(per) == list(PAPER_CONDITIONS)
    for cond in PAPER_CONDITIONS:
        assert set(per[cond]) == set(TRACKED)
        assert all(entry["n_points"] == 2 for entry in per[cond].values())  # 2 loads x 1 speed
    assert indicator_ranking(summary["spearman"]) == {
        c: [tuple(item) for item in r] for c, r in summary["ranking"].items()}
    for name in FIGURES:
        with Image.open(out / name) as image:
            assert image.format == "PNG" and min(image.size) >= 300, name
            colours = image.convert("RGB").getcolors(maxcolors=1 << 16)
            assert len(colours) > 50, name  # drawn, not a blank canvas


@pytest.mark.parametrize("argv, words", [
    (["--clearance-um", "100:0:10"], "stop is below start"),
    (["--load-n", ""], "--load-n '': expected"),
    (["--condition", "cracked"], "--condition"),
    (["--duration-s", "0.1"], "too short"),
    (["--rpm", "500", "--duration-s", "0.3"], "at 500 rpm needs at least"),
    (["--settle-s", "-1"], "--settle-s"),
    (["--clearance-um", "-10:10:10"], "--clearance-um '-10:10:10': must lie in [0, 500] um"),
    (["--bearing", "9999"], "unknown bearing"),
])
def test_bad_input_is_one_line_and_writes_nothing(argv: list[str], words: str, tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert main(["sweep", "--quick", *argv, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("bearing-ros sweep: error:") and words in err and "\n" not in err
    assert not out.exists()


def test_output_must_be_a_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "file"
    target.write_text("keep me")
    assert main(["sweep", "--quick", "-o", str(target)]) == 2
    assert "not a directory" in capsys.readouterr().err
    assert target.read_text() == "keep me"
