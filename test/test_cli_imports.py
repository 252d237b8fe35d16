"""The command line starts fast: ``bearing-ros --help``, every ``bearing-ros COMMAND --help`` and
``bearing-ros info`` import none of the heavy libraries (numba, SciPy, rclpy, Dask, pyarrow,
matplotlib) but those a table here states, each with its reason. Each case runs in a fresh
interpreter, so that what it loads is what a user's process loads."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from bearing_ros.cli import COMMANDS

HEAVY = ("numba", "scipy", "rclpy", "dask", "distributed", "pyarrow", "matplotlib")

PROBE = """
import contextlib, io, json, sys
from bearing_ros import cli
with contextlib.redirect_stdout(io.StringIO()):
    status = cli.main(sys.argv[1:])
print(json.dumps({"status": status, "heavy": sorted(m for m in %r if m in sys.modules),
                  "physics_model": "bearing_ros.physics.model" in sys.modules}))
""" % (HEAVY,)

READS_THE_MODEL = {"--help", "info", "simulate", "analyze", "bench-monitor", "demo", "sweep",
                   "bench", "fit-rig"}
"""Commands whose parser states bearing_ros.physics.model's facts (Operating's defaults, the
conditions, the structure file's keys: ``bench`` and ``fit-rig`` too) and so imports it (which
loads SciPy only in the functions that solve)."""
ALLOWED = {
    ("run", "--help"): {"rclpy", "numba", "scipy"},  # every node's parameters, from the nodes
}
"""What a case may load of HEAVY beyond the model's imports, and why."""


def loads(*argv: str) -> dict:
    done = subprocess.run([sys.executable, "-c", PROBE, *argv], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.splitlines()[-1])


def test_the_model_imports_without_scipy() -> None:
    """physics/model.py and physics/bearing.py import SciPy in the functions that solve, so that
    every help, which reads the model's defaults, starts without it."""
    code = "import sys, bearing_ros.physics.model; print('scipy' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True).stdout.strip() == "False"


CASES = [("--help",), ("info",), *((name.replace("_", "-"), "--help") for name in COMMANDS),
         ("log", "info", "--help"), ("log", "recover", "--help"), ("log", "plot", "--help")]


@pytest.mark.parametrize("argv", CASES, ids=" ".join)
def test_start_up_imports_no_heavy_library(argv) -> None:
    got = loads(*argv)
    assert got["status"] == 0
    allowed = set(ALLOWED.get(argv, ()))
    reads_the_model = argv[0] in READS_THE_MODEL
    assert set(got["heavy"]) <= allowed, f"bearing-ros {' '.join(argv)} loads {got['heavy']}"
    if reads_the_model:
        assert got["physics_model"]  # the stated reason holds
    else:
        assert not got["physics_model"] or argv in ALLOWED


def test_a_heavy_import_is_seen(tmp_path) -> None:
    """The probe sees what a command loads: running a simulation loads numba, its help not."""
    assert "numba" not in loads("simulate", "--help")["heavy"]
    ran = loads("simulate", "--duration-s", "0.01", "-o", str(tmp_path / "x.npz"))
    assert "numba" in ran["heavy"] and ran["status"] == 0
