"""``bearing-ros log plot``: a recorded stream drawn over time (issue 15, "look instead of read").

The log is written here without ROS (our writer, rosbag2's layout): an outer-race fault whose
clearance the source changes from 20 to 60 um halfway, announced by new stream metadata."""

from __future__ import annotations

import array

import numpy as np
import pytest

from bearing_ros import cli
from bearing_ros.analysis.offline import Options, analyze_log
from bearing_ros.commands import log as log_command
from bearing_ros.io import mcap as mcap_io
from bearing_ros.io import stream
from bearing_ros.physics.bearing import fault_frequencies, get_bearing
from bearing_ros.physics.integrator import StreamingSimulator
from bearing_ros.physics.model import Operating, make_model
from bearing_ros.study.log_plot import set_clearance, waterfall

from monitor_support import FS, NOISE_RMS, coarse_calibrator

CHUNK = 2560  # 0.1 s
T0_NS = 1_700_000_000 * 10**9
HALF_S = 3.0


@pytest.fixture(autouse=True)
def use_coarse_calibrator(monkeypatch):
    monkeypatch.setattr(log_command, "calibrator_from_args", lambda args: coarse_calibrator())


@pytest.fixture(scope="module")
def changing_log(tmp_path_factory):
    """6 s of an outer-race fault, clearance 20 um then 60 um, with metadata at the change."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

    path = tmp_path_factory.mktemp("log") / "change.mcap"
    bearing = get_bearing("6206")
    first = Operating(condition="outer", clearance_um=20.0)
    sim = StreamingSimulator(make_model(bearing, first), FS, noise_rms=NOISE_RMS, seed=7)
    sim.next(int(0.6 * FS))  # settled, as the simulator node starts
    with mcap_io.McapLogWriter(path) as writer:
        writer.add_topic("/vibration/meta", "std_msgs/msg/String",
                         [mcap_io.QosProfile(depth=1, durability="transient_local")])
        writer.add_topic("/vibration", "std_msgs/msg/Float64MultiArray", [mcap_io.QosProfile()])

        def meta(k: int, operating: Operating) -> None:
            text = stream.StreamMeta.create(FS, bearing, operating, first_sample=k * CHUNK,
                                            noise_rms=NOISE_RMS, stream_id="test").to_json()
            writer.write("/vibration/meta", serialize_message(String(data=text)),
                         T0_NS + k * 100_000_000 + 1)

        meta(0, first)
        for k in range(int(2 * HALF_S * FS) // CHUNK):
            if k == int(HALF_S * FS) // CHUNK:
                second = Operating(condition="outer", clearance_um=60.0)
                sim.set_operating(second)
                meta(k, second)
            msg = Float64MultiArray()
            msg.layout.dim = [MultiArrayDimension(label=a, size=b, stride=c)
                              for a, b, c in stream.layout_dims(k * CHUNK, k, CHUNK)]
            msg.data = array.array("d", np.ascontiguousarray(sim.next(CHUNK)).tobytes())
            writer.write("/vibration", serialize_message(msg), T0_NS + (k + 1) * 100_000_000)
    return path


def test_log_plot_writes_the_figure(changing_log, tmp_path, capsys) -> None:
    out = tmp_path / "change.png"
    assert cli.main(["log", "plot", str(changing_log), "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith(f"wrote {out}: ") and "updates over" in printed
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 50_000


def test_the_plotted_data(changing_log) -> None:
    log = analyze_log(changing_log, Options(), coarse_calibrator())
    t, um = set_clearance(log)
    assert um.tolist() == [20.0, 60.0]
    assert t[0] == pytest.approx(-0.1, abs=0.11) and t[1] == pytest.approx(HALF_S - 0.1, abs=0.01)
    times, freqs, db = waterfall(log, 500.0)
    assert db.shape == (len(log.updates), freqs.size) and times.size == len(log.updates)
    assert np.all(np.diff(times) > 0)
    bpfo = fault_frequencies(get_bearing("6206"), Operating.rpm).bpfo_hz
    at = np.argmin(np.abs(freqs - bpfo))
    assert np.median(db[:, at]) > 10.0  # the outer-race line stands above each window's median
    assert np.median(db[:, np.argmin(np.abs(freqs - 0.5 * bpfo))]) < 5.0
    def reports(keep) -> list:
        return [u.report for u, s in zip(log.updates, times) if keep(s)]

    def median(rs: list, name: str) -> float:
        return float(np.nanmedian([getattr(r, name) for r in rs]))

    # the estimate follows the set value: its interval (marginalised over what the rig may be off
    # in: honest, not tight) holds it before and after the change, and it moves up
    before, after = reports(lambda s: s < HALF_S - 0.1), reports(lambda s: s > HALF_S + 1.2)
    assert before and after
    for rs, um in ((before, 20.0), (after, 60.0)):
        assert median(rs, "clearance_um_low") <= um <= median(rs, "clearance_um_high"), um
    assert median(after, "clearance_um") > median(before, "clearance_um")


@pytest.mark.parametrize("name, extra, words", [
    ("fig.jpg", [], "the figure is a PNG"), ("fig.png", [], "no such file"),
    ("fig.png", ["--baseline", "gone.json"], "gone.json: No such file")])
def test_bad_arguments_are_one_line(tmp_path, capsys, name, extra, words) -> None:
    assert cli.main(["log", "plot", str(tmp_path / "missing.mcap"), "-o",
                     str(tmp_path / name), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("bearing-ros log: error:") and words in err and "\n" not in err
