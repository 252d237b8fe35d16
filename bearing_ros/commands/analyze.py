"""``bearing-ros analyze FILE``: fault, clearance, ISO class and health of a recorded signal.

Reads ``.npy`` (one 1-D array), ``.npz`` and ``.csv`` as written by ``bearing-ros simulate``
(``accel_m_s2`` / ``x_r_m_s2, y_r_m_s2`` with the JSON metadata giving sample rate, unit,
bearing, operating conditions, spall size and noise), ``.wav`` (integer PCM as a fraction of
full scale, then ``--scale``), and logs of the vibration stream, bag folders and ``.mcap`` files
(the monitor's own core over the whole log: the updates the live monitor gave). What the file
states is used; an option fills what it does not state, and an option that contradicts it is an
error naming both values (``--override-meta`` forces the option). Samples are converted to m/s^2
(``--units g`` for records in g, such as the CWRU data) before the analysis, whose calibration
is in m/s^2 (:mod:`bearing_ros.analysis.offline` does the work; this module parses and prints).
Integer samples (PCM WAV, integer arrays) are not taken for m/s^2: without ``--scale`` or
``--units`` only the fault lines are judged and the report says so. Any problem with the input
is one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from ..io.records import SUFFIXES, UNITS
from ..io.stream import CHANNELS
from ..limits import ANALYSED_RPM
from ..physics.model import Operating
from .common import (add_bearing_arguments, add_calibration_arguments, add_limited_argument,
                     add_structure_argument, bearing_from_args, calibrator_from_args,
                     kept_baseline, rig_from_args)

if TYPE_CHECKING:  # the analysis loads when the command runs
    from ..analysis.calibration import Baseline, Calibrator
    from ..analysis.diagnostics import Analysis
    from ..analysis.estimator import HealthReport
    from ..analysis.offline import Options, Settings
    from ..analysis.status import Update


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("analyze", help="fault, clearance and health of a recorded signal")
    p.add_argument("file", type=Path, help="signal file: " + ", ".join((*SUFFIXES, ".mcap"))
                   + ", or a bag folder")
    add_limited_argument(p, "record_fs_hz", option="--fs", help_text="sample rate; required "
                         "for .npy, .wav and a .csv without a time column or metadata")
    add_limited_argument(p, "rpm", limit=ANALYSED_RPM, help_text="shaft speed; required for "
                         ".npy, .csv and .wav unless the file states it (a .npz or .csv from "
                         "bearing-ros simulate and a log do)")
    add_bearing_arguments(p, default=None, default_text="from the file, else 6206")
    add_limited_argument(p, "load_n", help_text=f"radial load (default: from the file, else "
                         f"{Operating.load_n:g})")
    p.add_argument("--channel", choices=CHANNELS, default="y",
                   help="axis of a two-axis record (default y, the load direction)")
    p.add_argument("--units", choices=tuple(UNITS), default=None,
                   help="unit of the samples (default: from the file, else m/s^2)")
    p.add_argument("--scale", type=float, default=None,
                   help="m/s^2 (or --units) per unit of the samples, applied first: e.g. the "
                        "full scale of an integer PCM WAV (default 1). Integer samples (PCM WAV, "
                        "integer arrays) without --scale or --units have no physical scale: "
                        "fault lines only, no clearance")
    add_limited_argument(p, "noise_rms", help_text="sensor noise of the record, RMS (default: "
                         "from the file, else 0)")
    add_limited_argument(p, "defect_width_mm", help_text="spall width the fault curves assume "
                         f"(default: from the file, else {Operating.defect_width_mm:g})")
    add_limited_argument(p, "defect_depth_mm", help_text="spall depth the fault curves assume "
                         f"(default: from the file, else {Operating.defect_depth_mm:g})")
    add_structure_argument(p, "the rig assumed: its structure makes the curves, its sensor_gain "
                           "divides the samples (default: the paper's rig, gain 1)")
    p.add_argument("--override-meta", action="store_true",
                   help="use the options given where they contradict the file's own metadata "
                        "(default: such a contradiction is an error)")
    p.add_argument("--band", type=float, nargs=2, metavar=("LOW", "HIGH"),
                   help="fixed demodulation band, Hz (default: kurtogram with guard)")
    p.add_argument("--no-model", action="store_true",
                   help="fault lines only: no model calibration, no clearance (for a machine "
                        "the model does not describe)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (the report fields, line_fault, reasons, "
                        "model_fit; for a log also every update, the counters and notices)")
    p.add_argument("--plot", type=Path, metavar="PNG",
                   help="draw waveform, spectrum and envelope spectrum to this file")
    p.add_argument("--baseline", type=Path, metavar="BASE",
                   help="a record or log of the same rig at a known clearance "
                        "(--baseline-clearance-um or --baseline-iso-class; of a log, its first "
                        "window, as a live monitor marks it), or a baseline .json the monitor "
                        "kept (baseline_file): the clearance of FILE is estimated relative to it "
                        "(the rig's gain and transfer taken from it)")
    add_limited_argument(p, "clearance_um", option="--baseline-clearance-um",
                         help_text="the baseline's clearance, measured")
    p.add_argument("--baseline-iso-class", metavar="CLASS",
                   help="the baseline's ISO 5753-1 class (C2, CN, C3, C4, C5): its range assumed")
    add_calibration_arguments(p)
    p.set_defaults(func=run)


def origin_mark(settings: Settings, name: str) -> str:
    """`` (default: not in the file)`` for a fact that took the model's default, `` (WHERE)``
    for one inferred, ``""`` for one the file stated or the user gave."""
    from ..analysis.offline import DEFAULTED

    origin = settings.origin.get(name)
    if origin is None:
        return ""
    return " (default: not in the file)" if origin == DEFAULTED else f" ({origin})"


def speed_line(report: HealthReport, settings: Settings, tracked: bool) -> str:
    """The speed the lines were judged at, and where it came from."""
    rpm = report.features["shaft_hz_measured"] * 60
    if tracked:
        return f"speed      {rpm:.1f} rpm, the speed channel's mean (lines over shaft angle)"
    if report.inputs.startswith("contradicted"):
        return f"speed      {rpm:.1f} rpm as stated, which the signal contradicts"
    if report.inputs == "ok":
        return f"speed      {rpm:.1f} rpm from the shaft lines"
    if math.isclose(rpm, settings.rpm, rel_tol=1e-9):
        return (f"speed      {rpm:.1f} rpm as stated (no shaft line, and no fault comb stands "
                "out to measure it)")
    return f"speed      {rpm:.1f} rpm from the fault lines"


def text_report(report: HealthReport, settings: Settings, analysis: Analysis | None) -> str:
    from ..analysis.decision import FAULT_FAMILY
    from ..analysis.status import clearance_text

    f = report.features
    tracked = analysis is not None and analysis.order_tracked
    s, mark = settings, lambda name: origin_mark(settings, name)
    spall = (f"spall {s.defect_width_mm:g} x {s.defect_depth_mm:g} mm{mark('defect_width_mm')}"
             if mark("defect_width_mm") == mark("defect_depth_mm") else
             f"spall width {s.defect_width_mm:g} mm{mark('defect_width_mm')}, depth "
             f"{s.defect_depth_mm:g} mm{mark('defect_depth_mm')}")
    lines = [
        f"bearing {s.bearing.name}{mark('bearing')}, {s.rpm:g} rpm{mark('rpm')}, "
        f"{s.load_n:g} N{mark('load_n')}, fs {s.fs_hz:g} Hz",
        f"assumed    noise {s.noise_rms:g} m/s^2 RMS{mark('noise_rms')}, {spall}",
        speed_line(report, settings, tracked),
        f"fault      {report.fault} (confidence {report.fault_confidence:.2f}; lines alone: "
        f"{report.line_fault})",
        *([f"inputs     {report.inputs}"] if report.inputs.startswith("contradicted") else []),
        "clearance  " + (clearance_text(report, ", ISO ").removeprefix("clearance ")
                         if math.isfinite(report.clearance_um) else "no estimate"),
        *([f"spall      {report.spall_width_mm:.2f} mm [{report.spall_width_mm_low:.2f}, "
           f"{report.spall_width_mm_high:.2f}] (estimated with the clearance)"]
          if math.isfinite(report.spall_width_mm) else []),
        *([("weights    " + ", ".join(f"{k} {v:.2f}" for k, v in report.weights.items()))]
          if report.weights else []),
        f"health     {report.health}" + (f": {'; '.join(report.reasons)}" if report.reasons
                                         else ""),
        f"indicators rms {f['rms']:.4g} {settings.unit}, kurtosis {f['kurtosis']:.3g}, crest "
        f"factor {f['crest_factor']:.3g}, entropy {f['entropy']:.3f}, centroid "
        f"{f['centroid_hz']:.0f} Hz",
        f"envelope band {f['band_low_hz']:.0f}-{f['band_high_hz']:.0f} Hz"
        + (f" ({analysis.band_source})" if analysis else ""),
        f"line        amplitude ({settings.unit})^2   ratio",
    ]
    for name in ("fr", "ftf", "bpfo", "bpfo2", "bpfi", "bpfi2", "bpfi_sbl", "bpfi_sbu", "bsf",
                 "bsf2"):
        marker = " <" if name in FAULT_FAMILY.values() else ""
        lines.append(f"  {name:<9} {f[name + '_amp']:16.4g} {f[name + '_ratio']:9.1f}{marker}")
    lines.append("  < names a fault family ("
                 + ", ".join(f"{fault} {line}" for fault, line in FAULT_FAMILY.items())
                 + "); ratio: amplitude over the local background")
    return "\n".join(lines)


def options_from(args: argparse.Namespace) -> Options:
    """The :class:`~bearing_ros.analysis.offline.Options` of the command line."""
    from ..analysis.offline import Options

    return Options(bearing=bearing_from_args(args), fs_hz=args.fs, rpm=args.rpm,
                   load_n=args.load_n, noise_rms=args.noise_rms,
                   defect_width_mm=args.defect_width_mm, defect_depth_mm=args.defect_depth_mm,
                   channel=args.channel, units=args.units, scale=args.scale,
                   band_hz=tuple(args.band) if args.band else None,
                   use_model=not args.no_model, override_meta=args.override_meta,
                   rig=rig_from_args(args))


def _json_number(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def update_dict(update: Update) -> dict:
    """One update as JSON: the values the monitor's status carries (numbers as numbers)."""
    return {**update.text_values(),
            **{k: _json_number(v) for k, v in update.numeric_values().items()}}


def is_log(path: Path) -> bool:
    """A log of the stream (an ``.mcap`` file or a bag folder), not a record."""
    return path.suffix.lower() == ".mcap" or path.is_dir()


def baseline_from(args: argparse.Namespace, options: Options,
                  calibrator: Calibrator) -> Baseline | None:
    """The baseline of ``--baseline`` (a record or a log and its clearance, or a saved
    ``.json``; None without ``--baseline``).

    Raises:
        ValueError: for a clearance without a baseline or the other way round, both clearance
            options, a clearance with a saved baseline, an unreadable or broken file, or a
            baseline the model refuses (one line).
    """
    from ..analysis.offline import analyze_file, analyze_log

    given = [o for o, v in (("--baseline-clearance-um", args.baseline_clearance_um),
                            ("--baseline-iso-class", args.baseline_iso_class)) if v is not None]
    if args.baseline is None:
        if given:
            raise ValueError(f"{given[0]} needs --baseline")
        return None
    if args.baseline.suffix.lower() == ".json":  # kept by the monitor (its baseline_file)
        if given:
            raise ValueError(f"{given[0]}: a saved baseline ({args.baseline}) holds its "
                             "clearance")
        return kept_baseline(args.baseline)
    if len(given) != 1:
        raise ValueError("--baseline needs its clearance: --baseline-clearance-um or "
                         "--baseline-iso-class (one of them)")
    clearance = args.baseline_iso_class if args.baseline_clearance_um is None \
        else repr(args.baseline_clearance_um)  # an ISO class of the baseline file's bearing
    if is_log(args.baseline):  # its first judged window, as a live monitor marks it
        log = analyze_log(args.baseline, options, calibrator, baseline_clearance=clearance)
        if log.baseline is None:
            refused = [n for n in log.notices if n.startswith("baseline refused")]
            raise ValueError(f"{args.baseline}: "
                             + (refused[-1] if refused else "no window taken as the baseline"))
        return log.baseline
    try:
        report = analyze_file(args.baseline, options, calibrator,
                              baseline_clearance=clearance)[3]
    except ValueError as exc:  # named by its path, once
        text = str(exc)
        raise ValueError(text if text.startswith(str(args.baseline))
                         else f"{args.baseline}: {text}") from None
    return report.baseline


def run(args: argparse.Namespace) -> int:
    from ..analysis.offline import analyze_file, analyze_log

    options, calibrator = options_from(args), calibrator_from_args(args)
    baseline = baseline_from(args, options, calibrator)
    log = None
    if is_log(args.file):
        if not args.file.exists():
            raise ValueError(f"{args.file}: no such file")
        log = analyze_log(args.file, options, calibrator, baseline=baseline)
        x, settings, report, analysis = log.samples, log.settings, log.updates[-1].report, None
        last = log.updates[-1]  # as the monitor published it: the level after hysteresis
        report = replace(report, health=last.level,
                         reasons=((last.note,) if last.note else ()) + report.reasons)
    else:
        x, settings, analysis, report = analyze_file(args.file, options, calibrator,
                                                     baseline=baseline)
    if args.plot:
        from ..study.plots import report_figure  # matplotlib only when drawing

        report_figure(args.plot, x, settings, report, analysis)
    if args.json:
        out = report.to_dict()
        out.update(line_fault=report.line_fault, reasons=list(report.reasons),
                   model_fit=_json_number(report.model_fit), units=settings.unit,
                   baseline=baseline.describe() if baseline else None)
        if log is not None:
            out.update(updates=[update_dict(u) for u in log.updates], counters=log.counters,
                       notices=log.notices)
        print(json.dumps(out))
        return 0
    if log is not None:
        for u in log.updates:
            r = u.report
            print(f"sample {u.end_sample:>10}  {r.fault:<7} {r.fault_confidence:.2f}  "
                  f"clearance {r.clearance_um:6.1f} um [{r.clearance_um_low:6.1f}, "
                  f"{r.clearance_um_high:6.1f}]  {r.iso_class:<10} {u.level}")
        counted = {k: v for k, v in log.counters.items() if v}
        print("stream     " + ", ".join(f"{k} {v}" for k, v in counted.items()))
        for line in log.notices:
            print(f"note       {line}")
    if baseline is not None:
        print(f"baseline   {args.baseline}: {baseline.describe()}")
    print(text_report(report, settings, analysis))
    return 0
