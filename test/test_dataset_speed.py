"""Run-ups and coast-downs in datasets (issue 23): ``rpm_end_ratio`` in a spec, checked before
any work; a record is the streaming simulator on its own speed profile, computed here from knots
written out by hand; its indicators are judged with that speed as a speed channel; a spec
without the key plans what it planned before the key existed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import bearing_ros.dataset as bd
from bearing_ros.analysis.diagnostics import analyze
from bearing_ros.bench.transfer import training_set, window_features
from bearing_ros.dataset import engine
from bearing_ros.dataset.plan import plan
from bearing_ros.dataset.shard import add_sensor, record_model
from bearing_ros.dataset.spec import SpecError, load_spec
from bearing_ros.physics.bearing import get_bearing
from bearing_ros.physics.integrator import simulate
from bearing_ros.physics.speed import SpeedProfile
from conftest import REPO, spec_from

BASE = {"records": 6, "duration_s": 0.5, "fs_hz": 12000, "seed": 17, "bearing": "6205",
        "conditions": ["outer", "inner", "normal"], "rpm": [1200, 1500],
        "defect_width_mm": [0.4, 0.8], "noise_rms": 0.01, "shard_records": 3,
        "rpm_end_ratio": {"choice": [0.6, 1.0, 1.5]}}
"""6 records of 0.5 s at 12 kHz, steady, run up or coasting down, indicators on, two shards."""


@pytest.mark.parametrize("changes, words", [
    ({"rpm_end_ratio": 0.1}, "rpm_end_ratio: must lie in [0.25, 4], got 0.1"),
    ({"rpm_end_ratio": [1.0, 9.0]}, "rpm_end_ratio: must lie in [0.25, 4], got 9"),
    ({"rpm": 12000, "rpm_end_ratio": 2.0},
     "rpm_end_ratio: takes the speed at a record's end to 24000 rpm, which must lie in"),
    ({"rpm_end_ratio": 0.25}, "duration_s 0.5 is too short for the indicators at 300 rpm"),
])
def test_a_bad_speed_change_is_refused_in_one_line(changes, words) -> None:
    with pytest.raises(SpecError) as err:
        spec_from(BASE, **changes)
    assert words in str(err.value) and "\n" not in str(err.value)


# Made by the code before rpm_end_ratio existed (4356aea): record 5's seed and draws, and the rig
# files and profiles of records 0-7; the spec's fingerprint (it hashes the rig files' content and
# the spec's draws) of the rigs refitted with the balls' spacing in the prior surface and the
# specs drawing spacing_scale (a later quantity: the draws before it are as they were).
BEFORE = {"cwru_randomised": ("024ecac05bbae996", [1629.2300985990548, 1616.117124878407,
                                                   1.2432738335350062, 0.6559973161326216],
                              ["step", "step", "step", "geometric", "geometric", "step"],
                              [0] * 8),
          "hit_sm_randomised": ("e6ebd3b9920a9b23", [1193.2688116244094, 793.1297839622526,
                                                     1.2432738335350062, 0.6559973161326216],
                                ["step"] * 6, [1, 0, 0, 1, 1, 0, 1, 1])}


@pytest.mark.parametrize("name", sorted(BEFORE))
def test_a_spec_without_the_key_plans_what_it_planned_before(name: str) -> None:
    spec = load_spec(REPO / "config" / "transfer" / f"{name}.yaml")
    p = plan(spec)
    fingerprint, draws, profiles, rigs = BEFORE[name]
    assert spec.fingerprint() == fingerprint
    assert [float(p.values[q][5]) for q in ("rpm", "load_n", "mode_freq_scale",
                                            "daq_noise_scale")] == draws
    assert p.profile[:6].tolist() == profiles and p.rig[:8].tolist() == rigs
    assert np.all(p.values["rpm_end_ratio"] == 1.0)


def test_steady_records_keep_their_lockstep_blocks_and_ramps_run_alone() -> None:
    spec = spec_from(BASE, records=96, rpm=1500, noise_rms=None)
    p = plan(spec)
    ramp = set(np.flatnonzero(p.values["rpm_end_ratio"] != 1.0))
    lone = {int(i) for ids, units in zip(p.shards, p.units) for u in units if not u.lockstep
            for i in ids[u.start:u.stop]}
    assert ramp and ramp <= lone
    assert any(u.lockstep for units in p.units for u in units)


@pytest.fixture(scope="module")
def built(tmp_path_factory, client) -> Path:
    out = tmp_path_factory.mktemp("speed") / "ds"
    engine.build(spec_from(BASE), out, client=client)
    return out


@pytest.mark.slow  # a dataset built on Dask (about 12 s; the default tier is at 3 min)
def test_a_record_is_the_model_on_its_own_speed_profile(built: Path) -> None:
    ds = bd.open(built)
    rows = ds.manifest.to_pylist()
    assert {r["rpm_end_ratio"] for r in rows} == {0.6, 1.0, 1.5}
    bearing = get_bearing("6205")
    start = 0.05  # settle_s: 600 samples at 12 kHz
    for rid, row in enumerate(rows):
        rpm, ratio = row["rpm"], row["rpm_end_ratio"]
        profile = SpeedProfile((start, start + 0.5), (rpm, rpm * ratio))
        model = record_model(bearing, row["condition"], row)
        a = simulate(model, 0.5, 12000, settle_s=start, seed=row["seed"], rpm_profile=profile)
        want = add_sensor(a, row["seed"], row["sensor_gain"], row["noise_rms"])
        np.testing.assert_allclose(ds.signals([rid])[0], want.astype(np.float32), rtol=1e-5,
                                   atol=1e-5 * float(np.abs(want).max()))
        speed = ds.speed_rpm(rid)
        assert speed.shape == (6000,) and speed[0] == rpm
        assert speed[-1] == pytest.approx(rpm + (ratio - 1) * rpm * 5999 / 6000, rel=1e-12)
        if ratio != 1.0:
            steady = simulate(model, 0.5, 12000, settle_s=start, seed=row["seed"])
            assert not np.allclose(steady, a)  # the speed moves


@pytest.mark.slow  # a dataset built on Dask (about 12 s; the default tier is at 3 min)
def test_indicators_and_training_features_take_the_records_speed(built: Path) -> None:
    ds = bd.open(built)
    table = ds.indicators().to_pylist()
    bearing = get_bearing("6205")
    train = training_set(ds, bearing)
    checked = 0
    for rid, row in enumerate(table):
        if row["rpm_end_ratio"] == 1.0:
            continue
        y = ds.signals([rid])[0][1].astype(np.float64)
        shaft_hz = np.linspace(row["rpm"], row["rpm"] * row["rpm_end_ratio"], 6001)[:-1] / 60
        tracked = analyze(y, 12000, bearing, row["rpm"], shaft_hz=shaft_hz)
        assert tracked.order_tracked
        assert row["kurtosis"] == pytest.approx(tracked.features["kurtosis"], rel=1e-12)
        assert row["bpfo_ratio"] == pytest.approx(tracked.features["bpfo_ratio"], rel=1e-9)
        assert row["fault_call"] == tracked.decision.fault
        np.testing.assert_allclose(train.features[rid],
                                   window_features(y, bearing, row["rpm"], shaft_hz), rtol=1e-9)
        plain = analyze(y, 12000, bearing, row["rpm"])
        assert plain.features["bpfo_ratio"] != tracked.features["bpfo_ratio"]
        checked += 1
    assert checked >= 3
