"""The ranges written in the comments of config/simulator.yaml and config/monitor.yaml are the
ones the nodes check (their parameter's :class:`~bearing_ros.limits.Limit`, from
bearing_ros/limits.py): a comment cannot drift from the table. The values themselves are the
nodes' defaults (test_ros_config.py)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from bearing_ros.nodes import monitor, simulator
from bearing_ros.nodes.common import ParamSpec

REPO = Path(__file__).resolve().parents[1]

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
INTERVAL = re.compile(rf"([\[(])\s*({_NUMBER})\s*,\s*({_NUMBER})\s*([\])])")
"""A range as the comments write it: ``[0, 500]``, ``(0, 1e5]``."""
PARAMETER_LINE = re.compile(r"^\s+(\w+):[^#]*#(.*)$")


def range_errors(text: str, specs: tuple[ParamSpec, ...]) -> tuple[int, list[str]]:
    """How many ranges the comments of a params file ``text`` hold, and each one that is not
    its parameter's limit (or belongs to a parameter without one)."""
    by_name = {spec.name: spec for spec in specs}
    count, errors = 0, []
    for line in text.splitlines():
        match = PARAMETER_LINE.match(line)
        if not match:
            continue
        name, comment = match.groups()
        for opening, low, high, closing in INTERVAL.findall(comment):
            count += 1
            written = f"{opening}{low}, {high}{closing}"
            limit = by_name[name].limit if name in by_name else None
            if limit is None:
                errors.append(f"{name}: {written} in the comment, but no range is checked")
            elif ((opening == "(") != limit.low_open or closing != "]"
                  or not math.isclose(float(low), limit.low, abs_tol=0.0)
                  or not math.isclose(float(high), limit.high, abs_tol=0.0)):
                errors.append(f"{name}: {written} in the comment, limits.py says "
                              f"{limit.interval()}")
    return count, errors


@pytest.mark.parametrize("module, name", [(simulator, "simulator.yaml"),
                                          (monitor, "monitor.yaml")])
def test_comment_ranges_are_the_checked_ones(module, name) -> None:
    count, errors = range_errors((REPO / "config" / name).read_text(), module.PARAMETERS)
    assert errors == []
    limited = [spec for spec in module.PARAMETERS if spec.limit is not None]
    assert count == len(limited), "every parameter with a range says it in its comment"


def test_a_drifted_range_is_found() -> None:
    lines = ["    clearance_um: 20.0   # clearance, um [0, 400]",
             "    load_n: 1600.0       # load, N [0, 1e5]",
             "    rpm: 1500.0          # speed, rev/min [0, 2e4]",
             "    bearing: \"6206\"      # designation [1, 2]"]
    count, errors = range_errors("\n".join(lines), simulator.PARAMETERS)
    assert count == 4
    assert errors == ["clearance_um: [0, 400] in the comment, limits.py says [0, 500] um",
                      "load_n: [0, 1e5] in the comment, limits.py says (0, 100000] N",
                      "bearing: [1, 2] in the comment, but no range is checked"]
