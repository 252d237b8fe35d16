"""The key a curve is stored under: its operating point, its settings and the code it comes from.

:func:`calibration_key` hashes the operating point, the condition, the settings, the versions of
NumPy, SciPy and numba and :func:`source_hash`: the source files the curves depend on, found by
walking :data:`CURVE_PATHS`, so a code change never reuses a stale curve (it only costs the
curves being simulated again).
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from dataclasses import asdict
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .settings import CalibrationSettings, OperatingPoint

CALIBRATION_FORMAT = 2

PACKAGE = Path(__file__).resolve().parents[2]
"""The ``bearing_ros`` directory: the root the paths of :data:`CURVE_PATHS` are relative to."""

CURVE_PATHS: tuple[str, ...] = ("physics", "analysis/calibration", "analysis/diagnostics.py",
                                "analysis/order.py", "limits.py", "defaults.py", "config.py",
                                "io/files.py")
"""What a curve's values depend on, relative to :data:`PACKAGE`; a directory stands for every
``*.py`` file under it (:func:`source_files`).

- ``physics/``: the model and the integrator (``bearing.py``, ``model.py``, ``kernels.py``,
  ``integrator.py`` with ``speed.py``, ``batch.py``); walked whole, so a module the integrator
  comes to import is in the key without being named here.
- ``analysis/calibration/``: this package (how windows become a curve).
- ``analysis/diagnostics.py`` and ``analysis/order.py`` (which it imports): the indicators of a
  window (moments, amplitude spectrum, spectral indicators). Not all of ``analysis/``: the
  estimator and the monitors read curves but do not make them, and a change there would only
  make every curve again.
- ``limits.py`` (the nuisance steps' and the model's ranges), ``defaults.py`` (the window's
  default), ``config.py`` (how ``bearing.py`` reads the catalogue), ``io/files.py`` (how a
  curve and a baseline are written: imported, so hashed, though it changes no value).

The catalogue ``config/bearings.yaml`` is not hashed: its values enter the key through the
operating point's :class:`~bearing_ros.physics.bearing.Bearing`, which is all a curve takes
from it. ``test_calibration_package.py`` checks that every module the package imports, directly
or not, is one of these files.
"""


def source_files(paths: tuple[str, ...] = CURVE_PATHS, root: Path = PACKAGE) -> list[str]:
    """The files of ``paths`` (relative to ``root``), as posix paths relative to it: a file as
    itself, a directory as its ``*.py`` files, sorted, ``__pycache__`` (byte code and numba's
    cache) left out; in the order of ``paths``.

    Raises:
        FileNotFoundError: for a path that is neither a file nor a directory.
    """
    out: list[str] = []
    for name in paths:
        path = root / name
        if path.is_file():
            out.append(name)
        elif path.is_dir():
            found = []
            for folder, dirs, files in os.walk(path):
                dirs[:] = [d for d in dirs if d != "__pycache__"]
                found += [(Path(folder) / f).relative_to(root).as_posix()
                          for f in files if f.endswith(".py")]
            out += sorted(found)
        else:
            raise FileNotFoundError(f"source path {name} not found under {root}")
    return out


@functools.lru_cache(maxsize=4)
def source_hash(paths: tuple[str, ...] = CURVE_PATHS, root: Path = PACKAGE) -> str:
    """Hash of the names and contents of :func:`source_files` of ``paths`` (relative to ``root``,
    default :data:`CURVE_PATHS` of this package) and of the NumPy, SciPy and numba versions."""
    import numba
    import scipy

    digest = hashlib.sha256()
    for name in source_files(paths, root):
        digest.update(name.encode())
        digest.update((root / name).read_bytes())
    for module in (np, scipy, numba):
        digest.update(f"{module.__name__}=={module.__version__}".encode())
    return digest.hexdigest()[:16]


def calibration_key(point: OperatingPoint, condition: str,
                    settings: CalibrationSettings) -> str:
    """A stable hex key of everything a curve depends on."""
    return code_key({"format": CALIBRATION_FORMAT, "condition": condition,
                     "point": asdict(point), "settings": asdict(settings)})


def code_key(parts: Mapping[str, Any]) -> str:
    """A stable hex key of ``parts`` (dataclasses as :func:`~dataclasses.asdict`) and of the
    code (:func:`source_hash`)."""
    text = json.dumps(_jsonable({**parts, "code": source_hash()}), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, float):
        return repr(value)
    return value
