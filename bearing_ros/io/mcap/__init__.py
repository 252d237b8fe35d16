"""MCAP logs written as rosbag2 writes them, and read back without ROS.

Writing (:class:`~.writer.McapLogWriter` for one file, :class:`~.bag.BagWriter` for a bag folder
of split files with its ``metadata.yaml``, :func:`~.bag.open_writer` to pick) follows rosbag2's
MCAP storage plugin (``rosbag2_storage_mcap``, metadata version 9, the Jazzy/Kilted layout):

- profile ``ros2``; one schema per message type, named ``pkg/msg/Type``, encoding ``ros2msg``,
  whose text is the type's ``.msg`` file followed by each dependency as rosbag2's
  ``LocalMessageDefinitionSource`` appends them (:mod:`.definitions`);
- one channel per topic, message encoding ``cdr``, metadata ``offered_qos_profiles`` (the
  publishers' QoS as the YAML sequence rosbag2 writes, :mod:`.qos`) and ``topic_type_hash``;
- messages stored as received (serialized CDR, never re-encoded) with ``log_time`` the receive
  time and ``publish_time`` the publisher's source timestamp (ns since the Unix epoch);
- messages in chunks of bounded size and age, optionally compressed; a full disk stops the
  writer cleanly (:mod:`.writer`);
- on close, a ``rosbag2`` metadata record whose ``serialized_metadata`` is the bag's YAML
  metadata (what ``ros2 bag info`` shows, :mod:`.metadata`), then the summary section.

Reading (:class:`~.reader.McapLog`) scans a file or a bag folder linearly with the ``mcap``
package, so it reads complete, truncated and damaged files alike; :mod:`.cdr` decodes the
stream's two message types with NumPy; :mod:`.vibration` turns a log back into the vibration
stream with its metadata; :mod:`.inspect` summarises a log and :mod:`.recover` rebuilds a valid,
indexed one from a cut or damaged one.

Modules: ``qos``, ``definitions``, ``metadata``, ``sink`` (the output file), ``writer``, ``bag``,
``chunk`` (a chunk's records, checked and bounded), ``reader``, ``cdr``, ``vibration``,
``inspect``, ``recover``. They import the ``mcap`` package, PyYAML, NumPy and
:mod:`bearing_ros.io.stream`; never rclpy. The names below load their module when first used
(PEP 562), so that ``from bearing_ros.io.mcap import COMPRESSIONS`` (a parser's choices) loads
neither the ``mcap`` package nor the compressors.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "cdr": ("decode_float64_multiarray", "decode_string"),
    "bag": ("BagWriter", "default_bag_name", "log_files", "open_writer"),
    "definitions": ("COMPRESSIONS", "FLOAT64_MULTIARRAY", "STRING", "LogError", "OutputExists",
                    "message_definition", "share_directories", "type_description_hash"),
    "qos": ("QosProfile", "dump_qos_profiles", "parse_qos_profiles"),
    "reader": ("FileScan", "LogMessage", "LogTopic", "McapLog"),
    "vibration": ("StreamMessage", "VibrationChunk", "iter_stream", "iter_vibration"),
    "writer": ("ChunkPolicy", "McapLogWriter", "WriteFailure"),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}
__all__ = sorted(_MODULE_OF)


def __getattr__(name: str) -> Any:
    """A name of :data:`__all__`, or a submodule, imported on first use."""
    if name in _MODULE_OF:
        value = getattr(importlib.import_module(f".{_MODULE_OF[name]}", __name__), name)
    elif name in _EXPORTS or name in ("inspect", "metadata", "recover"):
        value = importlib.import_module(f".{name}", __name__)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
