"""rosbag2's bag metadata (version 9): the ``metadata.yaml`` of a bag folder and the ``rosbag2``
metadata record inside each MCAP file.

The layout is rosbag2_storage's YAML encoding of ``BagMetadata`` (Jazzy/Kilted, version 9):
``version``, ``storage_identifier``, ``duration`` (``nanoseconds``), ``starting_time``
(``nanoseconds_since_epoch``), ``message_count``, ``topics_with_message_count`` (each a
``topic_metadata`` with name, type, serialization format, the offered QoS profiles as a YAML
sequence and the type description hash, and its ``message_count``), ``compression_format`` and
``compression_mode`` (rosbag2's own file/message compression: empty here, MCAP chunk compression
is a storage option), ``relative_file_paths``, ``files`` (per file: path, starting time, duration,
message count), ``custom_data`` and ``ros_distro``. ``metadata.yaml`` holds it under the key
``rosbag2_bagfile_information``; the MCAP record named ``rosbag2`` holds it, without that key, as
``serialized_metadata``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import yaml

from ..files import write_replacing
from .definitions import LogError
from .qos import QosProfile

METADATA_VERSION = 9
STORAGE_IDENTIFIER = "mcap"
SERIALIZATION_FORMAT = "cdr"
METADATA_FILE = "metadata.yaml"
ROOT_KEY = "rosbag2_bagfile_information"


@dataclass
class TopicCount:
    """A recorded topic and how many of its messages a file (or bag) holds."""

    name: str
    type_name: str
    offered_qos: Sequence[QosProfile] = ()
    type_hash: str = ""
    count: int = 0


@dataclass
class FileSpan:
    """One storage file of a bag: its name, message times (ns since the epoch) and counts."""

    name: str
    first_ns: int | None = None
    last_ns: int = 0
    topics: dict[str, int] = field(default_factory=dict)

    @property
    def message_count(self) -> int:
        return sum(self.topics.values())

    def add(self, counts: dict[str, int], first_ns: int, last_ns: int) -> None:
        """Count messages per topic whose log times lie in ``[first_ns, last_ns]``."""
        for topic, n in counts.items():
            self.topics[topic] = self.topics.get(topic, 0) + n
        self.first_ns = first_ns if self.first_ns is None else min(self.first_ns, first_ns)
        self.last_ns = max(self.last_ns, last_ns)

    def as_rosbag2(self) -> dict[str, Any]:
        start = self.first_ns or 0
        return {"path": self.name, "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": self.last_ns - start if self.first_ns else 0},
                "message_count": self.message_count}


def ros_distro() -> str:
    """The ROS distribution in use (``ROS_DISTRO``; empty when unset)."""
    return os.environ.get("ROS_DISTRO", "")


def bag_metadata(topics: Iterable[TopicCount], files: Sequence[FileSpan]) -> dict[str, Any]:
    """rosbag2's ``BagMetadata`` (version 9) of a bag made of ``files``; ``topics`` carry the
    bag-wide message counts."""
    firsts = [f.first_ns for f in files if f.first_ns is not None]
    start = min(firsts) if firsts else 0
    end = max((f.last_ns for f in files if f.first_ns is not None), default=0)
    entries = [{
        "topic_metadata": {
            "name": t.name, "type": t.type_name, "serialization_format": SERIALIZATION_FORMAT,
            "offered_qos_profiles": [p.as_rosbag2() for p in t.offered_qos],
            "type_description_hash": t.type_hash,
        },
        "message_count": t.count,
    } for t in topics]
    return {
        "version": METADATA_VERSION,
        "storage_identifier": STORAGE_IDENTIFIER,
        "duration": {"nanoseconds": end - start if firsts else 0},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(e["message_count"] for e in entries),
        "topics_with_message_count": entries,
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.name for f in files],
        "files": [f.as_rosbag2() for f in files],
        "custom_data": {},
        "ros_distro": ros_distro(),
    }


def dump_metadata(metadata: dict[str, Any]) -> str:
    """The ``serialized_metadata`` text of the MCAP ``rosbag2`` record."""
    return yaml.safe_dump(metadata, sort_keys=False)


def write_metadata_yaml(folder: Path, metadata: dict[str, Any]) -> None:
    """Write ``folder/metadata.yaml`` atomically (:func:`~bearing_ros.io.files.replacing`: a new
    temporary file renamed over the old one, never written through a link)."""
    write_replacing(Path(folder) / METADATA_FILE,
                    yaml.safe_dump({ROOT_KEY: metadata}, sort_keys=False))


def read_metadata_yaml(folder: Path) -> dict[str, Any] | None:
    """The bag metadata of ``folder/metadata.yaml`` (None when there is none).

    Raises:
        LogError: when the file is there but is not rosbag2 bag metadata.
    """
    path = Path(folder) / METADATA_FILE
    if not path.is_file():
        return None
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
        info = data[ROOT_KEY]
        if not isinstance(info, dict) or not isinstance(info["relative_file_paths"], list):
            raise TypeError("not a mapping with relative_file_paths")
    except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise LogError(f"{path}: not rosbag2 bag metadata ({exc})") from exc
    return info


def parse_metadata(text: str) -> dict[str, Any] | None:
    """The bag metadata of a ``rosbag2`` record's ``serialized_metadata`` (None if empty)."""
    try:
        data = yaml.safe_load(text) if text else None
    except yaml.YAMLError:
        return None
    return data if isinstance(data, dict) else None
