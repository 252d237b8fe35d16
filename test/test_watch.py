"""``bearing-ros watch``'s text, without ROS (issue 24: nothing in the package showed
/diagnostics or the health topics; a user had to write an rclpy subscriber to see them)."""

from __future__ import annotations

from bearing_ros.commands.watch import SILENT_S, Monitors, matches, node_of, row

UPDATE = {"fault": "outer", "fault_confidence": "0.981", "clearance_um": "21.34",
          "clearance_um_low": "15.2", "clearance_um_high": "27.9", "iso_class": "CN",
          "shaft_hz_measured": "25.06", "rpm": "1500.0", "latency_ms": "12.4", "updates": "7.0"}
CALIBRATING = {"stale_reason": "calibrating", "calibrating": "outer bank for 6206 at 1500 rpm",
               "calibration_records_done": "2", "calibration_progress": "0.3"}


def test_names_and_targets() -> None:
    assert node_of("/pair3/monitor: bearing health") == "/pair3/monitor"
    assert node_of("/simulator") is None
    assert matches("/pair3/monitor", "/pair3") and matches("/pair3/monitor", "pair3/monitor")
    assert not matches("/pair30/monitor", "/pair3") and matches("/monitor", "")


def test_a_row_holds_what_a_user_looks_for() -> None:
    assert row("ERROR", "", UPDATE) == ("ERROR  outer (0.98), 21.3 um [15.2, 27.9] CN, 1504 rpm, "
                                        "latency 12 ms, update 7")
    no_estimate = dict(UPDATE, clearance_um="nan")
    assert "no clearance estimate" in row("WARN", "", no_estimate)
    assert row("STALE", "calibrating outer bank ...: 128 of 512 records", CALIBRATING) == \
        "STALE  calibrating outer bank ...: 128 of 512 records"


def test_lines_come_per_update_not_per_heartbeat() -> None:
    monitors = Monitors("/pair1")
    name = "/pair1/monitor: bearing health"
    assert monitors.take("/pair2/monitor: bearing health", "OK", "", UPDATE, 0.0) is None
    assert monitors.take("/pair1/simulator", "OK", "streaming", {}, 0.0) is None
    first = monitors.take(name, "STALE", "calibrating ... 128 of 512 records", CALIBRATING, 0.0)
    assert first.endswith("/pair1/monitor  STALE  calibrating ... 128 of 512 records")
    assert monitors.take(name, "STALE", "calibrating ... 41 s", CALIBRATING, 1.0) is None
    step = dict(CALIBRATING, calibration_records_done="3")
    assert monitors.take(name, "STALE", "calibrating ... 192 of 512 records", step, 2.0)
    assert "update 7" in monitors.take(name, "ERROR", "", UPDATE, 3.0)
    assert monitors.take(name, "ERROR", "", UPDATE, 4.0) is None  # the heartbeat's repeat
    assert "update 8" in monitors.take(name, "ERROR", "", dict(UPDATE, updates="8.0"), 4.5)


def test_the_board_shows_every_monitor_and_the_silent_ones_stale() -> None:
    monitors = Monitors()
    assert monitors.board(0.0) == ["waiting for monitor statuses on /diagnostics (Ctrl-C to "
                                   "stop)"]
    monitors.take("/a/monitor: bearing health", "ERROR", "", UPDATE, 0.0)
    monitors.take("/b/monitor: bearing health", "STALE", "calibrating x", CALIBRATING, 0.0)
    board = monitors.board(1.0)
    assert len(board) == 3 and board[1].startswith("/a/monitor  ERROR  outer (0.98)")
    assert board[2].startswith("/b/monitor  STALE  calibrating x")
    monitors.take("/b/monitor: bearing health", "STALE", "calibrating x", CALIBRATING,
                  SILENT_S + 1.5)
    later = monitors.board(SILENT_S + 2.0)
    assert "STALE  no status for" in later[1] and "calibrating x" in later[2]
    assert monitors.silent(SILENT_S + 2.0) == ["/a/monitor"]
