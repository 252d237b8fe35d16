"""``bearing-ros bench-pairs``: how many simulator + monitor pairs run in real time here
(:mod:`bearing_ros.bench.pairs` says what is measured)."""

from __future__ import annotations

import argparse
import json
import os
import sys

from ..nodes import loopback_env


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench-pairs", help="how many simulator+monitor pairs run in real time; "
                                            "about 3 min with the defaults",
                       description="Starts N namespaced simulator + monitor process pairs for "
                                   "each count in --pairs and measures them for --duration-s. "
                                   "Takes about --duration-s plus 20 s per count (start-up and "
                                   "catching up; more when the calibration cache is cold): "
                                   "about 3 min with the defaults.")
    p.add_argument("--pairs", default="4,8,10,12",
                   help="comma-separated pair counts to try, ascending (default 4,8,10,12)")
    p.add_argument("--duration-s", type=float, default=20.0,
                   help="measuring time per count, s (default 20)")
    p.add_argument("--stop-at-first-failure", action="store_true",
                   help="do not try larger counts once one is not sustained")
    p.add_argument("--json", action="store_true", help="print one JSON object at the end")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..bench.pairs import defaults, measure, prewarm

    try:
        counts = [int(x) for x in args.pairs.split(",")]
    except ValueError:
        raise ValueError(f"--pairs must be comma-separated integers, got {args.pairs!r}") from None
    if not counts or min(counts) < 1 or counts != sorted(counts):
        raise ValueError("--pairs must be ascending positive integers")
    if args.duration_s <= 0:
        raise ValueError("--duration-s must be positive")
    for note in loopback_env():
        print(f"bench-pairs: {note}", file=sys.stderr)
    results = []
    for n in counts:
        prewarm()  # per count: a curve cached by older code would not be found
        result = measure(n, args.duration_s)
        results.append(result)
        if not args.json:
            print(json.dumps(result), flush=True)
        if not result["sustained"] and args.stop_at_first_failure:
            break
    sustained = [r["pairs"] for r in results if r["sustained"]]
    d = defaults()
    summary = {"fs_hz": d["fs_hz"], "chunk_s": d["chunk_s"], "hop_s": d["hop_s"],
               "duration_s": args.duration_s,
               "cpus": os.cpu_count(), "max_pairs_sustained": max(sustained, default=0),
               "results": results}
    print(json.dumps(summary) if args.json else
          f"bench-pairs: {summary['max_pairs_sustained']} pairs sustained in real time")
    return 0
