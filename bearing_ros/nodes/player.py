"""``player``: replays a log (a bag folder or one MCAP file) onto the topics it was recorded
from, with its timing.

Message ``k`` goes out ``(log_time_k - log_time_0) / rate`` after playback starts, where
``log_time_0`` is the first message at or after ``start_offset_s`` into the log; the serialized
bytes are published as recorded. Each topic is offered with the QoS its publishers offered when
it was recorded (keep-last with at least :data:`MIN_DEPTH`), so the latched stream metadata is
latched again. With a start offset, the last message before the offset on every latched topic
(transient local: a state, as the stream metadata; not the vibration and speed streams, offered
transient local with a history for late recorders) is published first: a monitor listening to
the replay gets the stream metadata in force there.
``loop`` starts over at the end (the stream's sample index jumps back; a monitor resets on it).
By default every recorded topic but ``/diagnostics`` is replayed: a replayed monitor status
would mix with a live monitor's (``exclude_topics``; a topic listed in ``topics`` is replayed).

Parameters: ``file`` (required), ``rate`` (0.01-100), ``loop``, ``start_offset_s``, ``delay_s``
(wait before the first message, for subscribers to be discovered), ``topics`` (empty: all but
``exclude_topics``), ``exclude_topics``.
"""

from __future__ import annotations

import threading
import time
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..io.mcap import LogTopic, McapLog
from ..io.stream import SPEED_TOPIC, VIBRATION_TOPIC
from .common import ParamSpec, StoppableNode, declare, message_class, run

MIN_DEPTH = 50

PARAMETERS = (
    ParamSpec("file", "", "log to replay: a bag folder or an .mcap file", read_only=True),
    ParamSpec.limited("rate", 1.0, read_only=True),
    ParamSpec("loop", False, "start over at the end of the log", read_only=True),
    ParamSpec.limited("start_offset_s", 0.0, read_only=True),
    ParamSpec.limited("delay_s", 1.0, read_only=True),
    ParamSpec("topics", [""], "topics to replay; [''] or empty: all but exclude_topics",
              read_only=True),
    ParamSpec("exclude_topics", ["/diagnostics"], "topics not replayed unless listed in topics "
              "(a replayed monitor status would mix with a live monitor's)", read_only=True),
)


def offered_qos(topic: LogTopic) -> QoSProfile:
    """What to offer for a recorded topic: its first recorded offer, keep-last history."""
    offer = topic.offered_qos[0] if topic.offered_qos else None
    latched = offer is not None and offer.durability == "transient_local"
    best_effort = offer is not None and offer.reliability == "best_effort"
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=max(MIN_DEPTH, offer.depth if offer else 0),
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def _is_state(topic: LogTopic) -> bool:
    """Whether a recorded topic is a state (latched: its last message holds, as the stream
    metadata's) rather than a stream kept for late subscribers (the vibration and its speed,
    under any namespace). The recorded depth cannot tell: discovery does not carry it."""
    offers = topic.offered_qos
    stream = any(topic.topic.endswith(f"/{name}") for name in (VIBRATION_TOPIC, SPEED_TOPIC))
    return bool(offers) and offers[0].durability == "transient_local" and not stream


class PlayerNode(Node, StoppableNode):
    """Replays one MCAP log (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__("player")
        self.finished = threading.Event()
        values = declare(self, PARAMETERS)
        if not values["file"]:
            raise ValueError("player needs a log: --ros-args -p file:=BAG_FOLDER_OR_FILE.mcap")
        self._log = McapLog(values["file"])
        self._rate = values["rate"]
        self._loop = values["loop"]
        self._offset_ns = int(values["start_offset_s"] * 1e9)
        self._delay_s = values["delay_s"]
        recorded = self._log.read_topics()
        excluded = {t for t in values["exclude_topics"] if t}
        self._only = {t for t in values["topics"] if t} or set(recorded) - excluded
        missing = sorted(self._only - set(recorded))
        if missing:
            self.get_logger().warning(f"not in {self._log.path}: {', '.join(missing)}")
        self._outputs: dict[str, Any] = {}
        self._stop = threading.Event()
        self.published = 0
        self._scan()
        for topic in recorded.values():  # all before the first message is sent
            if topic.topic in self._only:
                self._outputs[topic.topic] = self.create_publisher(
                    message_class(topic.type_name), topic.topic, offered_qos(topic))
        self._thread = threading.Thread(target=self._play, name="player", daemon=True)
        self._thread.start()

    def _scan(self) -> None:
        """Read the log once: its first time (of any topic: the offset counts from the log's
        start) and the latched state at the offset."""
        self._start_ns = None
        self._latched_at_start: dict[str, bytes] = {}
        first = None
        for message in self._log.messages():
            first = message.log_time_ns if first is None else first
            if message.topic not in self._only:
                continue
            if message.log_time_ns >= first + self._offset_ns:
                self._start_ns = message.log_time_ns
                break
            if _is_state(self._log.topics[message.topic]):
                self._latched_at_start[message.topic] = message.data
        if self._start_ns is None:
            raise ValueError(f"{self._log.path}: no messages "
                             + ("" if first is None else f"after {self._offset_ns / 1e9:g} s"))
        self.get_logger().info(f"replaying {', '.join(sorted(self._only))} from "
                               f"{self._log.path} at rate {self._rate:g}"
                               + (", looping" if self._loop else ""))

    def _publish(self, topic: str, data: bytes) -> None:
        self._outputs[topic].publish(data)
        self.published += 1

    def _play(self) -> None:
        try:
            for topic, data in self._latched_at_start.items():
                self._publish(topic, data)
            if self._stop.wait(self._delay_s):
                return
            while not self._stop.is_set():
                wall0 = None  # the clock starts at the first message read, not before the read
                for message in self._log.messages(self._only):
                    if message.log_time_ns < self._start_ns:
                        continue
                    wall0 = time.monotonic() if wall0 is None else wall0
                    due = wall0 + (message.log_time_ns - self._start_ns) / 1e9 / self._rate
                    if self._stop.wait(max(0.0, due - time.monotonic())):
                        return
                    self._publish(message.topic, message.data)
                if self._log.truncated:
                    self.get_logger().warning(f"{self._log.path} ends early (not closed): "
                                              "replayed what it holds")
                if self._log.damage_note:
                    self.get_logger().warning(f"{self._log.path}: {self._log.damage_note}")
                if not self._loop:
                    break
        finally:
            self.get_logger().info(f"replayed {self.published} messages")
            self.finished.set()

    def shutdown(self, executor: Any) -> None:
        self._stop.set()
        self._thread.join()


def main(args: list[str] | None = None) -> int:
    return run(PlayerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
