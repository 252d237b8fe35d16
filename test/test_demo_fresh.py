"""The README's first command on a fresh machine: ``bearing-ros demo`` from an empty home and
calibration cache, two busy processes beside it on this 2-core machine (issue 24: the first run
gave up after 180 s, "no health update within 180 s", while the monitor calibrated; it must
succeed the first time, however long the calibration takes while it progresses).

Cold: nothing is cached but numba's kernels (in the checkout, as after ``pip install -e .``).
Minutes: in the slow tier."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rosproc import TRACEBACK, use_domain

pytestmark = [pytest.mark.slow, pytest.mark.ros]

LOAD_PROCESSES = 2


def test_the_first_demo_on_a_fresh_home_succeeds_under_load(tmp_path: Path) -> None:
    use_domain()
    home = tmp_path / "home"
    home.mkdir()
    env = {k: v for k, v in os.environ.items()
           if k not in ("BEARING_ROS_CACHE", "XDG_CACHE_HOME", "ROS_HOME", "ROS_LOG_DIR",
                        "MPLCONFIGDIR")}
    env["HOME"] = str(home)
    load = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
            for _ in range(LOAD_PROCESSES)]
    started = time.monotonic()
    try:
        demo = subprocess.run([sys.executable, "-m", "bearing_ros.cli", "demo", "--before-s", "3",
                               "--after-s", "4", "-o", str(tmp_path / "demo.mcap")],
                              capture_output=True, text=True, env=env, cwd=tmp_path,
                              timeout=3600)
    finally:
        for child in load:
            child.kill()
            child.wait()
    took = time.monotonic() - started
    out = demo.stdout + demo.stderr
    assert demo.returncode == 0, out
    assert TRACEBACK not in out, out
    assert "demo: monitor: calibrating normal bank for 6206 at 1500 rpm" in demo.stdout, out
    lines = demo.stdout.splitlines()
    change = next(i for i, line in enumerate(lines) if line.startswith("demo: >>> clearance_um "
                                                                        "20 -> 60 um"))
    health = [line for line in lines[change:]
              if len(line.split()) > 2 and line.split()[-2] in ("OK", "WARN", "ERROR")]
    assert health, out  # the monitor still updating after the change
    banks = list((home / ".cache" / "bearing_ros" / "calibration").glob("*.npz"))
    assert len(banks) >= 2, banks  # made here: the cache was empty
    print(f"fresh demo under load: {took:.0f} s, {len(banks)} banks made")
