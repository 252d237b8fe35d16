"""Locate and read the package's YAML configuration files (``config/`` in the source tree).

The files are found, in order, next to the source tree (editable install or checkout), in the
ament share directory (colcon or ROS install), and under ``sys.prefix/share/bearing_ros``
(where a plain ``pip install`` puts ``data_files``).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Any

import yaml

from .io.files import read_regular
from .limits import shown_path

PACKAGE = "bearing_ros"


def config_dir() -> Path:
    """Return the directory holding the package's YAML files.

    Raises:
        FileNotFoundError: when no candidate directory holds ``bearings.yaml``.
    """
    candidates = [Path(__file__).resolve().parent.parent / "config"]
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.append(Path(get_package_share_directory(PACKAGE)) / "config")
    except Exception:  # not a ROS install, or the package is not in the ament index
        pass
    candidates.append(Path(sys.prefix) / "share" / PACKAGE / "config")
    for path in candidates:
        if (path / "bearings.yaml").is_file():
            return path
    raise FileNotFoundError(
        "bearing_ros config directory not found; looked in " + ", ".join(map(str, candidates))
    )


MAX_YAML_BYTES = 1 << 20
"""Largest YAML file read (a bearing, structure or parameters file is a few kB)."""


def load_yaml(path: str | Path) -> Any:
    """Read one YAML file: a regular file of at most :data:`MAX_YAML_BYTES`, UTF-8
    (:func:`~bearing_ros.io.files.read_regular`: a FIFO, a device or a directory is refused, a
    file system that hangs costs at most its wait).

    Raises:
        ValueError: naming the file when it cannot be read or is not valid YAML (where, and
            what the parser met, without the file's text: a file may hold a password).
    """
    name = shown_path(path)
    try:
        text = read_regular(path, MAX_YAML_BYTES).decode("utf-8")
    except OSError as exc:
        raise ValueError(f"{name}: cannot read ({exc.strerror})") from exc
    except UnicodeDecodeError:
        raise ValueError(f"{name}: cannot read (not UTF-8 text)") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"{name}: malformed YAML{_yaml_problem(exc)}") from exc


def _yaml_problem(exc: yaml.YAMLError) -> str:
    """`` at line L, column C (what the parser met)``, a quoted text of the file cut out."""
    mark = getattr(exc, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    what = getattr(exc, "context", None) or getattr(exc, "problem", None) or ""
    what = re.sub(r"'(?!<)[^']{4,}'", "'...'", what)  # the file's words stay out of logs
    return f"{where} ({what})" if what else where


def load_config(name: str) -> Any:
    """Read ``config/<name>`` from :func:`config_dir`."""
    return load_yaml(config_dir() / name)
