"""Labelled datasets: the spec's checks, the plan, the Dask engine (determinism, resume after a
kill, failed tasks, directory checks), what the shards hold against independent computations,
the loader and the PyTorch recipe of docs/datasets.md."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import textwrap
import time
import types
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

import bearing_ros.dataset as bd
from bearing_ros.analysis.diagnostics import analyze, feature_names
from bearing_ros.cli import main
from bearing_ros.dataset import engine
from bearing_ros.dataset.layout import DatasetError
from bearing_ros.dataset.plan import LOCKSTEP_MIN, plan
from bearing_ros.dataset.shard import (META_KEY, ShardTask, file_sha256, read_identity,
                                       record_model, run_shard, verify_shard, write_table)
from bearing_ros.dataset.spec import QUANTITIES, SpecError, dump_spec, parse_spec
from bearing_ros.physics.bearing import get_bearing
from bearing_ros.physics.integrator import simulate
from bearing_ros.physics.kernels import LOCKSTEP_LANES
from bearing_ros.physics.model import CONDITIONS
from conftest import REPO, spec_from

BASE = {"records": 40, "duration_s": 0.25, "fs_hz": 12800, "seed": 11,
        "conditions": ["normal", "outer", "inner"], "rpm": {"choice": [1500, 1800]},
        "load_n": [800, 3000], "clearance_um": [0, 60], "noise_rms": [0.05, 0.5],
        "sensor_gain": [0.8, 1.2], "housing_stiffness_n_per_m": [1.0e9, 1.4e9],
        "shard_records": 16}
"""A small spec: 40 records of 0.25 s in 3 shards (two lock-step blocks, 8 lone records)."""


def spec_of(**changes) -> bd.spec.Spec:
    return spec_from(BASE, **changes)


@pytest.fixture(scope="module")
def reference(tmp_path_factory, client) -> Path:
    """The small spec's dataset, made once on two workers."""
    out = tmp_path_factory.mktemp("reference") / "ds"
    engine.build(spec_of(), out, client=client)
    return out


def shard_bytes(path: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((path / "shards").glob("*.parquet"))}


# --- the spec -----------------------------------------------------------------------------------

@pytest.mark.parametrize("changes, words", [
    ({"clearence_um": 20}, "unknown key 'clearence_um'"),
    ({"seed": None}, "missing key 'seed'"),
    ({"load_n": [800, 800]}, "load_n: empty range [800, 800]"),
    ({"load_n": [3000, 800]}, "load_n: empty range"),
    ({"rpm": [900, 1200, 1500]}, "rpm: a list is a [low, high] range"),
    ({"rpm": {"choice": []}}, "rpm: choice needs a non-empty list"),
    ({"rpm": {"pick": [1]}}, "rpm: a mapping must be {choice"),
    ({"clearance_um": [0, 600]}, "clearance_um: must lie in [0, 500] um, got 600"),
    ({"rpm": 0}, "rpm: must lie in (0, 20000] rev/min, got 0 (the analysis needs a turning"),
    ({"cage_slip": 0.5}, "cage_slip: must lie in [0, 0.2]"),
    ({"fs_hz": 100}, "fs_hz: must lie in [1000, 204800] Hz, got 100"),
    ({"sensor_gain": 0}, "sensor_gain: must lie in (0, 100]"),
    ({"poisson": 0.6}, "poisson: must lie in (0, 0.5]"),
    ({"housing_mass_kg": -1}, "housing_mass_kg: must be non-negative"),
    ({"defect_width_mm": [0, 1]}, "defect_width_mm reaches 0 but the conditions hold 'outer'"),
    ({"duration_s": 0.1}, "too short for the indicators at 1500 rpm"),
    ({"conditions": ["normal", "cracked"]}, "unknown condition 'cracked'"),
    ({"conditions": []}, "conditions: expected a non-empty list"),
    ({"grid": {"rpm": [1500]}}, "give either 'records'"),
    ({"records": None}, "give either 'records'"),
    ({"records": 0}, "records: must lie between 1"),
    ({"records": True}, "records: expected an integer"),
    ({"seed": -1}, "seed: must lie between 0"),
    ({"fs_hz": "fast"}, "fs_hz: expected a number"),
    ({"repeats": 2}, "'repeats' goes with 'grid'"),
    ({"bearing": "9999"}, "bearing:"),
    ({"records": None, "grid": {"rpm": [1500, 1500]}}, "grid: rpm lists a value twice"),
    ({"records": None, "grid": {"torque": [1]}}, "grid: unknown quantity 'torque'"),
    ({"records": None, "grid": {"load_n": [800]}}, "load_n: given both on the grid"),
    ({"indicators": "yes"}, "indicators: expected true or false"),
    ({"shard_records": 200000}, "shard_records: must lie between 1 and 100000"),
])
def test_bad_specs_are_refused_in_one_line(changes, words) -> None:
    with pytest.raises(SpecError) as err:
        spec_of(**changes)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_bad_spec_on_the_command_line_changes_nothing(tmp_path, capsys) -> None:
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump({**BASE, "load_n": [5, 1]}))
    assert main(["dataset", str(path), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "load_n: empty range" in err and str(path) in err
    assert not (tmp_path / "out").exists()
    path.write_text("records: [1,\n")
    assert main(["dataset", str(path), "-o", str(tmp_path / "out")]) == 2
    assert "not valid YAML (line" in capsys.readouterr().err


def test_dumped_spec_reads_back_equal() -> None:
    for spec in (spec_of(), spec_of(records=None, repeats=2, rpm=None, clearance_um=None,
                                    grid={"rpm": [1500, 1800], "clearance_um": [10, 30]})):
        again = parse_spec(yaml.safe_load(dump_spec(spec)))
        assert again.fingerprint() == spec.fingerprint()
    assert spec_of(seed=12).fingerprint() != spec_of().fingerprint()


# --- the plan -----------------------------------------------------------------------------------

def test_records_depend_on_seed_and_record_id_only() -> None:
    """Record r is the same in a 40- and an 80-record spec and whatever the shard size: its
    quantities, condition and seed come from (seed, r) alone."""
    a, b = plan(spec_of()), plan(spec_of(records=80, shard_records=48))
    assert np.array_equal(a.seed, b.seed[:40])
    assert list(a.condition) == list(b.condition[:40])
    for q in QUANTITIES:
        assert np.array_equal(a.values[q], b.values[q][:40]), q
    other = plan(spec_of(seed=12))
    assert not np.array_equal(a.values["load_n"], other.values["load_n"])


def test_draws_follow_the_spec() -> None:
    p = plan(spec_of(records=3000, shard_records=64))
    assert set(np.unique(p.values["rpm"])) == {1500.0, 1800.0}
    load = p.values["load_n"]
    assert 800 <= load.min() and load.max() <= 3000
    assert abs(np.mean(load) - 1900) < 40  # uniform: mean 1900, sd of the mean 12
    assert np.all(p.values["sensor_mass_kg"] == 0.02)  # left out: the model's default
    counts = {c: int(np.sum(p.condition == c)) for c in CONDITIONS}
    assert counts == {"normal": 1000, "outer": 1000, "inner": 1000, "ball": 0}
    balls = plan(spec_of(records=10, shard_records=64, conditions=["ball", "normal"]))
    assert list(balls.condition[:4]) == ["ball", "normal", "ball", "normal"]
    assert np.unique(p.seed).size == p.seed.size and p.seed.min() >= 0
    # adding a randomised quantity leaves the others' draws alone
    q = plan(spec_of(records=3000, shard_records=64, cage_slip=[0.0, 0.02]))
    assert np.array_equal(p.values["load_n"], q.values["load_n"])


def test_grid_gives_every_combination_repeats_times() -> None:
    spec = spec_of(records=None, repeats=2, rpm=None, clearance_um=None,
                   grid={"rpm": [1500, 1800], "clearance_um": [0, 20, 40]})
    p = plan(spec)
    assert len(p) == 3 * 2 * 3 * 2
    combos = [(c, r, k) for c, r, k in zip(p.condition, p.values["rpm"],
                                            p.values["clearance_um"])]
    assert len(set(combos)) == 18 and all(combos.count(x) == 2 for x in set(combos))
    assert 800 <= p.values["load_n"].min() and len(set(p.values["load_n"])) == len(p)


def test_shards_hold_whole_lockstep_blocks() -> None:
    p = plan(spec_of(records=200, shard_records=40, cage_slip={"choice": [0.0, 0.01]}))
    assert sorted(np.concatenate(p.shards).tolist()) == list(range(200))
    for ids, units in zip(p.shards, p.units):
        assert ids.size <= 40 and units[0].start == 0 and units[-1].stop == ids.size
        for unit in units:
            rows = ids[unit.start:unit.stop]
            if unit.lockstep:
                assert LOCKSTEP_MIN <= rows.size <= LOCKSTEP_LANES
                assert np.unique(p.values["rpm"][rows]).size == 1
                assert np.all(p.values["cage_slip"][rows] == 0)
    slip = np.flatnonzero(p.values["cage_slip"] > 0)
    lone = np.concatenate([ids[u.start:u.stop] for ids, units in zip(p.shards, p.units)
                           for u in units if not u.lockstep])
    assert set(slip) <= set(lone)


# --- what the shards hold -----------------------------------------------------------------------

def test_layout_manifest_and_card(reference: Path) -> None:
    spec = spec_of()
    assert (reference / "spec.yaml").read_text() == spec.text
    manifest = pq.read_table(reference / "manifest.parquet")
    assert manifest.column("record_id").to_pylist() == list(range(40))
    for name in ("condition", *QUANTITIES, "fs_hz", "seed", "shard", "row"):
        assert name in manifest.column_names
    p = plan(spec)
    assert np.array_equal(manifest.column("seed").to_numpy(), p.seed)
    for shard, row, rid in zip(manifest.column("shard").to_pylist(),
                               manifest.column("row").to_pylist(), range(40)):
        table = pq.read_table(reference / shard, columns=["record_id"])
        assert table.column("record_id")[row].as_py() == rid
    first = pq.read_table(reference / manifest.column("shard")[0].as_py())
    assert first.schema.field("x").type.value_type == "float"
    assert set(feature_names()) <= set(first.column_names)
    card = (reference / "README.md").read_text()
    assert "license: cc-by-4.0" in card
    for c in sorted(set(p.condition)):
        n = int(np.sum(p.condition == c))
        assert f"| {c} | {n} |" in card


def test_a_record_is_the_model_with_gain_and_noise(reference: Path) -> None:
    """Stored signals against the integrator run alone on the manifest's row: the sensor gain
    scales it, the rest is white noise of the drawn RMS, uncorrelated between axes."""
    ds = bd.open(reference)
    manifest = ds.manifest.to_pylist()
    bearing = get_bearing("6206")
    residual_rms, target_rms = [], []
    for rid in (0, 1, 5, 37):  # lock-step (1500 and 1800 rpm) and lone records
        row = manifest[rid]
        model = record_model(bearing, row["condition"], row)
        a = simulate(model, 0.25, 12800, settle_s=0.05)
        x = ds.signals([rid])[0].astype(np.float64)
        noise = x - row["sensor_gain"] * a
        residual_rms.append(np.sqrt(np.mean(noise ** 2)))
        target_rms.append(row["noise_rms"])
        assert abs(np.corrcoef(noise[0], noise[1])[0, 1]) < 0.05
        assert abs(np.corrcoef(noise[1], a[1])[0, 1]) < 0.05
    np.testing.assert_allclose(residual_rms, target_rms, rtol=0.03)


def test_indicators_are_the_monitors_on_the_stored_y(reference: Path) -> None:
    ds = bd.open(reference)
    table = ds.indicators().to_pylist()
    y = ds.signals([7])[0, 1].astype(np.float64)
    analysis = analyze(y, 12800.0, get_bearing("6206"), table[7]["rpm"])
    for name in feature_names():
        assert table[7][name] == pytest.approx(analysis.features[name], rel=1e-9, abs=1e-12)
    assert table[7]["fault_call"] == analysis.decision.fault


def test_record_does_not_depend_on_its_shard(tmp_path, client, reference) -> None:
    """Other shard sizes put records in other blocks: the samples agree to float32 rounding."""
    other = tmp_path / "other"
    engine.build(spec_of(shard_records=32), other, client=client)
    a, b = bd.open(reference).signals(), bd.open(other).signals()
    scale = np.abs(a).max(axis=2, keepdims=True)
    assert np.all(np.abs(a.astype(float) - b) <= 2e-6 * scale)


def test_same_bytes_whatever_the_workers_and_order(tmp_path, reference) -> None:
    """One worker, and three with the shards finishing in reverse order (thread clusters, where
    the reference had two worker processes) give the reference's bytes."""
    def shuffled(task: ShardTask) -> dict:
        time.sleep(0.3 * (3 - task.index))  # the order under test: the last shard first
        return run_shard(task)

    from distributed import Client, LocalCluster
    for name, workers, task in (("one", 1, run_shard), ("shuffled", 3, shuffled)):
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=False,
                          dashboard_address=":0") as cluster, Client(cluster) as threads:
            engine.build(spec_of(), tmp_path / name, client=threads, task=task)
    want = shard_bytes(reference)
    assert len(want) == 3
    assert shard_bytes(tmp_path / "one") == want
    assert shard_bytes(tmp_path / "shuffled") == want
    assert (tmp_path / "one" / "manifest.parquet").read_bytes() == \
        (reference / "manifest.parquet").read_bytes()


def test_float64_and_a_scheduler_address(tmp_path, client, reference) -> None:
    out = tmp_path / "f64"
    engine.build(spec_of(), out, scheduler=client.cluster.scheduler_address, dtype="float64")
    a, b = bd.open(out).signals(), bd.open(reference).signals()
    assert a.dtype == np.float64 and np.array_equal(a.astype(np.float32), b)


# --- directories, resume, failures ------------------------------------------------------------

def test_directories_are_checked_before_any_work(tmp_path, reference) -> None:
    before = {p: p.stat().st_mtime_ns for p in reference.rglob("*")}
    with pytest.raises(DatasetError, match="already holds this dataset .complete.; --resume"):
        engine.build(spec_of(), reference)
    with pytest.raises(DatasetError, match="holds another dataset .* differs in 'seed'"):
        engine.build(spec_of(seed=12), reference)
    with pytest.raises(DatasetError, match="made with dtype 'float32', this run has 'float64'"):
        engine.build(spec_of(), reference, resume=True, dtype="float64")
    assert {p: p.stat().st_mtime_ns for p in reference.rglob("*")} == before
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(DatasetError, match="not empty and holds no dataset"):
        engine.build(spec_of(), tmp_path)
    with pytest.raises(DatasetError, match="exists and is not a directory"):
        engine.build(spec_of(), tmp_path / "notes.txt")
    with pytest.raises(DatasetError, match="not a complete dataset"):
        bd.open(tmp_path)


@pytest.mark.slow  # about 5 s: a worker killed mid-shard, then the run resumed
def test_resume_after_a_killed_run(tmp_path, client, reference) -> None:
    """SIGKILL the command mid-run (cluster and all), then resume: the shards it finished are
    kept, the rest made, and the result is byte for byte the uninterrupted run's. A shard
    broken on disk is found and made again."""
    spec = tmp_path / "spec.yaml"
    spec.write_text(spec_of().text)
    out = tmp_path / "ds"
    proc = subprocess.Popen([sys.executable, "-m", "bearing_ros.cli", "dataset", str(spec), "-o",
                             str(out), "--workers", "1"], stdout=subprocess.DEVNULL,
                            stderr=(tmp_path / "stderr").open("w"), start_new_session=True)
    deadline = time.monotonic() + 120
    while not list((out / "shards").glob("*.parquet")) and time.monotonic() < deadline:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = sorted(p.name for p in (out / "shards").glob("*.parquet"))
    assert 1 <= len(done) < 3, (tmp_path / "stderr").read_text()
    assert not (out / "manifest.parquet").exists()
    with pytest.raises(DatasetError, match=f"{len(done)} of 3 shards done.; --resume"):
        engine.build(spec_of(), out, client=client)
    the_plan = plan(spec_of())
    result = engine.build(spec_of(), out, client=client, resume=True)
    kept = sum(ids.size for k, ids in enumerate(the_plan.shards)
               if Path(the_plan.shard_name(k)).name in done)
    assert result.made_records == 40 - kept and result.made_shards == 3 - len(done)
    assert shard_bytes(out) == shard_bytes(reference)
    broken = out / "shards" / "shard-00001.parquet"
    broken.write_bytes(broken.read_bytes()[:-100])
    result = engine.build(spec_of(), out, client=client, resume=True)
    assert list(result.redone) == [1] and result.made_shards == 1
    assert shard_bytes(out) == shard_bytes(reference)


def fail_shard_one(task: ShardTask) -> dict:
    if task.index == 1:
        raise OSError(28, "No space left on device")
    return run_shard(task)


def test_a_failing_shard_is_reported_by_record_id(tmp_path, client, reference) -> None:
    from distributed import Client, LocalCluster

    out = tmp_path / "ds"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                      dashboard_address=":0") as cluster, Client(cluster) as threads:
        with pytest.raises(DatasetError) as err:
            engine.build(spec_of(), out, client=threads, task=fail_shard_one, retries=1)
    message = str(err.value)
    ids = plan(spec_of()).shards[1]
    assert engine.id_ranges(ids) in message and "after 2 tries" in message
    assert "No space left on device" in message and "\n" not in message
    assert sorted(shard_bytes(out)) == ["shard-00000.parquet", "shard-00002.parquet"]
    assert not (out / "manifest.parquet").exists()
    sums = (out / "shards" / "SHA256SUMS").read_text().splitlines()  # as sha256sum -c reads it
    assert sums == [f"{file_sha256(out / 'shards' / n)}  {n}"
                    for n in ("shard-00000.parquet", "shard-00002.parquet")]
    engine.build(spec_of(), out, client=client, resume=True)
    assert shard_bytes(out) == shard_bytes(reference)
    assert not (out / "shards" / "SHA256SUMS").exists()
    assert read_identity(out / "manifest.parquet")["shard_sha256"] == \
        [file_sha256(out / "shards" / n) for n in sorted(shard_bytes(out))]


def test_a_task_failing_once_is_retried(tmp_path) -> None:
    from distributed import Client, LocalCluster

    marker = tmp_path / "failed-once"

    def flaky(task: ShardTask) -> dict:
        if task.index == 2 and not marker.exists():
            marker.write_text("")
            raise RuntimeError("worker lost its disk for a moment")
        return run_shard(task)

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=":0") as cluster, Client(cluster) as threads:
        result = engine.build(spec_of(), tmp_path / "ds", client=threads, task=flaky)
    assert marker.exists() and result.made_shards == 3


def copy_of(reference: Path, tmp_path: Path) -> Path:
    out = tmp_path / "ds"
    shutil.copytree(reference, out)
    return out


def test_resume_never_writes_through_a_link_in_the_dataset(tmp_path, client, reference) -> None:
    """A shard that is a link to a user's file, or a dangling link, is made again in its place:
    the remade shard went through the link into its target. A ``shards`` folder that is a link
    is refused before any work."""
    out = copy_of(reference, tmp_path)
    victim, outside = tmp_path / "victim.parquet", tmp_path / "outside.parquet"
    victim.write_bytes(b"a user's file")
    for k, target in ((1, victim), (2, outside)):
        shard = out / "shards" / f"shard-0000{k}.parquet"
        shard.unlink()
        shard.symlink_to(target)
    result = engine.build(spec_of(), out, client=client, resume=True)
    assert victim.read_bytes() == b"a user's file" and not outside.exists()
    assert sorted(result.redone) == [1, 2] and \
        all("a link, not a shard file" in why for why in result.redone.values())
    assert result.made_shards == 2 and shard_bytes(out) == shard_bytes(reference)
    assert not any(p.is_symlink() for p in (out / "shards").iterdir())
    moved = tmp_path / "moved"
    (out / "shards").rename(moved)
    (out / "shards").symlink_to(moved)
    with pytest.raises(DatasetError, match="shards: a link or a file, not the dataset's own"):
        engine.build(spec_of(), out, client=client, resume=True)


def test_resume_remakes_a_rewritten_shard_and_takes_datasets_made_before_hashes(
        tmp_path, client, reference) -> None:
    """A shard rewritten with other values but valid metadata and checksums was kept by resume:
    its SHA-256 differs from the one recorded when it was made, so it is made again. A dataset
    whose manifest has no hashes (made before they were kept) is checked the other ways, kept,
    and gets them."""
    import pyarrow as pa

    out = copy_of(reference, tmp_path)
    shard = out / "shards" / "shard-00001.parquet"
    table = pq.read_table(shard)
    x = table.column("x").combine_chunks()
    doubled = pa.ListArray.from_arrays(x.offsets, pa.compute.multiply(x.flatten(), 2))
    write_table(table.set_column(table.column_names.index("x"), "x", doubled)
                .replace_schema_metadata(table.schema.metadata), shard)
    verify_shard(shard, engine.settings_for(spec_of(), "float32"), plan(spec_of()).shards[1])
    result = engine.build(spec_of(), out, client=client, resume=True)
    assert list(result.redone) == [1] and "not the ones written" in result.redone[1]
    assert shard_bytes(out) == shard_bytes(reference)
    manifest = pq.read_table(out / "manifest.parquet")
    identity = json.loads(manifest.schema.metadata[META_KEY])
    hashes = identity.pop("shard_sha256")
    write_table(manifest.replace_schema_metadata({META_KEY: json.dumps(identity)}),
                out / "manifest.parquet")
    result = engine.build(spec_of(), out, client=client, resume=True)
    assert result.unhashed == 3 and result.made_shards == 0 and not result.redone
    assert read_identity(out / "manifest.parquet")["shard_sha256"] == hashes


@pytest.mark.parametrize("name", ["../outside.parquet", "/tmp/outside.parquet",
                                  "shards/leads-out.parquet"])
def test_the_reader_refuses_manifest_paths_outside_the_dataset(tmp_path, reference,
                                                               name) -> None:
    import pyarrow as pa

    out = copy_of(reference, tmp_path)
    (tmp_path / "outside.parquet").write_bytes((out / "shards" / "shard-00000.parquet")
                                               .read_bytes())
    (out / "shards" / "leads-out.parquet").symlink_to(tmp_path / "outside.parquet")
    opened = bd.open(out)
    manifest = pq.read_table(out / "manifest.parquet")
    shards = manifest.column("shard").combine_chunks()
    names = shards.dictionary.to_pylist()
    names[0] = name
    moved = pa.DictionaryArray.from_arrays(shards.indices, pa.array(names))
    write_table(manifest.set_column(manifest.column_names.index("shard"), "shard", moved),
                out / "manifest.parquet")
    row = int(np.flatnonzero(shards.indices.to_numpy() == 0)[0])
    with pytest.raises(DatasetError, match=re.escape(
            f"manifest.parquet: row {row} names shard {name!r}, outside the dataset")):
        bd.open(out)
    with pytest.raises(DatasetError, match="outside the dataset"):
        opened.read_shard(name)


def test_id_ranges() -> None:
    assert engine.id_ranges(np.array([5, 0, 1, 2, 7, 8])) == "0-2, 5, 7-8"


def test_unreachable_scheduler_is_one_line(monkeypatch, tmp_path) -> None:
    monkeypatch.setattr(engine, "CONNECT_TIMEOUT_S", 1.0)
    with pytest.raises(DatasetError, match="cannot reach the Dask scheduler at tcp://127.0.0.1:9"):
        engine.build(spec_of(), tmp_path / "ds", scheduler="tcp://127.0.0.1:9")
    with pytest.raises(DatasetError, match="--workers sizes the local cluster"):
        engine.build(spec_of(), tmp_path / "ds2", scheduler="tcp://127.0.0.1:9", workers=2)


# --- the command line and the loader --------------------------------------------------------------

def test_command_prints_a_line_per_shard_off_a_terminal(tmp_path, capsys) -> None:
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump({**BASE, "records": 20, "indicators": False}))
    code = main(["dataset", str(spec), "-o", str(tmp_path / "ds"), "--workers", "1"])
    out, err = capsys.readouterr()
    assert code == 0, err
    lines = [line for line in err.splitlines() if line.startswith("dataset: shard")]
    assert len(lines) == 2 and "20/20 records" in lines[-1] and "records/s" in lines[-1]
    assert "20 records in 2 shards" in out
    table = pq.read_table(tmp_path / "ds" / "shards" / "shard-00000.parquet")
    assert table.column_names == ["record_id", "x", "y"]


def test_progress_bar_on_a_terminal() -> None:
    from bearing_ros.commands.dataset import ProgressLine

    class Terminal:
        text = ""

        def isatty(self) -> bool:
            return True

        def write(self, s: str) -> None:
            self.text += s

        def flush(self) -> None:
            pass

    term = Terminal()
    bar = ProgressLine(term)
    bar(engine.Progress(30, 120, 1, 4, 30, 2.0, 0))
    assert term.text.startswith("\rdataset [#######") and "15.0 records/s" in term.text
    assert "ETA 0:06" in term.text and not term.text.endswith("\n")


def test_loader(reference: Path) -> None:
    ds = bd.open(reference)
    assert len(ds) == 40 and ds.conditions == ("normal", "outer", "inner")
    labels = ds.labels()
    assert labels.tolist() == [k % 3 for k in range(40)]
    every = ds.signals()
    some = ds.signals([33, 2, 17])
    assert every.shape == (40, 2, 3200) and every.dtype == np.float32
    assert np.array_equal(some, every[[33, 2, 17]])
    table = ds.table()
    assert table.num_rows == 40 and table.column("record_id").to_pylist() == list(range(40))
    assert np.array_equal(np.asarray(table.column("y")[9].as_py(), np.float32), every[9, 1])
    frame = ds.indicators().to_pandas()
    assert list(frame["record_id"]) == list(range(40)) and "kurtosis" in frame
    assert sum(t.num_rows for t in ds.iter_shards(["record_id"])) == 40


def test_readme_pytorch_recipe_runs(reference: Path) -> None:
    """The recipe in docs/datasets.md, run against a stand-in for the three names it takes from
    torch (torch itself is not a dependency): it yields every record once, float32, with labels."""
    page = (REPO / "docs" / "datasets.md").read_text()
    code = re.search(r"<!-- pytorch recipe -->\n```python\n(.*?)```", page, re.S).group(1)
    data = types.ModuleType("torch.utils.data")
    data.IterableDataset = object
    data.get_worker_info = lambda: None
    utils = types.ModuleType("torch.utils")
    utils.data = data
    torch = types.ModuleType("torch")
    torch.utils, torch.from_numpy = utils, lambda a: a
    saved = {k: sys.modules.get(k) for k in ("torch", "torch.utils", "torch.utils.data")}
    sys.modules.update({"torch": torch, "torch.utils": utils, "torch.utils.data": data})
    try:
        scope: dict = {}
        exec(textwrap.dedent(code), scope)
        items = list(scope["BearingRecords"](str(reference)))
    finally:
        for k, v in saved.items():
            if v is None:
                sys.modules.pop(k, None)
            else:
                sys.modules[k] = v
    assert len(items) == 40
    signal_, label = items[0]
    assert signal_.shape == (2, 3200) and signal_.dtype == np.float32
    assert sorted(int(lab) for _, lab in items) == sorted(bd.open(reference).labels().tolist())



def _allocation_faults() -> tuple[str | None, int]:
    """A worker's MALLOC_TRIM_THRESHOLD_ and its minor page faults over ten rounds of two
    arrays of the size of a one-second record's (200 kB), once a first round has been freed."""
    import resource

    2.0 * np.ones(25_600)
    before = resource.getrusage(resource.RUSAGE_THREAD).ru_minflt
    for _ in range(10):
        2.0 * np.ones(25_600)
    return (os.environ.get("MALLOC_TRIM_THRESHOLD_"),
            resource.getrusage(resource.RUSAGE_THREAD).ru_minflt - before)


def test_local_workers_keep_the_allocator_default(monkeypatch) -> None:
    """Dask's nannies would set MALLOC_TRIM_THRESHOLD_, fixing glibc's mmap threshold: every
    record-sized array mapped afresh, its pages faulting in again (the indicators at 1.7 times
    the CPU). The local workers reuse freed memory: under 400 page faults over twenty arrays of
    49 pages each (0 measured here), not the 1,020 of a worker with the nanny's setting."""
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    with engine.connect(workers=1) as c:
        (trim, faults), = c.run(_allocation_faults).values()
    assert trim is None and faults < 400, (trim, faults)


def test_integrator_on_all_cores_gives_the_same_records() -> None:
    """The benchmark's other arrangement (a shard's blocks in one batch call, spread over the
    cores) simulates the same samples."""
    from bearing_ros.dataset.shard import simulate_rows

    the_plan = plan(spec_of())
    task = engine.shard_task(the_plan, 0, Path("/nonexistent"), engine.settings_for(spec_of(),
                                                                                    "float32"))
    np.testing.assert_array_equal(simulate_rows(task), simulate_rows(task, together=True))


@pytest.mark.slow
def test_worker_memory_does_not_grow_with_records() -> None:
    """A worker holds one shard at a time: 20x the records, the same peak memory."""
    from bearing_ros.bench.dataset import worker_peak_rss_mb

    small, large = worker_peak_rss_mb(500), worker_peak_rss_mb(10_000)
    assert large < small + 30, (small, large)


def test_readme_spec_example_is_valid() -> None:
    """The spec example of docs/datasets.md parses as a spec."""
    page = (REPO / "docs" / "datasets.md").read_text()
    text = re.search(r"The spec \(YAML.*?```yaml\n(.*?)```", page, re.S).group(1)
    spec = parse_spec(yaml.safe_load(text), text)
    assert spec.n_records == 3000 and spec.draws["rpm"].kind == "choice"
    assert spec.draws["housing_stiffness_n_per_m"].values == (1.0e9, 1.4e9)
