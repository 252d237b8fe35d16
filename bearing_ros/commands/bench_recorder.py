"""``bearing-ros bench-recorder``: the recorder's memory and output over a long recording, or
its chunk compressions on vibration data (:mod:`bearing_ros.bench.recorder` says what is
measured)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..nodes import loopback_env


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench-recorder", help="recorder memory growth over a long recording "
                                              "(target < 5 MB/h; 1 h and a 1 min warm-up by "
                                              "default); --compression: chunk compression "
                                              "ratios")
    p.add_argument("--duration-s", type=float, default=3600.0,
                   help="recording time measured after the warm-up, s (default 3600)")
    p.add_argument("--warmup-s", type=float, default=60.0,
                   help="recording time before the baseline memory reading, s (default 60)")
    p.add_argument("--sample-s", type=float, default=10.0,
                   help="time between memory readings, s (default 10)")
    p.add_argument("-o", "--output", type=Path,
                   help="bag folder to write and keep (default: a temporary one, removed)")
    p.add_argument("--ros-args", dest="recorder_args", nargs=argparse.REMAINDER, default=[],
                   help="recorder parameters, e.g. --ros-args -p compression:=zstd")
    p.add_argument("--compression", action="store_true",
                   help="instead: ratio and speed of each chunk compression on vibration data")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..bench.recorder import compression_table, soak  # numba

    if args.compression:
        rows = compression_table()
        if args.json:
            print(json.dumps({"compression": rows}))
        else:
            for row in rows:
                print("  ".join(f"{k} {v}" for k, v in row.items()))
        return 0
    if args.duration_s <= 0 or args.warmup_s < 0 or args.sample_s <= 0:
        raise ValueError("--duration-s and --sample-s must be positive, --warmup-s not negative")
    if args.output is not None and args.output.exists():
        raise ValueError(f"{args.output} exists; give a new bag folder name")
    for note in loopback_env():
        print(f"bench-recorder: {note}", file=sys.stderr)

    def progress(sample: dict) -> None:
        if not args.json:
            print(f"t {sample['t_s']:7.0f} s  rss {sample['rss_mib']:7.2f} MiB  "
                  f"bag {sample['bag_mb']:9.1f} MB", flush=True)

    result = soak(args.duration_s, args.warmup_s, args.sample_s, args.output,
                  tuple(args.recorder_args), progress)
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            if key != "samples":
                print(f"{key:26s} {value}")
    return 0 if result["recorder_exit"] == 0 else 1
