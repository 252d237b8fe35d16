"""``bearing-ros sweep``: the paper's parameter study (see :mod:`bearing_ros.study.sweep`).

Writes ``sweep.csv`` (one row per case), ``summary.json`` (settings, timings, rank correlations
with clearance, the indicator ranking) and the figures of :mod:`bearing_ros.study.figures` into the
output directory; a progress bar goes to stderr. Everything is checked before any work starts.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ..limits import LIMITS
from ..study.grid import (DEFAULT_AXES, DEFAULT_DURATION_S, DEFAULT_SETTLE_S, QUICK_AXES,
                          QUICK_DURATION_S, QUICK_SETTLE_S, Grid)
from .common import add_bearing_arguments, bearing_from_args, limited

CSV_NAME, SUMMARY_NAME = "sweep.csv", "summary.json"
BAR_WIDTH = 30


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sweep", help="parameter study over clearance, load, speed and condition",
                       description="The paper's parameter study: every case simulated and "
                                   "analysed, sweep.csv, summary.json and the figures written to "
                                   "-o DIR. The default 594 cases take about 15-40 s on a 2-core "
                                   "machine, --quick 5-10 s.")
    for name, help_ in (("clearance_um", "diametral clearances, um"), ("load_n", "radial loads, N"),
                        ("rpm", "shaft speeds, rev/min")):
        p.add_argument("--" + name.replace("_", "-"), dest=name, metavar="SPEC",
                       help=f"{help_}: start:stop:step (stop included) or a,b,c "
                            f"(default {DEFAULT_AXES[name]}; --quick: {QUICK_AXES[name]})")
    p.add_argument("--condition", metavar="LIST",
                   help=f"comma-separated conditions (default {DEFAULT_AXES['condition']})")
    p.add_argument("--duration-s", type=limited(LIMITS["duration_s"]), metavar="S",
                   help=f"analysed record per case, s (default {DEFAULT_DURATION_S:g}; "
                        f"--quick: {QUICK_DURATION_S:g})")
    p.add_argument("--settle-s", type=limited(LIMITS["settle_s"]), metavar="S",
                   help=f"start-up discarded before the record, s (default "
                        f"{DEFAULT_SETTLE_S:g}; --quick: {QUICK_SETTLE_S:g})")
    p.add_argument("--quick", action="store_true",
                   help="small grid and short records (a smoke run); explicit options still win")
    add_bearing_arguments(p)
    p.add_argument("-o", "--output", required=True, metavar="DIR", type=Path,
                   help="directory for sweep.csv, summary.json and the figures")
    p.set_defaults(func=run)


class ProgressBar:
    """``[#####.....] done/total cases, elapsed`` on one stderr line."""

    def __init__(self) -> None:
        self._t0 = time.perf_counter()

    def __call__(self, done: int, total: int) -> None:
        filled = BAR_WIDTH * done // total
        print(f"\rsweep [{'#' * filled}{'.' * (BAR_WIDTH - filled)}] {done}/{total} cases, "
              f"{time.perf_counter() - self._t0:.1f} s", end="" if done < total else "\n",
              file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    from ..study.sweep import (check_duration, indicator_ranking, run_sweep, summary_document,
                               write_csv, write_summary)

    axes = QUICK_AXES if args.quick else DEFAULT_AXES
    grid = Grid.parse({k: axes[k] if getattr(args, k) is None else getattr(args, k)
                       for k in DEFAULT_AXES})
    duration = args.duration_s if args.duration_s is not None else (
        QUICK_DURATION_S if args.quick else DEFAULT_DURATION_S)
    settle = args.settle_s if args.settle_s is not None else (
        QUICK_SETTLE_S if args.quick else DEFAULT_SETTLE_S)
    bearing = bearing_from_args(args)
    check_duration(grid, bearing, duration, settle)
    out: Path = args.output
    if out.exists() and not out.is_dir():
        raise ValueError(f"-o {out}: exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"-o {out}: cannot create the directory ({exc.strerror})") from exc
    from ..study.figures import write_figures  # matplotlib only once the inputs are good

    t0 = time.perf_counter()
    result = run_sweep(grid, bearing, duration_s=duration, settle_s=settle,
                       progress=ProgressBar())
    write_csv(result.rows, out / CSV_NAME)
    document = summary_document(result)
    write_summary(document, out / SUMMARY_NAME)
    figures = write_figures(result, out)
    print(f"{len(result.rows)} cases ({duration:g} s each after {settle:g} s) in "
          f"{time.perf_counter() - t0:.1f} s: integration {result.simulate_s:.1f} s, analysis "
          f"{result.analyze_s:.1f} s")
    for cond, ranked in indicator_ranking(document["spearman"]).items():
        best = ", ".join(f"{name} {score:.2f}" for name, score in ranked[:4])
        print(f"  {cond:<6} |mean Spearman rho| with clearance: {best}")
    for path in (out / CSV_NAME, out / SUMMARY_NAME, *figures):
        print(f"wrote {path}")
    return 0
