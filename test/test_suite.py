"""Checks of the test suite itself: what every test may rely on."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import NOT_A_ROS_TEST, PRIVATE_CWD, PRIVATE_DIRS, REPO, SHARED_DIRS


def test_environment_is_private(private_home: Path) -> None:
    """Caches, ROS logs, matplotlib's config and the working directory point at the session's
    temp directory (the caches, under pytest-xdist, at the one the run's workers share), in this
    process and in the processes it starts."""
    for var, sub in PRIVATE_DIRS.items():
        path = Path(os.environ[var])
        assert path.name == sub.rsplit("/", 1)[-1] and path.is_dir()
        assert path == private_home / sub or (
            var in SHARED_DIRS and path == private_home.parent.parent / "shared_caches" / sub)
    assert Path.cwd() == private_home / PRIVATE_CWD
    child = subprocess.run([sys.executable, "-c", "import os, sys; "
                            "print(os.environ['HOME'], os.path.expanduser('~'), os.getcwd())"],
                           capture_output=True, text=True, check=True)
    home = str(private_home / PRIVATE_DIRS["HOME"])
    assert child.stdout.split() == [home, home, str(private_home / PRIVATE_CWD)]


TIERS_PROBE = '''
import pytest


def test_unit():
    pass


@pytest.mark.ros
def test_dds():
    pass


@pytest.mark.slow
def test_long():
    pass


@pytest.mark.slow
@pytest.mark.ros
def test_long_dds():
    pass
'''


def collected(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    """``pytest --collect-only`` of ``tmp_path`` with this suite's conftest as a plugin and
    setup.cfg's pytest options."""
    import configparser

    options = configparser.ConfigParser()
    options.read(REPO / "setup.cfg")
    ini = configparser.ConfigParser()
    ini["pytest"] = dict(options["tool:pytest"])
    del ini["pytest"]["testpaths"]
    with (tmp_path / "pytest.ini").open("w") as f:
        ini.write(f)
    env = {**os.environ, "PYTHONPATH": str(REPO / "test")}
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "conftest", "--collect-only",
                           "-q", "-p", "no:cacheprovider", *args], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)


def test_every_test_is_in_exactly_one_tier(tmp_path: Path) -> None:
    """``pytest``, ``pytest -m ros`` and ``pytest -m slow`` split the tests; slow wins over
    ros."""
    (tmp_path / "test_tiers.py").write_text(TIERS_PROBE)
    tiers = {}
    for name, args in (("default", ()), ("ros", ("-m", "ros")), ("slow", ("-m", "slow"))):
        done = collected(tmp_path, *args)
        assert done.returncode == 0, done.stdout + done.stderr
        tiers[name] = {line.split("::")[1] for line in done.stdout.splitlines() if "::" in line}
    assert tiers == {"default": {"test_unit"}, "ros": {"test_dds"},
                     "slow": {"test_long", "test_long_dds"}}


def test_a_ros_fixture_without_the_marker_stops_the_run(tmp_path: Path) -> None:
    (tmp_path / "test_unmarked.py").write_text("def test_nodes(ros_nodes):\n    pass\n")
    done = collected(tmp_path, "-m", "slow")  # refused whatever the tier asked for
    assert done.returncode == 4, done.stdout + done.stderr
    assert "must be marked ros: test_unmarked.py::test_nodes" in done.stderr, done.stderr


def test_a_test_not_marked_ros_can_start_no_ros_participant() -> None:
    """Neither a domain from rosproc nor rclpy: rcl refuses the domain id this test runs with
    (node processes it would start inherit it)."""
    import rclpy

    from rosproc import use_domain

    assert os.environ["ROS_DOMAIN_ID"] == NOT_A_ROS_TEST
    with pytest.raises(AssertionError, match="mark it ros"):
        use_domain()
    context = rclpy.Context()
    with pytest.raises(Exception, match="ROS_DOMAIN_ID is not an integral number"):
        rclpy.init(context=context)
