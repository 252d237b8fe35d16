"""Two source trees' benchmark figures, measured alternately in one run on one machine.

    python -m bearing_ros.bench.compare --base OTHER_TREE [--new DIR] [--rounds 3] \
        [--command "bench --json"] [--json]

``--base`` (required) is the other checkout of the package, e.g. a ``git worktree add`` of the
commit to compare against: the directory that holds its ``bearing_ros/cli.py``.

Runs ``python -m bearing_ros.cli <command>`` (a command that prints one JSON object of figures
as its last line) with ``PYTHONPATH`` set to each tree in turn, interleaved base, new, base,
new ... for ``--rounds`` rounds, so that whatever else loads the machine meets both trees alike;
then prints, per figure, each tree's median, the ratio of the medians new / base, the ratio
within each round (its spread shows the noise) and the load average before and after.

``--new`` defaults to the tree this module lives in. Any two checkouts of the package work (the
figures are matched by name; a figure only one tree reports is shown with no ratio). Each tree
keeps its own numba cache (in its ``__pycache__``); the benchmarks warm their kernels up before
timing, and ``--warmup N`` runs N untimed rounds first (a cold cache compiles there).
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

THIS_TREE = Path(__file__).resolve().parents[2]
"""The source tree this module belongs to (the default ``--new``)."""
_LAUNCH = ("import runpy, sys;"
           "sys.meta_path[:] = [f for f in sys.meta_path"
           " if not getattr(f, '__module__', '').startswith('__editable__')];"
           "sys.argv[0] = 'bearing_ros.cli';"
           "runpy.run_module('bearing_ros.cli', run_name='__main__', alter_sys=True)")
"""Runs ``bearing_ros.cli`` from ``PYTHONPATH`` alone: an editable install's import hook would
otherwise supply the installed tree's modules wherever the tree under test has none."""


def run_once(tree: Path, command: Sequence[str]) -> dict[str, float]:
    """The figures of one run of ``bearing_ros.cli <command>`` from ``tree``.

    Raises:
        RuntimeError: when the command fails or prints no JSON object last.
    """
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(tree)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    done = subprocess.run([sys.executable, "-c", _LAUNCH, *command], cwd=tree,
                          env=env, capture_output=True, text=True)
    lines = done.stdout.strip().splitlines()
    if done.returncode != 0 or not lines:
        raise RuntimeError(f"{tree}: {' '.join(command)} failed ({done.returncode}): "
                           f"{done.stderr.strip().splitlines()[-1:] or 'no output'}")
    try:
        figures = json.loads(lines[-1])
    except json.JSONDecodeError as err:
        raise RuntimeError(f"{tree}: the last line of output is not JSON: {lines[-1]!r}") from err
    return {k: float(v) for k, v in figures.items() if isinstance(v, (int, float))}


def compare(base: Path, new: Path, command: Sequence[str], rounds: int, warmup: int = 0,
            log=None) -> dict:
    """Run both trees alternately (base first in every round); medians and ratios per figure.

    Returns ``{"load_before", "load_after"}`` (1, 5, 15 min load averages) and ``"figures"``:
    name -> ``{"base": median, "new": median, "ratio": new / base or None, "paired": the ratios
    of the runs of each round, "base_runs", "new_runs"}``. ``log`` (a callable taking one line)
    is told about each run.
    """
    trees = {"base": Path(base).resolve(), "new": Path(new).resolve()}
    for tree in trees.values():
        if not (tree / "bearing_ros" / "cli.py").is_file():
            raise ValueError(f"{tree} is not a bearing_ros source tree (no bearing_ros/cli.py)")
    if rounds < 1 or warmup < 0:
        raise ValueError(f"rounds must be >= 1 and warmup >= 0, got {rounds}, {warmup}")
    load_before = os.getloadavg()
    runs: dict[str, list[dict[str, float]]] = {"base": [], "new": []}
    for r in range(warmup + rounds):
        for name, tree in trees.items():
            start = time.perf_counter()
            figures = run_once(tree, command)
            if log is not None:
                kind = "warm-up" if r < warmup else f"round {r - warmup + 1}/{rounds}"
                log(f"{kind} {name}: {time.perf_counter() - start:.0f} s, "
                    f"load {os.getloadavg()[0]:.2f}")
            if r >= warmup:
                runs[name].append(figures)
    names = list(dict.fromkeys(k for name in runs for run in runs[name] for k in run))
    table = {}
    for key in names:
        values = {name: [run[key] for run in runs[name] if key in run] for name in runs}
        medians = {name: statistics.median(v) if v else None for name, v in values.items()}
        ratio = None
        if medians["base"] and medians["new"] is not None:
            ratio = medians["new"] / medians["base"]
        paired = [n[key] / b[key] if b[key] else None
                  for b, n in zip(runs["base"], runs["new"]) if key in b and key in n]
        table[key] = {"base": medians["base"], "new": medians["new"], "ratio": ratio,
                      "paired": paired, "base_runs": values["base"], "new_runs": values["new"]}
    return {"base": str(trees["base"]), "new": str(trees["new"]), "command": list(command),
            "rounds": rounds, "load_before": load_before, "load_after": os.getloadavg(),
            "figures": table}


def _format(value: float | None) -> str:
    return "-" if value is None else f"{value:.4g}"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m bearing_ros.bench.compare",
        description="Run two source trees' benchmark alternately; print medians and ratios.")
    parser.add_argument("--base", required=True, type=Path, metavar="OTHER_TREE",
                        help="the source tree to compare against: another checkout of "
                             "bearing_ros (e.g. a git worktree of the base commit), the "
                             "directory holding its bearing_ros/cli.py")
    parser.add_argument("--new", type=Path, default=THIS_TREE,
                        help=f"the tree under test (default {THIS_TREE})")
    parser.add_argument("--rounds", type=int, default=3, help="timed runs of each tree (3)")
    parser.add_argument("--warmup", type=int, default=0, help="untimed runs of each first (0)")
    parser.add_argument("--command", default="bench --json",
                        help="bearing-ros subcommand and options (default 'bench --json')")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    try:
        result = compare(args.base, args.new, shlex.split(args.command), args.rounds,
                         args.warmup, log=lambda line: print(line, file=sys.stderr, flush=True))
    except (ValueError, RuntimeError) as err:
        print(f"compare: error: {err}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result))
        return 0
    load = lambda la: " ".join(f"{x:.2f}" for x in la)  # noqa: E731
    print(f"base {result['base']}\nnew  {result['new']}\n{args.rounds} rounds of "
          f"'{args.command}', interleaved; load average before {load(result['load_before'])}, "
          f"after {load(result['load_after'])}")
    print(f"{'figure':<22} {'base':>10} {'new':>10} {'new/base':>9}  per round")
    for key, row in result["figures"].items():
        ratio = "-" if row["ratio"] is None else f"{row['ratio']:.3f}"
        rounds = " ".join(f"{r:.3f}" for r in row["paired"] if r is not None)
        print(f"{key:<22} {_format(row['base']):>10} {_format(row['new']):>10} {ratio:>9}  "
              f"{rounds}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
