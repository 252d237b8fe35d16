"""Over DDS: the scalar topics viewers plot (issue 15: PlotJuggler drops arrays over 100 elements,
so the health values go out one by one as std_msgs/Float64 too, and the simulator's clearance
setting for the estimate to be plotted against)."""

from __future__ import annotations

import math
import signal

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.parameter import Parameter
from std_msgs.msg import Float64, Float64MultiArray

from bearing_ros.analysis.status import status_name
from bearing_ros.commands.demo import PATIENCE_S
from bearing_ros.nodes.common import (HEALTH_LEVEL_TOPIC, HEALTH_SCALARS, health_topic,
                                      reliable_qos)

from rosproc import NodeProcess, Probe, use_domain

pytestmark = pytest.mark.ros
START_UM, CHANGED_UM = 20.0, 35.0


def test_scalar_topics_carry_each_update_and_the_set_clearance(tmp_path) -> None:
    use_domain()
    probe = Probe()
    got: dict[str, list[float]] = {name: [] for name in (*HEALTH_SCALARS, "level", "set")}
    indicators: list[dict[str, float]] = []
    levels: list[int] = []
    statuses: list[tuple[str, dict, str]] = []  # the monitor's: (kind, values, message)

    def keep(key: str):
        return lambda msg: got[key].append(msg.data)

    def on_indicators(msg: Float64MultiArray) -> None:
        indicators.append(dict(zip(msg.layout.dim[0].label.split(","), msg.data)))

    def on_status(msg: DiagnosticArray) -> None:
        for s in msg.status:
            if s.name == status_name("/monitor"):
                levels.append(ord(s.level))
                values = {kv.key: kv.value for kv in s.values}
                statuses.append((values.get("stale_reason", "update"), values, s.message))

    for name in HEALTH_SCALARS:
        probe.node.create_subscription(Float64, "/" + health_topic(name), keep(name),
                                       reliable_qos(200))
    probe.node.create_subscription(Float64, "/" + HEALTH_LEVEL_TOPIC, keep("level"),
                                   reliable_qos(200))
    probe.node.create_subscription(Float64, "/simulator/clearance_um", keep("set"),
                                   reliable_qos(50))
    probe.node.create_subscription(Float64MultiArray, "/health/indicators", on_indicators,
                                   reliable_qos(200))
    probe.node.create_subscription(DiagnosticArray, "/diagnostics", on_status, reliable_qos(200))
    procs = [NodeProcess("simulator", "-p", "condition:=outer", "-p", "noise_rms:=1.0",
                         "-p", "seed:=3", "-p", f"clearance_um:={START_UM}", log_dir=tmp_path),
             NodeProcess("monitor", log_dir=tmp_path)]
    try:
        # the first updates wait for the monitor's calibration: as long as it progresses
        probe.spin_while_progressing(lambda: len(indicators) >= 12 and all(
            len(got[n]) >= 12 for n in HEALTH_SCALARS), lambda: statuses, PATIENCE_S,
            "a dozen health updates")
        assert got["set"] and set(got["set"]) == {START_UM}
        result = probe.set_parameter("/simulator", "clearance_um", Parameter.Type.INTEGER,
                                     int(CHANGED_UM))  # as ros2 param set sends "35"
        assert result.successful, result.reason
        probe.spin_until(lambda: got["set"][-1] == CHANGED_UM, 10, "the new setting")
    finally:
        codes = [p.stop(signal.SIGINT) for p in procs]
        probe.close()
    assert codes == [0, 0], [p.output() for p in procs]
    # the k-th message of each scalar topic is the k-th update (published one after the other)
    count = min(len(indicators), *(len(got[n]) for n in HEALTH_SCALARS))
    for k in range(count):
        for name in HEALTH_SCALARS:
            a, b = got[name][k], indicators[k][name]
            assert a == b or (math.isnan(a) and math.isnan(b)), (k, name, a, b)
    assert any(math.isfinite(v) for v in got["clearance_um"])
    assert set(got["level"]) <= {0.0, 1.0, 2.0, 3.0}
    # with every status: the tails agree (the two subscriptions may have matched at other times)
    assert len(levels) >= 10 and got["level"][-10:] == [float(v) for v in levels[-10:]]
