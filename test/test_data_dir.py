"""The tests find the real data where they are told (issue 24: only at ../shared/data beside the
checkout, hard-coded in conftest.py, so a clone elsewhere skipped them with no way to point at
the data): ``--data-dir DIR`` or ``BEARING_ROS_DATA``, the option first."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from conftest import DATA_ENV, REPO, SHARED_DATA

CWRU_TEST = "test/test_analyze.py::test_cwru_outer_race_record_lines_only"


def run_cwru_test(*options: str, data_env: str | None = None) -> str:
    env = {k: v for k, v in os.environ.items() if k != DATA_ENV}
    if data_env is not None:
        env[DATA_ENV] = data_env
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider",
                           CWRU_TEST, *options], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=300)
    return done.stdout


@pytest.mark.slow  # four pytest runs in child processes (42 s at load 7)
def test_data_dir_option_and_environment_point_at_the_data(tmp_path) -> None:
    absent = tmp_path / "absent"
    assert f"CWRU data not found at {absent / 'cwru'}" in run_cwru_test("--data-dir",
                                                                        str(absent))
    assert f"CWRU data not found at {absent / 'cwru'}" in run_cwru_test(data_env=str(absent))
    other = tmp_path / "other"
    assert f"CWRU data not found at {other / 'cwru'}" in run_cwru_test(
        "--data-dir", str(other), data_env=str(absent))  # the option before the environment
    if (SHARED_DATA / "cwru").is_dir():  # the real records, through a folder elsewhere
        moved = tmp_path / "moved"
        moved.mkdir()
        (moved / "cwru").symlink_to(SHARED_DATA / "cwru")
        assert "1 passed" in run_cwru_test("--data-dir", str(moved))
