"""A live load change followed without a gap (issue 22), over real DDS on loopback: the monitor
holds a calibration surface (``surface_file``, built here by ``bearing-ros calibrate`` over the
two loads) and its calibration cache is empty; ``param set /simulator load_n 2400`` (from 1600)
is judged from the surface, so the next clearance estimate comes within two windows of the
change, on the new load, and every interval after it holds the simulator's clearance (the model's
records: a check of the wiring and of honesty at a second load, not of accuracy on a real rig).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.parameter import Parameter
from std_msgs.msg import String

from bearing_ros.analysis.status import status_name
from bearing_ros.analysis.stream_facts import MonitorSettings
from bearing_ros.io.stream import StreamMeta
from bearing_ros.nodes.common import latched_qos, reliable_qos
from rosproc import NodeSet, Probe, run_cli, use_domain

pytestmark = pytest.mark.ros

CLEARANCE_UM, LOAD_N, CHANGED_N, RPM = 20.0, 1600.0, 2400.0, 1500.0
WINDOW_S = MonitorSettings().window_s


@pytest.fixture(scope="module")
def surface(tmp_path_factory) -> Path:
    """The paper's rig at 1500 rpm and 1600, 2400 N (the monitor's default settings)."""
    out = tmp_path_factory.mktemp("surface") / "s.npz"
    done = run_cli("calibrate", "--rpm", f"{RPM:g}:{RPM:g}", "--load-n",
                   f"{LOAD_N:g}:{CHANGED_N:g}", "--workers", "2", "-o", str(out),
                   timeout=1800)
    assert done.returncode == 0, done.stderr[-2000:]
    return out


def test_a_load_change_is_estimated_within_two_windows_and_honestly(tmp_path,
                                                                     surface) -> None:
    use_domain()
    name = status_name("/monitor")
    updates: list[tuple[float, dict[str, str], str]] = []  # (arrival, values, message)
    statuses: list[str] = []
    metas: list[StreamMeta] = []

    def on_diag(msg: DiagnosticArray) -> None:
        for s in msg.status:
            if s.name != name:
                continue
            values = {kv.key: kv.value for kv in s.values}
            statuses.append(values.get("stale_reason", "update"))
            if s.level != DiagnosticStatus.STALE and "start_sample" in values:
                updates.append((time.monotonic(), values, s.message))

    with Probe("load_probe") as probe, NodeSet(tmp_path) as nodes:
        probe.node.create_subscription(DiagnosticArray, "/diagnostics", on_diag,
                                       reliable_qos(100))
        probe.node.create_subscription(
            String, "/vibration/meta", lambda m: metas.append(StreamMeta.from_json(m.data)),
            latched_qos())
        nodes.start("monitor", "-p", f"surface_file:={surface}", "-p",
                    f"calibration_cache:={tmp_path / 'empty_cache'}")
        probe.wait_for_nodes("/monitor")
        nodes.start("simulator", "-p", "condition:=normal", "-p", f"rpm:={RPM}", "-p",
                    f"load_n:={LOAD_N}", "-p", f"clearance_um:={CLEARANCE_UM}", "-p",
                    "noise_rms:=1.0", "-p", "seed:=5")
        probe.wait_for_nodes("/simulator")
        probe.spin_until(lambda: len(updates) >= 4, 90, "four updates at 1600 N")
        assert "calibrating" not in statuses  # judged from the surface from the start
        result = probe.set_parameter("/simulator", "load_n", Parameter.Type.DOUBLE, CHANGED_N)
        assert result.successful, result.reason
        probe.spin_until(lambda: any(m.operating["load_n"] == CHANGED_N for m in metas), 10,
                         "the change's metadata")
        meta = next(m for m in metas if m.operating["load_n"] == CHANGED_N)
        seen = time.monotonic()

        def after() -> list[tuple[float, dict[str, str], str]]:
            return [u for u in updates if float(u[1]["start_sample"]) >= meta.first_sample]

        def estimated() -> tuple[float, dict[str, str], str] | None:
            return next((u for u in after() if math.isfinite(float(u[1]["clearance_um"]))),
                        None)

        probe.spin_until(lambda: estimated() is not None, 30, "an estimate after the change")
    assert "calibrating" not in statuses
    arrival, first, _ = estimated()
    shown = [(u[1]["start_sample"], u[1]["clearance_um"], u[2]) for u in after()]
    # the first estimate on a window wholly after the change: a window that starts within one
    # window of it (the one straight after may hold the simulator's transient to the new load
    # and get none), judged as soon as it is full, within two windows of the change (the
    # simulator runs in real time)
    assert float(first["start_sample"]) - meta.first_sample < WINDOW_S * meta.fs_hz, shown
    assert arrival - seen < 2 * WINDOW_S + 1.0, (arrival - seen, shown)
    for _, values, _ in after():  # every window after the change: the new load, and honest
        assert float(values["load_n"]) == CHANGED_N
        if math.isfinite(float(values["clearance_um"])):
            low, high = float(values["clearance_um_low"]), float(values["clearance_um_high"])
            assert low <= CLEARANCE_UM <= high, (low, values["clearance_um"], high)
    print("first estimate after the change:", arrival - seen, "s;", shown)
