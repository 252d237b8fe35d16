"""The nodes' parameters, config files, QoS rules and command-line conversions (no DDS traffic).

The node classes are built in-process from the shipped params files, so the files are checked the
way ROS reads them (a double written as 1500 would be refused there).
"""

from __future__ import annotations

import ast
import math
import subprocess
import sys
from pathlib import Path

import pytest
import rclpy
import yaml
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from bearing_ros import nodes
from bearing_ros.commands.param import coerce
from bearing_ros.io.mcap import LogTopic
from bearing_ros.io.mcap import QosProfile as Recorded
from bearing_ros.nodes import common, monitor, player, recorder, simulator
from bearing_ros.physics.model import OPERATING_LIMITS, Operating

from rosproc import use_domain

REPO = Path(__file__).resolve().parents[1]


def params_file(name: str) -> dict:
    return yaml.safe_load((REPO / "config" / name).read_text())["/**"]["ros__parameters"]


@pytest.mark.parametrize("module, name", [(simulator, "simulator.yaml"),
                                          (monitor, "monitor.yaml")])
def test_params_files_hold_the_declared_defaults(module, name) -> None:
    declared = {p.name: p.default for p in module.PARAMETERS}
    assert params_file(name) == declared
    for spec in module.PARAMETERS:
        assert spec.check(spec.default) is None, spec
        assert type(params_file(name)[spec.name]) is type(spec.default), spec.name


def test_simulator_defaults_come_from_the_model() -> None:
    specs = {p.name: p for p in simulator.PARAMETERS}
    for name, limit in OPERATING_LIMITS.items():
        assert specs[name].default == getattr(Operating(), name)
        assert specs[name].limit is limit
    assert specs["condition"].choices == ("normal", "outer", "inner", "ball")


def test_the_recorder_and_the_player_do_not_load_the_integrator() -> None:
    """They simulate nothing: numba (63 MiB a process) stays out of them; the simulator loads
    it (so the check can fail)."""
    def loads_numba(*modules: str) -> bool:
        code = "import sys, " + ", ".join(modules) + "; print('numba' in sys.modules)"
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              check=True)
        return done.stdout.strip() == "True"

    assert not loads_numba("bearing_ros.nodes.recorder", "bearing_ros.nodes.player")
    assert loads_numba("bearing_ros.nodes.simulator")


@pytest.mark.ros
def test_nodes_start_from_the_params_files() -> None:
    """ROS parses the shipped files; the nodes accept them as their start values."""
    use_domain()
    for module, cls, name in ((simulator, simulator.SimulatorNode, "simulator.yaml"),
                              (monitor, monitor.MonitorNode, "monitor.yaml")):
        rclpy.init(args=["test", "--ros-args", "--params-file", str(REPO / "config" / name)])
        try:
            node = cls()
            try:
                got = {p.name: node.get_parameter(p.name).value for p in module.PARAMETERS}
                assert got == params_file(name)
            finally:
                node.shutdown(None)
                node.destroy_node()
        finally:
            rclpy.try_shutdown()


@pytest.mark.ros
def test_start_values_out_of_range_stop_the_node() -> None:
    use_domain()
    rclpy.init(args=["test", "--ros-args", "-p", "clearance_um:=900.0"])
    try:
        with pytest.raises(ValueError, match=r"^clearance_um must lie in \[0, 500\] um, got 900$"):
            simulator.SimulatorNode()
    finally:
        rclpy.try_shutdown()


def test_settings_refuse_what_the_model_refuses() -> None:
    values = {p.name: p.default for p in simulator.PARAMETERS}
    simulator.Settings.from_values(values)
    for change, reason in (({"load_n": 0.0}, "load_n"), ({"bearing": "9999"}, "9999"),
                           ({"chunk_s": 1e-6, "fs_hz": 12800.0}, "holds no sample")):
        with pytest.raises(ValueError, match=reason):
            simulator.Settings.from_values({**values, **change})
    base = simulator.Settings.from_values(values)
    assert not simulator.Settings.from_values({**values, "clearance_um": 50.0}).restarts(base)
    assert simulator.Settings.from_values({**values, "seed": 3}).restarts(base)


def test_param_values_convert_to_the_declared_type() -> None:
    assert coerce("60", "double") == 60.0 and isinstance(coerce("60", "double"), float)
    assert math.isnan(coerce("nan", "double"))
    assert coerce("7", "integer") == 7
    assert coerce("true", "bool") is True
    assert coerce("6206", "string") == "6206"
    assert coerce("[a, /b]", "string_array") == ["a", "/b"]
    assert coerce("[1, 2.5]", "double_array") == [1.0, 2.5]
    for text, kind in (("abc", "double"), ("2.5", "integer"), ("yes please", "bool"),
                       ("3", "string_array")):
        with pytest.raises(ValueError):
            coerce(text, kind)


def test_loopback_environment() -> None:
    env: dict[str, str] = {}
    notes = nodes.loopback_env(env)
    assert env == {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": "0"}
    assert len(notes) == 2
    env = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_DOMAIN_ID": "5"}
    notes = nodes.loopback_env(env)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET" and "leave this host" in notes[0]
    assert nodes.loopback_env({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                               "ROS_DOMAIN_ID": "3"}) == []


def test_qos_rules() -> None:
    reliable = Recorded(durability="transient_local")
    best = Recorded(reliability="best_effort")
    latched = recorder.request_qos([reliable, reliable])
    assert latched.reliability == ReliabilityPolicy.RELIABLE
    assert latched.durability == DurabilityPolicy.TRANSIENT_LOCAL
    mixed = recorder.request_qos([reliable, best])
    assert mixed.reliability == ReliabilityPolicy.BEST_EFFORT
    assert mixed.durability == DurabilityPolicy.VOLATILE
    topic = LogTopic("/t", "std_msgs/msg/String", "ros2msg", "", "cdr", (reliable,), "")
    offer = player.offered_qos(topic)
    assert offer.durability == DurabilityPolicy.TRANSIENT_LOCAL and offer.depth >= 1
    recorded = common.recorded_qos(QoSProfile(depth=7, durability=DurabilityPolicy.VOLATILE))
    assert (recorded.history, recorded.depth, recorded.durability) == ("keep_last", 7, "volatile")
    assert recorded.deadline_ns == 0  # unspecified, as rclpy's default QoSProfile has it


def test_launch_file_names_the_installed_executables() -> None:
    """launch_ros is not on PyPI: the file is checked as source (it parses, and names only
    executables of NODES, which setup.py installs: test_packaging.py)."""
    tree = ast.parse((REPO / "launch" / "bearing_monitor.launch.py").read_text())
    executables = {kw.value.value for node in ast.walk(tree) if isinstance(node, ast.Call)
                   for kw in node.keywords if kw.arg == "executable"}
    assert executables == {"simulator", "monitor", "recorder"}
    assert executables <= set(nodes.NODES)
    text = (REPO / "launch" / "bearing_monitor.launch.py").read_text()
    assert '"simulator.yaml"' in text and '"monitor.yaml"' in text

