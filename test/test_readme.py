"""The README's first commands stay true: `.ci/run` runs the README's test command."""

from __future__ import annotations

from conftest import REPO

TOP_LINES = 12
"""The commands are the README's first code block, within its first lines (after the title and
the three lines on what the package is)."""


def readme_commands() -> list[str]:
    lines = (REPO / "README.md").read_text().splitlines()
    return [line.strip() for line in lines[:TOP_LINES] if line.startswith("    ")]


def test_ci_runs_the_readme_test_command() -> None:
    commands = readme_commands()
    assert len(commands) == 2, commands
    demo, tests = commands
    assert demo.endswith("bearing-ros demo")
    assert tests.endswith("pytest -n auto")
    assert tests in (REPO / ".ci" / "run").read_text()
