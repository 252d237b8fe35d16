"""Message definitions and type hashes of ROS 2 types, from the ``.msg``/``.json`` files rosidl
installs (no rclpy import), the log error type and the chunk compressions' names.
"""

from __future__ import annotations

import json
import os
import re
import sys
from pathlib import Path

FLOAT64_MULTIARRAY = "std_msgs/msg/Float64MultiArray"
STRING = "std_msgs/msg/String"
DEFINITION_DELIMITER = "=" * 80 + "\n"
COMPRESSIONS = {"none": "", "zstd": "zstd", "lz4": "lz4"}
"""Chunk compression names (as the recorder's ``compression`` parameter takes them) and the MCAP
chunk ``compression`` field (:mod:`.writer` compresses)."""


class LogError(ValueError):
    """A file that is not a readable MCAP log, or a message that cannot be decoded."""


class OutputExists(LogError):
    """An output file or bag folder is there already and was not to be overwritten."""


_PRIMITIVES = frozenset({"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
                         "uint16", "int32", "uint32", "int64", "uint64", "string", "wstring"})
# A field's type at the start of a line ("pkg/Type", "Type", "float64[]", "string<=5" ...).
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_TYPE_NAME = re.compile(r"([a-zA-Z][a-zA-Z0-9_]*)/(?:(msg)/)?([a-zA-Z][a-zA-Z0-9_]*)")


def share_directories() -> list[Path]:
    """Where ``share/<package>`` trees are looked for: ``AMENT_PREFIX_PATH``, then the venv."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    return [Path(p) / "share" for p in prefixes]


def _interface_file(type_name: str, suffix: str) -> Path:
    match = _TYPE_NAME.fullmatch(type_name)
    if match is None:
        raise LogError(f"message type {type_name!r} is not 'pkg/msg/Type' or 'pkg/Type'")
    package, _, name = match.groups()
    for share in share_directories():
        path = share / package / "msg" / f"{name}{suffix}"
        if path.is_file():
            return path
    raise LogError(f"no {name}{suffix} for {type_name} under "
                   + ", ".join(str(s / package / 'msg') for s in share_directories()))


def _dependencies(text: str, package: str) -> list[str]:
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        kind = match.group(1)
        if kind in _PRIMITIVES:
            continue
        found.add(kind if "/" in kind else f"{package}/{kind}")
    return sorted(found)


def message_definition(type_name: str) -> str:
    """The ``ros2msg`` schema text rosbag2 stores for a type (``.msg`` files from the share dir).

    The root's ``.msg`` text, then for every dependency not yet written, depth first in sorted
    order: a newline, 80 ``=``, ``MSG: pkg/Type`` and the dependency's text.

    Raises:
        LogError: when a ``.msg`` file is not found.
    """
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise LogError(f"message definition of {type_name} nests too deep")
        text = _interface_file(name, ".msg").read_text(encoding="utf-8")
        package = name.split("/")[0]
        out = text
        for dep in _dependencies(text, package):
            if dep not in seen:
                seen.add(dep)
                out += "\n" + DEFINITION_DELIMITER + f"MSG: {dep}\n" + append(dep, depth - 1)
        return out

    return append(type_name, 50)


def type_description_hash(type_name: str) -> str:
    """The type's ``RIHS01_...`` hash from the ``.json`` type description rosidl installs."""
    path = _interface_file(type_name, ".json")
    for entry in json.loads(path.read_text(encoding="utf-8")).get("type_hashes", []):
        if entry.get("type_name") == type_name:
            return str(entry["hash_string"])
    raise LogError(f"{path} holds no hash for {type_name}")
