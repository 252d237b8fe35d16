"""The top-level handler and the command line's rough edges (issue 15): Ctrl-C, SIGTERM and a
closed pipe end a command with one line and the shell's exit status; ``run`` refuses what is not
a ROS argument and lists the nodes' parameters in its help; an unreadable ``--params-file`` is
one line; values beginning with ``-`` are values; an empty parameter name is refused."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

from bearing_ros import cli
from bearing_ros.errors import Terminated, one_line
from bearing_ros.nodes import NODES

from rosproc import Probe, use_domain

TRACEBACK = "Traceback (most recent call last)"


def default_sigint() -> None:
    """In the child: Ctrl-C's default disposition, also when this test run was started in the
    background of a shell (which ignores SIGINT for it and every child)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def bearing_ros(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "bearing_ros.cli", *args], text=True,
                            stdout=kw.pop("stdout", subprocess.PIPE), stderr=subprocess.PIPE,
                            env=dict(os.environ), preexec_fn=default_sigint, **kw)


@pytest.mark.parametrize("exc, status, words", [
    (KeyboardInterrupt(), 130, "bearing-ros info: interrupted"),
    (Terminated(), 143, "bearing-ros info: terminated (SIGTERM)"),
    (ValueError("bad thing\nsecond line"), 2, "bearing-ros info: error: bad thing"),
    (FileNotFoundError(2, "No such file or directory", "x.yaml"), 2,
     "bearing-ros info: error: x.yaml: No such file or directory"),
])
def test_the_handler_turns_stops_and_errors_into_one_line(monkeypatch, capsys, exc, status,
                                                          words) -> None:
    def fail(args):
        raise exc

    monkeypatch.setattr("bearing_ros.commands.info.run", fail)
    assert cli.main(["info"]) == status
    assert capsys.readouterr().err == words + "\n"


def test_a_bug_keeps_its_traceback(monkeypatch) -> None:
    monkeypatch.setattr("bearing_ros.commands.info.run", lambda args: 1 / 0)
    with pytest.raises(ZeroDivisionError):
        cli.main(["info"])


def test_rcl_source_locations_are_dropped() -> None:
    exc = RuntimeError("failed to initialize rcl: Couldn't parse params file: 'x'. Error: "
                       "Error opening YAML file, at /project/src/parser.c:271, at "
                       "/project/src/rcl/arguments.c:415")
    assert one_line(exc) == ("failed to initialize rcl: Couldn't parse params file: 'x'. Error: "
                             "Error opening YAML file")


@pytest.mark.ros
@pytest.mark.parametrize("sig, status, words", [(signal.SIGINT, 130, "interrupted"),
                                                (signal.SIGTERM, 143, "terminated (SIGTERM)")])
def test_a_signal_while_waiting_on_ros_is_one_line(sig, status, words) -> None:
    """rclpy's own handler used to shut the context down under the command: "rcl node's context
    is invalid" (SIGINT) or a traceback."""
    use_domain()
    proc = bearing_ros("param", "list", "nobody_here", "--timeout-s", "60")
    with Probe() as probe:  # its client node is up: next it waits for the service
        probe.wait_for_nodes("/bearing_ros_param_client")
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == status, err
    assert err.strip().splitlines()[-1] == f"bearing-ros param: {words}", err
    assert TRACEBACK not in err


def test_a_closed_pipe_ends_quietly() -> None:
    read, write = os.pipe()
    os.close(read)  # the reader is gone before we write (as `| head` after its lines)
    proc = bearing_ros("info", "--json", stdout=write)
    os.close(write)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGPIPE, err
    assert err == "", err


def test_run_help_lists_every_node_parameter(capsys) -> None:
    from bearing_ros.nodes import monitor, player, recorder, simulator

    assert cli.main(["run", "--help"]) == 0
    text = capsys.readouterr().out
    for node, module in zip(NODES, (simulator, monitor, recorder, player)):
        assert f"{node} parameters" in text
        for spec in module.PARAMETERS:
            assert f"  {spec.name} (" in text, spec.name
    assert "rpm (double, default 1500.0, [0, 20000] rev/min)" in text


@pytest.mark.ros
def test_run_node_help_and_unknown_arguments_do_not_start_the_node() -> None:
    use_domain()
    helped = bearing_ros("run", "simulator", "--help")
    out, err = helped.communicate(timeout=60)
    assert helped.returncode == 0 and "simulator parameters" in out and "monitor" not in out
    assert "streaming" not in err
    bad = bearing_ros("run", "simulator", "--foo")
    out, err = bad.communicate(timeout=60)
    assert bad.returncode == 2
    assert err.strip().startswith("bearing-ros run: error: unexpected argument '--foo' before "
                                  "--ros-args") and "\n" not in err.strip()


@pytest.mark.ros
@pytest.mark.parametrize("content, words", [
    (None, "--params-file {path}: cannot read (No such file or directory)"),
    ("a: [\n", "--params-file {path}: malformed YAML at line 2, column 1"),
])
def test_run_with_a_bad_params_file_is_one_line(tmp_path, content, words) -> None:
    use_domain()
    path = tmp_path / "params.yaml"
    if content is not None:
        path.write_text(content)
    proc = bearing_ros("run", "simulator", "--ros-args", "--params-file", str(path))
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2, err
    lines = [line for line in err.splitlines() if "was unset" not in line]
    assert lines == [f"bearing-ros-simulator: error: {words.format(path=path)}"
                     + (" (while parsing a flow node)" if content else "")], err


@pytest.mark.parametrize("value", ["-inf", "-1e3", "-.5", "-NaN"])
def test_negative_values_are_values(value: str) -> None:
    args = cli.build_parser().parse_args(["param", "set", "simulator", "rpm", value])
    assert args.value == value


@pytest.mark.parametrize("argv, words", [
    (["param", "set", "simulator", "", "5"], "param set needs a parameter NAME, got ''"),
    (["param", "get", "simulator", " "], "param get needs a parameter NAME, got ' '"),
    (["param", "list", "simulator", ""], "param list takes no NAME, got ''"),
    (["param", "set", "simulator", "a b", "5"], "parameter names hold no spaces"),
    (["param", "get", "simulator", "rpm", "5"], "param get takes no VALUE, got '5'"),
])
def test_empty_parameter_names_are_refused(capsys, argv, words) -> None:
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("bearing-ros param: error: ") and words in err and "\n" not in err
