"""``bearing-ros log VERB``: look into recordings and repair them.

- ``log info BAG_OR_FILE [--json]``: files, topics, counts, duration and the gaps in each
  vibration stream's sample index, as ``ros2 bag info`` tells them, from one linear pass (so it
  describes a killed or damaged log as it is) (:mod:`bearing_ros.io.mcap.inspect`);
- ``log recover BROKEN -o FIXED``: a valid, indexed copy of a killed or truncated log, as
  ``mcap recover`` / ``ros2 bag reindex`` make (:mod:`bearing_ros.io.mcap.recover`);
- ``log plot BAG_OR_FILE -o PNG``: the stream replayed through the monitor's core, drawn over time
  (:mod:`bearing_ros.study.log_plot`).

Each verb is a ``add_<verb>(verbs)`` function that adds its parser and sets ``func``; a new verb
is one more such function in :data:`VERBS`.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

from ..io.mcap import COMPRESSIONS
from .common import add_calibration_arguments, calibrator_from_args, kept_baseline

if TYPE_CHECKING:  # the readers and the analysis load when a verb runs
    from ..analysis.offline import LogAnalysis
    from ..io.mcap.inspect import LogSummary
    from ..io.mcap.recover import Recovery


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("log", help="look into, repair or plot a recorded bag or MCAP file",
                       description="Look into recordings (bag folders or .mcap files), "
                                   "repair them, plot them.")
    verbs = p.add_subparsers(dest="verb", required=True, metavar="VERB")
    for add in VERBS:
        add(verbs)


def add_info(verbs: argparse._SubParsersAction) -> None:
    p = verbs.add_parser("info", help="topics, counts, duration, gaps (like ros2 bag info)")
    p.add_argument("log", type=Path, help="bag folder or .mcap file")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_info)


def add_recover(verbs: argparse._SubParsersAction) -> None:
    p = verbs.add_parser("recover", help="rebuild a valid, indexed log from a killed or "
                                         "truncated one (like mcap recover)")
    p.add_argument("log", type=Path, help="broken bag folder or .mcap file")
    p.add_argument("-o", "--output", type=Path, required=True,
                   help="new .mcap file, or bag folder (a name without .mcap)")
    p.add_argument("--compression", choices=tuple(COMPRESSIONS), default="none",
                   help="chunk compression of the output (default none)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_recover)


def add_plot(verbs: argparse._SubParsersAction) -> None:
    p = verbs.add_parser(
        "plot", help="clearance estimate, fault confidence, health and an envelope waterfall "
                     "over time, to a PNG",
        description="Replay a recorded vibration stream through the monitor's core (the updates "
                    "the live monitor gave) and draw, on one time axis: the clearance estimate "
                    "with its 95 % interval and the set value the stream's metadata states, the "
                    "fault confidence, the health level, and an envelope-spectrum waterfall "
                    "with the fault frequencies marked. Takes about as long as analyze on the "
                    "log: seconds with the calibration cached (after a demo), 5-20 s more per "
                    "operating point otherwise.")
    p.add_argument("log", type=Path, help="bag folder or .mcap file")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="PNG",
                   help="the figure to write")
    p.add_argument("--baseline", type=Path, metavar="KEPT.json",
                   help="a baseline the monitor kept (its baseline_file; the demo keeps its own "
                        "beside the recording): every window estimated relative to it")
    add_calibration_arguments(p)
    p.set_defaults(func=run_plot)


VERBS: tuple[Callable[[argparse._SubParsersAction], None], ...] = (add_info, add_recover,
                                                                    add_plot)


def _stamp(ns: int | None) -> str:
    if ns is None:
        return "-"
    return (time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(ns // 10**9))
            + f".{ns % 10**9 // 10**6:03d} ({ns // 10**9}.{ns % 10**9:09d})")


def _file_state(scan: Any) -> str:
    state = f"{scan.size / 1e6:.1f} MB, {scan.chunks} chunks"
    if scan.bad_chunks:
        state += f", {scan.bad_chunks} damaged (skipped)"
    if scan.footer and not scan.truncated:
        return state + ", closed"
    return state + (f", cut short: readable up to byte {scan.complete_bytes} of {scan.size}, "
                    "no summary")


DAMAGE_SHOWN = 5
"""Damaged chunks described one a line (the rest counted)."""


def damage_lines(scans: list[Any]) -> list[str]:
    """``NAME: chunk at byte N: why``, one line per damaged chunk (the first few)."""
    lines = [f"{scan.path.name}: {what}" for scan in scans for what in scan.damage]
    return lines[:DAMAGE_SHOWN] + ([f"... {len(lines) - DAMAGE_SHOWN} more"]
                                   if len(lines) > DAMAGE_SHOWN else [])


def info_dict(summary: LogSummary) -> dict[str, Any]:
    """``log info --json``: the summary as plain data."""
    return {
        "path": str(summary.path),
        "files": [{"path": str(f.path), "bytes": f.size, "chunks": f.chunks,
                   "bad_chunks": f.bad_chunks, "damage": f.damage,
                   "compression": sorted(f.compression),
                   "closed": f.footer and not f.truncated, "readable_bytes": f.complete_bytes}
                  for f in summary.files],
        "complete": summary.complete,
        "messages": summary.messages, "start_ns": summary.start_ns, "end_ns": summary.end_ns,
        "duration_s": summary.duration_s,
        "topics": {t.name: {"type": t.type_name, "count": t.count, "qos": t.qos}
                   for t in summary.topics.values()},
        "metadata_counts": summary.metadata_counts,
        "metadata_agrees": summary.metadata_agrees,
        "streams": {s.topic: {"chunks": s.chunks, "samples": s.samples, "fs_hz": s.fs_hz,
                              "malformed": s.malformed, "missing_samples": s.missing_samples,
                              "gaps": [{"first_sample": g.first_sample, "missing": g.missing,
                                        "log_time_ns": g.log_time_ns} for g in s.gaps]}
                    for s in summary.streams.values()},
    }


def info_text(summary: LogSummary) -> str:
    """``log info``: ``ros2 bag info``'s layout, with the file states and stream gaps."""
    files = summary.files
    rows = [("Files", [f"{f.path.name} ({_file_state(f)})" for f in files]),
            ("Bag size", [f"{sum(f.size for f in files) / 1e6:.1f} MB"]),
            ("Storage id", ["mcap"]),
            ("Chunk compression", [", ".join(sorted(c or "none" for f in files
                                                    for c in f.compression)) or "-"]),
            ("Duration", [f"{summary.duration_s:.3f} s"]),
            ("Start", [_stamp(summary.start_ns)]), ("End", [_stamp(summary.end_ns)]),
            ("Messages", [str(summary.messages)])]
    agrees = summary.metadata_agrees
    rows.append(("Metadata", ["none stored" if agrees is None else
                              "agrees with the messages found" if agrees else
                              f"says {sum(summary.metadata_counts.values())} messages, the files "
                              f"hold {summary.messages} (stale: log recover rebuilds it)"]))
    rows.append(("Topic information", [
        f"Topic: {t.name} | Type: {t.type_name} | Count: {t.count} | Serialization Format: cdr"
        + (f" | QoS: {t.qos}" if t.qos else "") for t in summary.topics.values()] or ["-"]))
    streams = []
    for s in summary.streams.values():
        span = f" ({s.samples / s.fs_hz:.3f} s at {s.fs_hz:g} Hz)" if s.fs_hz else ""
        line = f"{s.topic}: {s.chunks} chunks, {s.samples} samples{span}, "
        if not s.gaps:
            line += "no gaps"
        else:
            shown = ", ".join(f"{g.missing:+d} at sample {g.first_sample}" for g in s.gaps[:5])
            line += (f"{len(s.gaps)} gaps, {s.missing_samples} samples missing: {shown}"
                     + (" ..." if len(s.gaps) > 5 else ""))
        if s.malformed:
            line += f"; {s.malformed} malformed chunks"
        streams.append(line)
    rows.append(("Vibration streams", streams or ["-"]))
    if any(f.damage for f in files):
        rows.append(("Damaged chunks", damage_lines(files)))
    if not summary.complete:
        rows.append(("Note", [f"the log is incomplete: bearing-ros log recover {summary.path} "
                              "-o FIXED"]))
    width = max(len(name) for name, _ in rows) + 2
    return "\n".join(f"{(name + ':') if i == 0 else '':<{width}}{line}"
                     for name, lines in rows for i, line in enumerate(lines))


def run_info(args: argparse.Namespace) -> int:
    from ..io.mcap.inspect import summarize_log

    summary = summarize_log(args.log)
    print(json.dumps(info_dict(summary)) if args.json else info_text(summary))
    return 0


def recovery_text(result: Recovery) -> str:
    lines = [f"recovered {result.messages} messages from {result.source} into {result.output}"
             + (": " + ", ".join(f"{t} {n}" for t, n in result.topics.items())
                if result.topics else "")]
    for scan in result.scans:
        state = []
        if scan.bad_chunks:
            state.append(f"{scan.bad_chunks} damaged chunks skipped")
        if scan.truncated or not scan.footer:
            state.append(f"cut at byte {scan.complete_bytes} of {scan.size}")
        lines.append(f"  {scan.path.name}: {scan.chunks} chunks" +
                     (f", {', '.join(state)}" if state else ", complete"))
    lines += [f"  {line}" for line in damage_lines(result.scans)]
    if result.orphans:
        lines.append(f"  {result.orphans} messages skipped: their channel was lost")
    lines += [f"  {note}" for note in result.notes]
    return "\n".join(lines)


def run_recover(args: argparse.Namespace) -> int:
    from ..io.mcap import ChunkPolicy
    from ..io.mcap.recover import recover

    result = recover(args.log, args.output, ChunkPolicy(compression=args.compression),
                     overwrite=args.overwrite)
    if args.json:
        print(json.dumps({"source": str(result.source), "output": str(result.output),
                          "messages": result.messages, "topics": result.topics,
                          "orphans": result.orphans, "notes": result.notes,
                          "files": [{"path": str(s.path), "chunks": s.chunks,
                                     "bad_chunks": s.bad_chunks, "damage": s.damage,
                                     "closed": s.footer,
                                     "readable_bytes": s.complete_bytes, "bytes": s.size}
                                    for s in result.scans]}))
    else:
        print(recovery_text(result))
    return 0 if result.messages else 1


def plot_title(log: LogAnalysis, path: Path) -> str:
    """``NAME: 6206 at 1500 rpm, 1600 N, outer`` from the last update's facts and metadata."""
    f = log.updates[-1].facts
    condition = log.metas[-1][1].operating.get("condition") if log.metas else None
    return (f"{path.name}: {f.bearing.name} at {f.rpm:g} rpm, {f.load_n:g} N"
            + (f", {condition}" if condition else "") + f" ({len(log.updates)} updates)")


def run_plot(args: argparse.Namespace) -> int:
    if args.output.suffix.lower() != ".png":
        raise ValueError(f"-o {args.output}: the figure is a PNG; give NAME.png")
    from ..analysis.offline import Options, analyze_log

    baseline = None if args.baseline is None else kept_baseline(args.baseline)
    log = analyze_log(args.log, Options(), calibrator_from_args(args), baseline=baseline)
    from ..study.log_plot import log_figure  # matplotlib only when drawing

    log_figure(args.output, log, plot_title(log, args.log))
    print(f"wrote {args.output}: {len(log.updates)} updates over "
          f"{(log.updates[-1].stamp_ns - log.first_stamp_ns) / 1e9:.1f} s of {args.log}")
    return 0
