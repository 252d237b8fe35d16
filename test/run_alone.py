"""Run every collected test id alone, each in its own pytest process; report which fail.

A test must pass when run alone (``pytest test/x.py::test_y``), not only after the tests before
it in its file. This runs each id in a fresh process, at most ``--jobs`` at a time (default 2),
each slot with its own share of ``BEARING_ROS_TEST_DOMAINS`` so that parallel runs never meet::

    BEARING_ROS_TEST_DOMAINS=130-144 .venv/bin/python test/run_alone.py          # default tier
    BEARING_ROS_TEST_DOMAINS=130-144 .venv/bin/python test/run_alone.py -m ros   # ROS tests
    BEARING_ROS_TEST_DOMAINS=130-144 .venv/bin/python test/run_alone.py -m slow  # slow tests
    .venv/bin/python test/run_alone.py test/test_ros_nodes.py                    # one file

Prints one line per id (outcome, seconds) as they finish and, at the end, the failed ids with
the tail of their output. Exit status 1 if any id failed (or passed only as a skip: skipped ids
are listed, not counted as passing).
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from queue import Queue

from rosproc import DOMAINS_VAR, domain_range

REPO = Path(__file__).resolve().parents[1]


def collect(marker: str, paths: list[str]) -> list[str]:
    out = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-m", marker,
                          *paths], cwd=REPO, capture_output=True, text=True, check=True).stdout
    return [line for line in out.splitlines() if "::" in line]


def domain_slots(jobs: int) -> list[str]:
    """``BEARING_ROS_TEST_DOMAINS`` split into ``jobs`` ranges that do not overlap."""
    low, high = domain_range()
    size = (high - low + 1) // jobs
    if size < 1:
        raise SystemExit(f"{DOMAINS_VAR}={low}-{high} is too small for {jobs} jobs")
    return [f"{low + k * size}-{low + (k + 1) * size - 1}" for k in range(jobs)]


def outcome(returncode: int, output: str) -> str:
    if returncode == 0:
        last = output.strip().splitlines()[-1] if output.strip() else ""
        return "passed" if " passed" in last else "skipped" if "skipped" in last else "odd"
    return {1: "failed", 5: "not collected"}.get(returncode, f"exit {returncode}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("paths", nargs="*", help="test files or ids (default: the test paths)")
    parser.add_argument("-m", dest="marker", default="not slow and not ros",
                        help="marker expression, as pytest's -m (default: the default tier)")
    parser.add_argument("-j", "--jobs", type=int, default=2, help="processes at once (2)")
    parser.add_argument("--timeout", type=float, default=900.0, help="seconds per id (900)")
    args = parser.parse_args()
    ids = collect(args.marker, args.paths)
    slots: Queue[str] = Queue()
    for slot in domain_slots(args.jobs):
        slots.put(slot)
    print(f"{len(ids)} ids, {args.jobs} at a time", flush=True)

    def run(test_id: str) -> tuple[str, str, float, str]:
        domains = slots.get()
        start = time.monotonic()
        proc = subprocess.Popen([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                                 "-m", args.marker, test_id], cwd=REPO, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, start_new_session=True,
                                env={**os.environ, DOMAINS_VAR: domains})
        try:
            output = proc.communicate(timeout=args.timeout)[0]
            result = outcome(proc.returncode, output)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)  # pytest and the nodes it started
            output, result = proc.communicate()[0], "timeout"
        finally:
            slots.put(domains)
        seconds = time.monotonic() - start
        print(f"{result:>8} {seconds:6.1f} s  {test_id}", flush=True)
        return test_id, result, seconds, output

    with ThreadPoolExecutor(args.jobs) as pool:
        results = list(pool.map(run, ids))
    bad = [r for r in results if r[1] != "passed"]
    for test_id, result, _, output in bad:
        print(f"\n=== {result}: {test_id}\n" + "\n".join(output.splitlines()[-40:]))
    total = sum(r[2] for r in results)
    counts = [f"{sum(r[1] == k for r in bad)} {k}" for k in sorted({r[1] for r in bad})]
    print(f"\n{len(ids)} ids: " + ", ".join([f"{len(ids) - len(bad)} passed alone", *counts])
          + f" ({total:.0f} s of test processes)")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
