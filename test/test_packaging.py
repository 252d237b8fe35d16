"""The two build descriptions agree: setup.py (pip wheels, editable installs, colcon) and
package.xml (rosdep, colcon) name the same dependencies, and setup.py installs the node
executables that ``bearing_ros.nodes.NODES`` (their one home) names.

setup.py is run as the build tools run it, with ``setuptools.setup`` replaced by a recorder, so
that what is checked is what it would pass on."""

from __future__ import annotations

import runpy
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from unittest import mock

import pytest
from packaging.requirements import Requirement

from bearing_ros.nodes import NODES

REPO = Path(__file__).resolve().parents[1]

DEPENDENCIES: tuple[tuple[str | None, tuple[str, ...]], ...] = (
    # (setup.py requirement, its package.xml keys); None: package.xml only, with the reason
    ("numpy", ("python3-numpy",)),
    ("scipy", ("python3-scipy",)),
    ("numba", ("python3-numba",)),
    ("pyyaml", ("python3-yaml",)),
    ("matplotlib", ("python3-matplotlib",)),
    ("pillow", ("python3-pil",)),
    ("mcap", ("python3-mcap-pip",)),
    ("mcap-ros2-support", ("python3-mcap-ros2-support-pip",)),
    ("zstandard", ("python3-zstandard",)),
    ("lz4", ("python3-lz4",)),
    ("dask[distributed]", ("python3-dask", "python3-distributed")),
    ("pyarrow", ("python3-pyarrow-pip",)),
    # the datasets' tables as DataFrames (docs/datasets.md: `.to_pandas()`; issue 24: it came
    # only with the test extra); 85 MB installed, on about 800 MB
    ("pandas", ("python3-pandas",)),
    ("ros-rclpy", ("rclpy",)),
    ("ros-std-msgs", ("std_msgs",)),
    ("ros-diagnostic-msgs", ("diagnostic_msgs",)),
    ("ros-rcl-interfaces", ("rcl_interfaces",)),
    ("ros-rmw-fastrtps-cpp", ("rmw_fastrtps_cpp",)),
    ("ros-ament-index-python", ("ament_index_python",)),
    # launch/*.py, for `ros2 launch` in a ROS install; launch_ros is not on PyPI, and a pip
    # install starts the nodes with `bearing-ros run` / `bearing-ros demo` instead
    (None, ("ros2launch", "launch_ros")),
    # the test extra and the test_depends
    ("test: pytest", ("python3-pytest",)),
    # the default tier runs on every core (`pytest -n auto`, README)
    ("test: pytest-xdist", ("python3-pytest-xdist",)),
    ("test: rosbags", ("python3-rosbags-pip",)),
    ("test: ruff", ("python3-ruff-pip",)),
    # the ml extra's classifier (bench-transfer): its tests run in every tier
    ("test: scikit-learn", ("python3-sklearn",)),
)
"""Every dependency, once. The ``colcon`` extra (colcon itself, the build tool) is no dependency
of the package and has no key."""


def setup_arguments(*command: str) -> dict:
    """The keyword arguments setup.py passes to ``setuptools.setup`` when run with ``command``
    (from the checkout, as pip and colcon run it)."""
    with mock.patch("setuptools.setup") as setup, \
            mock.patch.object(sys, "argv", ["setup.py", *command]):
        runpy.run_path(str(REPO / "setup.py"), run_name="__main__")
    return setup.call_args.kwargs


def requirement_name(text: str) -> str:
    """``dask[distributed]>=2024.1`` -> ``dask[distributed]`` (name and extras, no version)."""
    req = Requirement(text)
    return req.name + (f"[{','.join(sorted(req.extras))}]" if req.extras else "")


def package_xml_keys(*tags: str) -> set[str]:
    root = ET.parse(REPO / "package.xml").getroot()
    return {e.text.strip() for tag in tags for e in root.iter(tag)}


def differences(table: tuple[tuple[str | None, tuple[str, ...]], ...], runtime: list[str],
                tested: list[str], exec_keys: set[str], test_keys: set[str]) -> list[str]:
    """What ``table`` misses or holds too much against setup.py's ``runtime`` requirements and
    ``tested`` ones (the test extra) and package.xml's ``exec_keys`` and ``test_keys``."""
    def split(for_tests: bool) -> tuple[set[str], set[str]]:
        rows = [(r, keys) for r, keys in table if (r or "").startswith("test: ") == for_tests]
        return ({r.removeprefix("test: ") for r, _ in rows if r is not None},
                {k for _, keys in rows for k in keys})

    found = []
    for for_tests, reqs, keys in ((False, runtime, exec_keys), (True, tested, test_keys)):
        table_reqs, table_keys = split(for_tests)
        names = {requirement_name(r) for r in reqs}
        found += [f"setup.py requires {n}, the table lacks it" for n in sorted(names - table_reqs)]
        found += [f"the table maps {n}, setup.py lacks it" for n in sorted(table_reqs - names)]
        found += [f"package.xml has {k}, the table lacks it" for k in sorted(keys - table_keys)]
        found += [f"the table maps to {k}, package.xml lacks it" for k in sorted(table_keys - keys)]
    every = [k for _, keys in table for k in keys]
    found += [f"{k} is mapped twice" for k in sorted({k for k in every if every.count(k) > 1})]
    return found


@pytest.fixture(scope="module")
def declared() -> tuple[list[str], list[str], set[str], set[str]]:
    """setup.py's runtime and test requirements, package.xml's exec and test keys."""
    arguments = setup_arguments("develop")
    return (arguments["install_requires"], arguments["extras_require"]["test"],
            package_xml_keys("exec_depend", "depend"), package_xml_keys("test_depend"))


def test_every_requirement_has_its_rosdep_keys(declared) -> None:
    assert differences(DEPENDENCIES, *declared) == []


def test_a_dependency_on_one_side_only_is_found(declared) -> None:
    runtime, tested, exec_keys, test_keys = declared
    assert differences(DEPENDENCIES, [*runtime, "h5py>=3"], tested, exec_keys, test_keys) == [
        "setup.py requires h5py, the table lacks it"]
    assert differences(DEPENDENCIES, runtime, tested, exec_keys - {"python3-lz4"},
                       test_keys) == ["the table maps to python3-lz4, package.xml lacks it"]
    assert differences(DEPENDENCIES, runtime, tested, exec_keys, test_keys | {"python3-mock"}
                       ) == ["package.xml has python3-mock, the table lacks it"]
    without_pillow = tuple(row for row in DEPENDENCIES if row[0] != "pillow")
    assert differences(without_pillow, runtime, tested, exec_keys, test_keys) == [
        "setup.py requires pillow, the table lacks it",
        "package.xml has python3-pil, the table lacks it"]


@pytest.mark.parametrize("command", ["develop", "install", "egg_info"])
def test_colcon_builds_install_every_node(command) -> None:
    """colcon runs setup.py develop / install: each node of NODES becomes an executable in
    lib/bearing_ros (``ros2 run bearing_ros <node>``)."""
    scripts = setup_arguments(command)["entry_points"]["console_scripts"]
    assert scripts == ["bearing-ros = bearing_ros.cli:main",
                       *(f"{n} = bearing_ros.nodes.{n}:main" for n in NODES)]
    assert len(NODES) == 4


@pytest.mark.parametrize("command", ["bdist_wheel", "editable_wheel", "dist_info"])
def test_wheels_install_only_the_command_line(command) -> None:
    """Generic names like ``simulator`` stay off a pip user's PATH (``bearing-ros run``)."""
    scripts = setup_arguments(command)["entry_points"]["console_scripts"]
    assert scripts == ["bearing-ros = bearing_ros.cli:main"]
