"""``bearing-ros dataset``: a labelled dataset from a spec, on Dask (:mod:`bearing_ros.dataset`);
``--bench`` measures the engine against the bare batch integrator
(:mod:`bearing_ros.bench.dataset`).

A progress bar (records, records/s, ETA) on a terminal, a plain line per shard otherwise, both on
stderr; the summary on stdout. Every input is checked before any work starts.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import TextIO

BAR_WIDTH = 30


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("dataset", help="labelled dataset from a YAML spec, on Dask")
    p.add_argument("spec", nargs="?", type=Path, metavar="SPEC.yaml",
                   help="the dataset spec (see README, Datasets)")
    p.add_argument("-o", "--output", type=Path, metavar="DIR", help="dataset directory")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running Dask scheduler (tcp://host:8786); default: a local cluster")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local cluster size (default: one single-threaded worker per core)")
    p.add_argument("--resume", action="store_true",
                   help="finish a dataset in DIR: verify its shards, make the missing ones")
    p.add_argument("--dtype", default="float32", choices=("float32", "float64"),
                   help="of the signal columns (default float32)")
    p.add_argument("--retries", type=int, default=2, metavar="N",
                   help="further tries of a failed shard (default 2)")
    p.add_argument("--bench", action="store_true",
                   help="measure throughput and scaling against the bare batch integrator")
    p.add_argument("--bench-records", type=int, default=256, metavar="N",
                   help="records per configuration of --bench (default 256)")
    p.add_argument("--bench-memory-records", type=int, default=100_000, metavar="N",
                   help="--bench: the large run of the memory check (default 100000; 0 skips)")
    p.add_argument("--json", action="store_true", help="--bench: print one JSON object")
    p.set_defaults(func=run)


class ProgressLine:
    """A bar with records, records/s and ETA on a terminal; one line per shard otherwise
    (``label``: what is made, ``unit``: what a shard is called)."""

    def __init__(self, stream: TextIO | None = None, label: str = "dataset",
                 unit: str = "shard") -> None:
        self.stream = sys.stderr if stream is None else stream
        self.tty = self.stream.isatty()
        self.label, self.unit = label, unit

    def __call__(self, p) -> None:
        eta = "--" if math.isnan(p.eta_s) else f"{int(p.eta_s) // 60}:{int(p.eta_s) % 60:02d}"
        counts = (f"{p.records_done}/{p.records_total} records, {p.rate:.1f} records/s, "
                  f"ETA {eta}")
        if self.tty:
            filled = BAR_WIDTH * p.records_done // max(1, p.records_total)
            end = "\n" if p.shards_done == p.shards_total else ""
            bar = "#" * filled + "." * (BAR_WIDTH - filled)
            print(f"\r{self.label} [{bar}] {counts}  ", end=end, file=self.stream, flush=True)
        else:
            print(f"{self.label}: {self.unit} {p.shard} done ({p.shards_done}/{p.shards_total} "
                  f"{self.unit}s, {counts})", file=self.stream, flush=True)


def run(args: argparse.Namespace) -> int:
    if args.bench:
        return bench(args)
    if args.spec is None or args.output is None:
        raise ValueError("give SPEC.yaml and -o DIR (or --bench)")
    if args.retries < 0:
        raise ValueError(f"--retries must be non-negative, got {args.retries}")
    from ..dataset.engine import build  # Dask, pyarrow and numba only when run
    from ..dataset.spec import load_spec

    spec = load_spec(args.spec)
    try:
        result = build(spec, args.output, scheduler=args.scheduler, workers=args.workers,
                       resume=args.resume, dtype=args.dtype, retries=args.retries,
                       progress=ProgressLine())
    except KeyboardInterrupt:
        print(f"bearing-ros dataset: interrupted; finished shards are kept in {args.output}: "
              "run again with --resume to finish", file=sys.stderr)
        return 130
    for shard, reason in sorted(result.redone.items()):
        print(f"dataset: shard {shard} was made again ({reason})", file=sys.stderr)
    if result.unhashed:
        print(f"dataset: {result.unhashed} shards had no recorded SHA-256 (made before hashes "
              "were kept): kept on their identity, page checksums and lengths; their hashes are "
              "recorded now", file=sys.stderr)
    kept = result.shards - result.made_shards
    made = (f"{result.made_records} made in {result.seconds:.1f} s, "
            f"{result.records_per_s:.1f} records/s on {result.workers} workers"
            if result.made_shards else "nothing to make")
    print(f"{result.out_dir}: {result.records} records in {result.shards} shards ({made}"
          f"{f'; {kept} shards verified and kept' if kept else ''})")
    return 0


def bench(args: argparse.Namespace) -> int:
    from ..bench.dataset import measure  # Dask, numba only when run

    if args.bench_records < 16 or args.bench_memory_records < 0:
        raise ValueError("--bench-records must be at least 16, --bench-memory-records >= 0")
    result = measure(records=args.bench_records, memory_records=args.bench_memory_records)
    if args.json:
        print(json.dumps(result))
        return 0
    for key, value in result.items():
        print(f"{key:<40} {value:.4g}" if isinstance(value, float) else f"{key:<40} {value}")
    return 0
