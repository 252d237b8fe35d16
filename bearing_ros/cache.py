"""Where the package keeps what it computes once (calibration curves): the default directory and
the word that asks for memory only.

Pure Python; it imports nothing of the package, so the command line can name the default in its
help without loading the calibration (:mod:`bearing_ros.analysis.calibration.store` keeps the
curves there).
"""

from __future__ import annotations

import os
from pathlib import Path

CACHE_ENV = "BEARING_ROS_CACHE"
"""Environment variable naming the default cache directory (empty: no disk cache)."""

MEMORY_ONLY = "memory"
"""The ``--calibration-cache`` / ``calibration_cache`` value that keeps curves in memory only."""


def default_cache_dir() -> Path | None:
    """``$BEARING_ROS_CACHE`` if set (empty: None, no disk cache), else
    ``$XDG_CACHE_HOME/bearing_ros`` or ``~/.cache/bearing_ros``."""
    env = os.environ.get(CACHE_ENV)
    if env is not None:
        return Path(env) if env else None
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "bearing_ros"
