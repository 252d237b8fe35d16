"""``bearing-ros bench-rig``: the shipped fitted rigs (``config/rigs/cwru_drive_end.yaml``,
``hit_sm_sq.yaml``) simulated for real records they were not fitted on, and compared with them
(:mod:`bearing_ros.bench.rig` says what is measured and each target)."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from .common import add_pool_arguments

DATA_ENV = "BEARING_ROS_DATA"
DEFAULT_DATA = Path("..") / "shared" / "data"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench-rig", help="fitted rig files against real records they were not "
                                         "fitted on (CWRU, HIT-SM SpectraQuest): levels, "
                                         "kurtosis, band, fault line, call; about 10 s, a "
                                         "minute more on first use (the kernels compile)",
                       description="Simulates config/rigs/cwru_drive_end.yaml (fitted on CWRU "
                                   "97) and hit_sm_sq.yaml (fitted on SQ_Normal_900) at each "
                                   "real record's speed and spall, and prints per record each "
                                   "metric against its target (docs/rig.md, 'bench-rig'). A "
                                   "record absent from --data is named and skipped.")
    p.add_argument("--data", type=Path, default=None, metavar="DIR",
                   help=f"folder holding cwru/ and hit_sm/, each with a manifest.csv (default "
                        f"${DATA_ENV}, else {DEFAULT_DATA})")
    p.add_argument("--seconds", type=float, default=None, metavar="S",
                   help="seconds simulated and compared of each record (default 3)")
    p.add_argument("--figure", type=Path, default=None, metavar="PNG",
                   help="also draw real against simulated spectra and envelope spectra of one "
                        "healthy, one outer and one inner record of each rig")
    add_pool_arguments(p, "simulating and measuring")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..bench.real import process_map
    from ..bench.rig import SECONDS, cases, compare, report, text
    from ..config import config_dir

    seconds = SECONDS if args.seconds is None else args.seconds
    if not 0.5 <= seconds <= 10.0:
        raise ValueError("--seconds must lie in [0.5, 10]")
    if args.figure is not None and args.figure.suffix.lower() != ".png":
        raise ValueError(f"--figure {args.figure}: the figure is a PNG; give NAME.png")
    data = args.data or Path(os.environ.get(DATA_ENV) or DEFAULT_DATA)
    todo, missing = cases(data, config_dir() / "rigs", seconds)
    if args.json or not todo:  # (the table lists them itself)
        for line in missing:
            print(f"bench-rig: {line}", file=sys.stderr)
    if not todo:
        raise ValueError(f"{data}: none of the bench's records found")
    t0 = time.perf_counter()
    pairs = process_map(compare, todo, args.workers)
    rep = report(pairs, missing)
    rep["seconds_taken"] = time.perf_counter() - t0
    if args.figure is not None:
        shown = [p for p in pairs if p.case.shown and not p.error]
        try:
            from ..study.plots import rig_overlay_figure  # matplotlib only when drawing
        except ImportError:
            raise ValueError("--figure needs matplotlib (pip install matplotlib)") from None
        if shown:
            rig_overlay_figure(args.figure, shown)
            rep["figure"] = str(args.figure)
        else:
            print(f"bench-rig: --figure: none of the records it shows was judged; "
                  f"{args.figure} not written", file=sys.stderr)
    print(json.dumps(rep) if args.json else text(rep))
    return 0
