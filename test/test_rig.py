"""The rig as data (issue 11): structure files read, refused in one line, simulated by
``simulate`` and the simulator node, assumed by ``analyze`` and the monitor's core."""

from __future__ import annotations

import json
import re
from dataclasses import fields

import numpy as np
import pytest
import yaml

from bearing_ros import cli
from bearing_ros.analysis.stream_facts import MonitorSettings, StreamFacts
from bearing_ros.analysis.stream_monitor import StreamMonitor
from bearing_ros.io import records
from bearing_ros.io.stream import Chunk
from bearing_ros.limits import LIMITS
from bearing_ros.physics.bearing import get_bearing
from bearing_ros.physics.model import Structure
from bearing_ros.physics.rig import RIG_KEYS, SWITCHES, Rig, load_rig_file

from conftest import REPO
from monitor_support import FS, NOISE_RMS, simulated, coarse_calibrator


def test_every_key_has_a_range_holding_the_default() -> None:
    assert RIG_KEYS == (*(f.name for f in fields(Structure)), "sensor_gain")
    for key, value in Rig().as_dict().items():
        assert key in SWITCHES or LIMITS[key].contains(value), key


def test_a_file_sets_what_it_names_and_keeps_the_rest(tmp_path) -> None:
    path = tmp_path / "rig.yaml"
    path.write_text("housing_damping_ns_per_m: 1879.24\nsensor_gain: 0.9\n")
    rig = load_rig_file(path)
    assert rig.sensor_gain == 0.9
    assert rig.structure.housing_damping_ns_per_m == 1879.24
    assert rig.structure.housing_mass_kg == Structure().housing_mass_kg
    path.write_text("")
    assert load_rig_file(path) == Rig()


@pytest.mark.parametrize("content, words", [
    ("housing_mas_kg: 0.5\n", "unknown key 'housing_mas_kg'"),
    ("poisson: 0.7\n", "poisson must lie in (0, 0.5]"),
    ("sensor_gain: 0\n", "sensor_gain must lie in (0, 100]"),
    ("housing_mass_kg: heavy\n", "housing_mass_kg must be a number"),
    ("- 1\n- 2\n", "a structure file is a mapping"),
    ("a: [\n", "malformed YAML"),
])
def test_bad_files_are_one_line_naming_file_and_key(tmp_path, capsys, content, words) -> None:
    path = tmp_path / "rig.yaml"
    path.write_text(content)
    with pytest.raises(ValueError) as info:
        load_rig_file(path)
    assert str(info.value).startswith(f"{path}: ") and words in str(info.value)
    assert "\n" not in str(info.value)
    assert "0.7" not in str(info.value) and "heavy" not in str(info.value)  # no value echoed
    assert cli.main(["simulate", "--structure-file", str(path), "-o",
                     str(tmp_path / "x.npz")]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and "\n" not in err and not (tmp_path / "x.npz").exists()


def test_simulate_scales_by_the_gain_and_simulates_the_structure(tmp_path, capsys) -> None:
    args = ["simulate", "--condition", "outer", "--duration-s", "0.2", "--seed", "3"]
    out = {}
    for name, content in (("plain", ""), ("gain", "sensor_gain: 2.0\n"),
                          ("damped", "housing_damping_ns_per_m: 1879.24\n")):
        rig = tmp_path / f"{name}.yaml"
        rig.write_text(content)
        assert cli.main([*args, "--structure-file", str(rig), "-o",
                         str(tmp_path / f"{name}.npz")]) == 0
        out[name] = records.read_record(tmp_path / f"{name}.npz").channels["y"]
    capsys.readouterr()
    np.testing.assert_allclose(out["gain"], 2.0 * out["plain"], rtol=1e-12, atol=1e-12)
    assert cli.main([*args, "--noise-rms", "0.5", "--structure-file", str(tmp_path / "gain.yaml"),
                     "-o", str(tmp_path / "noisy.npz")]) == 0
    noise = records.read_record(tmp_path / "noisy.npz").channels["y"] - out["gain"]
    assert np.std(noise) == pytest.approx(0.5, rel=0.05)  # the noise after the gain, not x2
    assert not np.allclose(out["damped"], out["plain"], rtol=1e-3)
    meta = records.read_record(tmp_path / "gain.npz").meta
    assert meta["rig"]["sensor_gain"] == 2.0


def test_analyze_takes_the_assumed_gain(tmp_path, capsys, monkeypatch) -> None:
    """A record of a sensor reading 2x, analysed assuming that gain, reads as the plain one."""
    from bearing_ros.commands import analyze

    monkeypatch.setattr(analyze, "calibrator_from_args", lambda args: coarse_calibrator())
    x = simulated("outer", 40.0)
    meta = {"fs_hz": FS, "noise_rms_m_s2": NOISE_RMS,
            "operating": {"rpm": 1500.0, "load_n": 1600.0}}
    records.write_record(tmp_path / "plain.npz", np.stack([x, x]), FS, meta)
    records.write_record(tmp_path / "double.npz", np.stack([2 * x, 2 * x]), FS, meta)
    rig = tmp_path / "rig.yaml"
    rig.write_text("sensor_gain: 2\n")
    assert cli.main(["analyze", str(tmp_path / "plain.npz"), "--json"]) == 0
    plain = capsys.readouterr().out
    assert cli.main(["analyze", str(tmp_path / "double.npz"), "--structure-file", str(rig),
                     "--json"]) == 0
    assert capsys.readouterr().out == plain


def test_the_monitor_core_divides_by_the_assumed_gain() -> None:
    x = simulated("outer", 40.0)
    facts = StreamFacts(FS, get_bearing("6206"), 1500.0, noise_rms=NOISE_RMS)
    reports = []
    for gain in (1.0, 3.0):
        core = StreamMonitor(MonitorSettings(rig=Rig(sensor_gain=gain)), coarse_calibrator(),
                             fallback=facts)
        # flush: a stream's first chunk waits for a speed channel until the next chunk
        events = core.chunk(Chunk(0, 0, np.stack([x, x])[:, :int(FS)] * gain), 0)
        events += core.flush()
        reports.append(events.updates[-1].report)
    assert reports[0].clearance_um == reports[1].clearance_um
    assert reports[0].features["kurtosis"] == pytest.approx(reports[1].features["kurtosis"])


def test_simulator_settings_read_the_file_and_take_a_live_gain(tmp_path) -> None:
    from bearing_ros.nodes.simulator import PARAMETERS, Settings

    rig = tmp_path / "rig.yaml"
    rig.write_text("sensor_gain: 0.9\nhousing_mass_kg: 0.5\n")
    values = {p.name: p.default for p in PARAMETERS}
    values["structure_file"] = str(rig)
    first = Settings.from_values(values)
    assert first.gain == pytest.approx(0.9) and first.filed_rig.structure.housing_mass_kg == 0.5
    live = Settings.from_values(dict(values, sensor_gain=2.0), first)
    assert live.gain == pytest.approx(1.8) and not live.restarts(first)
    plain = Settings.from_values(dict(values, structure_file=""), live)
    assert plain.restarts(live) and plain.gain == 1.0
    rig.write_text("sensor_gian: 1\n")
    with pytest.raises(ValueError, match="unknown key 'sensor_gian'"):
        Settings.from_values(dict(values, structure_file=str(rig) + ""), plain)


# --- the rig's sections (issue 21) ----------------------------------------------------------

RIGS = REPO / "config" / "rigs"


def test_the_shipped_paper_rig_is_the_default_and_the_fitted_rigs_say_what_they_fitted() -> None:
    assert load_rig_file(RIGS / "paper.yaml") == Rig()
    cwru = load_rig_file(RIGS / "cwru_drive_end.yaml")
    assert json.loads(cwru.fitted_on)["record"] == "cwru_97_Normal_0_DE.npy"
    assert cwru.realism.modes and cwru.realism.surface.on and cwru.realism.daq.on
    assert any("impact level is not predicted" in line for line in cwru.not_identified)
    for rig, record in (("hit_sm_sq", "SQ_Normal_900.npy"), ("hit_sm_sb", "SB_Normal_900.npy")):
        fitted = load_rig_file(RIGS / f"{rig}.yaml")
        assert json.loads(fitted.fitted_on)["record"] == record and fitted.realism.modes


def test_a_rig_file_round_trips_through_its_mapping(tmp_path) -> None:
    rig = load_rig_file(RIGS / "cwru_drive_end.yaml")
    path = tmp_path / "again.yaml"
    path.write_text(yaml.safe_dump(rig.as_dict()))
    assert load_rig_file(path) == rig


@pytest.mark.parametrize("content, words", [
    ("modes: [{f_hz: 3000, zeta: 0.02}]", "modes[0] needs participation_m_s2_per_n"),
    ("modes: [{f_hz: -1, zeta: 0.02, participation_m_s2_per_n: 1}]", "modes[0].f_hz must be"),
    ("surface: {roughness_um: 99}", "surface.roughness_um must be a number in"),
    ("surface: {waves_split: 30, waves_max: 20}", "must not exceed"),
    ("daq: {noise: 1}", "unknown key daq.noise"),
    ("machine: {force_n_per_rthz: 0.1}", "need modes"),
    ("tones: {f_hz: 5}", "tones must be a list"),
    ("jitter: {cage_slip: 0.5}", "cage_slip must be"),
])
def test_bad_sections_are_one_line_naming_the_key(tmp_path, content, words) -> None:
    path = tmp_path / "rig.yaml"
    path.write_text(content + "\n")
    with pytest.raises(ValueError, match=re.escape(words)) as info:
        load_rig_file(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)
