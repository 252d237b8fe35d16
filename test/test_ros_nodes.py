"""End-to-end over real DDS on loopback: simulator, monitor and recorders as separate processes.

One live set of processes (:func:`live`) serves the tests of this module, in this module's own
``ROS_DOMAIN_ID`` on loopback. What a test needs of it beyond the running stream is made on first
request by a module fixture, so that every test runs alone as well as in the file:
:func:`clearance_change` (the live change through the param CLI) and :func:`recording` (the live
recorder's log across the change, stopped with SIGINT), which the replay test plays back in a
domain of its own. Every node process is stopped and checked at the end (exit status 0 after
SIGINT, no traceback in its output): a node that fails there fails the test run.
"""

from __future__ import annotations

import array
import math
import signal
import statistics
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64MultiArray, String

from bearing_ros.analysis.status import status_name
from bearing_ros.commands.demo import PATIENCE_S
from bearing_ros.io import mcap as mcap_io
from bearing_ros.io import stream
from bearing_ros.io.stream import StreamMeta, parse_chunk
from bearing_ros.nodes.common import latched_qos, multiarray_layout, reliable_qos, stream_qos

from rosproc import NodeProcess, NodeSet, Probe, run_cli, separate_domain, use_domain

pytestmark = pytest.mark.ros


START_UM, CHANGED_UM = 20.0, 60.0
BURST = 300


@dataclass
class Observed:
    """What the probe has received."""

    chunks: list = field(default_factory=list)        # (sequence, first_sample, n, arrival)
    health: list = field(default_factory=list)        # (monotonic time, values dict, level)
    statuses: list = field(default_factory=list)      # every one: (kind, values, message)
    metas: list = field(default_factory=list)


def watch(probe: Probe, observed: Observed, monitor: str = status_name("/monitor")) -> None:
    def on_chunk(msg: Float64MultiArray) -> None:
        try:
            c = parse_chunk([(d.label, d.size, d.stride) for d in msg.layout.dim],
                            msg.layout.data_offset, msg.data)
        except stream.MalformedChunk:  # the ones the malformed-chunk test sends
            return
        observed.chunks.append((c.sequence, c.first_sample, c.n, time.monotonic()))

    def on_diag(msg: DiagnosticArray) -> None:
        for s in msg.status:
            if s.name != monitor:
                continue
            values = {k.key: k.value for k in s.values}
            observed.statuses.append((values.get("stale_reason", "update"), values, s.message))
            if s.level != DiagnosticStatus.STALE:
                observed.health.append((time.monotonic(), values, s.level))

    probe.node.create_subscription(Float64MultiArray, "/vibration", on_chunk, reliable_qos(50))
    probe.node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, reliable_qos(50))
    probe.node.create_subscription(
        String, "/vibration/meta", lambda m: observed.metas.append(StreamMeta.from_json(m.data)),
        latched_qos())


@dataclass
class Live:
    """The live set: the probe, what it received, and the node processes."""

    probe: Probe
    observed: Observed
    tmp: Path
    domain: int
    burst: Any  # the probe's publisher on /burst
    simulator: NodeProcess
    monitor: NodeProcess
    recorder: NodeProcess  # records to tmp/live.mcap; stopped by :func:`recording`
    killed: NodeProcess  # records to tmp/killed.mcap; the SIGKILL test kills it
    malformed_sent: int = 0
    """Malformed chunks the probe published on /vibration so far."""

    def health(self, count: int, timeout: float, what: str,
               accept: Callable[[dict], bool] = lambda values: True, *,
               progressing: bool = False) -> list[dict]:
        """The health values of the updates ``accept`` takes, once there are ``count``;
        ``progressing``: waited for as long as the monitor progresses, ``timeout`` the longest
        it may not (:meth:`~rosproc.Probe.spin_while_progressing`: a first calibration)."""
        def taken() -> list[dict]:
            return [v for _, v, _ in self.observed.health if accept(v)]

        def enough() -> bool:
            return len(taken()) >= count

        if progressing:
            self.probe.spin_while_progressing(enough, lambda: self.observed.statuses, timeout,
                                              what)
        else:
            self.probe.spin_until(enough, timeout, what)
        return taken()

    def recorders_running(self) -> int:
        return sum(p.proc.poll() is None for p in (self.recorder, self.killed))


@pytest.fixture(scope="module")
def live(tmp_path_factory) -> Iterator[Live]:
    domain = use_domain()
    tmp = tmp_path_factory.mktemp("ros_live")
    with Probe() as probe, NodeSet(tmp, stop_timeout=15) as nodes:
        observed = Observed()
        watch(probe, observed)
        state = Live(
            probe, observed, tmp, domain,
            probe.node.create_publisher(String, "/burst", reliable_qos(BURST)),
            nodes.start("simulator", "-p", "condition:=outer", "-p", "noise_rms:=1.0",
                        "-p", "seed:=7", "-p", f"clearance_um:={START_UM}"),
            nodes.start("monitor"),
            nodes.start("recorder", "-p", f"output:={tmp / 'live.mcap'}", "-p",
                        "topics:=[vibration, vibration/meta, /diagnostics, /burst]"),
            nodes.start("recorder", "-r", "__node:=killed_recorder", "-p",
                        f"output:={tmp / 'killed.mcap'}", "-p",
                        "chunk_size_kib:=0"))  # an MCAP chunk per message
        probe.wait_for_nodes("/simulator", "/monitor", "/recorder", "/killed_recorder")
        yield state


@dataclass(frozen=True)
class Change:
    """The live clearance change and the health updates around it."""

    before: list[dict]  # eight updates at START_UM, once the monitor keeps up
    cli: subprocess.CompletedProcess
    meta: StreamMeta  # the metadata the simulator sent for the change
    after: list[dict]  # eight updates on windows wholly after the change


@pytest.fixture(scope="module")
def clearance_change(live: Live) -> Change:
    """A change through SetParameters (the param CLI, an integer converted), made once."""
    # the first updates wait for the calibration and its backlog; from then on the monitor
    # keeps up
    before = live.health(8, PATIENCE_S, "the monitor to keep up",
                         lambda v: float(v["latency_ms"]) < 1000, progressing=True)[-8:]
    cli = run_cli("param", "set", "simulator", "clearance_um", str(int(CHANGED_UM)))
    assert cli.returncode == 0, cli.stderr
    metas = live.observed.metas
    live.probe.spin_until(
        lambda: any(m.operating["clearance_um"] == CHANGED_UM for m in metas), 10,
        "metadata of the change")
    meta = next(m for m in metas if m.operating["clearance_um"] == CHANGED_UM)
    after = live.health(8, 60, "updates on windows after the change",
                        lambda v: float(v["start_sample"]) >= meta.first_sample)[:8]
    return Change(before, cli, meta, after)


@dataclass(frozen=True)
class Recording:
    """The live recorder's log, stopped with SIGINT after the change and a burst on /burst."""

    path: Path
    last_seen: int  # the last chunk the probe had received when the recorder was stopped
    malformed: int  # malformed chunks sent while the recorder ran
    exit_code: int
    output: str


@pytest.fixture(scope="module")
def recording(live: Live, clearance_change: Change) -> Recording:
    probe, recorder = live.probe, live.recorder
    probe.spin_until(lambda: live.burst.get_subscription_count() > 0, 30, "recorder on /burst")
    for i in range(BURST):
        live.burst.publish(String(data=str(i)))
    probe.spin_for(0.2)  # the recorder takes the burst before SIGINT (nothing of its own says so)
    last_seen = live.observed.chunks[-1][0]
    exit_code = recorder.stop(signal.SIGINT)
    return Recording(live.tmp / "live.mcap", last_seen, live.malformed_sent, exit_code,
                     recorder.output())


def recorded_chunks(path: Path) -> int:
    """Vibration chunks in a log being written (0 while it is not yet an MCAP file)."""
    try:
        return sum(1 for _ in mcap_io.iter_vibration(path))
    except (OSError, mcap_io.LogError):
        return 0


def test_stream_and_latched_metadata(live: Live) -> None:
    probe, obs = live.probe, live.observed
    probe.spin_until(lambda: len(obs.chunks) >= 30, 90, "vibration chunks")
    # paced by the sample clock: 20 chunks of 0.1 s take 2 s (no start-up burst)
    recent = obs.chunks[-21:]
    assert abs((recent[-1][3] - recent[0][3]) - 20 * recent[0][2] / 25600.0) < 0.5, recent
    seqs = [c[0] for c in obs.chunks]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))
    assert all(b[1] == a[1] + a[2] for a, b in zip(obs.chunks, obs.chunks[1:]))
    # the probe, there before the simulator, got the metadata published at the start
    assert obs.metas and obs.metas[0].first_sample == 0
    # a subscriber that joins now still gets the metadata in force
    metas = []
    probe.node.create_subscription(String, "/vibration/meta",
                                   lambda m: metas.append(StreamMeta.from_json(m.data)),
                                   latched_qos())
    probe.spin_until(lambda: bool(metas), 10, "latched metadata")
    meta = metas[0]
    assert meta == obs.metas[-1]
    assert meta.fs_hz == 25600.0 and meta.units == "m/s^2" and meta.channels == ("x", "y")
    assert meta.operating["condition"] == "outer"
    assert meta.bearing_model().name == "6206"


def test_bad_values_are_refused_and_the_stream_goes_on(live: Live) -> None:
    probe, obs = live.probe, live.observed
    clearance = probe.get_parameter("/simulator", "clearance_um")
    before = len(obs.chunks)
    for name, type_, value in (("clearance_um", Parameter.Type.DOUBLE, -5.0),
                               ("clearance_um", Parameter.Type.DOUBLE, math.nan),
                               ("clearance_um", Parameter.Type.STRING, "wide"),
                               ("rpm", Parameter.Type.STRING, "fast"),
                               ("condition", Parameter.Type.STRING, "cracked"),
                               ("bearing", Parameter.Type.STRING, "9999"),
                               ("chunk_s", Parameter.Type.DOUBLE, 1e-6)):
        result = probe.set_parameter("/simulator", name, type_, value)
        assert not result.successful, (name, value)
        assert result.reason, (name, value)
    assert probe.get_parameter("/simulator", "clearance_um") == clearance
    assert probe.get_parameter("/simulator", "condition") == "outer"
    probe.spin_until(lambda: len(obs.chunks) >= before + 5, 10, "chunks after refusals")
    seqs = [c[0] for c in obs.chunks]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))


def test_health_as_numeric_topics(live: Live) -> None:
    """The indicators and the envelope spectrum, for plotting, next to /diagnostics."""
    probe = live.probe
    live.health(1, PATIENCE_S, "a first health update", progressing=True)
    got: dict[str, Float64MultiArray] = {}
    for topic in ("/health/indicators", "/health/envelope"):
        probe.node.create_subscription(Float64MultiArray, topic,
                                       lambda m, t=topic: got.__setitem__(t, m), reliable_qos(5))
    probe.spin_until(lambda: len(got) == 2, 20, "indicator and envelope messages")
    ind = got["/health/indicators"]
    names = ind.layout.dim[0].label.split(",")
    assert len(names) == ind.layout.dim[0].size == len(ind.data)
    values = dict(zip(names, ind.data))
    assert {"clearance_um", "clearance_um_low", "clearance_um_high", "fault_confidence", "rms",
            "kurtosis", "centroid_hz", "bpfo_ratio", "latency_ms"} <= set(values)
    assert values["clearance_um_low"] <= values["clearance_um"] <= values["clearance_um_high"]
    env = got["/health/envelope"]
    rows, bins = env.layout.dim
    assert (rows.size, rows.stride) == (2, 2 * bins.size) and len(env.data) == 2 * bins.size
    freqs = np.asarray(env.data[:bins.size])
    assert freqs[0] == 0 and np.all(np.diff(freqs) > 0) and freqs[-1] > 200  # Hz, past 2 BPFI


def test_malformed_chunks_are_counted_and_skipped(live: Live) -> None:
    probe = live.probe
    # once the monitor keeps up (after a slow calibration it works through a backlog first)
    live.health(1, PATIENCE_S, "the monitor to keep up",
                lambda v: float(v["latency_ms"]) < 1000, progressing=True)
    # the stream's QoS: a recorder that asked for transient local (every publisher offered it
    # when it subscribed) matches no volatile publisher
    bad = probe.node.create_publisher(Float64MultiArray, "/vibration", stream_qos())
    subscribers = 1 + live.recorders_running()  # the monitor and the recorders still running
    probe.spin_until(lambda: bad.get_subscription_count() >= subscribers, 20,
                     "monitor and recorders")
    empty = Float64MultiArray(layout=multiarray_layout(stream.layout_dims(0, 0, 0)))
    nan = Float64MultiArray(layout=multiarray_layout(stream.layout_dims(0, 0, 2)),
                            data=array.array("d", [1.0, math.nan, 0.0, 0.0]))
    flat = Float64MultiArray(data=array.array("d", [1.0, 2.0, 3.0]))
    for msg in (empty, nan, flat):
        bad.publish(msg)
    live.malformed_sent += 3
    counted = live.health(1, 20, "an update counting them",
                          lambda v: float(v["malformed_chunks"]) >= 2)
    assert float(counted[-1]["malformed_chunks"]) == 2  # empty, layout
    assert float(counted[-1]["nonfinite_chunks"]) == 1
    assert float(counted[-1]["dropped_samples"]) == 0
    before = len(live.observed.health)
    live.health(before + 4, 20, "updates after the malformed chunks")
    monitor = live.monitor.output()
    assert monitor.count("skipping malformed") == 3, monitor  # once per kind


def test_live_clearance_change_moves_the_estimate(clearance_change: Change) -> None:
    """A change through SetParameters (the param CLI, integer converted) moves the estimate; the
    intervals (marginalised over what the rig may be off in, issue 11: honest, not tight) hold
    the set clearance before and after."""
    def median(updates: list[dict], key: str) -> float:
        return statistics.median(float(v[key]) for v in updates)

    before, after = clearance_change.before, clearance_change.after
    assert {v["fault"] for v in before} == {"outer"}
    assert median(before, "clearance_um_low") <= START_UM <= median(before, "clearance_um_high")
    assert f"clearance_um = {CHANGED_UM}" in clearance_change.cli.stdout
    assert median(after, "clearance_um_low") <= CHANGED_UM <= median(after, "clearance_um_high")
    assert median(after, "clearance_um") > median(before, "clearance_um"), (before, after)


def test_sigkill_leaves_all_but_the_last_chunk(live: Live) -> None:
    probe, obs, killed = live.probe, live.observed, live.killed
    path = live.tmp / "killed.mcap"
    end = time.monotonic() + 60
    while recorded_chunks(path) < 10:
        assert time.monotonic() < end, f"no 10 chunks in {path} after 60 s:\n{killed.output()}"
        probe.spin_for(0.5)
    probe.spin_for(1.0)  # chunks written after the first ten: the kill comes mid-stream
    last_seen = obs.chunks[-1][0]
    killed.stop(signal.SIGKILL)
    log = mcap_io.McapLog(path)
    chunks = [c.chunk.sequence for c in mcap_io.iter_vibration(log.path)]
    assert chunks == list(range(chunks[0], chunks[0] + len(chunks)))
    # the probe and the recorder receive the same chunks; at most the one in flight is lost
    assert chunks[-1] >= last_seen - 1, (chunks[-1], last_seen)
    assert log.metadata is None  # no summary: the reader recovered the file's chunks alone


def test_sigint_recording_holds_every_message(live: Live, recording: Recording) -> None:
    assert recording.exit_code == 0, recording.output
    path = recording.path
    log = mcap_io.McapLog(path)
    messages = list(log.messages())
    assert not log.truncated and log.metadata["message_count"] == len(messages)
    assert [mcap_io.decode_string(m.data) for m in messages if m.topic == "/burst"] == \
        [str(i) for i in range(BURST)]
    chunks = [c.chunk.sequence for c in mcap_io.iter_vibration(path)]
    assert chunks == list(range(chunks[0], chunks[0] + len(chunks)))
    assert chunks[-1] >= recording.last_seen
    seen = [c[0] for c in live.observed.chunks if chunks[0] <= c[0] <= chunks[-1]]
    assert set(seen) <= set(chunks)
    # an independent reader
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_KILTED)
    with Reader(path) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts["/vibration"] == len(chunks) + recording.malformed  # recorded as sent
        assert counts["/burst"] == BURST
        assert counts["/diagnostics"] > 0 and counts["/vibration/meta"] >= 2
        conn, _, raw = next(m for m in reader.messages() if m[0].topic == "/vibration")
        msg = store.deserialize_cdr(raw, conn.msgtype)
        assert msg.data.size == 2 * msg.layout.dim[1].size


def test_replay_gives_the_same_fault_and_clearance(live: Live, recording: Recording) -> None:
    """The recording, replayed into a fresh monitor in another domain, gives the live answer."""
    path = recording.path
    live_last = live.observed.health[-1][1]
    live_low = float(live_last["clearance_um_low"])
    live_high = float(live_last["clearance_um_high"])
    recorded = {c.chunk.sequence: c.log_time_ns for c in mcap_io.iter_vibration(path)}
    log_start = min(m.log_time_ns for m in mcap_io.McapLog(path).messages())
    offset_s = (max(recorded.values()) - log_start) / 1e9 - 6.0  # the last 6 s of the stream

    with separate_domain(), Probe("replay_probe") as probe, NodeSet(live.tmp) as nodes:
        observed = Observed()
        watch(probe, observed)
        monitor = nodes.start("monitor")
        probe.spin_until(lambda: probe.node.count_publishers("/diagnostics") > 0, 60,
                         "the replay monitor")
        player = nodes.start("player", "-p", f"file:={path}", "-p",
                             f"start_offset_s:={offset_s}", "-p", "rate:=1.5")
        probe.spin_until(lambda: player.proc.poll() is not None, 60, "the player to finish")
        assert player.proc.returncode == 0, player.output()
        probe.spin_for(1.0)  # the monitor's last updates, a hop after the player's last chunk
        assert len(observed.health) >= 4, monitor.output()
        last = observed.health[-1][1]
        assert last["fault"] == live_last["fault"] == "outer"
        assert live_low <= float(last["clearance_um"]) <= live_high, (last, live_last)
        assert float(last["dropped_samples"]) == 0
        # original timing at rate 1.5: the chunks' spacing in the log, shrunk by 1.5
        replayed = observed.chunks
        assert [c[0] for c in replayed] == list(range(replayed[0][0], replayed[-1][0] + 1))
        assert replayed[-1][0] == max(recorded)
        span = replayed[-1][3] - replayed[0][3]
        expected = (recorded[replayed[-1][0]] - recorded[replayed[0][0]]) / 1e9 / 1.5
        assert expected > 2.0 and abs(span - expected) < 0.1 * expected + 0.2, (span, expected)


def test_player_loops_and_sigterm_closes_cleanly(tmp_path) -> None:
    """A looping replay with its original spacing; SIGTERM ends player and recorder cleanly."""
    source = tmp_path / "five.mcap"
    with mcap_io.McapLogWriter(source) as writer:
        writer.add_topic("/loop_test", "std_msgs/msg/String", [mcap_io.QosProfile()])
        for i in range(5):
            writer.write("/loop_test", serialize_message(String(data=str(i))), 10**9 + i * 10**8)
    copy = tmp_path / "copy.mcap"
    got: list[tuple[str, float]] = []
    with separate_domain(), Probe() as probe, NodeSet(tmp_path) as nodes:
        probe.node.create_subscription(  # the writer's clock: a busy probe takes them late
            String, "/loop_test",
            lambda m, info: got.append((m.data, info["source_timestamp"] / 1e9)),
            reliable_qos(50))
        recorder = nodes.start("recorder", "-p", f"output:={copy}", "-p",
                               "topics:=[/loop_test]")
        player = nodes.start("player", "-p", f"file:={source}", "-p", "loop:=true", "-p",
                             "delay_s:=2.0")
        try:
            probe.spin_until(lambda: probe.node.count_subscribers("/loop_test") >= 2, 60,
                             "the recorder on /loop_test")  # once the player's topic is seen
            start = len(got)
            probe.spin_until(lambda: len(got) >= start + 12, 60, "two loops of the replay")
        finally:
            assert player.stop(signal.SIGTERM) == 0, player.output()
        order = [int(g[0]) for g in got]  # the first ones may go out before the probe matched
        assert all(b == (a + 1) % 5 for a, b in zip(order, order[1:])), order
        gaps = [b[1] - a[1] for a, b, i in zip(got, got[1:], order) if i != 4]
        assert all(0.04 < g < 0.25 for g in gaps), gaps  # recorded 0.1 s apart
        probe.spin_for(0.5)  # the recorder takes the last replayed messages before SIGTERM
        assert recorder.stop(signal.SIGTERM) == 0, recorder.output()
    log = mcap_io.McapLog(copy)
    copied = [mcap_io.decode_string(m.data) for m in log.messages()]
    assert not log.truncated and log.metadata["message_count"] == len(copied) >= 10


def test_sigusr1_prints_a_nodes_stacks_and_it_goes_on(tmp_path) -> None:
    """SIGUSR1 (what the demo and these tests send a node that does not stop, before killing
    it) prints every thread's stack; the node goes on and still stops cleanly on SIGINT."""
    source = tmp_path / "one.mcap"
    with mcap_io.McapLogWriter(source) as writer:
        writer.add_topic("/usr1_test", "std_msgs/msg/String", [mcap_io.QosProfile()])
        writer.write("/usr1_test", serialize_message(String(data="0")), 10**9)
    with separate_domain(), Probe() as probe, NodeSet(tmp_path) as nodes:
        player = nodes.start("player", "-p", f"file:={source}", "-p", "loop:=true")
        probe.spin_until(lambda: probe.node.count_publishers("/usr1_test") >= 1, 60,
                         "the player's topic")
        player.proc.send_signal(signal.SIGUSR1)
        probe.spin_until(lambda: "most recent call first" in player.output(), 10,
                         "the player's stacks")
        assert "spin_once" in player.output()  # the main thread, in the executor
        assert player.proc.poll() is None
        assert player.stop(signal.SIGINT) == 0, player.output()


def test_speed_ramp_speed_topic_and_growing_spall(tmp_path) -> None:
    """A new rpm is reached over rpm_ramp_s: vibration/speed carries every sample's speed (the
    ramp, linear, as long as asked), the metadata the profile that gives it; a ball spall is
    taken live, and grows: the metadata is re-sent with the width in force."""
    from bearing_ros.io.stream import parse_speed_chunk
    from bearing_ros.physics.speed import SpeedProfile

    speeds: dict[int, np.ndarray] = {}
    metas: list[StreamMeta] = []
    fs = 25600.0
    with separate_domain(), Probe() as probe, NodeSet(tmp_path) as nodes:
        def on_speed(msg: Float64MultiArray) -> None:
            c = parse_speed_chunk([(d.label, d.size, d.stride) for d in msg.layout.dim],
                                  msg.layout.data_offset, msg.data)
            speeds[c.first_sample] = c.samples[0]

        probe.node.create_subscription(Float64MultiArray, "/vibration/speed", on_speed,
                                       reliable_qos(50))
        probe.node.create_subscription(
            String, "/vibration/meta", lambda m: metas.append(StreamMeta.from_json(m.data)),
            latched_qos())
        nodes.start("simulator", "-p", "rpm:=900.0", "-p", "rpm_ramp_s:=0.5", "-p",
                    "realtime:=false")
        probe.wait_for_nodes("/simulator")
        probe.spin_until(lambda: len(speeds) >= 3, 90, "speed chunks")
        for name, value in (("rpm", 1800.0), ("condition", "ball")):
            result = probe.set_parameter("/simulator", name, Parameter.Type.DOUBLE
                                         if name == "rpm" else Parameter.Type.STRING, value)
            assert result.successful, result.reason
        probe.spin_until(lambda: any(m.operating["condition"] == "ball" for m in metas), 30,
                         "metadata of the ball spall")
        probe.spin_until(lambda: speeds and max(speeds) > max(
            m.first_sample for m in metas) + fs, 60, "a second of speed after the changes")
        result = probe.set_parameter("/simulator", "defect_growth_mm_per_h",
                                     Parameter.Type.DOUBLE, 1000.0)
        assert result.successful, result.reason
        probe.spin_until(lambda: any(m.operating["defect_width_mm"] > 0.83 for m in metas), 60,
                         "metadata of the grown spall")
    grown = [m for m in metas if m.defect_growth_mm_per_h == 1000.0]
    widths = [m.operating["defect_width_mm"] for m in grown]
    assert len(grown) >= 3 and widths == sorted(widths) and widths[-1] > 0.83
    rate = (widths[-1] - widths[0]) / ((grown[-1].first_sample - grown[0].first_sample) / fs)
    assert rate * 3600 == pytest.approx(1000.0, rel=0.05)  # the width in force, per hour
    firsts = sorted(speeds)
    speed = np.concatenate([speeds[f] for f in firsts])
    assert all(b == a + speeds[a].size for a, b in zip(firsts, firsts[1:]))  # gap-free
    ramp = (speed > 900.0) & (speed < 1800.0)
    assert abs(int(ramp.sum()) - 0.5 * fs) <= 1 and speed[0] == 900.0 and speed[-1] == 1800.0
    np.testing.assert_allclose(np.diff(speed[ramp]), 900.0 / (0.5 * fs), rtol=1e-6)
    meta = next(m for m in metas if m.operating["rpm"] == 1800.0)
    profile = SpeedProfile.parse(meta.rpm_profile)
    np.testing.assert_allclose(profile.rpm_at((firsts[0] + np.arange(speed.size)) / fs), speed,
                               rtol=1e-9)
