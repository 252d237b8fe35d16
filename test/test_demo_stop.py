"""``bearing-ros demo`` stopped the way everyone stops it, and its first calibration's backlog
(issue 15: Ctrl-C printed a 25-line ExternalShutdownException traceback and no summary; the first
run printed ~80 stale lines at once, latency 21 s falling to 8 ms)."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import pytest

from bearing_ros.commands.demo import (BACKLOG_LATENCY_S, BACKLOG_PATIENCE_S, WAITING_EVERY_S,
                                       Backlog, WaitingLines, _summary)
from bearing_ros.io.mcap import McapLogWriter, QosProfile, iter_vibration

from rosproc import use_domain
from test_cli_errors import default_sigint
from test_mcap_io import DIAG, diag_message

TRACEBACK = "Traceback (most recent call last)"
HEALTH_LINE = re.compile(r"\s*\d+\.\d\s+\S+\s+\S+\s+\[.*\]\s+.*(OK|WARN|ERROR)\s+\S+$")


def latency(ms: float) -> dict[str, str]:
    return {"latency_ms": repr(ms)}


def test_the_backlog_is_skipped_with_one_line() -> None:
    backlog = Backlog()
    seen = [backlog.take(100.0 + 0.01 * k, latency(21000.0 - 400 * k)) for k in range(50)]
    assert seen == [(False, None)] * 50
    show, note = backlog.take(101.0, latency(8.0))
    assert show and note == ("demo: skipped 50 updates the monitor worked off after it "
                             "calibrated (latency 21.0 s down to 1.4 s); live from here")
    assert backlog.take(101.2, latency(3000.0)) == (True, None)  # later delays are shown


def test_no_backlog_no_line_and_a_monitor_that_stays_behind_is_shown() -> None:
    assert Backlog().take(0.0, latency(5.0)) == (True, None)
    behind = Backlog()
    assert behind.take(0.0, latency(2e3 * BACKLOG_LATENCY_S)) == (False, None)
    show, note = behind.take(BACKLOG_PATIENCE_S, latency(2e3 * BACKLOG_LATENCY_S))
    assert show and "skipped 1 updates" in note


def test_waiting_lines_do_not_scroll_a_line_a_second() -> None:
    """The first calibration took 70 s on a loaded machine: "busy for 36.5 s", "busy for 37.5 s"
    ... a line each, with "no vibration data" in between."""
    waiting = WaitingLines()
    lines = []
    for k in range(70):
        kind, message = (("silent", f"no vibration data for 0.{k % 7} s") if k % 5 == 4 else
                         ("busy", f"analysing: busy for {k:.1f} s"))
        line = waiting.take(float(k), kind, message)
        if line:
            lines.append((k, line))
    assert [k for k, _ in lines] == [0, 4, 15, 19, 30, 34, 45, 49, 60, 64]
    assert lines[0][1] == "demo: monitor: analysing: busy for 0.0 s"
    assert all(b - a >= WAITING_EVERY_S for (a, x), (b, y) in zip(lines, lines[2:]))


@pytest.mark.ros
def test_ctrl_c_stops_the_nodes_and_prints_the_summary(tmp_path) -> None:
    use_domain()
    log = tmp_path / "demo.mcap"
    demo = subprocess.Popen(
        [sys.executable, "-m", "bearing_ros.cli", "demo", "--before-s", "60", "-o", str(log)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
        env=dict(os.environ), start_new_session=True,  # its own process group, as a terminal's
        preexec_fn=default_sigint)
    lines = []
    deadline = time.monotonic() + 300
    for line in demo.stdout:
        lines.append(line.rstrip("\n"))
        if HEALTH_LINE.match(line) or time.monotonic() > deadline:
            break
    healthy = bool(lines) and HEALTH_LINE.match(lines[-1])
    os.killpg(demo.pid, signal.SIGINT)  # Ctrl-C reaches the whole foreground group
    out, err = demo.communicate(timeout=60)
    out = "\n".join(lines) + "\n" + out
    both = f"--- the demo's stdout:\n{out}\n--- its stderr:\n{err}"  # every message has both
    assert healthy, both
    assert demo.returncode == 130, both
    assert TRACEBACK not in out + err, both
    assert err.strip().splitlines()[-1] == "bearing-ros demo: interrupted", both
    assert re.search(rf"^demo: log {re.escape(str(log))}: \d+ vibration chunks \(\S+ s, 0 gaps\)"
                     r", \d+ health updates$", out, re.M), both
    assert f"demo: plot it:    bearing-ros log plot {log} -o {log.with_suffix('.png')}" in out, \
        both
    with pytest.raises(ProcessLookupError):  # no node of the demo is left running
        os.killpg(demo.pid, 0)
    from rosbags.rosbag2 import Reader

    assert "exited with status" not in err, both  # every node stopped cleanly
    with Reader(log) as reader:  # closed properly: an independent reader takes it
        topics = {c.topic for c in reader.connections}
        assert topics >= {"/vibration", "/vibration/meta"}, f"topics {topics}\n{both}"
        assert reader.message_count > 0, both
    # the recorder had the stream from sample 0 (transient local), however late it matched
    chunks = list(iter_vibration(log))
    assert (chunks[0].chunk.sequence, chunks[0].chunk.first_sample) == (0, 0), both


def test_a_log_without_vibration_gives_no_happy_summary(tmp_path, capsys) -> None:
    path = tmp_path / "demo.mcap"
    with McapLogWriter(path) as writer:
        writer.add_topic("/diagnostics", DIAG, [QosProfile()])
        writer.write("/diagnostics", diag_message(), 1_700_000_000_000_000_000)
    _summary(path, 3, True, None)
    captured = capsys.readouterr()
    assert captured.out == ""  # no counts, no replay or plot hints
    assert captured.err == (f"demo: the recorder's log {path} holds no vibration chunk: the "
                            "recorder never got the stream (see its lines above)\n")
    with pytest.raises(ValueError, match="holds no vibration chunk"):
        _summary(path, 3, False, None)


def test_a_child_that_does_not_stop_shows_its_stacks_and_is_killed(monkeypatch, capfd) -> None:
    """A node that ignores SIGINT (a hang in its shutdown) is sent SIGUSR1 before it is killed:
    its stacks (faulthandler, as :func:`bearing_ros.nodes.common.run` registers it) show where it
    hangs."""
    import subprocess
    import sys

    from bearing_ros.commands import demo

    monkeypatch.setattr(demo, "STOP_WAIT_S", 1.0)
    code = ("import faulthandler, signal, sys, time\n"
            "signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
            "faulthandler.register(signal.SIGUSR1, all_threads=True)\n"
            "print('up', flush=True)\n"
            "def stuck_in_shutdown():\n"
            "    time.sleep(60)\n"
            "stuck_in_shutdown()\n")
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline() == "up\n"
    demo._stop({"simulator": child})
    err = capfd.readouterr().err
    assert "demo: simulator did not stop on SIGINT; its stacks, then killing it" in err
    assert "stuck_in_shutdown" in err
    assert child.returncode == -9
    assert "demo: simulator exited with status -9" in err
