"""One bearing-file reader for the command line and the nodes: the flat form, the catalogue's own
form (entries keyed by name, as config/bearings.yaml), ``name:`` allowed; the simulator's and the
monitor's ``bearing_file`` parameter; integer literals for double and string parameters (issue
15: a catalogue-form file was refused with "missing balls, ...", the simulator could not use a
custom bearing, ``-p bearing:=6205`` failed as INTEGER, ``-p rpm:=1000`` was refused)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import rclpy
import yaml
from rclpy.parameter import Parameter

from bearing_ros import cli
from bearing_ros.physics import bearing as br
from bearing_ros.physics.bearing import BearingError
from bearing_ros.nodes import monitor, simulator

from conftest import REPO
from rosproc import use_domain

GEOMETRY = ("balls: 9\nball_diameter_mm: 7.94\npitch_diameter_mm: 39.04\n"
            "contact_angle_deg: 0\n")
CATALOGUE = REPO / "config" / "bearings.yaml"


def indented(text: str) -> str:
    return "".join(f"  {line}\n" for line in text.splitlines())


def test_flat_file_with_and_without_name(tmp_path: Path) -> None:
    plain, named = tmp_path / "plain.yaml", tmp_path / "named.yaml"
    plain.write_text(GEOMETRY)
    named.write_text("name: my6205\n" + GEOMETRY)
    assert br.load_bearing_file(plain).name == "plain.yaml"
    b = br.load_bearing_file(named)
    assert b.name == "my6205"
    assert br.fault_frequencies(b, 60).bpfo_hz == pytest.approx(3.5848, abs=2e-4)


def test_catalogue_form_one_entry_is_taken(tmp_path: Path) -> None:
    path = tmp_path / "mine.yaml"
    path.write_text('"my6205":\n' + indented(GEOMETRY))
    b = br.load_bearing_file(path)
    assert b.name == "my6205" and b.balls == 9


def test_the_catalogue_itself_is_a_bearing_file() -> None:
    assert br.load_bearing_file(CATALOGUE, "6205") == br.get_bearing("6205")
    with pytest.raises(BearingError, match=r"holds 2 bearings \(6206, 6205\); name the one"):
        br.load_bearing_file(CATALOGUE)
    with pytest.raises(BearingError, match="no bearing '6204'; it holds 6206, 6205"):
        br.load_bearing_file(CATALOGUE, "6204")


@pytest.mark.parametrize("text, words", [
    ("a:\n" + indented(GEOMETRY) + "balls: 9\n", "mixes geometry keys with named entries (a)"),
    ("[1, 2]\n", "expected a bearing geometry"),
    ("a:\n  balls: 9\n", "bearing 'a': missing ball_diameter_mm"),
])
def test_bad_files_are_one_line_naming_the_file(tmp_path: Path, text: str, words: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(BearingError) as err:
        br.load_bearing_file(path)
    assert "bad.yaml" in str(err.value) and words in str(err.value)
    assert "\n" not in str(err.value)


def info_json(capsys: pytest.CaptureFixture[str], *args: str) -> dict:
    assert cli.main(["info", "--json", *args]) == 0
    return json.loads(capsys.readouterr().out)


def test_cli_reads_both_forms(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from_catalogue = info_json(capsys, "--bearing", "6205")
    picked = info_json(capsys, "--bearing-file", str(CATALOGUE), "--bearing", "6205")
    assert picked == from_catalogue
    path = tmp_path / "one.yaml"
    geometry = {k: v for k, v in br.get_bearing("6205").as_dict_mm().items() if k != "name"}
    path.write_text(yaml.safe_dump({"6205": geometry}))
    assert info_json(capsys, "--bearing-file", str(path))["bpfo_hz"] == from_catalogue["bpfo_hz"]
    assert cli.main(["info", "--bearing-file", str(CATALOGUE)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("bearing-ros info: error:") and "holds 2 bearings" in err
    assert "\n" not in err


def test_help_says_what_a_bearing_file_holds(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["simulate", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "flat (balls, ball_diameter_mm" in text and "keyed by name as config/bearings.yaml" \
        in text


def simulator_values(**changes) -> dict:
    return {**{p.name: p.default for p in simulator.PARAMETERS}, **changes}


def test_simulator_settings_take_a_bearing_file(tmp_path: Path) -> None:
    path = tmp_path / "mine.yaml"
    path.write_text("name: mine\n" + GEOMETRY)
    settings = simulator.Settings.from_values(simulator_values(bearing_file=str(path)))
    assert settings.bearing.name == "mine" and settings.bearing.ball_diameter == \
        pytest.approx(7.94e-3)
    picked = simulator.Settings.from_values(simulator_values(bearing_file=str(CATALOGUE),
                                                              bearing="6205"))
    assert picked.bearing == br.get_bearing("6205")
    assert picked.restarts(settings)
    path.write_text("name: changed\n" + GEOMETRY)  # read again only when the parameters change
    again = simulator.Settings.from_values(simulator_values(bearing_file=str(path), rpm=900.0),
                                           settings)
    assert again.bearing.name == "mine" and not again.restarts(settings)
    with pytest.raises(BearingError, match="missing.yaml"):
        simulator.Settings.from_values(simulator_values(bearing_file=str(tmp_path /
                                                                         "missing.yaml")))


@pytest.fixture
def ros_args():
    """``rclpy.init`` with the given ROS arguments, in a test domain; shut down afterwards."""
    use_domain()
    nodes = []

    def start(cls, *args: str):
        rclpy.init(args=["test", "--ros-args", *args])
        node = cls()
        nodes.append(node)
        return node

    yield start
    for node in nodes:
        node.shutdown(None)
        node.destroy_node()
    rclpy.try_shutdown()


@pytest.mark.ros
def test_nodes_take_integer_literals_and_a_bearing_file(ros_args, tmp_path: Path) -> None:
    node = ros_args(simulator.SimulatorNode, "-p", "rpm:=1000", "-p", "bearing:=6205",
                    "-p", f"bearing_file:={CATALOGUE}")
    assert node.get_parameter("rpm").value == 1000.0
    assert node.get_parameter("rpm").type_ == Parameter.Type.DOUBLE
    assert node.get_parameter("bearing").value == "6205"
    # later changes as ros2 param set sends them: integers for a double and for a string
    results = node.set_parameters([Parameter("clearance_um", Parameter.Type.INTEGER, 40),
                                   Parameter("bearing", Parameter.Type.INTEGER, 6206)])
    assert all(r.successful for r in results), results
    assert node.get_parameter("clearance_um").value == 40.0
    assert node.get_parameter("bearing").value == "6206"
    bad = node.set_parameters([Parameter("bearing_file", Parameter.Type.STRING,
                                         str(tmp_path / "missing.yaml"))])[0]
    assert not bad.successful and "missing.yaml" in bad.reason
    assert node.get_parameter("bearing_file").value == str(CATALOGUE)  # the old value stays


@pytest.mark.ros
def test_monitor_takes_a_bearing_file_without_metadata(ros_args, tmp_path: Path) -> None:
    path = tmp_path / "mine.yaml"
    path.write_text("name: mine\n" + GEOMETRY)
    node = ros_args(monitor.MonitorNode, "-p", "use_stream_meta:=false",
                    "-p", f"bearing_file:={path}", "-p", "fs_hz:=12000", "-p", "rpm:=1797")
    assert node.get_parameter("fs_hz").value == 12000.0
    assert node.get_parameter("bearing_file").value == str(path)
    assert node._core.facts.bearing == br.load_bearing_file(path)
