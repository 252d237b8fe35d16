"""``bearing-ros demo`` as a user runs it (short phases): what it prints and the log it leaves.

The demo starts its own simulator, monitor and recorder; it runs here in a domain of its own
(:func:`rosproc.use_domain`), from a temporary working directory. The banks of the demo's
operating point are made first, in the session's cache (:func:`calibrated`): a cold calibration
of two banks took 144 s at load 5, the demo then ended while its monitor was still working off
that backlog and judged no window after the change. The first run on an empty cache is
test_demo_fresh's (slow tier).
"""

from __future__ import annotations

import json
import re
import statistics

import pytest

from bearing_ros.io.stream import StreamMeta, parse_chunk
from bearing_ros.physics.model import Operating

from rosproc import TRACEBACK, run_cli, use_domain

pytestmark = pytest.mark.ros

BEFORE_S, AFTER_S = 2.0, 4.0
START_UM, CHANGED_UM = 20.0, 60.0  # the demo's defaults
LINE = re.compile(r"\s*(?P<t>\d+\.\d)\s+(?P<set>\S+)\s+(?P<est>\S+)\s+\[(?P<low>\S+), "
                  r"(?P<high>\S+)\]\s+(?P<iso>.+?)\s+(?P<fault>\S+) \((?P<conf>\S+)\)\s+"
                  r"(?P<health>OK|WARN|ERROR)\s+(?P<latency>\S+)")
"""One health line: t_s, set_um, est_um, [interval], ISO class, fault (confidence), health,
latency_ms."""


@pytest.fixture(scope="module")
def calibrated() -> None:
    """The normal and outer banks of the demo's stream (the simulator's defaults: 6206 at
    25.6 kHz, noise 1 m/s^2) made by the monitor's own core in the session's cache, which the
    demo's monitor shares (``$BEARING_ROS_CACHE``)."""
    from bearing_ros.analysis.calibration import Calibrator
    from bearing_ros.analysis.calibration.store import open_store
    from bearing_ros.analysis.monitor import RollingMonitor
    from bearing_ros.analysis.stream_facts import MonitorSettings

    s = MonitorSettings()
    RollingMonitor(25600.0, "6206", Operating.rpm, Operating.load_n, s.window_s, s.hop_s,
                   channel=s.channel, noise_rms=1.0, config=s.config,
                   calibrator=Calibrator(store=open_store("")),
                   structure=s.rig.structure).prepare(("normal", "outer"))


def test_demo_prints_the_change_and_leaves_a_readable_log(tmp_path, calibrated) -> None:
    domain = use_domain()
    log = tmp_path / "demo.mcap"
    demo = run_cli("demo", "--before-s", str(BEFORE_S), "--after-s", str(AFTER_S),
                   "-o", str(log), timeout=300, cwd=tmp_path)
    out = demo.stdout
    assert demo.returncode == 0, out + demo.stderr
    assert TRACEBACK not in out + demo.stderr, out + demo.stderr
    assert "did not stop" not in demo.stderr, demo.stderr
    assert "demo: monitor: calibrating" not in out, out  # the banks were found: calibrated()
    lines = out.splitlines()
    assert f"demo: ROS_DOMAIN_ID {domain}, ROS_AUTOMATIC_DISCOVERY_RANGE LOCALHOST" in lines
    assert f"demo: starting simulator (outer, clearance {START_UM:g} um" in out
    assert f"recorder -> {log}" in out
    header = next(i for i, line in enumerate(lines) if line.split()[:3] == ["t_s", "set_um",
                                                                             "est_um"])
    change = lines.index(f"demo: >>> clearance_um {START_UM:g} -> {CHANGED_UM:g} um "
                         "(SetParameters on /simulator)")
    before = [m for line in lines[header + 1:change] if (m := LINE.fullmatch(line))]
    after = [m for line in lines[change + 1:] if (m := LINE.fullmatch(line))]
    assert before and after, out
    # the monitor's first window is the rig's baseline at the starting clearance
    assert f"demo: monitor's baseline: {START_UM:g} um, outer" in out, out
    # the estimate follows the simulator's clearance, once a window lies wholly after the change
    # ('-': no estimate for that window, which the monitor may honestly say now and then); its
    # interval, a mixture over the rig prior's draws (issue 22), holds the set value. The
    # baseline does not narrow it much (0-104 um at 20 um with it, 1.6 of 32 draws effective:
    # an outer-race clearance trades off against the spall width; docs/monitor.md)
    medians = []
    for rows, set_um in ((before, START_UM), (after, CHANGED_UM)):
        windows = [m for m in rows if m["set"] == f"{set_um:g}"]
        held = [m for m in windows if m["est"] != "-"]
        assert held and len(held) >= len(windows) / 2, (set_um, out)
        assert statistics.median(float(m["low"]) for m in held) <= set_um \
            <= statistics.median(float(m["high"]) for m in held), (set_um, out)
        medians.append(statistics.median(float(m["est"]) for m in held))
        assert {m["fault"] for m in rows} == {"outer"}, out
    assert medians[1] > medians[0], out
    summary = re.search(r"^demo: log (\S+): (\d+) vibration chunks \((\S+) s, (\d+) gaps\), "
                        r"(\d+) health updates$", out, re.M)
    assert summary and summary[1] == str(log), out
    assert summary[4] == "0" and int(summary[5]) >= len(before) + len(after), out
    assert f"demo: replay it:  bearing-ros run player --ros-args -p file:={log}" in lines

    # the log, read by an independent reader: the stream without a gap, and the change in it
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_KILTED)
    chunks, metas = [], []
    with Reader(log) as reader:
        assert {c.topic for c in reader.connections} >= {"/vibration", "/vibration/meta",
                                                         "/diagnostics"}
        for conn, _, raw in reader.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            if conn.topic == "/vibration":
                chunks.append(parse_chunk([(d.label, d.size, d.stride) for d in msg.layout.dim],
                                          msg.layout.data_offset, msg.data))
            elif conn.topic == "/vibration/meta":
                metas.append(StreamMeta.from_json(msg.data))
    assert len(chunks) == int(summary[2]) >= 10 * (BEFORE_S + AFTER_S)  # 0.1 s chunks
    assert [c.sequence for c in chunks] == list(range(chunks[0].sequence,
                                                      chunks[0].sequence + len(chunks)))
    assert all(b.first_sample == a.first_sample + a.n for a, b in zip(chunks, chunks[1:]))
    assert [m.operating["clearance_um"] for m in metas] == [START_UM, CHANGED_UM]

    # the baseline the monitor kept beside the log judges the replay as it judged live
    kept = tmp_path / "demo_baseline.json"
    assert f"--baseline {kept}" in out and kept.exists(), out
    replay = run_cli("analyze", str(log), "--baseline", str(kept), "--json", timeout=300,
                     cwd=tmp_path)
    assert replay.returncode == 0, replay.stderr
    last = json.loads(replay.stdout)
    assert last["baseline"].startswith(f"{START_UM:g} um, outer"), last["baseline"]
    assert last["clearance_um_low"] <= CHANGED_UM <= last["clearance_um_high"], last
