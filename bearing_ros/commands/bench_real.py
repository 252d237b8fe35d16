"""``bearing-ros bench-real DIR...``: the fault call on folders of labelled real records
(:mod:`bearing_ros.bench.real` says what is measured)."""

from __future__ import annotations

import argparse
import json

from .common import add_calibration_arguments, add_pool_arguments


def _factor(text: str) -> float:
    """``3`` (per cent) as the factor 1.03, ``-3`` as 0.97."""
    try:
        pct = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a percentage: {text[:40]!r}") from None
    if not -50.0 < pct < 50.0 or pct == 0.0:
        raise argparse.ArgumentTypeError(f"a speed offset in per cent, non-zero, within "
                                         f"+/-50: {text[:40]!r}")
    return 1.0 + pct / 100.0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench-real", help="fault calls on folders of real records with a "
                                          "manifest.csv (confusion tables, false alarms, speed "
                                          "off by a few per cent); about 1 s per record",
                       description="Judges every record of each folder's manifest.csv by its "
                                   "fault lines (as analyze --no-model), at the stated speed "
                                   "and at each --rpm-off, and prints per folder, rig and "
                                   "condition the calls, the share right, the calls kept with "
                                   "the speed off and the other faults called then, and the "
                                   "time per record. A bad manifest row is reported by file "
                                   "and line; the other records still count. Layout: "
                                   "docs/monitor.md, 'Real records'.")
    p.add_argument("folders", nargs="+", metavar="DIR",
                   help="folders holding a manifest.csv and the records it names")
    p.add_argument("--channel-policy", choices=("faulted", "all"), default="faulted",
                   help="faulted (default): the faulted bearing's sensor only; all: also the "
                        "other bearing's sensor, as rows of their own (role cross)")
    p.add_argument("--rpm-off", type=_factor, action="append", default=[], metavar="PCT",
                   help="also judge each record with its stated speed off by PCT per cent "
                        "(repeatable: --rpm-off 3 --rpm-off -3)")
    p.add_argument("--exclude", action="append", default=[], metavar="RECORD",
                   help="leave out a record (its name, or FOLDER:NAME; repeatable)")
    p.add_argument("--holdout", action="store_true",
                   help="also leave one rig out: the constants chosen on real records (bands, "
                        "impact_depth, depth_ratio) chosen again on the other rigs' records and "
                        "applied to it (rigs: the manifest's rig column, else the folder)")
    p.add_argument("--model", action="store_true",
                   help="also judge each record as the monitor does by default (with the "
                        "paper rig's model: calibrates each operating point on first use, "
                        "cached; records whose units are not g or m/s^2 are left out)")
    add_calibration_arguments(p)
    add_pool_arguments(p, "judging records")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..bench.real import ModelSettings, judge_folders, report, text

    model = ModelSettings(args.calibration_cache, args.surface, args.exact_rig) \
        if args.model else None
    judged, problems = judge_folders(args.folders, args.rpm_off, args.exclude, args.workers,
                                     model)
    rep = report(judged, problems, args.rpm_off, args.channel_policy)
    if args.holdout:
        from ..bench.holdout import holdout

        rep["holdout"] = holdout([j.record for j in judged if not j.error], args.workers)
    print(json.dumps(rep) if args.json else text(rep))
    return 0
