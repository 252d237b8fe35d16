"""The demo waits while the monitor makes progress and gives up only when nothing progresses,
saying what was running (issue 24: it gave up after a fixed 180 s, "no health update within
180 s", while the monitor was "busy for 89.6 s" calibrating; there was no way to wait longer)."""

from __future__ import annotations

import pytest

from bearing_ros import cli
from bearing_ros.commands.demo import Patience


def calibrating(done: int, fraction: float) -> tuple[str, dict[str, str], str]:
    values = {"stale_reason": "calibrating", "calibration_records_done": str(done),
              "calibration_progress": f"{fraction:.4f}", "chunks": "3"}
    return "calibrating", values, (f"calibrating outer bank for 6206 at 1500 rpm, 1600 N: "
                                   f"{done * 64} of 512 records ({fraction:.0%})")


def test_a_calibration_that_progresses_is_waited_for_however_long() -> None:
    patience = Patience(timeout_s=60.0, start_s=0.0)
    for k in range(40):  # 20 min, a step every 30 s
        patience.see(30.0 * k, *calibrating(k // 4, k / 40))
        patience.check(30.0 * k + 29.0)


def test_nothing_progressing_gives_up_saying_what_was_running() -> None:
    patience = Patience(timeout_s=60.0, start_s=0.0)
    patience.see(10.0, *calibrating(2, 0.25))
    for t in range(11, 70):  # the message counts seconds; the progress stands still
        kind, values, message = calibrating(2, 0.25)
        patience.see(float(t), kind, values, message + f", {t} s so far")
        patience.check(float(t))
    with pytest.raises(ValueError) as info:
        patience.check(70.5)
    text = str(info.value)
    assert text.startswith("the monitor made no progress for 60 s; its last status: "
                           "calibrating outer bank for 6206 at 1500 rpm, 1600 N: 128 of 512 "
                           "records")
    assert "--timeout-s" in text


def test_a_monitor_that_never_reports_is_named() -> None:
    patience = Patience(timeout_s=30.0, start_s=5.0)
    patience.check(35.0)
    with pytest.raises(ValueError, match=r"no status from the monitor within 30 s .*--timeout-s"):
        patience.check(35.5)


def test_timeout_option(capsys) -> None:
    assert cli.main(["demo", "--help"]) == 0
    assert "--timeout-s" in capsys.readouterr().out
    assert cli.main(["demo", "--timeout-s", "0"]) == 2
    assert "--timeout-s" in capsys.readouterr().err
