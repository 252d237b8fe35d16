"""``bearing-ros info``: geometry, fault frequencies, contact stiffness and clearance classes."""

from __future__ import annotations

import argparse
import json

from .common import add_bearing_arguments, add_operating_arguments, bearing_from_args


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("info", help="bearing geometry, fault frequencies, stiffness, ISO classes")
    add_bearing_arguments(p)
    add_operating_arguments(p, "rpm", "defect_width_mm", "defect_depth_mm")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..physics.bearing import clearance_table, defect_depth, fault_frequencies
    from ..physics.hertz import ball_stiffness

    bearing = bearing_from_args(args)
    freqs = fault_frequencies(bearing, args.rpm)
    info = {
        "bearing": bearing.as_dict_mm(),
        "rpm": args.rpm,
        **freqs.as_dict(),
        "stiffness_n_per_m1_5": ball_stiffness(bearing),
        "defect_width_mm": args.defect_width_mm,
        "defect_depth_um": defect_depth(bearing.ball_diameter, args.defect_width_mm * 1e-3,
                                        args.defect_depth_mm * 1e-3) * 1e6,
        "clearance_classes_um": {c: list(r) for c, r in clearance_table(bearing.bore).items()},
    }
    if args.json:
        print(json.dumps(info))
        return 0
    g = info["bearing"]
    print(f"bearing {g['name']}: {g['balls']} balls, ball {g['ball_diameter_mm']:.3f} mm, "
          f"pitch {g['pitch_diameter_mm']:.3f} mm, contact angle {g['contact_angle_deg']:g} deg, "
          f"bore {g['bore_mm']:g} mm")
    print(f"at {args.rpm:g} rpm:")
    for key, label in (("fr_hz", "shaft"), ("ftf_hz", "cage (FTF)"), ("bpfo_hz", "BPFO"),
                       ("bpfi_hz", "BPFI"), ("bsf_hz", "BSF")):
        print(f"  {label:<11} {info[key]:10.2f} Hz")
    print(f"contact stiffness K   {info['stiffness_n_per_m1_5']:.4g} N/m^1.5")
    print(f"defect depth          {info['defect_depth_um']:.2f} um "
          f"(W = {args.defect_width_mm:g} mm, spall {args.defect_depth_mm:g} mm)")
    print("ISO radial internal clearance, um:")
    for c, (low, high) in info["clearance_classes_um"].items():
        print(f"  {c:<3} {low:5g} - {high:g}")
    return 0
