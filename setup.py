"""Build script for bearing_ros: an ament_python ROS 2 package that also installs with pip."""

import ast
import sys
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "bearing_ros"
HERE = Path(__file__).resolve().parent


def node_names() -> tuple[str, ...]:
    """``NODES`` of bearing_ros/nodes/__init__.py, its one home, read as source: setup.py runs
    before the package (or its dependencies) can be imported, in a pip build, an editable
    install and a colcon build alike."""
    tree = ast.parse((HERE / PACKAGE / "nodes" / "__init__.py").read_text())
    for node in tree.body:
        if (isinstance(node, ast.Assign) and len(node.targets) == 1
                and isinstance(node.targets[0], ast.Name) and node.targets[0].id == "NODES"):
            return tuple(ast.literal_eval(node.value))
    raise RuntimeError(f"no NODES = (...) in {PACKAGE}/nodes/__init__.py")


NODES = node_names()

# A colcon build runs setup.py develop/install and puts these into lib/bearing_ros for
# `ros2 run bearing_ros <node>`. A pip wheel gets only `bearing-ros` (its `run` subcommand starts
# the same nodes) so that generic names like `simulator` do not land on the user's PATH.
building_wheel = any(arg in ("bdist_wheel", "editable_wheel", "dist_info") for arg in sys.argv)
scripts = [f"bearing-ros = {PACKAGE}.cli:main"]
if not building_wheel:
    scripts += [f"{node} = {PACKAGE}.nodes.{node}:main" for node in NODES]

ROS_WHEELS = [
    "ros-rclpy",
    "ros-std-msgs",
    "ros-diagnostic-msgs",
    "ros-rcl-interfaces",
    "ros-rmw-fastrtps-cpp",
    "ros-ament-index-python",
]

setup(
    name=PACKAGE,
    version="0.2.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config/rigs", glob("config/rigs/*.yaml")),
        (f"share/{PACKAGE}/config/transfer", glob("config/transfer/*.yaml")),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.xml")
         + glob("config/*.json")),
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
    ],
    python_requires=">=3.10",
    install_requires=[
        "numpy>=1.24",
        "scipy>=1.11",
        "numba>=0.59",
        "pyyaml>=6",
        "matplotlib>=3.7",
        "pillow>=9",
        "mcap>=1.1",
        "mcap-ros2-support>=0.5",
        "zstandard>=0.19",  # MCAP chunk compression (also mcap's own dependencies)
        "lz4>=4",
        "dask[distributed]>=2024.1",
        "pyarrow>=15",
        "pandas>=2",  # the datasets' tables as DataFrames (docs/datasets.md)
        *ROS_WHEELS,
    ],
    extras_require={"test": ["pytest>=7", "pytest-xdist>=3", "rosbags>=0.9", "ruff>=0.6",
                             "scikit-learn>=1.3"],  # the ml extra's tests run in every tier
                    "colcon": ["colcon-common-extensions>=0.3"],
                    "ml": ["scikit-learn>=1.3"]},
    zip_safe=True,
    maintainer="bearing_ros developers",
    maintainer_email="dev@bearing-ros.invalid",
    description="Rolling-bearing vibration simulator and condition monitor for ROS 2",
    license="Apache-2.0",
    entry_points={"console_scripts": scripts},
)
