"""``bearing-ros analyze``: readers, the JSON object, the plot and one-line errors.

Run in-process through :func:`bearing_ros.cli.main` with the small test calibration in place of
the command's own.
"""

from __future__ import annotations

import array
import math
import json

import numpy as np
import pytest
from scipy.io import wavfile

from bearing_ros import cli
from bearing_ros.commands import analyze
from bearing_ros.io import records

from monitor_support import FS, NOISE_RMS, simulated, coarse_calibrator

REQUIRED = ("fault", "fault_confidence", "clearance_um", "clearance_um_low", "clearance_um_high",
            "iso_class", "health", "features")
FEATURES = ("rms", "kurtosis", "crest_factor", "entropy", "centroid_hz", "shaft_hz_measured",
            "bpfo_amp", "bpfo_ratio", "bpfi_amp", "bpfi_ratio", "bsf_amp", "bsf_ratio",
            "fr_amp", "ftf_ratio")


@pytest.fixture(autouse=True)
def use_coarse_calibrator(monkeypatch):
    monkeypatch.setattr(analyze, "calibrator_from_args", lambda args: coarse_calibrator())


def run_json(capsys, *args: str) -> dict:
    assert cli.main(["analyze", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def error_of(capsys, *args: str) -> str:
    assert cli.main(["analyze", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("bearing-ros analyze: error:") and "\n" not in err
    return err


@pytest.mark.slow  # 17 s: a calibration
def test_simulate_npz_and_csv_round_trip(tmp_path, capsys) -> None:
    for suffix in (".npz", ".csv"):
        out = tmp_path / f"rec{suffix}"
        assert cli.main(["simulate", "--condition", "outer", "--clearance-um", "27.5",
                         "--duration-s", "1.5", "--noise-rms", str(NOISE_RMS), "--seed", "5",
                         "-o", str(out)]) == 0
        capsys.readouterr()
        record = records.read_record(out)
        assert record.fs_hz == FS and record.units == "m/s^2"
        assert set(record.channels) == {"x", "y"} and record.channels["y"].size == int(1.5 * FS)
        data = run_json(capsys, str(out))  # fs, speed, load and noise come from the file
        assert tuple(data)[:len(REQUIRED)] == REQUIRED
        assert data["line_fault"] == "outer" and isinstance(data["reasons"], list)
        assert all(key in data["features"] for key in FEATURES)
        assert data["fault"] == "outer" and data["health"] == "ERROR"
        assert abs(data["clearance_um"] - 27.5) <= 20.0  # honest, not tight: issue 11
        assert data["clearance_um_low"] <= 27.5 <= data["clearance_um_high"]


@pytest.mark.parametrize("condition, profile", [("ball", "0:900,4:1800"),
                                                ("inner", "0:1800,4:900")])
def test_run_up_record_is_diagnosed_over_shaft_angle(tmp_path, capsys, condition: str,
                                                     profile: str) -> None:
    # simulate writes the speed of every sample (speed_rpm); analyze resamples to shaft angle
    out = tmp_path / "run.npz"
    assert cli.main(["simulate", "--condition", condition, "--rpm-profile", profile,
                     "--duration-s", "4", "--noise-rms", "1", "--seed", "6", "-o",
                     str(out)]) == 0
    capsys.readouterr()
    assert records.read_record(out).speed_rpm is not None
    data = run_json(capsys, str(out))
    assert data["fault"] == condition and data["fault_confidence"] > 0.9
    assert data["clearance_um"] is None
    assert any("over shaft angle" in reason for reason in data["reasons"])
    assert data["features"]["shaft_hz_measured"] == pytest.approx(1350.0 / 60, rel=5e-3)


def test_npy_needs_fs_and_rpm_and_gives_a_readable_report(tmp_path, capsys) -> None:
    path = tmp_path / "y.npy"
    np.save(path, simulated("inner", 17.5))
    assert "--fs" in error_of(capsys, str(path), "--rpm", "1500")
    assert "--rpm" in error_of(capsys, str(path), "--fs", "25600")
    plot = tmp_path / "plot.png"
    assert cli.main(["analyze", str(path), "--fs", "25600", "--rpm", "1500", "--noise-rms",
                     str(NOISE_RMS), "--plot", str(plot)]) == 0
    text = capsys.readouterr().out
    assert "fault      inner" in text and "clearance" in text and "bpfi" in text
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_wav_is_read_as_pcm_full_scale(tmp_path) -> None:
    x = simulated("normal", 12.5)[:4000]
    pcm = np.round(np.clip(x / 20.0, -1, 1) * 32767).astype(np.int16)
    path = tmp_path / "s.wav"
    wavfile.write(path, int(FS), np.stack([pcm, pcm], axis=1))
    record = records.read_record(path)
    assert record.fs_hz == FS and set(record.channels) == {"x", "y"}
    np.testing.assert_allclose(record.channels["y"] * 32768, pcm, atol=0)


def test_mcap_log_runs_the_rolling_monitor(tmp_path, capsys) -> None:
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

    from bearing_ros.io import mcap as mcap_io
    from bearing_ros.io import stream
    from bearing_ros.physics.bearing import get_bearing
    from bearing_ros.physics.model import Operating

    y = simulated("outer", 37.5)
    both = np.stack([np.zeros_like(y), y])
    meta = stream.StreamMeta.create(FS, get_bearing("6206"), Operating(condition="outer"),
                                    noise_rms=NOISE_RMS)
    path = tmp_path / "log.mcap"
    with mcap_io.McapLogWriter(path) as writer:
        writer.add_topic("/vibration/meta", "std_msgs/msg/String",
                         [mcap_io.QosProfile(depth=1, durability="transient_local")])
        writer.add_topic("/vibration", "std_msgs/msg/Float64MultiArray", [mcap_io.QosProfile()])
        writer.write("/vibration/meta", serialize_message(String(data=meta.to_json())), 1)
        n = 2560
        for k in range(both.shape[1] // n):
            msg = Float64MultiArray()
            msg.layout.dim = [MultiArrayDimension(label=a, size=b, stride=c)
                              for a, b, c in stream.layout_dims(k * n, k, n)]
            msg.data = array.array("d", np.ascontiguousarray(both[:, k * n:(k + 1) * n])
                                   .tobytes())
            writer.write("/vibration", serialize_message(msg), 2 + k)
    data = run_json(capsys, str(path))
    assert data["fault"] == "outer" and len(data["updates"]) == 5
    answered = [u for u in data["updates"] if math.isfinite(u["clearance_um"])]
    assert answered and all(u["clearance_um_low"] <= 37.5 <= u["clearance_um_high"]
                            for u in answered)  # honest (issue 22: wide over the rig prior)


def test_mcap_log_with_a_speed_topic_is_judged_over_shaft_angle(tmp_path, capsys) -> None:
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

    from bearing_ros.bench.signals import fault_signal, ramp
    from bearing_ros.io import mcap as mcap_io
    from bearing_ros.io import stream
    from bearing_ros.physics.bearing import get_bearing
    from bearing_ros.physics.model import Operating

    bearing = get_bearing("6206")
    speed = ramp(900.0, 1800.0, 3.0, FS) * 60.0  # rpm
    y = fault_signal("ball", bearing, speed / 60.0, FS, seed=4)
    both = np.stack([np.zeros_like(y), y])
    meta = stream.StreamMeta.create(FS, bearing, Operating(rpm=1350.0, condition="ball"))

    def message(dims: list, rows: np.ndarray) -> bytes:
        msg = Float64MultiArray()
        msg.layout.dim = [MultiArrayDimension(label=a, size=b, stride=c) for a, b, c in dims]
        msg.data = array.array("d", np.ascontiguousarray(rows).tobytes())
        return serialize_message(msg)

    path = tmp_path / "log.mcap"
    with mcap_io.McapLogWriter(path) as writer:
        writer.add_topic("/vibration/meta", "std_msgs/msg/String",
                         [mcap_io.QosProfile(depth=1, durability="transient_local")])
        for topic in ("/vibration/speed", "/vibration"):
            writer.add_topic(topic, "std_msgs/msg/Float64MultiArray", [mcap_io.QosProfile()])
        writer.write("/vibration/meta", serialize_message(String(data=meta.to_json())), 1)
        n = 2560
        for k in range(both.shape[1] // n):  # a chunk's speed first, as the simulator sends
            part = slice(k * n, (k + 1) * n)
            writer.write("/vibration/speed",
                         message(stream.speed_layout_dims(k * n, k, n), speed[None, part]),
                         2 + 2 * k)
            writer.write("/vibration", message(stream.layout_dims(k * n, k, n), both[:, part]),
                         3 + 2 * k)
    assert cli.main(["analyze", str(path), "--no-model", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["updates"]) == 9
    calls = [u["fault"] for u in data["updates"]]
    # issue 20's comb decision misses one window (1.2-1.5 krpm in it: the ball comb at log10 p
    # -1.6 after the Bonferroni factor of every band); never a race call
    assert calls.count("ball") >= 8 and set(calls) <= {"ball", "none"}, calls
    assert any("over shaft angle" in r for r in data["reasons"])  # (the last window's)


def test_cwru_outer_race_record_lines_only(cwru_dir, capsys) -> None:
    data = run_json(capsys, str(cwru_dir / "cwru_130_OR007at6_0_DE.npy"), "--fs", "12000",
                    "--rpm", "1797", "--bearing", "6205", "--units", "g", "--no-model")
    assert data["fault"] == "outer" and data["clearance_um"] is None
    assert data["features"]["rms"] == pytest.approx(0.669 * 9.80665, rel=1e-3)


@pytest.mark.parametrize("content, message", [
    ("missing", "no such file"),
    ("suffix", "unknown file type"),
    ("2d", "1-D array"),
    ("nan", "NaN"),
    ("short", "too short"),
    ("garbage", "cannot read"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, content: str, message: str) -> None:
    path = tmp_path / ("x.txt" if content == "suffix" else "x.npy")
    if content == "2d":
        np.save(path, np.zeros((2, 30000)))
    elif content == "nan":
        np.save(path, np.r_[np.ones(30000), np.nan])
    elif content == "short":
        np.save(path, np.random.default_rng(1).standard_normal(500))
    elif content in ("garbage", "suffix"):
        path.write_bytes(b"not an array")
    assert message in error_of(capsys, str(path), "--fs", "25600", "--rpm", "1500")


def test_bad_options_are_one_line(tmp_path, capsys) -> None:
    path = tmp_path / "y.npy"
    np.save(path, simulated("normal", 12.5))
    assert "fs/2" in error_of(capsys, str(path), "--fs", "25600", "--rpm", "1500", "--band",
                              "5000", "20000")
    assert "rpm" in error_of(capsys, str(path), "--fs", "25600", "--rpm", "-5")
