"""Arguments shared by several subcommands.

Each helper imports the cores it needs when it is called, so that a command's parser loads only
what its own options need (``bearing-ros COMMAND --help`` stays quick; see :mod:`bearing_ros.cli`).
"""

from __future__ import annotations

import argparse
import os
from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

from ..cache import MEMORY_ONLY, default_cache_dir
from ..limits import LIMITS, Limit

if TYPE_CHECKING:
    from ..analysis.calibration import Baseline, Calibrator
    from ..physics.bearing import Bearing
    from ..physics.model import Operating
    from ..physics.rig import Rig


def limited(limit: Limit) -> Callable[[str], float]:
    """An argparse ``type``: a number inside ``limit`` (refused with the table's reason)."""
    def parse(text: str) -> float:
        try:
            value = int(text) if limit.integer else float(text)
        except ValueError:
            kind = "a whole number" if limit.integer else "a number"
            raise argparse.ArgumentTypeError(f"expected {kind}, got {text!r}") from None
        refusal = limit.refusal(value)
        if refusal:
            raise argparse.ArgumentTypeError(refusal)
        return value

    parse.__name__ = "number"  # argparse names the type in some messages
    return parse


def add_limited_argument(parser: argparse.ArgumentParser, name: str, default: Any = None, *,
                         option: str | None = None, limit: Limit | None = None,
                         help_text: str | None = None) -> None:
    """``--name-with-dashes`` (or ``option``), a number checked against
    :data:`~bearing_ros.limits.LIMITS` ``[name]`` (or ``limit``); the help says what it is
    (``help_text``, else the table's description), its range and its default."""
    limit = limit or LIMITS[name]
    text = f"{help_text or limit.description}; {limit.interval()}"
    if default is not None:
        text += " (default %(default)s)"
    parser.add_argument(option or "--" + name.replace("_", "-"), type=limited(limit),
                        default=default, help=text)


def process_count(text: str) -> int:
    """``--workers``'s value: a whole number of processes, at least 1."""
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number of at least 1, got "
                                         f"{text[:40]!r}")
    return n


def add_pool_arguments(parser: argparse.ArgumentParser, doing: str) -> None:
    """``--workers`` (processes ``doing`` its records, default every core) and ``--json``, as
    the benches on folders of records take them."""
    parser.add_argument("--workers", type=process_count, default=os.cpu_count() or 1,
                        help=f"processes {doing} (default: every core)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def add_operating_arguments(parser: argparse.ArgumentParser, *names: str) -> None:
    """Options ``--rpm``, ``--load-n``, ... for the named :class:`Operating` fields (all by
    default), with the dataclass's defaults and the shared table's ranges."""
    from ..physics.model import CONDITIONS, DEFECT_PROFILES, OPERATING_DESCRIPTIONS, Operating

    choices = {"condition": CONDITIONS, "defect_profile": DEFECT_PROFILES}  # not numbers
    for name in names or tuple(OPERATING_DESCRIPTIONS):
        if name in choices:
            parser.add_argument("--" + name.replace("_", "-"), default=getattr(Operating, name),
                                choices=choices[name],
                                help=f"{OPERATING_DESCRIPTIONS[name]} (default %(default)s)")
        else:
            add_limited_argument(parser, name, getattr(Operating, name))


def operating_from_args(args: argparse.Namespace) -> Operating:
    """The :class:`Operating` of the options :func:`add_operating_arguments` added."""
    from ..physics.model import Operating

    return Operating(**{f.name: getattr(args, f.name) for f in fields(Operating)
                        if hasattr(args, f.name)})


BEARING_FILE_HELP = (
    "YAML file of a bearing geometry in catalogue units: flat (balls, ball_diameter_mm, "
    "pitch_diameter_mm, contact_angle_deg; optional name, bore_mm, outside_mm, inner_raceway_mm, "
    "outer_raceway_mm, groove ratios, ball_mass_kg) or keyed by name as config/bearings.yaml is "
    "(--bearing NAME picks an entry when it holds several)")
"""What a bearing file may hold (:func:`~bearing_ros.physics.bearing.load_bearing_file`)."""


def add_bearing_arguments(parser: argparse.ArgumentParser, default: str | None = "6206",
                          default_text: str = "6206") -> None:
    """``--bearing NAME`` (catalogue) and ``--bearing-file YAML`` (a user's geometry; with both,
    NAME picks an entry of the file); ``default`` None: neither given means "not stated"
    (``default_text`` says what holds then)."""
    parser.add_argument("--bearing", metavar="NAME",
                        help=f"catalogue designation, or an entry of --bearing-file (default "
                             f"{default_text})")
    parser.add_argument("--bearing-file", metavar="YAML", help=BEARING_FILE_HELP)
    parser.set_defaults(bearing_default=default)


def bearing_from_args(args: argparse.Namespace) -> Bearing | None:
    """The bearing of :func:`add_bearing_arguments` (None when not given and no default)."""
    from ..physics.bearing import get_bearing, load_bearing_file

    if args.bearing_file:
        return load_bearing_file(args.bearing_file, args.bearing)
    name = args.bearing or args.bearing_default
    return None if name is None else get_bearing(name)


def add_structure_argument(parser: argparse.ArgumentParser, role: str) -> None:
    """``--structure-file YAML``: the rig (:mod:`bearing_ros.physics.rig`); ``role`` says what
    it is to this command."""
    from ..physics.rig import RIG_KEYS, SECTION_KEYS

    parser.add_argument("--structure-file", metavar="YAML",
                        help=f"{role}: YAML mapping of any of {', '.join(RIG_KEYS)} and the "
                             f"sections {', '.join(SECTION_KEYS)} (docs/rig.md)")


def rig_from_args(args: argparse.Namespace) -> Rig:
    """The rig of ``--structure-file`` (the default rig without it)."""
    from ..physics.rig import load_rig_file

    return load_rig_file(args.structure_file)


def add_calibration_arguments(parser: argparse.ArgumentParser) -> None:
    """``--surface FILE|none``: the calibration surface; ``--calibration-cache DIR|memory``:
    where banks simulated on demand (points outside the surface) are kept between runs;
    ``--exact-rig``."""
    parser.add_argument(
        "--surface", metavar="FILE", default="",
        help="calibration surface (bearing-ros calibrate): a point inside it is judged at once; "
             "'none' (the default): each operating point calibrated on demand, kept in the "
             "calibration cache")
    parser.add_argument(
        "--calibration-cache", metavar="DIR", default="",
        help="directory of the cache of calibrations made on demand, shared by runs and "
             f"processes; '{MEMORY_ONLY}' keeps them in memory only (default: "
             f"$BEARING_ROS_CACHE, else {default_cache_dir()})")
    parser.add_argument(
        "--exact-rig", action="store_true",
        help="take the assumed rig as exactly the model (no rig prior, the stated spall "
             "only): a self-consistency check on the model's own records; on any other rig a "
             "wrong clearance with a tight interval")


def kept_baseline(path: Path) -> Baseline:
    """The baseline a monitor kept in ``path`` (its ``baseline_file``).

    Raises:
        ValueError: naming the file, for one that cannot be read or is no baseline.
    """
    from ..analysis.calibration import Baseline

    try:
        return Baseline.load(path)
    except OSError as exc:
        raise ValueError(f"{path}: {exc.strerror or exc}") from None


def calibrator_from_args(args: argparse.Namespace) -> Calibrator:
    """The :class:`~bearing_ros.analysis.calibration.Calibrator` of ``--surface``,
    ``--calibration-cache`` and ``--exact-rig``.

    Raises:
        ValueError: for a surface file that cannot be used (one line).
    """
    from ..analysis.calibration import open_calibrator

    return open_calibrator(args.calibration_cache, args.surface, args.exact_rig)

