"""The docs followed literally: their concrete command lines, run as written from a checkout
(issue 15). Each line is looked up verbatim first in the docs page that holds it (docs/, where
the README's content moved), so an edit there that breaks a command breaks this test. The CWRU
example skips, naming the record, where the data is absent. The demo, the ROS examples and the
benchmarks have tests of their own (test_demo*, test_ros_*)."""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO

pytestmark = pytest.mark.slow

CWRU_EXAMPLE = ("bearing-ros analyze ../shared/data/cwru/cwru_130_OR007at6_0_DE.npy --fs 12000 "
                "--rpm 1797 --bearing 6205 --units g --json")
STEPS = (
    ("cli.md", "bearing-ros info --bearing 6206 --rpm 1500 [--json]", ["--json"], '"bpfo_hz"'),
    ("cli.md", "bearing-ros info --bearing-file config/bearings.yaml --bearing 6205", [],
     "bearing 6205"),
    ("cli.md", "bearing-ros run simulator --help", [], "simulator parameters"),
    ("paper.md", "bearing-ros sweep --quick -o out/quick", [], "wrote out/quick/summary.json"),
)
"""(docs page, its text, extra arguments for a bracketed option, words the output holds)."""


def docs_text(page: str) -> str:
    """A page of docs/ with its whitespace collapsed (so a command may wrap)."""
    return " ".join((REPO / "docs" / page).read_text().split())


def bearing_ros(line: str, cwd: Path) -> subprocess.CompletedProcess:
    argv = shlex.split(line.split("#")[0].replace("[--json]", ""))
    assert argv[0] == "bearing-ros"
    return subprocess.run([sys.executable, "-m", "bearing_ros.cli", *argv[1:]], cwd=cwd,
                          capture_output=True, text=True, timeout=600, env=dict(os.environ))


@pytest.mark.parametrize("page, line, extra, words", STEPS)
def test_readme_command(page: str, line: str, extra: list[str], words: str,
                        tmp_path: Path) -> None:
    assert line in docs_text(page), (page, line)
    checkout = tmp_path / "checkout"  # the docs' paths are relative to the checkout
    checkout.mkdir()
    (checkout / "config").symlink_to(REPO / "config")
    result = bearing_ros(" ".join([line.replace(" [--json]", ""), *extra]), checkout)
    assert result.returncode == 0, result.stderr
    assert words in result.stdout


def test_readme_simulate_then_analyze(tmp_path: Path) -> None:
    text = docs_text("cli.md")
    assert "bearing-ros simulate --condition outer --clearance-um 20 --load-n 1600 --rpm 1500 " \
           "\\ --duration-s 2 --fs 25600" in text
    simulate = bearing_ros("bearing-ros simulate --condition outer --clearance-um 20 --load-n 1600"
                           " --rpm 1500 --duration-s 2 --fs 25600 -o out.npz", tmp_path)
    assert simulate.returncode == 0, simulate.stderr
    analyze = bearing_ros("bearing-ros analyze out.npz --calibration-cache memory", tmp_path)
    assert analyze.returncode == 0, analyze.stderr
    assert "fault      outer" in analyze.stdout


def test_readme_cwru_example(data_dir, tmp_path) -> None:
    """Run where ``../shared/data`` is the data (``--data-dir``, ``$BEARING_ROS_DATA``)."""
    assert CWRU_EXAMPLE in docs_text("monitor.md")
    cwd = tmp_path / "clone"
    cwd.mkdir()
    (tmp_path / "shared").mkdir()
    (tmp_path / "shared" / "data").symlink_to(data_dir)
    record = data_dir / "cwru" / "cwru_130_OR007at6_0_DE.npy"
    if not record.is_file():
        missing = bearing_ros(CWRU_EXAMPLE, cwd)
        assert missing.returncode == 2 and "cwru_130_OR007at6_0_DE.npy: no such file" in \
            missing.stderr, missing.stderr
        pytest.skip(f"CWRU record 130 not found at {record} (docs/monitor.md: Real data says "
                    "where to fetch it); analyze said so in one line")
    result = bearing_ros(CWRU_EXAMPLE, cwd)
    assert result.returncode == 0, result.stderr
    assert '"fault": "outer"' in result.stdout
