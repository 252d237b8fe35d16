"""The key a curve is stored under: its operating point, its settings and the code it comes from.

:func:`calibration_key` hashes the operating point, the condition, the settings, the versions of
NumPy, SciPy and numba and :func:`source_hash`: the source files the curves depend on, found by
following the imports of :data:`CURVE_MODULES`, so a code change never reuses a stale curve (it
only costs the curves being simulated again).
"""

from __future__ import annotations

import ast
import functools
import hashlib
import json
from dataclasses import asdict
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .settings import CalibrationSettings, OperatingPoint

CALIBRATION_FORMAT = 3

PACKAGE = Path(__file__).resolve().parents[2]
"""The ``bearing_ros`` directory: the root of the source files :func:`source_files` finds."""

CURVE_MODULES: tuple[str, ...] = ("bearing_ros.analysis.calibration",)
"""The modules a curve is made by: every module they import, directly or not, anywhere in their
text (functions included), is one of the files its key hashes (:func:`source_files`). So the
model, the integrator, the kernels and the indicators' analysis modules enter the key because
the calibration imports them, and a module one of them comes to import enters it without being
named anywhere; the estimator and the monitors, which read curves but do not make them, stay out
(a change there would only make every curve again). The catalogue ``config/bearings.yaml`` is
not hashed: its values enter the key through the operating point's
:class:`~bearing_ros.physics.bearing.Bearing`, which is all a curve takes from it."""


def module_file(name: str, root: Path = PACKAGE) -> Path | None:
    """The file of module ``bearing_ros.x.y`` under ``root`` (``x/y.py`` or
    ``x/y/__init__.py``), or None."""
    base = root.joinpath(*name.split(".")[1:])
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def _module_name(path: Path, root: Path) -> str:
    parts = (root.name, *path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_modules(path: Path, root: Path = PACKAGE) -> set[str]:
    """The ``bearing_ros`` modules the file ``path`` (under ``root``) imports anywhere in its
    text: ``from .x import name`` counts as module ``x.name`` where that is a module, else as
    ``x``; a package's ``__init__`` counts for each module imported from it."""
    name = _module_name(path, root)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
            target = (f"{base}.{node.module}" if node.module else base) if node.level \
                else node.module or ""
            subs = [f"{target}.{a.name}" for a in node.names]
            targets = [target] + [s for s in subs if module_file(s, root) is not None]
        else:
            continue
        for target in targets:
            parts = target.split(".")
            if parts[0] != root.name:
                continue
            # a module's packages run first: their __init__ files count too
            out |= {".".join(parts[:i]) for i in range(1, len(parts) + 1)
                    if module_file(".".join(parts[:i]), root) is not None}
    return out


def source_files(modules: tuple[str, ...] = CURVE_MODULES, root: Path = PACKAGE) -> list[str]:
    """The files of ``modules`` (a package stands for each of its ``*.py`` files) and of every
    module they import, directly or not (:func:`imported_modules`), as sorted posix paths
    relative to ``root`` (the ``bearing_ros`` directory).

    Raises:
        FileNotFoundError: for a module that has no file under ``root``.
    """
    todo: list[Path] = []
    for name in modules:
        path = module_file(name, root)
        if path is None:
            raise FileNotFoundError(f"module {name} not found under {root}")
        todo += sorted(path.parent.glob("*.py")) if path.name == "__init__.py" else [path]
    seen: set[Path] = set()
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        todo += [module_file(m, root) for m in imported_modules(path, root)]
    return sorted(p.relative_to(root).as_posix() for p in seen)


@functools.lru_cache(maxsize=4)
def source_hash(modules: tuple[str, ...] = CURVE_MODULES, root: Path = PACKAGE) -> str:
    """Hash of the names and contents of :func:`source_files` of ``modules`` (default
    :data:`CURVE_MODULES`; files under ``root``, the ``bearing_ros`` directory) and of the
    NumPy, SciPy and numba versions."""
    import numba
    import scipy

    digest = hashlib.sha256()
    for name in source_files(modules, root):
        digest.update(name.encode())
        digest.update((root / name).read_bytes())
    for module in (np, scipy, numba):
        digest.update(f"{module.__name__}=={module.__version__}".encode())
    return digest.hexdigest()[:16]


def calibration_key(point: OperatingPoint, condition: str,
                    settings: CalibrationSettings) -> str:
    """A stable hex key of everything a curve depends on."""
    return code_key({"format": CALIBRATION_FORMAT, "condition": condition,
                     "point": asdict(point), "settings": settings.build_signature()})


def code_key(parts: Mapping[str, Any]) -> str:
    """A stable hex key of ``parts`` (dataclasses as :func:`~dataclasses.asdict`) and of the
    code (:func:`source_hash`)."""
    text = json.dumps(jsonable({**parts, "code": source_hash()}), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, float):
        return repr(value)
    return value
