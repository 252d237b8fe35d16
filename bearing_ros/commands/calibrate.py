"""``bearing-ros calibrate``: a calibration surface over speed x load, on Dask
(:mod:`bearing_ros.analysis.calibration.build`).

A progress bar (records, records/s, ETA) on a terminal, a line per node otherwise, on stderr; an
interrupted build keeps the nodes it finished (``SURFACE.parts/``) and the same command makes the
rest. The paper's rig over its whole operating range (84 nodes: 7 speeds x 3 loads x normal,
outer, inner and ball; about 60 CPU min)::

    bearing-ros calibrate --rpm 900:1800 --load-n 800:3200 -o surface_6206.npz

then ``analyze --surface surface_6206.npz`` or the monitor's ``surface_file`` judge any point
inside it without simulating. No surface is shipped (the repository holds no generated data):
without one, each point's banks are simulated on demand into the calibration cache.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from .common import add_bearing_arguments, add_limited_argument, bearing_from_args

RPM_STEP = 150.0
"""Speed nodes' spacing, rpm: fault curves interpolate to about 0.2 of the rig prior's spread
over 100 rpm and 0.7 over 200 (research issue 22, docs/monitor.md); 150 makes 7 speed nodes of
900-1800 rpm instead of 10, and the carry bench measures honesty between its nodes."""
LOAD_RATIO = 2.0
"""Largest ratio of neighbouring load nodes (interpolated in c / delta0(F))."""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("calibrate", help="calibration surface over speed x load, on Dask (about "
                                         "40 CPU s per node; the paper's rig's range, 84 nodes, "
                                         "about 60 CPU min)")
    p.add_argument("rig", nargs="?", type=Path, metavar="RIG.yaml",
                   help="the rig's structure file (default: the paper's rig)")
    p.add_argument("--rpm", required=True, metavar="A:B",
                   help="speed range, rpm: nodes every --rpm-step from A to B")
    p.add_argument("--load-n", required=True, metavar="A:B",
                   help="load range, N: nodes from A to B at most --load-ratio apart")
    p.add_argument("--rpm-step", type=float, default=RPM_STEP,
                   help="spacing of the speed nodes, rpm (default %(default)s)")
    p.add_argument("--load-ratio", type=float, default=LOAD_RATIO,
                   help="largest ratio of neighbouring load nodes (default %(default)s)")
    add_limited_argument(p, "record_fs_hz", 25600.0, option="--fs",
                         help_text="sample rate of the records judged")
    add_limited_argument(p, "noise_rms", 1.0, help_text="sensor noise of the records judged")
    add_bearing_arguments(p)
    p.add_argument("--channel", choices=("x", "y"), default="y",
                   help="axis judged (default y, the load direction)")
    p.add_argument("--scheduler", metavar="ADDR",
                   help="a running Dask scheduler (default: a local cluster)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local cluster's worker processes (default: one per usable core)")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="SURFACE",
                   help="surface file to write (.npz)")
    p.add_argument("--json", action="store_true", help="print the build's statistics as JSON")
    p.set_defaults(func=run)


def parse_range(text: str, option: str) -> tuple[float, float]:
    """``A:B`` (or ``A``) as two numbers, A <= B, both positive.

    Raises:
        ValueError: one line naming the option.
    """
    parts = text.split(":")
    try:
        values = [float(v) for v in parts]
    except ValueError:
        values = []
    if len(values) == 1:
        values *= 2
    if len(values) != 2 or not all(math.isfinite(v) and v > 0 for v in values) \
            or values[0] > values[1]:
        raise ValueError(f"{option} {text!r}: A:B with 0 < A <= B needed")
    return values[0], values[1]


def speed_nodes(low: float, high: float, step: float) -> list[float]:
    """Nodes from ``low`` to ``high``, at most ``step`` apart (both ends included)."""
    if not step > 0:
        raise ValueError(f"--rpm-step must be positive, got {step:g}")
    n = max(1, math.ceil((high - low) / step - 1e-9))
    return [round(low + (high - low) * i / n, 6) for i in range(n + 1)] if high > low else [low]


def load_nodes(low: float, high: float, ratio: float) -> list[float]:
    """Nodes from ``low`` to ``high``, neighbours at most ``ratio`` apart (geometric)."""
    if not ratio > 1:
        raise ValueError(f"--load-ratio must be above 1, got {ratio:g}")
    if high == low:
        return [low]
    n = max(1, math.ceil(math.log(high / low) / math.log(ratio) - 1e-9))
    return [round(low * (high / low) ** (i / n), 6) for i in range(n + 1)]


def run(args: argparse.Namespace) -> int:
    import shlex
    import sys

    from ..analysis.calibration import CalibrationSettings, OperatingPoint
    from ..analysis.calibration.build import build_surface
    from ..physics.rig import load_rig_file
    from .dataset import ProgressLine

    rpm = speed_nodes(*parse_range(args.rpm, "--rpm"), args.rpm_step)
    loads = load_nodes(*parse_range(args.load_n, "--load-n"), args.load_ratio)
    rig = load_rig_file(args.rig)
    point = OperatingPoint(bearing_from_args(args), rpm[0], loads[0], args.fs,
                           noise_rms=args.noise_rms, channel=1 if args.channel == "y" else 0,
                           structure=rig.structure)
    command = shlex.join(["bearing-ros", *sys.argv[1:]])
    surface, stats = build_surface(point, CalibrationSettings(), rpm, loads, args.output,
                                   scheduler=args.scheduler, workers=args.workers,
                                   progress=ProgressLine(label="calibrate", unit="node"),
                                   command=command)
    if args.json:
        print(json.dumps({"output": str(args.output), **stats}))
    else:
        print(f"{args.output}: {surface.describe()}; {stats['nodes_made']} of "
              f"{stats['nodes']} nodes made, {stats['records']} records in "
              f"{stats['wall_s']:.0f} s ({stats['task_cpu_s']:.0f} CPU s in the tasks)")
    return 0
