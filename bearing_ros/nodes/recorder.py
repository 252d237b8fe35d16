"""``recorder``: chosen topics to a bag folder (or one MCAP file), as rosbag2 records them.

``output:=NAME`` writes the bag folder ``NAME/`` (``metadata.yaml``, ``NAME_0.mcap``, split into
``NAME_1.mcap`` ... by ``max_bag_size_mb`` and ``max_bag_duration_s``) as ``ros2 bag record -s
mcap`` does; ``output:=NAME.mcap`` writes that single file. The default is
``rosbag2_<date>-<time>`` in the working directory. An existing output is refused (exit status
2) unless ``overwrite:=true``, which replaces an MCAP file, or removes the files of a bag folder
whose ``metadata.yaml`` is rosbag2 metadata naming them, and refuses (exit status 2, the reason
said, nothing touched) a link, any other file, or a folder holding anything else.

Each topic is subscribed once a publisher of it is discovered (polled every
``discovery_period_s``), with rosbag2's rule for the requested QoS: reliable if every publisher
offers reliable, transient local if every publisher offers it (so latched stream metadata is
recorded even when it was published before the recorder started, and the vibration stream, kept
by its publisher, from sample 0). Messages arrive serialized (raw subscriptions) and are written
as they are, in the order received, with the receive time as log time (never before the last
one's: a history handed late keeps its place) and the publisher's source timestamp as publish
time, in chunks of at most ``chunk_size_kib`` and
``chunk_duration_s`` (a timer closes a chunk that has become that old), optionally compressed
(:mod:`bearing_ros.io.mcap.writer`). A SIGKILL loses at most the chunk being filled.

SIGINT and SIGTERM stop it: it first keeps taking what DDS still delivers (until nothing has
arrived for :data:`DRAIN_QUIET_S`, at most :data:`DRAIN_MAX_S`), then closes the file with its
summary. A full disk or a write error stops the recording: the files are closed readable up to
the last complete chunk, the counts of messages written and lost are logged and sent as an ERROR
on ``/diagnostics`` (status ``<node>: recording``), and the process exits with status 1.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from ..io.mcap import (COMPRESSIONS, ChunkPolicy, OutputExists, WriteFailure, default_bag_name,
                       open_writer)
from ..io.mcap import QosProfile as RecordedQos
from ..io.stream import META_TOPIC, SPEED_TOPIC, VIBRATION_TOPIC
from .common import (ParamSpec, StoppableNode, declare, message_class, recorded_qos,
                     reliable_qos, run)

QUEUE_DEPTH = 1000
"""Subscription keep-last depth: messages DDS holds for the recorder while it writes."""
DRAIN_QUIET_S = 0.3
DRAIN_MAX_S = 3.0
LINGER_S = 0.5
"""After a failure, how long the node stays up for its ERROR status to be delivered, s."""
MATCH_WAIT_S = 3.0
"""After a failure that came before any subscriber of ``/diagnostics`` had matched (a full disk
at the first chunk: the stream's history comes at once), how long to wait for one, s."""
MB = 1_000_000
STATUS_TASK = "recording"
"""The ERROR status is named as diagnostic_updater names a task: ``<node>: recording``."""

PARAMETERS = (
    ParamSpec("topics", [VIBRATION_TOPIC, META_TOPIC, SPEED_TOPIC, "/diagnostics"],
              "topics to record; relative names take the node's namespace", read_only=True),
    ParamSpec("output", "", "bag folder to write, or a single file if it ends in .mcap; "
              "empty: rosbag2_<date>-<time> in the working directory", read_only=True),
    ParamSpec("overwrite", False, "replace an existing output (an MCAP file, or a bag folder "
              "holding only the files its metadata.yaml names)", read_only=True),
    ParamSpec.limited("chunk_size_kib", ChunkPolicy().max_bytes // 1024, read_only=True),
    ParamSpec.limited("chunk_duration_s", ChunkPolicy().max_s, read_only=True),
    ParamSpec("compression", ChunkPolicy().compression, "MCAP chunk compression",
              choices=tuple(COMPRESSIONS), read_only=True),
    ParamSpec.limited("max_bag_size_mb", 0, read_only=True),
    ParamSpec.limited("max_bag_duration_s", 0.0, read_only=True),
    ParamSpec.limited("discovery_period_s", 0.5, read_only=True),
)


def request_qos(offers: list[RecordedQos]) -> QoSProfile:
    """rosbag2's ``adapt_request_to_offers``: the most a subscription may ask of all offers."""
    reliable = all(o.reliability == "reliable" for o in offers)
    latched = all(o.durability == "transient_local" for o in offers)
    return QoSProfile(
        depth=QUEUE_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


class RecorderNode(Node, StoppableNode):
    """Records topics to a bag folder or one MCAP file (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__("recorder")
        self.finished = threading.Event()
        values = declare(self, PARAMETERS)
        self._wanted = list(dict.fromkeys(self.resolve_topic_name(t) for t in values["topics"]))
        output = Path(values["output"] or default_bag_name())
        policy = ChunkPolicy(max_bytes=values["chunk_size_kib"] * 1024,
                             max_s=values["chunk_duration_s"],
                             compression=values["compression"])
        try:
            self._writer = open_writer(output, policy,
                                       max_file_bytes=values["max_bag_size_mb"] * MB,
                                       max_file_s=values["max_bag_duration_s"],
                                       overwrite=values["overwrite"])
        except OutputExists as exc:  # with overwrite: not a bag of ours, the reason said
            raise ValueError(str(exc) if values["overwrite"] else
                             f"{exc} (set overwrite:=true to replace it)") from None
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics",
                                               reliable_qos(10))
        self._recording: dict[str, Any] = {}
        self._warned: set[str] = set()
        self._last_message = time.monotonic()
        self._log_ns = 0  # the last log time written, ns
        self._failure: WriteFailure | None = None
        self._failure_status: DiagnosticArray | None = None  # the ERROR status, once failed
        self._failure_sent = False  # whether a subscriber had matched when it was published
        self._discovery = self.create_timer(values["discovery_period_s"], self._discover)
        self._flusher = self.create_timer(max(0.01, policy.max_s / 10), self._flush)
        self.get_logger().info(f"recording {', '.join(self._wanted)} to {output.resolve()}"
                               + ("" if output.suffix == ".mcap" else " (bag folder)"))
        self._discover()

    @property
    def path(self) -> str:
        return str(self._writer.path)

    def _discover(self) -> None:
        for topic in self._wanted:
            if topic in self._recording:
                continue
            infos = [i for i in self.get_publishers_info_by_topic(topic)  # not its own status
                     if (i.node_name, i.node_namespace) != (self.get_name(),
                                                             self.get_namespace())]
            types = sorted({info.topic_type for info in infos})
            if len(types) != 1:
                if len(types) > 1 and topic not in self._warned:
                    self._warned.add(topic)
                    self.get_logger().warning(f"{topic} has publishers of several types "
                                              f"{types}: not recorded")
                continue
            try:
                msg_type = message_class(types[0])
                offers = [recorded_qos(info.qos_profile) for info in infos]
                self._writer.add_topic(topic, types[0], offers, str(infos[0].topic_type_hash))
            except WriteFailure as failure:
                self._fail(failure)
                return
            except ValueError as exc:  # type not installed, no .msg definition
                if topic not in self._warned:
                    self._warned.add(topic)
                    self.get_logger().error(f"{topic}: {exc}; not recorded")
                continue
            self._recording[topic] = self.create_subscription(
                msg_type, topic, lambda data, info, t=topic: self._on_message(t, data, info),
                request_qos(offers), raw=True)
            self.get_logger().info(f"recording {topic} ({types[0]})")

    def _on_message(self, topic: str, data: bytes, info: dict[str, Any]) -> None:
        self._last_message = time.monotonic()
        # the log time: the reception stamp, never before the last message's (a reliable reader
        # hands a sample it held back for a repair, e.g. a transient-local history, after the
        # later ones with their older stamps: readers that order by log time keep this order)
        self._log_ns = max(self._log_ns, info["received_timestamp"])
        try:
            self._writer.write(topic, data, self._log_ns, info["source_timestamp"],
                               info.get("publication_sequence_number") or 0)
        except WriteFailure as failure:
            self._fail(failure)

    def _flush(self) -> None:
        try:
            self._writer.flush_due()
        except WriteFailure as failure:
            self._fail(failure)

    def _fail(self, failure: WriteFailure) -> None:
        """Stop recording: say so once (log and /diagnostics), exit with status 1."""
        if self._failure is not None:
            return
        self._failure = failure
        self.exit_code = 1
        self._discovery.cancel()
        self._flusher.cancel()
        for subscription in self._recording.values():
            self.destroy_subscription(subscription)
        self.get_logger().error(f"recording stopped: {failure}")
        status = DiagnosticStatus(
            level=DiagnosticStatus.ERROR, name=f"{self.get_fully_qualified_name()}: {STATUS_TASK}",
            message=f"recording stopped: {failure.reason}", hardware_id=str(failure.path),
            values=[KeyValue(key="output", value=self.path),
                    KeyValue(key="file", value=str(failure.path)),
                    KeyValue(key="messages_written", value=str(failure.written)),
                    KeyValue(key="messages_lost", value=str(failure.lost)),
                    KeyValue(key="summary_written", value=str(failure.summary).lower())])
        self._failure_status = DiagnosticArray(status=[status])
        self._failure_status.header.stamp = self.get_clock().now().to_msg()
        self._failure_sent = self._diag_pub.get_subscription_count() > 0
        self._diag_pub.publish(self._failure_status)
        self.finished.set()

    def shutdown(self, executor: Any) -> None:
        """Drain what DDS still holds, then close the output with its summary (after a failure:
        stay up briefly for the ERROR status to go out, sent again once a subscriber matched
        when none had)."""
        self._discovery.cancel()
        self._flusher.cancel()
        start = time.monotonic()
        if self._failure is not None:
            if not self._failure_sent:  # nobody had matched: wait for a listener, send again
                while (self._diag_pub.get_subscription_count() == 0
                       and time.monotonic() - start < MATCH_WAIT_S):
                    executor.spin_once(timeout_sec=0.05)
                if self._diag_pub.get_subscription_count() > 0:
                    self._diag_pub.publish(self._failure_status)
                start = time.monotonic()
            while time.monotonic() - start < LINGER_S:
                executor.spin_once(timeout_sec=0.05)
            return
        while time.monotonic() - start < DRAIN_MAX_S \
                and time.monotonic() - max(start, self._last_message) < DRAIN_QUIET_S:
            executor.spin_once(timeout_sec=0.02)
        try:
            self._writer.close()
        except WriteFailure as failure:
            self.exit_code = 1
            self.get_logger().error(f"recording stopped: {failure}")
            return
        counts = ", ".join(f"{t} {n}" for t, n in self._writer.topics.items()) or "nothing"
        self.get_logger().info(f"closed {self._writer.path}: {counts}")


def main(args: list[str] | None = None) -> int:
    return run(RecorderNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
