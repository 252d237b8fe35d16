"""The monitor under fault injection, over real DDS on loopback: a simulator killed and restarted,
a 10-million-sample chunk, and the replay of the recorded log through ``bearing-ros analyze``.

One monitor and one recorder serve the module (:func:`rig`); the simulator starts after both
listen, so the monitor and the log see the same stream. Its kill and restart are made once, on
first request (:func:`restart`), so that every test runs alone as well as in the file. The
stream is a healthy 6206 at 10 um (the middle of CN) without sensor noise: a case whose clearance
the estimator gets right, so an alarm could only come from the stream's start, its death or its
restart.
"""

from __future__ import annotations

import array
import json
import signal
import time
from dataclasses import dataclass, field

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from std_msgs.msg import Float64MultiArray, String

from bearing_ros.analysis.calibration import Baseline
from bearing_ros.analysis.status import COUNTERS, status_name
from bearing_ros.commands.demo import PATIENCE_S
from bearing_ros.io import stream
from bearing_ros.nodes.common import latched_qos, multiarray_layout, reliable_qos

from rosproc import NodeSet, Probe, run_cli, use_domain

pytestmark = pytest.mark.ros

SIMULATOR = ("-p", "condition:=normal", "-p", "clearance_um:=10.0", "-p", "seed:=1")
WINDOW_S = 1.0
STALL_S = PATIENCE_S
"""How long the monitor may make no progress (no calibration step, no chunk analysed) while a
test waits for its first update: the demo's patience (``demo --timeout-s``)."""


@dataclass
class Seen:
    """Every status of the monitor: (arrival, level, message, values)."""

    statuses: list = field(default_factory=list)

    def updates(self) -> list[dict]:
        """The values of each update once (a heartbeat repeats the last one)."""
        out: list[dict] = []
        for _, level, _, values in self.statuses:
            if level != DiagnosticStatus.STALE and (not out or out[-1]["updates"] !=
                                                     values["updates"]):
                out.append(values)
        return out

    def since(self, t: float) -> list:
        return [s for s in self.statuses if s[0] >= t]


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    use_domain()
    tmp = tmp_path_factory.mktemp("ros_monitor")
    seen = Seen()
    name = status_name("/monitor")

    def on_diag(msg: DiagnosticArray) -> None:
        for s in msg.status:
            if s.name == name:
                seen.statuses.append((time.monotonic(), s.level, s.message,
                                      {kv.key: kv.value for kv in s.values}))

    with Probe("monitor_probe") as probe, NodeSet(tmp, stop_timeout=15) as nodes:
        probe.node.create_subscription(DiagnosticArray, "/diagnostics", on_diag,
                                       reliable_qos(100))
        # publishers of the stream's topics before the simulator's, so that the recorder (which
        # subscribes to what it discovers) listens from the stream's first chunk; the vibration
        # one sends the oversized chunk later
        intruder = probe.node.create_publisher(Float64MultiArray, "/vibration", reliable_qos(1))
        probe.node.create_publisher(String, "/vibration/meta", latched_qos())
        probe.node.create_publisher(Float64MultiArray, "/vibration/speed", reliable_qos(1))
        procs = {"monitor": nodes.start("monitor", "-p",
                                        f"baseline_file:={tmp / 'baseline.json'}"),
                 "recorder": nodes.start("recorder", "-p", f"output:={tmp / 'live.mcap'}", "-p",
                                         "topics:=[vibration, vibration/meta, vibration/speed, "
                                         "/diagnostics]")}
        # the speed too: the monitor judges with every sample's speed, so must the replay
        probe.spin_until(lambda: all(probe.node.count_subscribers(t) >= 2 for t in (
            "/vibration", "/vibration/meta", "/vibration/speed")), 60,
            "monitor and recorder listening")
        yield {"probe": probe, "seen": seen, "tmp": tmp, "procs": procs, "intruder": intruder,
               "nodes": nodes}


def first_status(rig, after: float, timeout: float, what: str, accept, *,
                 progressing: bool = False) -> tuple:
    """The first status arriving after ``after`` that ``accept`` takes; ``progressing``: waited
    for as long as the monitor progresses, ``timeout`` the longest it may not
    (:meth:`~rosproc.Probe.spin_while_progressing`)."""
    seen = rig["seen"]
    found = []

    def done() -> bool:
        found[:] = [s for s in seen.since(after) if accept(s)]
        return bool(found)

    if progressing:
        rig["probe"].spin_while_progressing(
            done, lambda: [(s[3].get("stale_reason", "update"), s[3], s[2])
                           for s in seen.since(after)], timeout, what)
    else:
        rig["probe"].spin_until(done, timeout, what)
    return found[0]


@dataclass(frozen=True)
class Restart:
    """The stream's kill and restart, as the probe saw them: (arrival, level, message, values)
    of the first STALE status after the kill, of the first status that sees data again, and of
    the first update after the restart."""

    killed: float
    stale: tuple
    restarted: float
    resumed: tuple
    back: tuple


@pytest.fixture(scope="module")
def restart(rig) -> Restart:
    """A simulator started, SIGKILLed once the monitor keeps up (after a slow calibration it
    works through a backlog first, its updates then no sign of live data), started again; made
    once. The second simulator streams on for the tests that follow."""
    probe, procs, nodes = rig["probe"], rig["procs"], rig["nodes"]
    start = time.monotonic()
    procs["simulator"] = nodes.start("simulator", *SIMULATOR)
    # the first judgement waits for the calibration of this operating point (two banks on a
    # cold cache: 1-5 min by the load) and the backlog after it: as long as they progress
    first_status(rig, start, STALL_S, "an update within 1 s of its data",
                 lambda s: s[1] != DiagnosticStatus.STALE
                 and float(s[3].get("latency_ms", "inf")) < 1000, progressing=True)
    probe.spin_for(3.0)  # updates of the first run, for the replay to compare
    procs["simulator"].stop(signal.SIGKILL)
    killed = time.monotonic()
    stale = first_status(rig, killed, 10, "STALE after the kill",
                         lambda s: s[1] == DiagnosticStatus.STALE)
    probe.spin_for(2.5)  # the silence under test: heartbeats while stale
    restarted = time.monotonic()
    procs["simulator"] = nodes.start("simulator", *SIMULATOR)
    resumed = first_status(rig, restarted, 60, "the monitor to see data again",
                           lambda s: s[3].get("stale_reason") == "filling")
    back = first_status(rig, restarted, 60, "an update after the restart",
                        lambda s: s[1] != DiagnosticStatus.STALE)
    probe.spin_for(3.0)  # updates of the second run, for the replay to compare
    return Restart(killed, stale, restarted, resumed, back)


def test_a_killed_and_restarted_stream_gives_stale_and_no_alarm(rig, restart) -> None:
    seen, procs = rig["seen"], rig["procs"]
    stale = restart.stale
    assert stale[0] - restart.killed < 5.0 and stale[3]["stale_reason"] == "silent", stale
    assert stale[2].startswith("no vibration data for")
    beats = [s for s in seen.since(stale[0]) if s[1] == DiagnosticStatus.STALE
             and s[0] < restart.restarted]
    assert len(beats) >= 3, beats  # a heartbeat at least once a second while stale
    resumed, back = restart.resumed, restart.back
    assert resumed[2].startswith("filling the window after a new stream"), resumed
    # the first window of the new run on the hop grid: within a window and a hop of the data
    # (the new run's chunks sent before the monitor matched the new publisher are lost)
    assert back[3]["stream_starts"] == "2.0", back
    assert back[0] - resumed[0] < WINDOW_S + 0.25 + 1.0, back[0] - resumed[0]
    levels = {s[1] for s in seen.statuses}
    assert levels <= {DiagnosticStatus.OK, DiagnosticStatus.STALE}, \
        [s[2] for s in seen.statuses if s[1] not in (DiagnosticStatus.OK,
                                                      DiagnosticStatus.STALE)]
    assert {u["fault"] for u in seen.updates()} == {"none"}
    monitor_log = procs["monitor"].output()
    assert "Traceback" not in monitor_log and "not analysed" not in monitor_log, monitor_log


def test_the_log_replayed_through_analyze_equals_the_live_updates(rig, restart) -> None:
    """``bearing-ros analyze log.mcap`` runs the monitor's core over what the recorder got:
    every window both judged gets the same values, but for the counters, which count what each
    receiver got (the SIGKILL may cost one of them the last chunk the other got, and either may
    miss the restarted simulator's first chunks)."""
    assert rig["procs"]["recorder"].stop(signal.SIGINT) == 0
    result = run_cli("analyze", str(rig["tmp"] / "live.mcap"), "--json", timeout=300)
    assert result.returncode == 0, result.stderr
    offline = json.loads(result.stdout)["updates"]

    def key(values: dict) -> tuple[float, float]:
        return float(values["stream_starts"]), float(values["end_sample"])

    live = {key(v): v for v in rig["seen"].updates()}
    replayed = {key(u): u for u in offline}
    common = sorted(set(live) & set(replayed))
    # every update the probe got after the log's first of its run has its twin (the probe may
    # miss some of the burst that follows the first calibration: keep-last history; the
    # recorder may match a new simulator's publisher later than the monitor does)
    logged_from = {run: min((k[1] for k in replayed if k[0] == run), default=np.inf)
                   for run in (1.0, 2.0)}
    expected = [k for k in live if k[1] >= logged_from[k[0]]]
    assert len(common) >= len(expected) - 2 and len(common) >= 20, \
        (sorted(set(expected) - set(replayed)), logged_from)
    assert {k[0] for k in common} == {1.0, 2.0}  # both runs of the simulator
    for k in common:
        for name, value in replayed[k].items():
            if name in COUNTERS:
                continue
            if isinstance(value, str):
                assert live[k][name] == value, (k, name)
            elif value is None:
                assert live[k][name] == "nan", (k, name)
            else:
                assert float(live[k][name]) == value, (k, name, live[k][name], value)


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS")) / 1024


def test_a_10_million_sample_chunk_is_refused_and_costs_nothing_lasting(rig, restart) -> None:
    """With the restarted simulator streaming."""
    probe, seen = rig["probe"], rig["seen"]
    pid = rig["procs"]["monitor"].proc.pid
    big = rig["intruder"]
    samples = []
    for _ in range(3):
        probe.spin_for(0.3)  # the resident size sampled over time, the stream running
        samples.append(rss_mb(pid))
    before = float(np.median(samples))
    n = 10_000_000
    msg = Float64MultiArray(layout=multiarray_layout(stream.layout_dims(0, 0, n)),
                            data=array.array("d", bytes(16 * n)))
    sent = time.monotonic()
    big.publish(msg)
    del msg
    counted = first_status(rig, sent, 60, "the chunk counted",
                           lambda s: s[3].get("oversized_chunks") == "1.0")
    # the stream goes on: an update within 3 s of the refusal, none of them late by 3 s
    update = first_status(rig, counted[0], 3.0, "an update after the refusal",
                          lambda s: s[1] == DiagnosticStatus.OK)
    stamps = [s[0] for s in seen.since(sent - 1.0) if s[0] <= update[0]]
    assert max(np.diff(stamps)) < 3.0, np.diff(stamps)
    probe.spin_for(3.0)  # what the refusal costs once the stream has gone on for a while
    after = rss_mb(pid)
    assert after - before < 50.0, (before, after)
    log = rig["procs"]["monitor"].output()
    assert "refused chunk seq=0: 10000000 samples per axis" in log, log


def test_the_baseline_parameter_marks_a_window_and_a_bad_one_changes_nothing(rig,
                                                                             restart) -> None:
    """``baseline`` set over SetParameters, as ``bearing-ros param set`` does: an unknown class
    is refused with the reason and changes nothing; ``CN`` marks the next window (the stream's
    healthy 6206 at 10 um, inside CN), later statuses name the baseline; a number (a double, as
    ``param set`` sends 12.5) marks one measured; ``''`` drops it. The monitor keeps it in its
    ``baseline_file`` and a monitor started with that file loads it."""
    from rclpy.parameter import Parameter

    probe = rig["probe"]
    result = probe.set_parameter("/monitor", "baseline", Parameter.Type.STRING, "C9")
    assert not result.successful and "no ISO class 'C9'" in result.reason
    assert probe.get_parameter("/monitor", "baseline") == ""
    marked = time.monotonic()
    assert probe.set_parameter("/monitor", "baseline", Parameter.Type.STRING, "CN").successful
    taken = first_status(rig, marked, 30, "an update judged against the baseline",
                         lambda s: s[3].get("baseline", "").startswith("12.5 +/- 4.3 um, normal"))
    assert taken[1] != DiagnosticStatus.ERROR
    assert "baseline set (ISO class CN assumed)" in rig["procs"]["monitor"].output()
    measured = time.monotonic()  # a number, as `param set /monitor baseline 12.5` sends it
    assert probe.set_parameter("/monitor", "baseline", Parameter.Type.DOUBLE, 12.5).successful
    first_status(rig, measured, 30, "an update against the measured baseline",
                 lambda s: s[3].get("baseline", "").startswith("12.5 um, normal"))
    kept = rig["tmp"] / "baseline.json"  # the monitor's baseline_file
    assert kept.exists() and Baseline.load(kept).describe().startswith("12.5 um, normal")
    saved = kept.read_text()
    dropped = time.monotonic()
    assert probe.set_parameter("/monitor", "baseline", Parameter.Type.STRING, "").successful
    first_status(rig, dropped, 30, "an update without the baseline",
                 lambda s: s[1] != DiagnosticStatus.STALE and s[3].get("baseline") == "")
    assert not kept.exists()
    # a monitor started with a kept baseline loads it; a broken file is named, and it runs on
    # (in a namespace of their own: no stream, no calibration)
    (rig["tmp"] / "again.json").write_text(saved)
    (rig["tmp"] / "broken.json").write_text("{")
    starts = {name: rig["nodes"].start("monitor", "-r", f"__ns:=/{name}", "-p",
                                       f"baseline_file:={rig['tmp'] / (name + '.json')}")
              for name in ("again", "broken")}
    wanted = {"again": "baseline loaded from", "broken": "baseline not loaded, starting without"}
    probe.spin_until(lambda: all(wanted[n] in p.output() for n, p in starts.items()), 60,
                     "both monitors to say what became of their baseline files")
    assert "broken.json: not a baseline" in starts["broken"].output()
    for proc in starts.values():
        assert proc.stop() == 0


def test_every_update_is_first_sent_by_the_worker_with_its_latency(rig, restart) -> None:
    """The heartbeat repeats an update only once the worker has published it: the first status
    of every update carries ``latency_ms`` (the demo skips the backlog after a calibration by
    it; a repeat sent first, without it, made the demo print 200 stale lines). Over every status
    this module's monitor sent (the first calibration, a kill, a restart, the baseline)."""
    first: dict[str, dict[str, str]] = {}
    for _, level, _, values in rig["seen"].statuses:
        if level != DiagnosticStatus.STALE:
            first.setdefault(values["updates"], values)
    assert len(first) >= 10
    assert all("latency_ms" in v for v in first.values()), \
        sorted(n for n, v in first.items() if "latency_ms" not in v)
