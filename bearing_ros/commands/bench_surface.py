"""``bearing-ros bench-surface``: building a calibration surface against the bare batch
integrator, and with 1 up to N Dask workers, in one run (:mod:`bearing_ros.bench.surface` says
what is measured)."""

from __future__ import annotations

import argparse
import json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench-surface", help="a calibration surface's build against the bare "
                                             "batch integrator, with 1 to N Dask workers "
                                             "(4 nodes, 2048 records; about 3 min on 2 cores)",
                       description="Times the bare batch integrator on the records of a "
                                   "4-node surface, then bearing-ros calibrate's build of it on "
                                   "local clusters of 1 up to --workers processes, and prints "
                                   "records per second, their ratio (target <= 1.5) and the "
                                   "scaling (docs/monitor.md, 'Surfaces').")
    p.add_argument("--workers", type=int, default=2, metavar="N",
                   help="the most worker processes (default %(default)s)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..bench.surface import measure, text

    result = measure(args.workers)
    print(json.dumps(result) if args.json else text(result))
    return 0
