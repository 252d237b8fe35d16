"""The monitor node's ``baseline_file`` over real processes (issue 25): a file of values no
baseline has (offsets of 1e300 crashed the node at start; now weights of 1e300) and a user's
file that is no baseline are logged by name, the node starts and runs without a baseline, and
neither file is touched.
What a baseline set later does to such a file is checked without DDS in test_baseline.py."""

from __future__ import annotations

import numpy as np
import pytest

from bearing_ros.analysis.calibration.baseline import BASELINE_FORMAT
from rosproc import NodeSet, Probe, use_domain
from test_baseline import made_baseline

pytestmark = pytest.mark.ros


def test_a_bad_or_foreign_baseline_file_is_named_and_the_monitor_runs_without_it(
        tmp_path) -> None:
    use_domain()
    files = {"huge": tmp_path / "huge.json", "user": tmp_path / "user.json"}
    files["huge"].write_text(made_baseline(weights=np.full(32, 1e300)).to_json())
    files["user"].write_text('{"my": "settings"}')
    before = {name: path.read_bytes() for name, path in files.items()}
    (tmp_path / "logs").mkdir()
    with Probe("baseline_file_probe") as probe, NodeSet(tmp_path / "logs") as nodes:
        monitors = {name: nodes.start("monitor", "-r", f"__ns:=/{name}", "-p",
                                      f"baseline_file:={path}")
                    for name, path in files.items()}
        probe.spin_until(lambda: all("baseline not loaded, starting without one" in p.output()
                                     for p in monitors.values()), 60,
                         "both monitors to say their baseline file was not loaded")
        probe.wait_for_nodes("/huge/monitor", "/user/monitor")
        assert f"{files['huge']}: not a baseline (weights must be finite" in \
            monitors["huge"].output()
        assert f"{files['user']}: format None, expected {BASELINE_FORMAT}" in \
            monitors["user"].output()
        for proc in monitors.values():
            assert proc.proc.poll() is None and "Traceback" not in proc.output()
            assert proc.stop() == 0
    assert {name: path.read_bytes() for name, path in files.items()} == before
