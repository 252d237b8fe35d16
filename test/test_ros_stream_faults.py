"""Issue 25's stream faults over real DDS on loopback: recorders started before the simulator
and after its first chunks hold the stream from sample 0; file parameters that are a FIFO, or
hold a secret, are refused at once naming the file and key, never the values, the old value
kept; a long value is refused cut, at start and when set; the monitor refuses metadata out of
its limits and a stream of refused chunks is STALE with the reason.

One simulator and two recorders serve the module (:func:`rig`); the monitor test runs in a
domain of its own, fed by the probe.
"""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray, String

from bearing_ros.analysis.status import status_name
from bearing_ros.io.stream import StreamMeta, layout_dims, parse_chunk
from bearing_ros.nodes.common import latched_qos, multiarray_layout, reliable_qos, stream_qos
from bearing_ros.physics.bearing import get_bearing
from bearing_ros.physics.model import Operating

from rosproc import NodeSet, Probe, separate_domain, use_domain

pytestmark = pytest.mark.ros

FS = 25600.0
N = 2560  # the simulator's 0.1 s chunk


def recorded_chunks(path: Path) -> list[tuple[int, int]]:
    """(sequence, first sample) of every /vibration message of a log, read by rosbags."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_KILTED)
    out = []
    with Reader(path) as reader:
        connections = [c for c in reader.connections if c.topic == "/vibration"]
        assert connections, f"{path}: no /vibration connection (topics: " \
                            f"{[c.topic for c in reader.connections]})"
        for conn, _, raw in reader.messages(connections=connections):
            msg = store.deserialize_cdr(raw, conn.msgtype)
            c = parse_chunk([(d.label, d.size, d.stride) for d in msg.layout.dim],
                            msg.layout.data_offset, msg.data)
            out.append((c.sequence, c.first_sample))
    return out


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    use_domain()
    tmp = tmp_path_factory.mktemp("ros_stream_faults")
    seen: list[int] = []

    def on_chunk(msg: Float64MultiArray) -> None:
        seen.append(parse_chunk([(d.label, d.size, d.stride) for d in msg.layout.dim],
                                msg.layout.data_offset, msg.data).sequence)

    with Probe("faults_probe") as probe, NodeSet(tmp) as nodes:
        probe.node.create_subscription(Float64MultiArray, "/vibration", on_chunk,
                                       reliable_qos(50))
        before = nodes.start("recorder", "-r", "__node:=before", "-p",
                             f"output:={tmp / 'before.mcap'}", "-p",
                             "topics:=[vibration, vibration/speed]")
        probe.wait_for_nodes("/before")
        simulator = nodes.start("simulator", "-p", "seed:=3")
        # the second recorder starts once chunks went out (gone for a volatile subscriber; the
        # history holds 5 s, and a recorder takes 2 to 4 s to start under load)
        probe.spin_until(lambda: len(seen) >= 3, 120, "3 chunks of the simulator")
        after = nodes.start("recorder", "-r", "__node:=after", "-p",
                            f"output:={tmp / 'after.mcap'}", "-p", "topics:=[vibration]")
        probe.wait_for_nodes("/simulator", "/after")
        yield {"probe": probe, "seen": seen, "tmp": tmp, "before": before, "after": after,
               "simulator": simulator}


def test_recorders_started_before_and_after_the_simulator_hold_sample_0(rig) -> None:
    probe, seen = rig["probe"], rig["seen"]
    started = len(seen)
    probe.spin_until(lambda: "recording /vibration " in rig["after"].output(), 30,
                     "the late recorder's subscription")
    probe.spin_until(lambda: len(seen) >= started + 10, 30, "10 chunks more")
    for name in ("before", "after"):
        recorder = rig[name]
        assert recorder.stop(signal.SIGINT) == 0, recorder.output()
        chunks = recorded_chunks(rig["tmp"] / f"{name}.mcap")
        assert chunks[0] == (0, 0), f"{name}: first chunk {chunks[0]}\n{recorder.output()}"
        sequences = [s for s, _ in chunks]  # in log-time order (rosbags sorts by it)
        assert sequences == list(range(len(chunks))), f"{name}: {sequences}"
        assert all(b == a + N for (_, a), (_, b) in zip(chunks, chunks[1:]))
        assert len(chunks) >= 25


def test_file_parameters_are_refused_at_once_naming_file_and_key(rig, tmp_path) -> None:
    probe = rig["probe"]
    fifo = tmp_path / "bearing.yaml"
    os.mkfifo(fifo)
    secret = tmp_path / "secret.yaml"
    secret.write_text("balls: 9\nball_diameter_mm: hunter2-password\npitch_diameter_mm: 46\n"
                      "contact_angle_deg: 0\n")
    structure = tmp_path / "rig.yaml"
    structure.write_text("housing_mass_kg: hunter2-password\n")
    for name, path, words in (("bearing_file", fifo, f"{fifo}: a FIFO, not a regular file"),
                              ("structure_file", fifo, f"{fifo}: a FIFO, not a regular file"),
                              ("bearing_file", secret, f"{secret}: bearing 'secret.yaml': "
                                                       "ball_diameter_mm must be a number"),
                              ("structure_file", structure,
                               f"{structure}: housing_mass_kg must be a number")):
        started = time.monotonic()
        result = probe.set_parameter("/simulator", name, Parameter.Type.STRING, str(path))
        took = time.monotonic() - started
        assert not result.successful and words in result.reason, (name, result.reason)
        assert "hunter2" not in result.reason
        assert took < 2.0, f"{name}={path}: answered after {took:.1f} s"
        assert probe.get_parameter("/simulator", name) == ""  # the old value kept
    # the node still answers and streams, and stops on SIGINT (the NodeSet checks exit 0)
    count = len(rig["seen"])
    probe.spin_until(lambda: len(rig["seen"]) >= count + 5, 10, "chunks after the refusals")
    assert "hunter2" not in rig["simulator"].output()


def test_a_long_value_is_refused_cut_and_the_old_value_kept(rig) -> None:
    probe = rig["probe"]
    long = "cracked" * 10_000
    result = probe.set_parameter("/simulator", "condition", Parameter.Type.STRING, long)
    assert not result.successful
    assert result.reason.endswith("... (70000 characters)") and len(result.reason) < 250, \
        result.reason[:300]
    assert probe.get_parameter("/simulator", "condition") == "normal"
    result = probe.set_parameter("/simulator", "clearance_um", Parameter.Type.STRING, long)
    assert not result.successful and len(result.reason) < 250, result.reason[:300]
    assert len(rig["simulator"].output()) < 20_000  # the value is in no log line either


def test_the_monitor_refuses_bad_metadata_and_is_stale_while_it_refuses_chunks(tmp_path) -> None:
    with separate_domain(), Probe("monitor_probe") as probe, NodeSet(tmp_path) as nodes:
        fifo = tmp_path / "baseline.json"
        os.mkfifo(fifo)
        statuses: list[DiagnosticStatus] = []
        name = status_name("/monitor")
        probe.node.create_subscription(
            DiagnosticArray, "/diagnostics",
            lambda m: statuses.extend(s for s in m.status if s.name == name), reliable_qos(50))
        meta_pub = probe.node.create_publisher(String, "/vibration/meta", latched_qos())
        chunk_pub = probe.node.create_publisher(Float64MultiArray, "/vibration", stream_qos())
        monitor = nodes.start("monitor", "-p", "max_chunk_s:=1.0", "-p",
                              f"baseline_file:={fifo}")
        probe.wait_for_nodes("/monitor")
        probe.spin_until(lambda: meta_pub.get_subscription_count() > 0
                         and chunk_pub.get_subscription_count() > 0, 30, "the monitor")
        good = StreamMeta.create(FS, get_bearing("6206"), Operating(), stream_id="probe",
                                 chunk_s=0.1)
        bad = json.dumps({**json.loads(good.to_json()), "fs_hz": 25.6})
        meta_pub.publish(String(data=bad))

        def values() -> dict[str, str]:
            return {kv.key: kv.value for kv in statuses[-1].values} if statuses else {}

        probe.spin_until(lambda: values().get("malformed_meta") == "1", 30,
                         "the bad metadata counted")
        meta_pub.publish(String(data=good.to_json()))
        probe.spin_for(0.5)
        # every chunk 1.2 s long: refused, and the status says so while they keep coming
        rng = np.random.default_rng(0)
        n = 12 * N
        k = 0
        while not (statuses and int(values().get("oversized_chunks", 0)) >= 10):
            assert k < 300, f"no 10 refused chunks counted after {k} sent:\n{monitor.output()}"
            chunk_pub.publish(Float64MultiArray(
                layout=multiarray_layout(layout_dims(k * n, k, n)),
                data=rng.normal(size=2 * n).tolist()))
            k += 1
            probe.spin_for(0.1)
        last = statuses[-1]
        assert last.level == DiagnosticStatus.STALE, last
        assert values()["stale_reason"] == "refused", values()
        assert last.message.startswith("refusing the chunks ("), last.message
        assert "samples per axis (1.2 s at 25600 Hz), more than max_chunk_s = 1 s" in last.message
        # a baseline no model takes, and a long one, refused at once: the old value kept
        for value, words in (("1e308", "each must lie in"), ("CN" * 5000, "(10000 characters)")):
            result = probe.set_parameter("/monitor", "baseline", Parameter.Type.STRING, value)
            assert not result.successful and words in result.reason, result.reason[:300]
            assert len(result.reason) < 300, result.reason[:300]
            assert probe.get_parameter("/monitor", "baseline") == ""
        log = monitor.output()
        assert "CN" * 100 not in log
        assert log.count("fs_hz must lie in [1000, 1000000] Hz, got 25.6") == 1, log
        assert log.count("refused chunk seq=") == 1, log  # once, then counted
        assert f"{fifo}: a FIFO, not a regular file" in log, log
        assert monitor.proc.poll() is None


def test_start_values_of_the_wrong_type_or_too_long_are_refused_cut(rig, ros_nodes) -> None:
    """``-p`` values the node refuses at start: one line, exit 2, the value cut."""
    for param, words in ((f"condition:={'x' * 5000}", "... (5000 characters)"),
                         ("clearance_um:=wide", "clearance_um must be of type double, got "
                                                "'wide' of type string")):
        node = ros_nodes.start("simulator", "-r", "__node:=refused", "-p", param, expect_exit=2)
        node.proc.wait(timeout=60)
        assert node.stop() == 2
        output = node.output()
        assert words in output and "x" * 100 not in output, output[:500]
        assert len(output) < 2000, output[:500]
