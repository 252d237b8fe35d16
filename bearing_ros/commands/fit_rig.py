"""``bearing-ros fit-rig HEALTHY... -o RIG.yaml``: a rig file fitted on one or more healthy
records of the rig (:mod:`bearing_ros.analysis.rigfit`; several share the modes, e.g. one per
speed): the modes between the bearing and the sensor, the sensor's noise floor, the records'
tones and their quantisation step; what healthy records cannot fix is written into the file's
``not_identified`` and printed. The file is what ``simulate --structure-file`` and the simulator
node's ``structure_file`` take."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..io.records import SUFFIXES, UNITS
from ..io.stream import CHANNELS
from ..limits import LIMITS
from .common import (add_bearing_arguments, add_limited_argument, add_operating_arguments,
                     bearing_from_args, limited)


def register(sub: argparse._SubParsersAction) -> None:
    from ..physics.model import Operating  # the defaults (as add_operating_arguments reads them)

    p = sub.add_parser("fit-rig", help="fit a rig file (modes, noise, tones) to healthy "
                                        "records of a rig")
    p.add_argument("files", nargs="+", type=Path, metavar="file",
                   help="healthy record of the rig: " + ", ".join(SUFFIXES) + "; several (e.g. "
                        "one per speed) share the modes and the noise floor")
    add_limited_argument(p, "record_fs_hz", option="--fs", help_text="sample rate; required "
                         "for .npy, .wav and a .csv without a time column or metadata")
    add_bearing_arguments(p)
    p.add_argument("--rpm", type=limited(LIMITS["rpm"]), nargs="+", default=[Operating.rpm],
                   metavar="RPM", help=f"shaft speed of the records: one for all, or one per "
                   f"file; {LIMITS['rpm'].interval()} (default {Operating.rpm:g})")
    add_operating_arguments(p, "load_n", "clearance_um")
    p.add_argument("--channel", choices=CHANNELS, default="y",
                   help="axis of a two-axis record (default y, the load direction)")
    p.add_argument("--units", choices=tuple(UNITS), default=None,
                   help="unit of the samples (default: from the file, else m/s^2)")
    p.add_argument("--band", type=float, nargs=2, metavar=("LOW", "HIGH"), default=None,
                   help="band of the fit, Hz (default 100 Hz to the lower of 5 kHz and 0.42 of "
                        "the rate)")
    p.add_argument("--modes", type=int, default=None, metavar="N",
                   help="number of modes fitted (default 9)")
    p.add_argument("-o", "--output", required=True, type=Path, metavar="RIG.yaml",
                   help="the rig file written")
    p.add_argument("--json", action="store_true", help="print the fit as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import yaml

    from ..analysis.rigfit import N_MODES, Healthy, fit_rig, refusal
    from ..io.records import read_record, select_channel, to_si
    from ..physics.model import Operating, make_model

    if args.output.suffix.lower() not in (".yaml", ".yml"):
        raise ValueError(f"output must end in .yaml or .yml, got {args.output.name!r}")
    if len(args.rpm) not in (1, len(args.files)):
        raise ValueError(f"--rpm: give one speed for all the files or one per file ("
                         f"{len(args.files)}), got {len(args.rpm)}")
    if len({f.name for f in args.files}) < len(args.files):
        raise ValueError("a record is given twice")
    rpms = args.rpm * len(args.files) if len(args.rpm) == 1 else args.rpm
    bearing = bearing_from_args(args)
    records = []
    for path, rpm in zip(args.files, rpms):
        record = read_record(path)
        fs = args.fs or record.fs_hz
        if fs is None:
            raise ValueError(f"{path}: no sample rate; pass --fs")
        x = to_si(select_channel(record, args.channel, path), args.units or record.units, 1.0,
                  path)
        why = refusal(x, float(fs))
        if why is not None:
            raise ValueError(f"{path}: {why}")
        operating = Operating(rpm=rpm, load_n=args.load_n, clearance_um=args.clearance_um)
        records.append(Healthy(x, float(fs), make_model(bearing, operating)))
    one = len(records) == 1
    fitted_on = {"record": ", ".join(f.name for f in args.files), "channel": args.channel,
                 "rpm": rpms[0] if one else rpms, "load_n": args.load_n,
                 "clearance_um": args.clearance_um, "bearing": bearing.name}
    fit = fit_rig(records, band=None if args.band is None else tuple(args.band),
                  n_modes=args.modes or N_MODES, fitted_on=fitted_on)
    text = yaml.safe_dump(fit.rig.as_dict(), sort_keys=False)
    fitted = "one healthy record" if one else f"{len(records)} healthy records"
    args.output.write_text(f"# bearing-ros fit-rig: a rig fitted on {fitted}; read "
                           "not_identified\n" + text)
    summary = {
        "output": str(args.output), "work_fs_hz": fit.work_fs_hz, "fit_rms_db": fit.fit_rms_db,
        "modes": [{"f_hz": m.mode.f_hz, "zeta": m.mode.zeta,
                   "participation_m_s2_per_n": m.mode.participation_m_s2_per_n,
                   "sd_log": list(m.sd_log), "identified": m.identified} for m in fit.modes],
        "noise_m_s2_per_rthz": fit.rig.realism.daq.noise_m_s2_per_rthz,
        "tones": len(fit.rig.realism.tones), "not_identified": list(fit.rig.not_identified)}
    if args.json:
        print(json.dumps(summary, indent=1))
        return 0
    print(f"wrote {args.output}: {len(fit.modes)} modes, {summary['tones']} tones, noise "
          f"{summary['noise_m_s2_per_rthz']:.3g} m/s^2/sqrt(Hz); fit residual "
          f"{fit.fit_rms_db:.2f} dB RMS at {fit.work_fs_hz:g} Hz")
    for m in fit.modes:
        sd = ", ".join(f"{v:.2g}" for v in m.sd_log)
        print(f"  mode {m.mode.f_hz:8.1f} Hz  zeta {m.mode.zeta:.3f}  r "
              f"{m.mode.participation_m_s2_per_n:+.3g} (m/s^2)/N  sd log (f, zeta, |r|) {sd}"
              f"{'' if m.identified else '  NOT IDENTIFIED'}")
    print("not identified:")
    for line in fit.rig.not_identified:
        print(f"  - {line}")
    return 0
