"""``bearing-ros watch`` over DDS: a simulator + monitor pair in a namespace, watched piped and
on a terminal (issue 24: run as separate nodes the monitor printed nothing and nothing in the
package showed its health). The monitor's console log is checked here too: its start, its
calibration with progress, its end and the level it reached.

The monitor calibrates cold, in a cache of its own (minutes under load): the session's cache
holds this operating point once an earlier ros test calibrated it, and then the first updates came
~5 s after the monitor's start, before a watch still starting under load had subscribed."""

from __future__ import annotations

import os
import pty
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

from bearing_ros.analysis.calibration import CalibrationSettings
from bearing_ros.analysis.status import status_name
from bearing_ros.commands.demo import BACKLOG_LATENCY_S, PATIENCE_S
from bearing_ros.nodes.common import reliable_qos

from rosproc import Probe, use_domain
from test_cli_errors import default_sigint

pytestmark = pytest.mark.ros

NAMESPACE = "/w1"
UPDATES = 6
SHOWN_WITHIN_S = 2.0


class Output:
    """The lines a child prints, each with its arrival time (a reader thread)."""

    def __init__(self, fd: int) -> None:
        self.lines: list[tuple[float, str]] = []
        self.raw = bytearray()
        self._fd = fd
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        pending = b""
        while True:
            try:
                data = os.read(self._fd, 65536)
            except OSError:  # the pty closed
                return
            if not data:
                return
            now = time.monotonic()
            self.raw += data
            pending += data
            *done, pending = pending.split(b"\n")
            self.lines += [(now, line.decode(errors="replace")) for line in done]

    def join(self) -> None:
        self._thread.join(timeout=10)


def watch(*args: str, stdout: int) -> subprocess.Popen:
    """A watch process whose stderr goes to a temporary file (``proc.err_file``), not to a pipe
    nobody reads until the end: a full one would block the watch in a write, deaf to SIGINT."""
    err_file = tempfile.TemporaryFile()
    proc = subprocess.Popen([sys.executable, "-m", "bearing_ros.cli", "watch", *args],
                            stdin=subprocess.DEVNULL, stdout=stdout, stderr=err_file,
                            env=dict(os.environ), preexec_fn=default_sigint)  # as from a shell
    proc.err_file = err_file
    return proc


def err_of(proc: subprocess.Popen) -> str:
    """The last 3000 characters a :func:`watch` printed on stderr."""
    proc.err_file.seek(0)
    return proc.err_file.read().decode(errors="replace")[-3000:]


def test_watch_shows_each_update_within_2_s_and_ends_on_ctrl_c(ros_nodes, tmp_path) -> None:
    use_domain()
    arrivals: dict[str, float] = {}  # update number -> when the probe got it
    statuses: list[tuple[str, dict, str]] = []  # the monitor's: (kind, values, message)
    name = status_name(f"{NAMESPACE}/monitor")

    def on_diag(msg: DiagnosticArray) -> None:
        for s in msg.status:
            if s.name == name:
                values = {kv.key: kv.value for kv in s.values}
                statuses.append((values.get("stale_reason", "update"), values, s.message))
            if s.name == name and s.level != DiagnosticStatus.STALE:
                if not float(values.get("latency_ms", "inf")) <= 1e3 * BACKLOG_LATENCY_S:
                    continue  # backlog worked off after the calibration: a burst of statuses
                    # faster than the monitor's keep-last writer history is acknowledged by a
                    # second reader (the demo skips them too); live updates are what is timed
                arrivals.setdefault(str(int(float(values["updates"]))), time.monotonic())

    read_fd, write_fd = os.pipe()
    piped = watch(NAMESPACE, stdout=write_fd)
    os.close(write_fd)
    lines = Output(read_fd)
    master, slave = pty.openpty()
    tty = watch(stdout=slave)
    os.close(slave)
    screen = Output(master)
    try:
        with Probe("watch_probe") as probe:
            probe.node.create_subscription(DiagnosticArray, "/diagnostics", on_diag,
                                           reliable_qos(100))
            probe.spin_until(lambda: len([s for s in probe.node.get_subscriptions_info_by_topic(
                "/diagnostics") if s.node_name == "bearing_ros_watch"]) == 2, 60,
                "both watches subscribed to /diagnostics")  # every status from the first on
            ns = ("-r", f"__ns:={NAMESPACE}")
            monitor = ros_nodes.start("monitor", *ns, "-p",
                                      f"calibration_cache:={tmp_path / 'cache'}")
            ros_nodes.start("simulator", *ns, "-p", "condition:=outer", "-p", "seed:=3")
            probe.spin_while_progressing(lambda: len(arrivals) >= UPDATES, lambda: statuses,
                                         PATIENCE_S, f"{UPDATES} updates")  # a cold calibration
            time.sleep(SHOWN_WITHIN_S)
            for child in (piped, tty):
                child.send_signal(signal.SIGINT)
            stopped_at = time.monotonic()
            assert piped.wait(timeout=60) == 0, err_of(piped)
            assert tty.wait(timeout=60) == 0, err_of(tty)
            exit_s = time.monotonic() - stopped_at  # 15 s was too short once in the whole tier
            assert exit_s < 60, exit_s
    finally:
        for child in (piped, tty):  # never left running into later tests
            if child.poll() is None:
                child.kill()
                child.wait()
    lines.join()
    screen.join()
    shown = {}  # update number -> (when the watch printed it, the line)
    for at, line in lines.lines:
        if number := re.search(r", update (\d+)$", line):
            shown.setdefault(number[1], (at, line))
    late = {k: round(shown[k][0] - t, 2) if k in shown else None for k, t in arrivals.items()
            if t < time.monotonic() - SHOWN_WITHIN_S}
    assert late and all(d is not None and d <= SHOWN_WITHIN_S for d in late.values()), \
        (late, lines.lines[-20:])
    first = shown[min(shown, key=int)][1]
    assert f"{NAMESPACE}/monitor  " in first and " rpm, latency " in first, first
    texts = [line for _, line in lines.lines]
    assert any(f"{NAMESPACE}/monitor  STALE  calibrating normal bank for 6206" in t
               for t in texts), texts[:20]
    # on a terminal: rows redrawn in place
    raw = screen.raw.decode(errors="replace")
    assert raw.count("\x1b[J") >= 2 and re.search(r"\x1b\[\d+F", raw), raw[-500:]
    assert f"{NAMESPACE}/monitor" in raw and " update " in raw
    # the monitor's own console
    log = monitor.output()
    assert f"monitoring {NAMESPACE}/vibration" in log, log
    settings = CalibrationSettings()  # the monitor's: a bank is its draws x clearance nodes
    records = settings.draws * len(settings.clearances_um)
    assert re.search(r"calibrating normal bank for 6206 at 1500 rpm, 1600 N: \d+ of "
                     f"{records} records", log), log
    assert "calibrated in " in log and "health none yet -> " in log, log
