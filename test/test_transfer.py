"""``bearing-ros bench-transfer`` (issue 23): the windows and their rate, the features, the
reference classifier (skipped, by name, without scikit-learn), end to end on a tiny dataset and a
tiny real folder made here (records simulated on a rig, with a ``manifest.csv`` as in the shared
data), the report's facts, determinism, and one-line refusals. The slow test runs the shipped
specs on the shared data (skipped, by name, when it is absent)."""

from __future__ import annotations

import csv
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from bearing_ros.bench import transfer
from bearing_ros.cli import main
from bearing_ros.physics.bearing import get_bearing
from bearing_ros.physics.integrator import simulate
from bearing_ros.physics.model import Model, Operating
from bearing_ros.physics.rig import load_rig_file
from conftest import REPO

HAS_SKLEARN = True
try:
    import sklearn  # noqa: F401
except ImportError:
    HAS_SKLEARN = False
needs_sklearn = pytest.mark.skipif(not HAS_SKLEARN, reason="scikit-learn not installed (the ml "
                                   "extra: pip install -e '.[ml]')")

SPEC = {"records": 16, "duration_s": 0.5, "fs_hz": 12000, "seed": 2, "bearing": "6205",
        "conditions": ["normal", "outer", "inner", "ball"], "indicators": False,
        "rig": "cwru_drive_end", "rpm": [1700, 1800], "defect_width_mm": [0.3, 0.6],
        "mode_freq_scale": [0.9, 1.1], "shard_records": 8}
COLUMNS = ("file", "record", "condition", "faulted_bearing", "channel", "fault_size", "fs_hz",
           "rpm", "load", "bearing", "balls", "ball_diameter_mm", "pitch_diameter_mm",
           "contact_angle_deg", "units", "samples", "note")
REAL = (("n1", "normal", 12000, 1797), ("o1", "outer", 24000, 1750), ("i1", "inner", 12000, 1772),
        ("b1", "ball", 12000, 1797), ("x", "outer", 12000, 1797))
"""The tiny real folder: record, condition, rate, speed (``x`` the excluded record 174's role:
fan end, so not tested)."""


def write_real_folder(folder: Path) -> None:
    """Five 1 s records simulated on the CWRU rig with other parameters than the spec's."""
    folder.mkdir()
    rig = load_rig_file(REPO / "config" / "rigs" / "cwru_drive_end.yaml")
    bearing = get_bearing("6205")
    with open(folder / "manifest.csv", "w", newline="") as fh:
        out = csv.DictWriter(fh, COLUMNS)
        out.writeheader()
        for k, (name, condition, fs, rpm) in enumerate(REAL):
            model = Model(bearing, rig.structure, Operating(condition=condition, rpm=rpm,
                                                            defect_width_mm=0.5))
            x = simulate(model, 1.0, fs, settle_s=0.05, seed=100 + k, realism=rig.realism)[1]
            np.save(folder / f"{name}.npy", (x / 9.80665).astype(np.float32))
            out.writerow({"file": f"{name}.npy", "record": name, "condition": condition,
                          "faulted_bearing": "fan end" if name == "x" else
                          ("none" if condition == "normal" else "drive end"),
                          "channel": "FE" if name == "x" else "DE", "fault_size": "",
                          "fs_hz": fs, "rpm": rpm, "load": "0 hp", "bearing": "6205",
                          "balls": 9, "ball_diameter_mm": 7.94, "pitch_diameter_mm": 39.04,
                          "contact_angle_deg": 0.0, "units": "g", "samples": x.size,
                          "note": ""})


def test_windows_are_cut_at_the_analysis_rate() -> None:
    t = np.arange(48000 * 2 + 100) / 48000
    w = transfer.windows(np.sin(2 * np.pi * 1000 * t), 48000, 0.5)
    assert w.shape == (4, 6000)
    spectrum = np.abs(np.fft.rfft(w[1]))
    assert np.argmax(spectrum) == 500  # 1 kHz at 2 Hz bins
    assert transfer.windows(np.ones(30000) + t[:30000], 12000, 1.0).shape == (2, 12000)
    for fs in (8000, 12000.5):
        with pytest.raises(transfer.TransferError, match="at least 12000"):
            transfer.windows(np.ones(100000), fs, 1.0)


def test_features_ignore_the_unit_and_the_gain() -> None:
    rig = load_rig_file(REPO / "config" / "rigs" / "cwru_drive_end.yaml")
    model = Model(get_bearing("6205"), rig.structure, Operating(condition="outer", rpm=1797))
    x = simulate(model, 0.5, 12000, settle_s=0.05, seed=1, realism=rig.realism)[1]
    f = transfer.window_features(x, get_bearing("6205"), 1797)
    assert f.shape == (len(transfer.FEATURES),) and np.all(np.isfinite(f))
    for scale in (1 / 9.80665, 3.0):  # in g; a sensor reading 3 times high
        np.testing.assert_allclose(transfer.window_features(x * scale, get_bearing("6205"),
                                                            1797), f, rtol=1e-6, atol=1e-9)
    assert f[transfer.FEATURES.index("score_outer")] > f[transfer.FEATURES.index("score_inner")]
    called = {c: f[transfer.FEATURES.index(f"called_{c}")] for c in transfer.FAULT_CALLS}
    assert called == {"outer": 1.0, "inner": 0.0, "ball": 0.0}  # the monitor's own call


def test_without_scikit_learn_the_error_is_one_line(monkeypatch, tmp_path, capsys) -> None:
    monkeypatch.setitem(sys.modules, "sklearn", None)
    with pytest.raises(transfer.TransferError, match=r"pip install -e '\.\[ml\]'"):
        transfer.reference_classifier()
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(SPEC))
    assert main(["bench-transfer", str(spec), "--real", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "scikit-learn" in err and err.count("\n") == 0


@needs_sklearn
@pytest.mark.parametrize("changes, folder, words", [
    ({"fs_hz": 10000}, True, "sample rate 10000 Hz"),
    ({}, False, "real: no manifest.csv"),
    ({}, "file,record\na.npy,a\n", "manifest.csv: no column condition, fs_hz"),
    ({}, ",".join(COLUMNS) + "\n" + ",".join(["a.npy", "a", "outer", "drive end", "DE", "",
                                              "8000", "1797", "", "6205", "9", "7.94", "39.04",
                                              "0", "g", "10", ""]) + "\n",
     "record a: sample rate 8000 Hz"),
    ({"mode_zeta_scale": [1, 9]}, True, "mode_zeta_scale: 9 takes modes.zeta"),
])
def test_bad_input_is_refused_in_one_line_before_any_work(tmp_path, capsys, changes, folder,
                                                         words) -> None:
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump({**SPEC, **changes}))
    real = tmp_path / "real"
    real.mkdir()
    if folder:
        (real / "manifest.csv").write_text(folder if isinstance(folder, str)
                                           else ",".join(COLUMNS) + "\n")
    out = tmp_path / "ds"
    assert main(["bench-transfer", str(spec), "--real", str(real), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and err.count("\n") == 0
    assert not out.exists()


@pytest.mark.slow  # about 8 s; the shipped specs' run below covers the command too
@needs_sklearn
def test_end_to_end_on_a_tiny_dataset_and_real_folder(tmp_path, capsys, monkeypatch) -> None:
    monkeypatch.setattr(transfer, "TREES", 100)  # the wiring, not the figure: a smaller forest
    write_real_folder(tmp_path / "real")
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(SPEC))
    reports = []
    for _ in ("made", "reused"):  # the dataset's own determinism: test_dataset_rigs
        assert main(["bench-transfer", str(spec), "--real", str(tmp_path / "real"), "--json",
                     "--workers", "2", "-o", str(tmp_path / "kept")]) == 0
        reports.append(json.loads(capsys.readouterr().out))
    one, two = reports
    seen = one["trained_on"]
    assert seen["records"] == 16 and seen["real_records_in_training"] == 0
    assert seen["rigs"] == {"cwru_drive_end.yaml": 16}
    assert seen["ranges"]["mode_freq_scale"] == "uniform in [0.9, 1.1]"
    assert seen["features"] == list(transfer.FEATURES)
    calls = seen["monitor_calls_on_training"]  # every simulated record, by its condition
    assert sum(sum(c.values()) for c in calls.values()) == 16
    assert set(calls) <= set(transfer.LABELS) and all(set(c) == {"none", *transfer.FAULT_CALLS}
                                                       for c in calls.values())
    real = one["folders"]["real"]
    assert real["records"] == 4 and real["windows"] == 8  # x left out; 1 s records, 0.5 s windows
    table = real["table"]
    assert sum(sum(row.values()) for row in table.values()) == 8
    assert sum(table["outer"].values()) == 2 and sum(table["ball"].values()) == 2
    assert real["scored"] == 6 and real["accuracy"] == real["right"] / 6
    by_record = real["by_record"]
    assert sorted(by_record) == ["b1", "i1", "n1", "o1"]  # x left out
    assert by_record["o1"]["condition"] == "outer" and sum(by_record["o1"]["calls"].values()) == 2
    assert sum(by_record[n]["calls"][c] for n in by_record
               for c in (by_record[n]["condition"],) if c != "ball") == real["right"]
    assert one["folders"] == two["folders"]  # training and testing deterministic, to the digit
    assert (tmp_path / "kept" / "manifest.parquet").is_file()
    assert main(["bench-transfer", str(spec), "--real", str(tmp_path / "real"), "-o",
                 str(tmp_path / "kept")]) == 0  # reused: verified, nothing made
    text = capsys.readouterr().out
    assert "no real record used in training" in text and "true / called" in text
    assert "rigs: cwru_drive_end.yaml (16 records)" in text
    assert "the monitor's own call on the simulated records: " in text
    run_own_model_recipe(tmp_path / "kept", tmp_path / "real")
    said = capsys.readouterr().out.splitlines()
    counts = {m[1]: int(m[3]) for m in (re.fullmatch(r"(\w+): (\d+) of (\d+) windows right", line)
                                        for line in said) if m and int(m[2]) <= int(m[3])}
    assert counts == {"normal": 2, "outer": 4, "inner": 2, "ball": 2}  # x, a fan-end target, too


def run_own_model_recipe(dataset: Path, real: Path) -> None:
    """docs/datasets.md's "own model" recipe, with its two folders set to these."""
    page = (REPO / "docs" / "datasets.md").read_text()
    code = re.search(r"<!-- own model recipe -->\n```python\n(.*?)```", page, re.S).group(1)
    assert code.count('"DATASET"') == 1 and code.count('"REAL"') == 1
    exec(code.replace('"DATASET"', repr(str(dataset))).replace('"REAL"', repr(str(real))), {})


@pytest.mark.slow
@needs_sklearn
def test_shipped_specs_on_the_shared_data(data_dir, tmp_path, capsys) -> None:
    folders = [data_dir / "cwru", data_dir / "hit_sm"]
    if not all((f / "manifest.csv").is_file() for f in folders):
        pytest.skip(f"no real records (cwru/, hit_sm/) under {data_dir}")
    out = {}
    for name in ("cwru_randomised", "cwru_paper", "hit_sm_randomised"):
        argv = ["bench-transfer", str(REPO / "config" / "transfer" / f"{name}.yaml"), "--real",
                *map(str, folders), "--exclude", "cwru:174", "--json"]
        assert main(argv) == 0
        out[name] = json.loads(capsys.readouterr().out)
    for report in out.values():
        assert report["trained_on"]["real_records_in_training"] == 0
        assert report["trained_on"]["records"] == 400
        assert report["folders"]["cwru"]["records"] == 40  # drive end and normal, 174 left out
        assert report["folders"]["hit_sm"]["records"] == 26
        assert report["folders"]["cwru"]["scored"] == 228
    rand, paper, hit = (out[n]["folders"] for n in ("cwru_randomised", "cwru_paper",
                                                     "hit_sm_randomised"))
    # measured 2026-12-25 with 2000 trees, the monitor's call among the features and the balls'
    # spacing in the rigs (drawn, spacing_scale): 0.882 and 0.823 on the randomised CWRU rig
    # (seeds 24, 25: 0.886 / 0.854, 0.890 / 0.792; before the spacing 0.816 / 0.846), 0.373 and
    # 0.546 on the paper's (the CWRU target, 0.9, is not met); HIT-SM on its own two rigs 0.900
    # (its target 0.8; 0.908 and 0.892 on seeds 24 and 25; before 0.854). The forest's seed moves
    # CWRU's figure by about 0.01 (sd over random_state 0-9 at 3000 trees), the dataset's seed by
    # about 0.01-0.03; HIT-SM on the CWRU rig (another rig) by 0.03-0.06
    assert rand["cwru"]["accuracy"] >= 0.86 and rand["hit_sm"]["accuracy"] >= 0.75
    assert hit["hit_sm"]["accuracy"] >= 0.85
    # the realism check that needs no real record: the monitor calls 2 of the CWRU rig's 100
    # simulated healthy records a fault (29 with the balls exactly a pitch apart), as it calls
    # none of the real healthy windows
    healthy = out["cwru_randomised"]["trained_on"]["monitor_calls_on_training"]["normal"]
    assert sum(healthy.values()) == 100 and healthy["none"] >= 95, healthy
    assert "defect_profile" in out["cwru_randomised"]["trained_on"]["ranges"]
    assert out["hit_sm_randomised"]["trained_on"]["rigs"] == {"hit_sm_sq.yaml": 195,
                                                             "hit_sm_sb.yaml": 205}
    assert paper["cwru"]["accuracy"] < 0.5
    assert rand["cwru"]["accuracy"] > paper["cwru"]["accuracy"] + 0.3
