"""``bearing-ros bench``: speed and accuracy of the compiled integrator
(:mod:`bearing_ros.bench.integrator` says what is measured)."""

from __future__ import annotations

import argparse
import json

from .common import add_structure_argument, rig_from_args


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="integrator speed and accuracy (one JSON object); about 30 s",
                       description="Speed and accuracy of the compiled integrator, measured side "
                                   "by side in one run. Takes about 30 s on a quiet 2-core "
                                   "machine (longer under load).")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_structure_argument(p, "a rig whose sources and chain are measured beside the plain "
                           "model (rtf_rig_*, rig_rtf_ratio_*; default: none)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..bench.integrator import measure  # numba, scipy only when run

    result = measure(rig_from_args(args) if args.structure_file else None)
    if args.json:
        print(json.dumps(result))
        return 0
    for key, value in result.items():
        print(f"{key:<20} {value:.4g}")
    return 0
