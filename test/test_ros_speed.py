"""The live monitor through a run-up, over real DDS on loopback: the simulator ramps the speed
and sends every sample's speed on ``vibration/speed``; the monitor judges the windows of the ramp
over shaft angle (the model's records: a self-consistency check of the wiring)."""

from __future__ import annotations

import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.parameter import Parameter

from bearing_ros.analysis.status import status_name
from bearing_ros.nodes.common import reliable_qos

from rosproc import NodeSet, Probe, use_domain

pytestmark = pytest.mark.ros


def test_the_monitor_judges_a_run_up_over_shaft_angle(tmp_path) -> None:
    use_domain()
    name = status_name("/monitor")
    updates: dict[str, tuple[str, str]] = {}  # update count -> (fault, message)

    def on_diag(msg: DiagnosticArray) -> None:
        for s in msg.status:
            values = {kv.key: kv.value for kv in s.values}
            if s.name == name and s.level != DiagnosticStatus.STALE and "updates" in values:
                updates[values["updates"]] = (values["fault"], s.message)

    def tracked() -> list[tuple[str, str]]:
        return [u for u in updates.values() if "over shaft angle" in u[1]]

    with Probe("speed_probe") as probe, NodeSet(tmp_path) as nodes:
        probe.node.create_subscription(DiagnosticArray, "/diagnostics", on_diag,
                                       reliable_qos(100))
        nodes.start("monitor", "-p", f"calibration_cache:={tmp_path / 'cache'}")
        probe.wait_for_nodes("/monitor")
        nodes.start("simulator", "-p", "condition:=inner", "-p", "rpm:=900.0", "-p",
                    "rpm_ramp_s:=8.0", "-p", "noise_rms:=1.0", "-p", "seed:=3")
        probe.wait_for_nodes("/simulator")
        result = probe.set_parameter("/simulator", "rpm", Parameter.Type.DOUBLE, 1800.0)
        assert result.successful, result.reason
        start = time.monotonic()
        probe.spin_until(lambda: len(tracked()) >= 4, 120, "four windows of the ramp judged")
    assert time.monotonic() - start < 120
    assert all(fault == "inner" for fault, _ in tracked()), tracked()
