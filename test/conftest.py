"""Shared test fixtures and helpers, and the test tiers.

Every test is in exactly one tier (docs/testing.md):

- the default tier, ``pytest`` (setup.cfg: ``-m "not slow and not ros"``): unit and core tests;
- ``pytest -m ros``: the tests that start ROS participants (rclpy in the test process, node
  processes, the demo); they must be marked ``ros``;
- ``pytest -m slow``: accuracy grids, long reference comparisons, the colcon build.

A test marked both ``slow`` and ``ros`` (the colcon build, the recorder's soak) is in the slow
tier: in a ``-m`` expression ``ros`` stands for ``ros and not slow`` (:func:`pytest_configure`).
A test that asks for a fixture of :data:`ROS_FIXTURES` without the ``ros`` marker stops the run
at collection; one that starts rclpy or a node without it fails (:data:`NOT_A_ROS_TEST`).
"""

from __future__ import annotations

import os
import re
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
SHARED_DIRS = frozenset({"XDG_CACHE_HOME", "BEARING_ROS_CACHE"})
"""The variables of :data:`PRIVATE_DIRS` whose directory the workers of one run share."""
PRIVATE_CWD = "cwd"
"""The session's working directory (under the same temp directory): a default output (a recorder
without ``output``, a demo without ``-o``) lands there, never in the checkout."""

ROS_FIXTURES = frozenset({"ros_nodes"})
"""Fixtures that start ROS node processes: a test asking for one must be marked ``ros``."""
NOT_A_ROS_TEST = "not-a-ros-test"
"""``ROS_DOMAIN_ID`` while a test not marked ``ros`` runs (setup to teardown): rcl refuses it
("ROS_DOMAIN_ID is not an integral number"), so such a test can start neither rclpy nor a node
process, and :func:`rosproc.use_domain` refuses it a domain with a message naming the marker."""


def pytest_configure(config: pytest.Config) -> None:
    """``-m ros`` selects the ros tier: a test marked ``slow`` too is in the slow tier only.
    A run on pytest-xdist workers (``-n auto``) compiles the kernels (every part of
    :data:`bearing_ros.physics.warm.PARTS`, the rig variant too) here, once, before it starts
    them: each worker then finds them in numba's cache instead of every worker compiling them
    at once."""
    if config.option.markexpr:
        config.option.markexpr = re.sub(r"\bros\b", "(ros and not slow)",
                                        config.option.markexpr)
    if (config.getoption("numprocesses", None) and not is_worker(config)
            and not (config.option.collectonly or config.option.help)):
        from bearing_ros.physics.warm import PARTS, cache_kernels

        cache_kernels(PARTS)


def is_worker(config: pytest.Config) -> bool:
    """Whether this process is a pytest-xdist worker."""
    return hasattr(config, "workerinput")


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Refuse the run (before ``-m`` deselects anything) if a test asks for a fixture of
    :data:`ROS_FIXTURES` without the ``ros`` marker."""
    wrong = [item.nodeid for item in items
             if ROS_FIXTURES & set(getattr(item, "fixturenames", ()))
             and item.get_closest_marker("ros") is None]
    if wrong:
        raise pytest.UsageError("tests using ROS fixtures (" + ", ".join(sorted(ROS_FIXTURES))
                                + ") must be marked ros: " + ", ".join(wrong))


@pytest.hookimpl(wrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: pytest.Item | None):
    """A test not marked ``ros`` runs with ``ROS_DOMAIN_ID`` = :data:`NOT_A_ROS_TEST` (its
    module- and session-scoped fixtures set up inside it as well); the value before is put back
    after its teardown."""
    if item.get_closest_marker("ros") is not None:
        return (yield)
    before = os.environ.get("ROS_DOMAIN_ID")
    os.environ["ROS_DOMAIN_ID"] = NOT_A_ROS_TEST
    try:
        return (yield)
    finally:
        if before is None:
            os.environ.pop("ROS_DOMAIN_ID", None)
        else:
            os.environ["ROS_DOMAIN_ID"] = before


@pytest.fixture(autouse=True, scope="session")
def private_home(tmp_path_factory, request) -> Path:
    """A session-wide temp directory standing in for the home, every cache and the working
    directory. Under pytest-xdist the caches of :data:`SHARED_DIRS` are one for all workers (a
    point one worker calibrated, the others load: the store locks it); home and working
    directory stay each worker's own."""
    root = tmp_path_factory.mktemp("private_home")
    shared = (tmp_path_factory.getbasetemp().parent / "shared_caches"
              if is_worker(request.config) else root)
    with pytest.MonkeyPatch.context() as patch:
        for var, sub in PRIVATE_DIRS.items():
            path = (shared if var in SHARED_DIRS else root) / sub
            path.mkdir(parents=True, exist_ok=True)
            patch.setenv(var, str(path))
        (root / PRIVATE_CWD).mkdir()
        patch.chdir(root / PRIVATE_CWD)
        yield root


@pytest.fixture(autouse=True, scope="session")
def kernels_from_cache(private_home, request) -> None:
    """The test process loads the compiled kernels from numba's cache, as the dataset's workers
    do (see :mod:`bearing_ros.physics.warm`): records made here and in a worker agree to the bit.
    A pytest-xdist worker finds them there already (:func:`pytest_configure` put them there before
    it started)."""
    if is_worker(request.config):
        return
    from bearing_ros.physics.warm import PARTS, cache_kernels

    cache_kernels(PARTS)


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


def spec_from(base: dict, **changes):
    """A dataset spec of ``base`` with ``changes`` (a None value drops the key)."""
    import yaml

    from bearing_ros.dataset.spec import parse_spec

    data = {k: v for k, v in {**base, **changes}.items() if v is not None}
    return parse_spec(data, yaml.safe_dump(data))


@pytest.fixture(scope="module")
def client():
    """A Dask client of two single-threaded worker processes, as ``bearing-ros dataset`` starts
    them on this machine."""
    from bearing_ros.dataset import engine

    with engine.connect(workers=2) as c:
        yield c
