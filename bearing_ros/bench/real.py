"""Fault calls on folders of labelled real records (``bearing-ros bench-real``).

Every record of each folder's manifest (:mod:`bearing_ros.io.labelled`) is judged whole by its
fault lines alone (:func:`~bearing_ros.analysis.diagnostics.analyze`, as ``bearing-ros analyze
--no-model`` does: the clearance model needs the rig, which a folder does not describe), at the
stated speed and at the stated speed off by each factor of ``offsets`` (a motor's slip, a
drive's setpoint). With ``model``, also as the monitor judges by default
(:func:`~bearing_ros.analysis.estimator.assess_record` at the stated speed, on the paper's rig
at the default load, samples in m/s^2): its fault call keeps the lines' call unless the healthy
model explains an outer-race one (varying compliance); records whose ``units`` are not ``g`` or
``m/s^2`` are not judged so. The calls are tabled per folder, rig, role and condition:

- **right**: the condition's call (``normal``: ``none``); **false alarms**: fault calls
  (``outer``, ``inner``, ``ball``) on normal records;
- per offset, **kept**: the call made at the stated speed; **other fault**: a fault call that
  is not the stated speed's call (the one thing a wrong speed must never cause).

A record that cannot be read or judged is a problem naming its file; the others still count.
Nothing here is simulated or tuned: the records are judged as a user's would be.
"""

from __future__ import annotations

import functools
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Sequence, TypeVar

from ..analysis.decision import FAULT_CALLS, FAULTS, RIGHT_CALL
from ..analysis.diagnostics import analyze
from ..io.labelled import ROLES, LabelledRecord, RowProblem, read_folder
from ..io.records import UNITS

T = TypeVar("T")
R = TypeVar("R")
STATED = "stated"
MODEL = "model"
"""The key of the call with the model (at the stated speed)."""


def offset_name(factor: float) -> str:
    """``+3%`` for 1.03, ``-3%`` for 0.97."""
    return f"{100 * (factor - 1):+g}%"


@dataclass(frozen=True)
class Call:
    """What a record was called at one speed: the fault, its confidence (0-1), the speed factor
    the monitor used over the one it was given, and its input check."""

    fault: str
    confidence: float
    speed_factor: float
    inputs: str


@dataclass(frozen=True)
class Judged:
    """One record's calls (``stated`` and each offset's name) and the time to judge it at every
    speed, s; ``error`` where it could not be read or judged."""

    record: LabelledRecord
    calls: dict[str, Call] = field(default_factory=dict)
    seconds: float = 0.0
    error: str = ""


@dataclass(frozen=True)
class ModelSettings:
    """Where the model's calibration comes from, as ``--calibration-cache``, ``--surface`` and
    ``--exact-rig`` give it (:func:`~bearing_ros.analysis.calibration.open_calibrator`)."""

    cache: str = ""
    surface: str = ""
    exact_rig: bool = False


@functools.lru_cache(maxsize=None)
def _calibrator(model: ModelSettings):  # one per process and settings
    from ..analysis.calibration import open_calibrator
    return open_calibrator(model.cache, model.surface, model.exact_rig)


def judge(record: LabelledRecord, offsets: Sequence[float] = (),
          model: ModelSettings | None = None) -> Judged:
    """``record`` judged at its stated speed and at each factor of ``offsets`` on it, and with
    the model unless ``model`` is None."""
    t0 = time.perf_counter()
    try:
        x = record.samples()
        calls = {}
        for name, factor in [(STATED, 1.0)] + [(offset_name(f), f) for f in offsets]:
            d = analyze(x, record.fs_hz, record.bearing, record.rpm * factor).decision
            calls[name] = Call(d.fault, d.confidence, d.speed_factor, d.inputs)
        if model is not None and record.units in UNITS:
            from ..analysis.estimator import assess_record
            a, rep = assess_record(x * UNITS[record.units], record.fs_hz, record.bearing,
                                   record.rpm, calibrator=_calibrator(model))
            calls[MODEL] = Call(rep.fault, rep.fault_confidence, a.decision.speed_factor,
                                a.decision.inputs)
    except (ValueError, OSError) as exc:
        return Judged(record, error=str(exc))
    return Judged(record, calls, time.perf_counter() - t0)


def process_map(fn: Callable[[T], R], items: Sequence[T], workers: int) -> list[R]:
    """``[fn(i) for i in items]``, on ``workers`` processes when there are more than one (and
    more than one item)."""
    if workers > 1 and len(items) > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            return list(pool.map(fn, items, chunksize=1))
    return [fn(i) for i in items]


def _judge_args(args: tuple[LabelledRecord, tuple[float, ...], ModelSettings | None]
                ) -> Judged:
    return judge(*args)


def judge_folders(folders: Iterable[str | Path], offsets: Sequence[float] = (),
                  exclude: Iterable[str] = (), workers: int = 1,
                  model: ModelSettings | None = None) -> tuple[list[Judged], list[RowProblem]]:
    """Every record of every folder judged (excluded ones are read but not judged; with the
    model unless ``model`` is None, see :func:`judge`), on ``workers`` processes, and the
    manifest rows that could not be read.

    Raises:
        ValueError: for a folder without a readable manifest.
    """
    records: list[LabelledRecord] = []
    problems: list[RowProblem] = []
    for folder in folders:
        recs, probs = read_folder(folder, exclude)
        records += recs
        problems += probs
    todo = [(r, tuple(offsets), model) for r in records if r.role != "excluded"]
    judged = process_map(_judge_args, todo, workers)
    judged += [Judged(r) for r in records if r.role == "excluded"]
    return judged, problems


def tables(judged: Sequence[Judged], roles: Sequence[str] = ("target",), call: str = STATED
           ) -> list[dict]:
    """One row per folder, rig, role and condition of the judged records of ``roles`` (that
    have the call ``call``: ``stated``, or ``model``): the count, each call's count, right,
    accuracy, false alarms (normal records), per offset kept (the stated speed's call) and other
    fault, and the mean time per record (s)."""
    groups: dict[tuple[str, str, str, str], list[Judged]] = {}
    for j in judged:
        r = j.record
        if r.role in roles and call in j.calls:
            groups.setdefault((r.folder, r.rig, r.role, r.condition), []).append(j)
    order = {c: i for i, c in enumerate((*ROLES, *RIGHT_CALL))}
    rows = []
    for (folder, rig, role, condition), js in sorted(
            groups.items(), key=lambda kv: (kv[0][0], kv[0][1], order[kv[0][2]], order[kv[0][3]])):
        counts = Counter(j.calls[call].fault for j in js)
        right = counts[RIGHT_CALL[condition]]
        offsets = [k for k in js[0].calls if k not in (STATED, MODEL)] if call == STATED else []
        rows.append({
            "folder": folder, "rig": rig, "role": role, "condition": condition, "n": len(js),
            "calls": {c: counts[c] for c in FAULTS}, "right": right,
            "accuracy": right / len(js),
            "false_alarms": sum(counts[c] for c in FAULT_CALLS) if condition == "normal" else 0,
            "kept": {k: sum(j.calls[k].fault == j.calls[STATED].fault for j in js)
                     for k in offsets},
            "other_fault": {k: sum(j.calls[k].fault in FAULT_CALLS
                                   and j.calls[k].fault != j.calls[STATED].fault for j in js)
                            for k in offsets},
            "s_per_record": sum(j.seconds for j in js) / len(js)})
    return rows


def report(judged: Sequence[Judged], problems: Sequence[RowProblem], offsets: Sequence[float],
           channel_policy: str) -> dict:
    """The whole bench as one JSON-able dict: the tables, every record's calls, the problems."""
    roles = ("target",) if channel_policy == "faulted" else ("target", "cross")
    return {
        "offsets": [offset_name(f) for f in offsets], "channel_policy": channel_policy,
        "tables": tables(judged, roles),
        "model_tables": tables(judged, roles, MODEL),
        "records": [{"key": j.record.key, "file": str(j.record.path), "role": j.record.role,
                     "condition": j.record.condition,
                     "calls": {k: vars(c) for k, c in j.calls.items()},
                     "seconds": j.seconds, "error": j.error} for j in judged],
        "excluded": [j.record.key for j in judged if j.record.role == "excluded"],
        "problems": [str(p) for p in problems]
                    + [f"{j.record.path}: {j.error}" for j in judged if j.error],
    }


def _table_text(rows: list[dict], offs: list[str]) -> list[str]:
    head = (f"{'folder':<10} {'rig':<10} {'role':<7} {'condition':<9} {'n':>4} "
            + " ".join(f"{c:>7}" for c in FAULTS) + f" {'right':>7}"
            + "".join(f" {'kept ' + o:>10} {'other ' + o:>10}" for o in offs) + f" {'s/rec':>6}")
    lines = [head]
    for t in rows:
        lines.append(
            f"{t['folder']:<10} {t['rig']:<10} {t['role']:<7} {t['condition']:<9} {t['n']:>4} "
            + " ".join(f"{t['calls'][c]:>7}" for c in FAULTS)
            + f" {100 * t['accuracy']:>6.0f}%"
            + "".join(f" {t['kept'][o]:>10} {t['other_fault'][o]:>10}" for o in offs)
            + f" {t['s_per_record']:>6.2f}")
    alarms = sum(t["false_alarms"] for t in rows)
    normal = sum(t["n"] for t in rows if t["condition"] == "normal")
    lines.append(f"false alarms on normal records: {alarms} of {normal}")
    return lines


def text(rep: dict) -> str:
    """The report's tables (the lines' calls; the model's, where judged), its exclusions and its
    problems as text."""
    lines = _table_text(rep["tables"], rep["offsets"])
    if rep["model_tables"]:
        lines += ["with the model (at the stated speed):"] + _table_text(rep["model_tables"], [])
    if rep.get("holdout"):
        from .holdout import holdout_text
        lines += ["leave one rig out:"] + holdout_text(rep["holdout"])
    if rep["excluded"]:
        lines.append(f"excluded: {', '.join(rep['excluded'])}")
    lines += [f"problem: {p}" for p in rep["problems"]]
    return "\n".join(lines)
