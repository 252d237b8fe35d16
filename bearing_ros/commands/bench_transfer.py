"""``bearing-ros bench-transfer SPEC.yaml --real DIR...``: make the spec's dataset (on Dask, as
``bearing-ros dataset`` does), train the reference classifier of
:mod:`bearing_ros.bench.transfer` on its simulated records only, and call every window of the
real folders' records (each folder a ``manifest.csv`` as in the shared data): per folder a
confusion table (true condition x call) and the accuracy over normal, outer and inner windows.
The report states what the classifier saw: the rig files, the ranges drawn, the number of
records, and that no real record was used in training."""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench-transfer", help="train on a simulated dataset, test on real "
                       "records (needs the ml extra)")
    p.add_argument("spec", type=Path, metavar="SPEC.yaml", help="the dataset spec trained on")
    p.add_argument("--real", type=Path, nargs="+", required=True, metavar="DIR",
                   help="folders of real records, each with a manifest.csv")
    p.add_argument("--exclude", action="append", default=[], metavar="RECORD",
                   help="leave out a real record (its name, or FOLDER:NAME; repeatable)")
    p.add_argument("-o", "--output", type=Path, metavar="DIR",
                   help="keep the dataset here (made or, when it holds this dataset, verified "
                        "and reused; default: a temporary folder, removed)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local cluster size (default: one single-threaded worker per core)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..bench import transfer
    from ..dataset import open as open_dataset
    from ..dataset.engine import build
    from ..dataset.layout import describe
    from ..dataset.spec import QUANTITIES, load_spec
    from ..physics.bearing import get_bearing

    transfer.require_sklearn()
    spec = load_spec(args.spec)
    transfer.check_rate(spec.fs_hz)
    for folder in args.real:  # every folder read and checked before any work
        transfer.tested_records(folder, args.exclude)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="bench-transfer-") as tmp:
        out = args.output or Path(tmp) / "dataset"
        made = build(spec, out, workers=args.workers, resume=True)
        t1 = time.perf_counter()
        training = transfer.training_set(open_dataset(out), get_bearing(spec.bearing))
    model = transfer.fit(training)
    t2 = time.perf_counter()
    results = transfer.run_folders(model, args.real, spec.duration_s, args.exclude)
    t3 = time.perf_counter()
    varied = {q: describe(spec, q) for q in QUANTITIES
              if q in spec.grid or spec.draws[q].kind != "fixed"}
    if spec.profiles:
        varied["defect_profile"] = "one of " + ", ".join(spec.profiles)
    seen = {"spec": str(args.spec), "records": int(training.labels.size),
            "conditions": list(spec.conditions), "bearing": spec.bearing,
            "rigs": training.rigs or {"(none: the paper's rig)": int(training.labels.size)},
            "ranges": varied, "duration_s": spec.duration_s, "fs_hz": spec.fs_hz,
            "real_records_in_training": 0, "features": list(transfer.FEATURES),
            "monitor_calls_on_training": transfer.simulated_calls(training),
            "analysis_fs_hz": transfer.ANALYSIS_FS_HZ,
            "classifier": f"StandardScaler + RandomForestClassifier({transfer.TREES} trees, "
                          f"random_state {transfer.RANDOM_STATE})"}
    timing = {"dataset_s": t1 - t0, "dataset_records_per_s": made.records_per_s,
              "train_s": t2 - t1, "test_s": t3 - t2}
    if args.json:
        print(json.dumps({"trained_on": seen, "folders": transfer.as_json(results),
                          "seconds": timing}))
        return 0
    rigs = ", ".join(f"{k} ({v} records)" for k, v in seen["rigs"].items())
    print(f"trained on {seen['records']} simulated records of {args.spec} only (no real record "
          f"used in training): bearing {spec.bearing}, conditions "
          f"{', '.join(spec.conditions)}, {spec.duration_s:g} s at {spec.fs_hz:g} Hz")
    print(f"rigs: {rigs}")
    print("ranges: " + ("; ".join(f"{q} {d}" for q, d in varied.items()) or "none"))
    print(f"classifier: {seen['classifier']} on {len(transfer.FEATURES)} features of "
          f"{spec.duration_s:g} s windows at {transfer.ANALYSIS_FS_HZ:g} Hz")
    print("the monitor's own call on the simulated records: " + "; ".join(
        f"{label} " + ", ".join(f"{n} {c}" for c, n in calls.items() if n)
        for label, calls in seen["monitor_calls_on_training"].items()))
    for r in results:
        print(f"\n{r.folder}: {r.windows} windows of {r.records} records")
        for line in transfer.table_lines(r):
            print(f"  {line}")
    print(f"\n({timing['dataset_s']:.0f} s dataset, {timing['train_s']:.0f} s features and "
          f"training, {timing['test_s']:.0f} s testing)", file=sys.stderr)
    return 0
