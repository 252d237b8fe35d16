"""``bearing-ros simulate``: sensor acceleration of one operating condition to ``.npz`` or
``.csv`` (written by :func:`bearing_ros.io.records.write_record`)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING

from ..defaults import FS_HZ
from .common import (add_bearing_arguments, add_limited_argument, add_operating_arguments,
                     add_structure_argument, bearing_from_args, operating_from_args,
                     rig_from_args)

if TYPE_CHECKING:
    from ..physics.speed import SpeedProfile


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("simulate", help="simulate sensor acceleration to .npz or .csv")
    add_bearing_arguments(p)
    add_operating_arguments(p)
    add_limited_argument(p, "duration_s", 2.0)
    add_limited_argument(p, "settle_s", 0.0)
    add_limited_argument(p, "fs_hz", FS_HZ, option="--fs", help_text="sample rate")
    add_limited_argument(p, "seed", help_text="seed of noise and cage slip (default and -1: "
                         "fresh entropy)")
    noise = p.add_mutually_exclusive_group()
    add_limited_argument(noise, "noise_rms", 0.0, help_text="white sensor noise, RMS (0: off)")
    noise.add_argument("--snr-db", type=float, default=None,
                       help="white sensor noise set by the signal-to-noise ratio, dB (the signal "
                            "is the noise-free RMS over both axes)")
    add_limited_argument(p, "cage_slip", 0.0, help_text="random cage slip per ball pass, "
                         "fraction of the ball-pass speed (0.01-0.02 typical; 0: off)")
    add_limited_argument(p, "defect_growth_mm_per_h", 0.0)
    p.add_argument("--rpm-profile", type=profile_argument, default=None, metavar="T:RPM,...",
                   help="varying shaft speed, linear between the knots T:RPM (s from the start, "
                        "settling included; rev/min, each in the --rpm range), constant before "
                        "the first and after the last, e.g. 0:900,4:1800; replaces --rpm (the "
                        "written operating rpm is the last knot's)")
    add_structure_argument(p, "the rig simulated (default: the paper's, gain 1)")
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="output .npz or .csv")
    p.set_defaults(func=run)


def profile_argument(text: str) -> SpeedProfile:
    """An argparse ``type``: :meth:`SpeedProfile.parse` with its one-line refusal."""
    from ..physics.speed import SpeedProfile

    try:
        return SpeedProfile.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def run(args: argparse.Namespace) -> int:
    # numba loads here, not at import (bearing-ros --help imports this module)
    import numpy as np

    from ..io.records import WRITE_SUFFIXES, write_record
    from ..physics.integrator import simulate
    from ..physics.model import make_model
    from ..physics.rig import noise_generator, sensor_output
    from ..physics.speed import SpeedProfile

    out = Path(args.output)
    if out.suffix.lower() not in WRITE_SUFFIXES:
        raise ValueError(f"output must end in {' or '.join(WRITE_SUFFIXES)}, got {out.name!r}")
    if args.snr_db is not None and not math.isfinite(args.snr_db):
        raise ValueError(f"--snr-db must be a finite number, got {args.snr_db}")
    profile = args.rpm_profile
    if profile is not None:
        args.rpm = profile.rpm[-1]
    operating = operating_from_args(args)
    rig = rig_from_args(args)
    model = make_model(bearing_from_args(args), operating, rig.structure)
    seed = None if args.seed is None or args.seed < 0 else args.seed
    options = dict(settle_s=args.settle_s, seed=seed, cage_slip=args.cage_slip,
                   rpm_profile=profile, defect_growth_mm_per_h=args.defect_growth_mm_per_h,
                   realism=rig.realism, sensor_gain=rig.sensor_gain)
    noise_rms, clean = args.noise_rms, None
    if args.snr_db is not None or rig.sensor_gain != 1.0:
        clean = simulate(model, args.duration_s, args.fs, **options)
    if args.snr_db is not None:
        noise_rms = float(np.sqrt(np.mean(clean**2))) / 10 ** (args.snr_db / 20)
    if rig.sensor_gain == 1.0:
        accel = simulate(model, args.duration_s, args.fs, noise_rms=noise_rms, **options)
    else:  # the gain acts on the acceleration, the noise comes after it
        accel = sensor_output(clean, rig.sensor_gain, noise_rms, noise_generator(seed))
    meta = {
        "fs_hz": args.fs,
        "units": {"accel": "m/s^2", "t": "s"},
        "channels": ["X_r''", "Y_r''"],
        "operating": operating.__dict__,
        "bearing": model.bearing.as_dict_mm(),
        "settle_s": args.settle_s,
        "noise_rms_m_s2": noise_rms,
        "snr_db": args.snr_db,
        "cage_slip": args.cage_slip,
        "seed": seed,
        "rpm_profile": None if profile is None else profile.as_text(),
        "defect_growth_mm_per_h": args.defect_growth_mm_per_h,
        "rig": rig.as_dict(),  # the truth of the simulation; analyze does not read it as a fact
    }
    settle = int(round(args.settle_s * args.fs))
    speed = (profile or SpeedProfile.constant(operating.rpm)).rpm_at(
        (settle + np.arange(accel.shape[1])) / args.fs)
    write_record(out, accel, args.fs, meta, speed_rpm=speed)
    print(f"wrote {accel.shape[1]} samples ({args.duration_s:g} s at {args.fs:g} Hz, "
          f"{args.condition}) to {out}")
    return 0
