"""``bearing-ros analyze`` takes the facts a file or log states about itself; an option that
contradicts them is an error naming both values, unless ``--override-meta``.

In-process through :func:`bearing_ros.cli.main` with the small test calibration.
"""

from __future__ import annotations

import array
from pathlib import Path

import numpy as np
import pytest
import yaml

from bearing_ros import cli
from bearing_ros.analysis import offline
from bearing_ros.io import stream
from bearing_ros.physics.bearing import get_bearing
from bearing_ros.physics.integrator import simulate
from bearing_ros.physics.model import Operating, make_model

from monitor_support import FS, NOISE_RMS, coarse_calibrator
from test_analyze import error_of, use_coarse_calibrator  # noqa: F401 (the coarse calibration)
from test_analyze import run_json as analyze_json


@pytest.fixture(scope="module")
def custom_record(tmp_path_factory) -> Path:
    """An outer-race record of a bearing that is in no catalogue (11 balls, another pitch)."""
    tmp = tmp_path_factory.mktemp("custom")
    geometry = {"balls": 11, "ball_diameter_mm": 7.5, "pitch_diameter_mm": 40.0,
                "contact_angle_deg": 0.0, "bore_mm": 25.0, "outside_mm": 55.0}
    (tmp / "custom.yaml").write_text(yaml.safe_dump(geometry))
    out = tmp / "custom.npz"
    assert cli.main(["simulate", "--bearing-file", str(tmp / "custom.yaml"), "--condition",
                     "outer", "--duration-s", "1.5", "--settle-s", "0.3", "--defect-depth-mm",
                     "0.05", "--noise-rms", "0.2", "--seed", "3", "-o", str(out)]) == 0
    return out


def test_a_custom_bearing_record_is_judged_with_its_own_geometry(custom_record, capsys) -> None:
    capsys.readouterr()
    data = analyze_json(capsys, str(custom_record), "--no-model")
    assert data["fault"] == "outer" and data["health"] == "ERROR"
    # the catalogue bearing contradicts the file: an error naming both, unless forced
    err = error_of(capsys, str(custom_record), "--bearing", "6206", "--no-model")
    assert "--bearing '6206' contradicts the file's 'custom.yaml'" in err
    assert "--override-meta" in err
    forced = analyze_json(capsys, str(custom_record), "--bearing", "6206", "--no-model",
                          "--override-meta")
    assert forced["fault"] != "outer"  # the 6206's lines are not this bearing's


def test_every_stated_fact_reaches_the_analysis(custom_record) -> None:
    _, settings, _, _ = offline.analyze_file(custom_record, offline.Options(use_model=False),
                                             coarse_calibrator())
    assert settings.bearing.balls == 11 and settings.fs_hz == FS
    assert (settings.rpm, settings.load_n) == (Operating.rpm, Operating.load_n)
    assert settings.noise_rms == 0.2
    assert (settings.defect_width_mm, settings.defect_depth_mm) == (0.8, 0.05)


@pytest.mark.parametrize("option, value, named", [
    ("--rpm", "1800", "--rpm 1800 contradicts the file's 1500"),
    ("--fs", "12800", "--fs 12800 contradicts the file's 25600"),
    ("--load-n", "800", "--load-n 800 contradicts the file's 1600"),
    ("--units", "g", "--units g contradicts the file's m/s^2"),
    ("--defect-depth-mm", "0.1", "--defect-depth-mm 0.1 contradicts the file's 0.05"),
])
def test_a_contradicting_option_is_an_error_naming_both(custom_record, capsys, option, value,
                                                        named) -> None:
    assert named in error_of(capsys, str(custom_record), option, value, "--no-model")


def test_an_agreeing_option_is_fine_and_override_forces(custom_record, capsys) -> None:
    assert analyze_json(capsys, str(custom_record), "--rpm", "1500.0", "--fs", "25600",
                        "--no-model")["fault"] == "outer"
    forced = analyze_json(capsys, str(custom_record), "--units", "g", "--no-model",
                          "--override-meta")
    plain = analyze_json(capsys, str(custom_record), "--no-model")
    assert forced["features"]["rms"] == pytest.approx(9.80665 * plain["features"]["rms"])


def write_log(path: Path, meta: stream.StreamMeta, samples: np.ndarray, n: int = 2560) -> None:
    """A log as the recorder writes it: the metadata, then 0.1 s chunks."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray, String

    from bearing_ros.io import mcap as mcap_io
    from bearing_ros.nodes.common import multiarray_layout

    with mcap_io.McapLogWriter(path) as writer:
        writer.add_topic("/vibration/meta", "std_msgs/msg/String",
                         [mcap_io.QosProfile(depth=1, durability="transient_local")])
        writer.add_topic("/vibration", "std_msgs/msg/Float64MultiArray", [mcap_io.QosProfile()])
        writer.write("/vibration/meta", serialize_message(String(data=meta.to_json())), 1)
        for k in range(samples.shape[1] // n):
            msg = Float64MultiArray(
                layout=multiarray_layout(stream.layout_dims(k * n, k, n)),
                data=array.array("d", np.ascontiguousarray(samples[:, k * n:(k + 1) * n])
                                 .tobytes()))
            writer.write("/vibration", serialize_message(msg), 2 + k)


@pytest.mark.slow  # 16 s: a calibration of the 6205
def test_a_6205_log_is_judged_as_a_6205(tmp_path, capsys) -> None:
    """The log's bearing (not the 6206 default) reaches the estimator: a clearance is given."""
    op = Operating(condition="outer", clearance_um=30.0)
    bearing = get_bearing("6205")
    samples = simulate(make_model(bearing, op), 1.6, FS, settle_s=0.3, noise_rms=NOISE_RMS,
                       seed=12)
    path = tmp_path / "6205.mcap"
    write_log(path, stream.StreamMeta.create(FS, bearing, op, noise_rms=NOISE_RMS,
                                             stream_id="a"), samples)
    data = analyze_json(capsys, str(path))
    assert [u["bearing"] for u in data["updates"]] == ["6205"] * 3
    assert all(u["fault"] == "outer" and u["clearance_um_low"] <= 30.0 <= u["clearance_um_high"]
               for u in data["updates"])
    assert data["counters"]["chunks"] == 16 and data["counters"]["dropped_samples"] == 0
    assert "--bearing '6206' contradicts the file's '6205'" in error_of(
        capsys, str(path), "--bearing", "6206")


def test_an_absurd_sample_is_a_one_line_error(tmp_path, capsys) -> None:
    """Finite but beyond any sensor: it used to overflow the analysis with errno 34."""
    path = tmp_path / "spike.npy"
    x = np.random.default_rng(0).standard_normal(30000)
    x[100] = 1e200
    np.save(path, x)
    assert "holds a sample of 1e+200 m/s^2" in error_of(capsys, str(path), "--fs", "25600",
                                                          "--rpm", "1500")
