"""While it calibrates, the monitor says so with its progress, and what it finished stays cached
(issue 24: the demo gave up after 180 s on "busy for 89.6 s, a new operating point is calibrated
first", with no progress to wait on; an aborted calibration left only a lock file).

A calibration of few clearances and rig draws (seconds, not minutes)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from bearing_ros.analysis.calibration import CalibrationSettings, Calibrator
from bearing_ros.analysis.calibration.settings import OperatingPoint
from bearing_ros.analysis.calibration.store import DiskStore
from bearing_ros.analysis.stream_facts import MonitorSettings, StreamFacts
from bearing_ros.analysis.stream_monitor import StreamMonitor
from bearing_ros.io.stream import Chunk
from bearing_ros.physics.bearing import get_bearing

from monitor_support import FS, simulated

TINY = CalibrationSettings(clearances_um=tuple(float(c) for c in range(0, 121, 20)), draws=8)
"""7 clearances x 8 rig draws: 56 records per bank."""
POINT = OperatingPoint(get_bearing("6206"), 1500.0, 1600.0, FS, noise_rms=0.5)
N = 2560


def test_a_calibrating_monitor_reports_its_progress() -> None:
    calibrator = Calibrator(TINY)
    monitor = StreamMonitor(MonitorSettings(), calibrator,
                            fallback=StreamFacts(FS, POINT.bearing, 1500.0, 1600.0, 0.5))
    y = simulated("outer", 20.0, duration_s=1.2)
    chunks = [Chunk(k * N, k, np.vstack([y[k * N:(k + 1) * N]] * 2)) for k in range(12)]
    statuses, done = [], threading.Event()

    def watch() -> None:  # as the node's executor thread: chunks arrive, statuses go out
        while not done.is_set():
            monitor.arrived()
            statuses.append(monitor.status())
            time.sleep(0.02)

    watcher = threading.Thread(target=watch)
    watcher.start()
    try:
        updates = []
        for c in chunks:
            monitor.arrived()
            updates += monitor.chunk(c).updates
    finally:
        done.set()
        watcher.join()
    assert updates and calibrator.simulations >= 2  # normal, outer (and what else it asks)
    calibrating = [s for s in statuses if s.values.get("stale_reason") == "calibrating"]
    assert calibrating, {s.values.get("stale_reason") for s in statuses}
    first = calibrating[0]
    assert first.level == "STALE" and first.key == ("STALE", "calibrating")
    assert first.message.startswith("calibrating normal bank for 6206 at 1500 rpm, 1600 N: "
                                    "0 of 56 records"), first.message
    outer = [s for s in calibrating if s.values["calibrating"].startswith("outer")]
    assert outer and {s.values["calibration_records"] for s in outer} == {"56"}
    for kind in ("normal", "outer"):  # the fraction only grows, within each bank
        fractions = [float(s.values["calibration_progress"]) for s in calibrating
                     if s.values["calibrating"].startswith(kind)]
        assert fractions == sorted(fractions) and len(set(fractions)) > 2, (kind, fractions)
    assert calibrator.progress is None  # done: no progress left standing


ABORT = """
import sys
from bearing_ros.analysis.calibration import Calibrator
from bearing_ros.analysis.calibration.store import DiskStore
from test_calibration_progress import POINT, TINY
calibrator = Calibrator(TINY, DiskStore(sys.argv[1]))
for condition in ("normal", "outer", "inner"):
    calibrator.bank(POINT, condition)
"""


@pytest.mark.slow  # about 5 s of calibration
def test_an_aborted_calibration_keeps_the_banks_it_finished(tmp_path) -> None:
    """The banks made before SIGKILL stay in the cache; the one under way leaves its lock
    file, which blocks nobody: the next calibrator makes only the banks missing."""
    store = DiskStore(tmp_path)
    folder = tmp_path / "calibration"
    child = subprocess.Popen([sys.executable, "-c", ABORT, str(tmp_path)],
                             cwd=Path(__file__).parent, env=dict(os.environ, PYTHONPATH=(
                                 os.pathsep.join(filter(None, (str(Path(__file__).parent),
                                                               os.environ.get("PYTHONPATH")))))))
    try:
        deadline = time.monotonic() + 300
        while not list(folder.glob("*.npz")) and time.monotonic() < deadline:
            assert child.poll() is None, "the calibration ended before it was stopped"
            time.sleep(0.05)
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
    finished = len(list(folder.glob("*.npz")))
    assert 1 <= finished < 3 and list(folder.glob("*.lock"))
    calibrator = Calibrator(TINY, store)
    started = time.monotonic()
    for condition in ("normal", "outer", "inner"):
        calibrator.bank(POINT, condition)
    assert calibrator.simulations == 3 - finished  # none made again
    assert len(list(folder.glob("*.npz"))) == 3
    assert time.monotonic() - started < 300
