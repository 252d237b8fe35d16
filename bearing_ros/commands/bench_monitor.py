"""``bearing-ros bench-monitor``: cost of one rolling monitor update, and the accuracy grid
(:mod:`bearing_ros.bench.monitor` says what is measured)."""

from __future__ import annotations

import argparse
import json

from ..bench.monitor import GRID_NOISE_RMS
from ..physics.model import Operating
from .common import add_calibration_arguments, add_limited_argument, calibrator_from_args


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench-monitor", help="cost of one rolling monitor update (target < 5 ms),"
                                             " about 20 s; --grid: fault and clearance accuracy, "
                                             "about 1 min",
                       description="Cost of one rolling monitor update and of one large chunk "
                                   "against small ones (about 20 s, plus 5-20 s to calibrate "
                                   "when the cache is cold); --grid instead: fault call and "
                                   "clearance accuracy over 108 simulated records (about 1 min "
                                   "on a 2-core machine, a few more with a cold cache); "
                                   "--diagnosis: the fault call over ball, outer and inner "
                                   "records at 900-1800 rpm and over run-ups and coast-downs "
                                   "(lines only, no calibration; a few minutes).")
    p.add_argument("--grid", action="store_true",
                   help="run the accuracy grid (speeds x loads x conditions x clearances)")
    p.add_argument("--carry", action="store_true",
                   help="run the carry bench (issue 22): 16 rigs off the model in several "
                        "quantities at once, 800-3200 N, 900-1800 rpm, healthy and faulty, "
                        "without a baseline and with a healthy one carried to other loads, "
                        "speeds and conditions; honest and answered shares, MAE, interval width "
                        "(about 700 records of 4 s; minutes on 2 cores, judged on the surface)")
    p.add_argument("--healthy", action="store_true",
                   help="healthy records at 900-1800 rpm, 800-3200 N, 0-100 um: the share the "
                        "monitor calls a fault, and the lines alone (36 records; minutes with a "
                        "cold cache)")
    p.add_argument("--diagnosis", action="store_true",
                   help="run the fault-call grid: ball/outer/inner, steady 900-1800 rpm and "
                        "run-ups/coast-downs 900 <-> 1800 rpm in 4 s, noise 1 m/s^2")
    p.add_argument("--updates", type=int, default=200, help="timed updates (default 200)")
    add_limited_argument(p, "cage_slip", 0.0, help_text="--grid: random cage slip of the "
                         "records (the calibration has none)")
    add_limited_argument(p, "defect_width_mm", Operating.defect_width_mm, help_text="--grid: "
                         "spall width of the records (the calibration assumes "
                         f"{Operating.defect_width_mm:g} mm)")
    add_limited_argument(p, "noise_rms", GRID_NOISE_RMS, option="--record-noise-rms",
                         help_text=f"--grid: sensor noise of the records, RMS (the monitor is "
                                   f"told {GRID_NOISE_RMS:g} m/s^2)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_calibration_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..bench.diagnosis import run_diagnosis_grid, table  # numba
    from ..bench.carry import run_carry
    from ..bench.monitor import run_grid, run_healthy, run_update_bench
    from ..physics.bearing import get_bearing

    if args.updates < 1:
        raise ValueError(f"--updates must be at least 1, got {args.updates}")
    bearing = get_bearing("6206")
    chosen = [f"--{name}" for name in ("grid", "diagnosis", "carry", "healthy")
              if getattr(args, name)]
    if len(chosen) > 1:
        raise ValueError(f"{' and '.join(chosen)} are separate benchmarks: give one")
    if args.diagnosis:
        result = run_diagnosis_grid(bearing)
        if not args.json:
            print(table(result))
            print("wrong calls:", "; ".join(result["wrong"]) or "none")
            return 0
        print(json.dumps(result))
        return 0
    calibrator = calibrator_from_args(args)
    if args.carry:
        result = run_carry(bearing, calibrator)
    elif args.healthy:
        result = run_healthy(bearing, calibrator)
    elif args.grid:
        result = run_grid(bearing, calibrator, cage_slip=args.cage_slip,
                          defect_width_mm=args.defect_width_mm,
                          record_noise_rms=args.record_noise_rms)
    else:
        result = run_update_bench(bearing, calibrator, args.updates)
    if args.json:
        print(json.dumps(result))
    elif args.carry:
        for name in ("without_baseline", "issue_case", "with_baseline", "with_baseline_race",
                     "carry_points_without_baseline"):
            print(f"{name:30s} " + ", ".join(f"{k} {v:.3g}" for k, v in result[name].items()))
        for line in result["baselines_refused"]:
            print(f"baseline refused: {line}")
    else:
        for key, value in result.items():
            print(f"{key:28s} {value:.4g}" if isinstance(value, float) else f"{key:28s} {value}")
    return 0
