"""The vibration stream in a log: its chunks, each with the stream metadata in force for it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator

from ..stream import (META_TOPIC, SPEED_TOPIC, VIBRATION_TOPIC, Chunk, MalformedChunk, StreamMeta,
                      parse_chunk)
from .cdr import decode_float64_multiarray, decode_string
from .definitions import FLOAT64_MULTIARRAY, STRING, LogError
from .reader import LogMessage, McapLog


@dataclass(frozen=True)
class VibrationChunk:
    """One chunk of a recorded vibration stream with the metadata in force for it.

    Attributes:
        chunk: first sample, sequence and (2, n) samples in m/s^2.
        meta: the latest stream metadata recorded before this chunk (None if none yet).
        log_time_ns: when the recorder received the chunk.
        publish_time_ns: when the source published it.
    """

    chunk: Chunk
    meta: StreamMeta | None
    log_time_ns: int
    publish_time_ns: int

    @property
    def fs_hz(self) -> float | None:
        return self.meta.fs_hz if self.meta else None


def _namespace_of(topic: str, suffix: str) -> str | None:
    if topic == suffix or topic == "/" + suffix:
        return ""
    return topic[: -len(suffix) - 1] if topic.endswith("/" + suffix) else None


def stream_messages(messages: Iterable[LogMessage], topics: Iterable[str] = ()
                    ) -> Iterator[tuple[LogMessage, VibrationChunk | MalformedChunk | None]]:
    """Every message of a log, with what it is to a vibration stream.

    A ``Float64MultiArray`` on a topic named ``vibration`` (in any namespace) or listed in
    ``topics`` comes with its :class:`VibrationChunk` (the metadata in force: the latest valid
    message on ``<topic>/meta`` before it), or with the :class:`MalformedChunk` it raised;
    every other message comes with None.
    """
    metas: dict[str, StreamMeta] = {}
    listed = set(topics)
    for message in messages:
        item: VibrationChunk | MalformedChunk | None = None
        if message.type_name == STRING and _namespace_of(message.topic, META_TOPIC) is not None:
            try:
                metas[message.topic[: -len("/meta")]] = StreamMeta.from_json(
                    decode_string(message.data))
            except ValueError:  # LogError is a ValueError
                pass
        elif message.type_name == FLOAT64_MULTIARRAY and (
                message.topic in listed
                or _namespace_of(message.topic, VIBRATION_TOPIC) is not None):
            try:
                dims, offset, values = decode_float64_multiarray(message.data)
                item = VibrationChunk(parse_chunk(dims, offset, values), metas.get(message.topic),
                                      message.log_time_ns, message.publish_time_ns)
            except MalformedChunk as exc:
                item = exc
            except LogError as exc:
                item = MalformedChunk("cdr", str(exc))
        yield message, item


def iter_vibration(path: str | Path, topic: str | None = None) -> Iterator[VibrationChunk]:
    """The chunks of one vibration stream in a log, each with its stream metadata.

    Args:
        path: an MCAP log, a file or a bag folder (complete, or truncated by a killed
            recorder).
        topic: the vibration topic (e.g. ``/vibration`` or ``/pair3/vibration``); by default the
            first one found. Its metadata is read from the sibling ``<topic>/meta``.

    Malformed chunks are skipped (they are not the stream's).

    Raises:
        LogError: when the file is not an MCAP log.
    """
    chosen = topic
    for message, item in stream_messages(McapLog(Path(path)).messages(), [topic] if topic else ()):
        if isinstance(item, VibrationChunk):
            chosen = chosen or message.topic
            if message.topic == chosen:
                yield item


@dataclass(frozen=True)
class StreamMessage:
    """One message of a recorded vibration stream, as stored (for a receiver to replay).

    Attributes:
        kind: ``"meta"`` (a ``vibration/meta`` string, ``data`` its text), ``"chunk"`` (a
            ``vibration`` message, ``data`` its serialized CDR) or ``"speed"`` (a
            ``vibration/speed`` message, the shaft speed of a chunk's samples in rev/min, serialized
            CDR).
        data: see ``kind``.
        log_time_ns, publish_time_ns: as in :class:`~.reader.LogMessage`.
    """

    kind: str
    data: str | bytes
    log_time_ns: int
    publish_time_ns: int


def iter_stream(path: str | Path | McapLog, topic: str | None = None
                ) -> Iterator[StreamMessage]:
    """The metadata, chunk and speed messages of one vibration stream, in the order they were
    logged, undecoded (malformed ones included): what a receiver of the live stream got.

    ``topic`` as for :func:`iter_vibration` (default: the first vibration topic found; metadata
    and speed logged before it are kept for it). ``path`` may be an :class:`~.reader.McapLog`,
    whose scans then say what the pass met (damaged chunks).

    Raises:
        LogError: when the file is not an MCAP log.
    """
    log = path if isinstance(path, McapLog) else McapLog(Path(path))
    chosen = topic
    early: dict[str, list[StreamMessage]] = {}  # metadata and speed before a stream is chosen
    for message in log.messages():
        item, owner = None, None
        if message.type_name == STRING and _namespace_of(message.topic, META_TOPIC) is not None:
            try:
                text = decode_string(message.data)
            except ValueError:  # LogError: not a string at all
                continue
            item = StreamMessage("meta", text, message.log_time_ns, message.publish_time_ns)
            owner = message.topic[: -len("/meta")]
        elif message.type_name != FLOAT64_MULTIARRAY:
            continue
        elif _namespace_of(message.topic, SPEED_TOPIC) is not None:
            item = StreamMessage("speed", message.data, message.log_time_ns,
                                 message.publish_time_ns)
            owner = message.topic[: -len("/speed")]
        if item is not None:  # metadata or speed: of the chosen stream, or kept until one is
            if chosen is None:
                early.setdefault(owner, []).append(item)
            elif owner == chosen:
                yield item
            continue
        if chosen is None and _namespace_of(message.topic, VIBRATION_TOPIC) is not None:
            chosen = message.topic
            yield from early.pop(chosen, [])
        if message.topic == chosen:
            yield StreamMessage("chunk", message.data, message.log_time_ns,
                                message.publish_time_ns)
