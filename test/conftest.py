"""Shared test fixtures and helpers."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"
"""Where the real data (CWRU, HIT-SM records) is by default: beside the checkout."""
DATA_ENV = "BEARING_ROS_DATA"
"""Environment variable naming the real data's folder instead (``--data-dir`` wins over it)."""

PRIVATE_DIRS = {
    "HOME": "home",
    "XDG_CACHE_HOME": "xdg-cache",
    "BEARING_ROS_CACHE": "bearing-ros-cache",
    "ROS_HOME": "ros",
    "ROS_LOG_DIR": "ros/log",
    "MPLCONFIGDIR": "matplotlib",
}
"""Environment variables pointed at a session temp directory: caches, ROS logs and matplotlib's
config land there, never in the real home (set in ``os.environ``, so child processes inherit
them)."""
PRIVATE_CWD = "cwd"
"""The session's working directory (under the same temp directory): a default output (a recorder
without ``output``, a demo without ``-o``) lands there, never in the checkout."""


@pytest.fixture(autouse=True, scope="session")
def private_home(tmp_path_factory) -> Path:
    """A session-wide temp directory standing in for the home, every cache and the working
    directory."""
    root = tmp_path_factory.mktemp("private_home")
    with pytest.MonkeyPatch.context() as patch:
        for var, sub in PRIVATE_DIRS.items():
            path = root / sub
            path.mkdir(parents=True, exist_ok=True)
            patch.setenv(var, str(path))
        (root / PRIVATE_CWD).mkdir()
        patch.chdir(root / PRIVATE_CWD)
        yield root


@pytest.fixture(autouse=True, scope="session")
def kernels_from_cache(private_home) -> None:
    """The test process loads the compiled kernels from numba's cache, as the dataset's workers
    do (see :mod:`bearing_ros.physics.warm`): records made here and in a worker agree to the bit."""
    from bearing_ros.physics.warm import cache_kernels

    cache_kernels()


@pytest.fixture
def ros_nodes(tmp_path):
    """A :class:`rosproc.NodeSet` logging to ``tmp_path``: the nodes a test starts with
    ``ros_nodes.start(...)`` are stopped and checked when it ends (see rosproc)."""
    from rosproc import NodeSet  # imports rclpy: only for the tests that ask

    with NodeSet(tmp_path) as nodes:
        yield nodes


def pytest_addoption(parser) -> None:
    parser.addoption("--data-dir", type=Path, default=None, metavar="DIR",
                     help=f"folder of the real data (cwru/ ...; default ${DATA_ENV}, else "
                          f"{SHARED_DATA})")


@pytest.fixture(scope="session")
def data_dir(request) -> Path:
    """The real data's folder: ``--data-dir``, else ``$BEARING_ROS_DATA``, else
    :data:`SHARED_DATA`."""
    given = request.config.getoption("--data-dir") or os.environ.get(DATA_ENV)
    return Path(given).expanduser().absolute() if given else SHARED_DATA


@pytest.fixture
def cwru_dir(data_dir) -> Path:
    """The CWRU records of :func:`data_dir`; skips when they are absent."""
    path = data_dir / "cwru"
    if not path.is_dir():
        pytest.skip(f"CWRU data not found at {path}")
    return path


@pytest.fixture
def small_disk(tmp_path):
    """A 1 MiB tmpfs (needs root, as in CI); skipped where mounting is not allowed, the
    injected-error and file-size-limit tests cover the same path there."""
    mount = tmp_path / "disk"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1M", "tmpfs", str(mount)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)
