"""Datasets on rig files (issue 23): the ``rig`` key and the factors of
:data:`bearing_ros.dataset.rigs.RIG_QUANTITIES`, checked before any work; every drawn value and
the rig file's name in the manifest; a record is the streaming simulator on the rig's scaled
realism, computed here on its own; the same spec gives the same bytes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import bearing_ros.dataset as bd
from bearing_ros.cli import main
from bearing_ros.dataset import engine
from bearing_ros.dataset.plan import plan
from bearing_ros.dataset.rigs import RIG_QUANTITIES, scaled_realism
from bearing_ros.dataset.shard import add_sensor, record_model
from bearing_ros.dataset.spec import (STRUCTURE_QUANTITIES, SpecError, dump_spec, load_spec,
                                      parse_spec)
from bearing_ros.physics.bearing import get_bearing
from bearing_ros.physics.integrator import simulate
from bearing_ros.physics.rig import load_rig_file
from conftest import REPO, spec_from
from test_dataset_profile import BASE as PROFILES

RIGS = REPO / "config" / "rigs"
BASE = {"records": 8, "duration_s": 0.2, "fs_hz": 12000, "seed": 5, "bearing": "6205",
        "conditions": ["normal", "outer", "inner", "ball"], "indicators": False,
        "rpm": [1700, 1800], "defect_width_mm": [0.2, 0.6],
        "rig": {"choice": ["cwru_drive_end", "paper"]},
        "mode_freq_scale": [0.8, 1.25], "mode_zeta_scale": {"choice": [0.5, 1.0, 2.0]},
        "daq_noise_scale": [0.5, 2.0], "tone_scale": [0.0, 2.0], "noise_rms": [0.0, 0.1],
        "sensor_gain": [0.9, 1.1], "shard_records": 4}
"""8 records of 0.2 s at 12 kHz on two rigs, two shards."""


@pytest.fixture(scope="module")
def reference(tmp_path_factory, client) -> Path:
    out = tmp_path_factory.mktemp("rigs") / "ds"
    engine.build(spec_from(BASE), out, client=client)
    return out


@pytest.mark.parametrize("changes, words", [
    ({"rig": "no_such_rig"}, "rig: no rig file 'no_such_rig'"),
    ({"rig": {"choice": []}}, "rig: expected a rig file or {choice"),
    ({"rig": {"choice": ["paper", "paper.yaml"]}}, "rig: a rig file is listed twice"),
    ({"rig": 3}, "rig: a rig file is named by its path"),
    ({"housing_mass_kg": 1.0}, "housing_mass_kg: the rig file sets the structure"),
    ({"rig": None}, "mode_freq_scale: scales a rig file's part, give a 'rig'"),
    ({"mode_freq_scale": [0.1, 1.0]}, "mode_freq_scale: must lie in [0.25, 4], got 0.1"),
    ({"mode_zeta_scale": [1.0, 9.0]}, "mode_zeta_scale: 9 takes modes.zeta of "
                                      "cwru_drive_end.yaml out of range"),
    ({"surface_scale": [1.0, 1.0]}, "surface_scale: empty range"),
])
def test_bad_rig_keys_are_refused_in_one_line_writing_nothing(changes, words, tmp_path,
                                                               capsys) -> None:
    with pytest.raises(SpecError) as err:
        spec_from(BASE, **changes)
    assert words in str(err.value) and "\n" not in str(err.value)
    path = tmp_path / "spec.yaml"  # the same on the command line
    path.write_text(yaml.safe_dump({k: v for k, v in {**BASE, **changes}.items()
                                    if v is not None}))
    assert main(["dataset", str(path), "-o", str(tmp_path / "out")]) == 2
    assert words in capsys.readouterr().err and not (tmp_path / "out").exists()


def test_rig_paths_are_relative_to_the_spec_and_its_content_is_in_the_fingerprint(
        tmp_path) -> None:
    rig = yaml.safe_load((RIGS / "cwru_drive_end.yaml").read_text())
    (tmp_path / "mine.yaml").write_text(yaml.safe_dump(rig))
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump({**BASE, "rig": {"choice": ["mine.yaml", "paper"]}}))
    spec = load_spec(path)
    assert [r.name for r in spec.rigs] == ["mine.yaml", "paper.yaml"]
    rig["daq"]["noise_m_s2_per_rthz"] *= 2
    (tmp_path / "mine.yaml").write_text(yaml.safe_dump(rig))
    edited = load_spec(path)
    assert edited.fingerprint() != spec.fingerprint()
    again = parse_spec(yaml.safe_load(dump_spec(edited)))
    assert again.fingerprint() == edited.fingerprint()


def test_records_of_a_rig_with_realism_run_alone_and_draw_both_rigs() -> None:
    p = plan(spec_from(BASE, records=64, rpm=1800, noise_rms=None, sensor_gain=None))
    names = np.array([p.spec.rigs[k].name for k in p.rig])
    assert set(names) == {"cwru_drive_end.yaml", "paper.yaml"}
    lone = {int(i) for ids, units in zip(p.shards, p.units) for u in units if not u.lockstep
            for i in ids[u.start:u.stop]}
    assert lone >= set(np.flatnonzero(names == "cwru_drive_end.yaml"))
    assert any(u.lockstep for units in p.units for u in units)  # the paper's rig in blocks


def test_manifest_holds_the_rig_and_every_drawn_value(reference: Path) -> None:
    m = bd.open(reference).manifest.to_pandas()
    cwru = load_rig_file(RIGS / "cwru_drive_end.yaml")
    assert set(m["rig"]) == {"cwru_drive_end.yaml", "paper.yaml"}
    assert "Rig files (`rig` column; one drawn per record): `cwru_drive_end.yaml`, `paper.yaml`" \
        in (reference / "README.md").read_text()
    for q in RIG_QUANTITIES:
        assert q in m.columns
    assert m["mode_freq_scale"].between(0.8, 1.25).all() and m["mode_freq_scale"].nunique() == 8
    assert set(m["mode_zeta_scale"]) <= {0.5, 1.0, 2.0}
    assert (m["surface_scale"] == 1.0).all()
    for name, rig in (("cwru_drive_end.yaml", cwru), ("paper.yaml", load_rig_file(None))):
        rows = m[m["rig"] == name]
        for q in STRUCTURE_QUANTITIES:  # the rig file's structure (here both the paper's)
            assert (rows[q] == getattr(rig.structure, q)).all(), (name, q)


def test_a_rig_record_is_the_streaming_simulator_on_the_scaled_realism(reference: Path) -> None:
    ds = bd.open(reference)
    rows = ds.manifest.to_pylist()
    bearing = get_bearing("6205")
    checked = 0
    for rid, row in enumerate(rows):
        if row["rig"] != "cwru_drive_end.yaml":
            continue
        rig = load_rig_file(RIGS / row["rig"])
        model = record_model(bearing, row["condition"], row, rig.structure)
        a = simulate(model, 0.2, 12000, settle_s=0.05, seed=row["seed"],
                     cage_slip=row["cage_slip"], realism=scaled_realism(rig.realism, row),
                     sensor_gain=rig.sensor_gain)
        want = add_sensor(a, row["seed"], row["sensor_gain"], row["noise_rms"])
        np.testing.assert_allclose(ds.signals([rid])[0], want.astype(np.float32), rtol=1e-6,
                                   atol=1e-6 * float(np.abs(want).max()))
        plain = simulate(model, 0.2, 12000, settle_s=0.05, seed=row["seed"],
                         realism=rig.realism)
        assert not np.allclose(plain, a)  # the factors act
        checked += 1
    assert checked >= 2


def test_same_spec_and_seed_give_the_same_bytes(tmp_path, reference: Path) -> None:
    engine.build(spec_from(BASE), tmp_path / "again", workers=1)
    for name in ("manifest.parquet", *(f"shards/{p.name}" for p in
                                       sorted((reference / "shards").glob("*.parquet")))):
        assert (tmp_path / "again" / name).read_bytes() == (reference / name).read_bytes(), name


def test_both_spall_profiles_are_drawn_and_each_record_is_its_model(tmp_path: Path,
                                                                   client) -> None:
    """``defect_profile`` drawn per record (the spec's checks: test_dataset_profile.py)."""
    out = tmp_path / "ds"
    engine.build(spec_from(PROFILES), out, client=client)
    ds = bd.open(out)
    rows = ds.manifest.to_pylist()
    assert {r["defect_profile"] for r in rows} == {"step", "geometric"}
    assert "Spall profile (`defect_profile` column; one drawn per record): `step`, " \
           "`geometric`" in (out / "README.md").read_text()
    bearing = get_bearing("6205")
    for rid, row in enumerate(rows[:4]):
        model = record_model(bearing, row["condition"], row, profile=row["defect_profile"])
        assert model.geometric == (row["defect_profile"] == "geometric")
        a = simulate(model, 0.2, 12000, settle_s=0.05)
        want = add_sensor(a, row["seed"], row["sensor_gain"], row["noise_rms"])
        np.testing.assert_allclose(ds.signals([rid])[0], want.astype(np.float32), rtol=1e-5,
                                   atol=1e-5 * float(np.abs(want).max()))
        other = "step" if row["defect_profile"] == "geometric" else "geometric"
        b = simulate(record_model(bearing, row["condition"], row, profile=other), 0.2, 12000,
                     settle_s=0.05)
        assert not np.allclose(a, b)  # the profile acts


WARMED = """
import json, sys
from pathlib import Path
import yaml
from numba.core.dispatcher import Dispatcher
from bearing_ros.dataset import engine
from bearing_ros.dataset.plan import plan
from bearing_ros.dataset.shard import indicator_rows, simulate_rows
from bearing_ros.dataset.spec import parse_spec

def loaded():
    return {(name, key, str(sig)) for name, module in list(sys.modules.items())
            if name.startswith("bearing_ros.") for key, obj in vars(module).items()
            if isinstance(obj, Dispatcher) and obj.__module__ == name for sig in obj.signatures}

data = json.loads(sys.argv[1])
spec = parse_spec(data, yaml.safe_dump(data))
settings = engine.settings_for(spec, "float32")
engine.warm_up(engine.kernel_parts(settings), settings)
before = loaded()
the_plan = plan(spec)
for k in range(len(the_plan.shards)):
    task = engine.shard_task(the_plan, k, Path("/nonexistent"), settings)
    indicator_rows(simulate_rows(task)[1].astype("float32"), task)
print(json.dumps([len(before), sorted(map(list, loaded() - before))]))
"""


@pytest.mark.slow  # a fresh process warms up and runs a rig shard (the default tier is at 3 min)
def test_the_workers_warm_up_loads_every_kernel_a_rig_shard_and_its_indicators_call() -> None:
    """A worker's warm-up for a spec on a rig with realism (:func:`~bearing_ros.dataset.engine.
    kernel_parts`: the rig variant too) and indicators (the analysis on a synthetic record)
    leaves nothing for its first shard to load from numba's cache (or compile, which may round
    differently: :mod:`bearing_ros.physics.warm`), in a fresh process."""
    spec = spec_from(BASE, indicators=True, duration_s=0.5)
    settings = engine.settings_for(spec, "float32")
    assert engine.kernel_parts(settings) == ("lockstep", "lone", "rig")
    plain = engine.settings_for(spec_from(BASE, rig="paper", mode_freq_scale=None,
                                          mode_zeta_scale=None, daq_noise_scale=None,
                                          tone_scale=None), "float32")
    assert engine.kernel_parts(plain) == ("lockstep", "lone")
    names = {engine.WarmKernels(engine.kernel_parts(settings), settings).name,
             engine.WarmKernels(engine.kernel_parts(settings)).name, engine.WarmKernels().name}
    assert len(names) == 3  # a worker warmed for one run warms again for another's parts
    data = {**BASE, "indicators": True, "duration_s": 0.5}
    done = subprocess.run([sys.executable, "-c", WARMED, json.dumps(data)], cwd=REPO,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    count, new = json.loads(done.stdout.strip().splitlines()[-1])
    assert count > 0 and new == []
