"""Writing: :class:`McapLogWriter`, serialized messages to one MCAP file in rosbag2's layout, in
chunks of bounded size and age, stopped cleanly when the disk is full.

Chunks: messages are gathered in a chunk until it holds :attr:`ChunkPolicy.max_bytes` of records
or spans :attr:`ChunkPolicy.max_s` of log time (:meth:`McapLogWriter.flush_due` closes it by the
wall clock when messages stop coming); the chunk is then compressed (``none``, ``zstd``, ``lz4``)
and handed to the OS in one write with its message indexes. A process killed with SIGKILL loses
at most the chunk being filled; :class:`~bearing_ros.io.mcap.reader.McapLog` reads the rest and
``bearing-ros log recover`` rebuilds the index. Schemas and channels are written outside chunks
as topics are added. Chunks carry their CRC (rosbag2 leaves it 0). Memory is one chunk plus the
summary's chunk index (about 100 bytes per chunk).

Full disk, write errors: before each chunk the writer makes sure that the chunk and, after it,
the summary fit (Linux: the space is reserved beyond the end of file with
``fallocate(FALLOC_FL_KEEP_SIZE)`` and released at close; the process's ``RLIMIT_FSIZE`` is
respected: :class:`~.sink.FileSink`). When they do not, or a write fails anyway, the writer
stops for good: it cuts the file back to the end of the last complete chunk, writes the summary
there (when the file system still takes it) and raises :class:`WriteFailure` with the exact
counts. Nothing is written after the first failure, so no chunk is left half on disk.
"""

from __future__ import annotations

import importlib.metadata
import struct
import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import lz4.frame
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Header, Message, MessageIndex,
                          Metadata, MetadataIndex, Schema, Statistics, SummaryOffset)

from .definitions import (COMPRESSIONS, LogError, message_definition,
                          type_description_hash)
from .metadata import (METADATA_VERSION, SERIALIZATION_FORMAT, FileSpan, TopicCount,
                       bag_metadata, dump_metadata)
from .qos import QosProfile, dump_qos_profiles
from .sink import MAGIC, FileSink

PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = SERIALIZATION_FORMAT
_COMPRESS: dict[str, Callable[[bytes], bytes]] = {
    "": lambda data: data, "zstd": zstandard.compress, "lz4": lz4.frame.compress}
SUMMARY_MARGIN = 64 * 1024
"""Room kept free beyond the summary's size (the metadata record's growth, a bag's
metadata.yaml), bytes."""


@dataclass(frozen=True)
class ChunkPolicy:
    """When a chunk is closed, and how it is compressed.

    Attributes:
        max_bytes: close a chunk once its records reach this size (uncompressed), bytes;
            0 closes a chunk after every message.
        max_s: close a chunk before it spans this much log time (and, through
            :meth:`McapLogWriter.flush_due`, once its first message is this old), s.
        compression: ``none``, ``zstd`` or ``lz4`` (:data:`COMPRESSIONS`).
    """

    max_bytes: int = 1024 * 1024
    max_s: float = 1.0
    compression: str = "none"

    def __post_init__(self) -> None:
        if self.compression not in COMPRESSIONS:
            raise LogError(f"compression must be one of {', '.join(COMPRESSIONS)}, "
                           f"got {self.compression!r}")
        if self.max_bytes < 0 or not self.max_s > 0:
            raise LogError(f"chunk limits must be positive, got {self.max_bytes} bytes and "
                           f"{self.max_s} s")


class WriteFailure(LogError):
    """The writer stopped on a full disk or a write error (see the module docstring).

    Attributes:
        path: the file.
        reason: what failed, one line.
        written: messages in the file (complete chunks).
        lost: messages given to the writer that are not in the file.
        summary: whether the file got its summary (else only a linear read or
            ``log recover`` gets its messages).
    """

    def __init__(self, path: Path, reason: str, written: int, lost: int, summary: bool) -> None:
        super().__init__(reason)
        self.path, self.reason = path, reason
        self.written, self.lost, self.summary = written, lost, summary

    def __str__(self) -> str:
        return (f"{self.path}: {self.reason}; {self.written} messages written, {self.lost} lost, "
                + ("file closed with its summary" if self.summary else
                   "file has no summary (bearing-ros log recover rebuilds it)"))


@dataclass
class _Topic:
    count: TopicCount
    channel_id: int
    pending: int = 0


@dataclass
class _Chunk:
    """The chunk being filled: its records, message indexes and counts."""

    records: RecordBuilder = field(default_factory=RecordBuilder)
    index: dict[int, list[tuple[int, int]]] = field(default_factory=dict)
    first_ns: int = 0
    last_ns: int = 0
    messages: int = 0

    def add(self, message: Message) -> None:
        if not self.messages:
            self.first_ns = self.last_ns = message.log_time
        self.first_ns = min(self.first_ns, message.log_time)
        self.last_ns = max(self.last_ns, message.log_time)
        self.index.setdefault(message.channel_id, []).append(
            (message.log_time, self.records.count))
        message.write(self.records)
        self.messages += 1


def _record(*records: Any) -> bytes:
    builder = RecordBuilder()
    for r in records:
        r.write(builder)
    return builder.end()


def _package_version() -> str:
    try:
        return importlib.metadata.version("bearing_ros")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


class McapLogWriter:
    """Write serialized ROS 2 messages to an MCAP file laid out as rosbag2 lays it out.

    Use :meth:`add_topic` once per topic, then :meth:`write` per message, then :meth:`close`
    (also on exceptions: use it as a context manager). An existing file is refused unless
    ``overwrite``. See the module docstring for chunking and failures.

    Args:
        path: output file (parent directories are created).
        policy: chunk size, age and compression.
        overwrite: replace an existing MCAP file (never a link, a folder or another file).
        metadata: the rosbag2 bag metadata to store in the file at close (a bag folder passes
            the whole bag's, as rosbag2 does); default: this file's own.
    """

    def __init__(self, path: str | Path, policy: ChunkPolicy = ChunkPolicy(), *,
                 overwrite: bool = False,
                 metadata: Callable[[], dict[str, Any]] | None = None) -> None:
        self.path = Path(path)
        self.policy = policy
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._metadata = metadata or self.file_metadata
        self._sink: FileSink | None = FileSink(self.path, overwrite)
        self._schemas: dict[str, Schema] = {}
        self._channels: list[Channel] = []
        self._topics: dict[str, _Topic] = {}
        self._chunk = _Chunk()
        self._chunk_indexes = bytearray()  # the summary's chunk index records, as written
        self._chunks = 0
        self.span = FileSpan(self.path.name)
        """Messages in the file so far (complete chunks), per topic, with their times."""
        self.lost = 0
        self.failure: WriteFailure | None = None
        self._metadata_room = SUMMARY_MARGIN
        library = f"bearing_ros {_package_version()} (rosbag2 layout v{METADATA_VERSION})"
        self._append(MAGIC + _record(Header(profile=PROFILE, library=library)))

    # --- what has been written --------------------------------------------------------------

    @property
    def topics(self) -> dict[str, int]:
        """Messages in the file per topic (those of the chunk being filled not yet)."""
        return {name: t.count.count for name, t in self._topics.items()}

    @property
    def topic_counts(self) -> list[TopicCount]:
        return [t.count for t in self._topics.values()]

    @property
    def pending(self) -> int:
        """Messages in the chunk being filled."""
        return self._chunk.messages

    @property
    def size(self) -> int:
        """Bytes in the file."""
        return self._sink.offset if self._sink else self.path.stat().st_size

    @property
    def closed(self) -> bool:
        return self._sink is None

    def schema_text(self, type_name: str) -> str:
        """The schema text stored for a type added."""
        return self._schemas[type_name].data.decode("utf-8")

    def file_metadata(self) -> dict[str, Any]:
        """The rosbag2 ``BagMetadata`` (version 9) of what is in this file so far."""
        return bag_metadata(self.topic_counts, [self.span])

    # --- writing ----------------------------------------------------------------------------

    def add_topic(self, topic: str, type_name: str,
                  offered_qos: Sequence[QosProfile] = (), type_hash: str | None = None,
                  definition: str | None = None) -> None:
        """Register a topic (schema once per type); ``type_hash`` and ``definition`` (the
        ``ros2msg`` schema text) default to the installed type's.

        Raises:
            LogError: for a topic added twice or a type without installed definition.
            WriteFailure: when the file cannot take it.
        """
        self._check_open()
        if topic in self._topics:
            raise LogError(f"topic {topic} already added")
        records = []
        if type_name not in self._schemas:
            schema = Schema(id=len(self._schemas) + 1, name=type_name, encoding=SCHEMA_ENCODING,
                            data=(definition or message_definition(type_name)).encode("utf-8"))
            records.append(schema)
        else:
            schema = self._schemas[type_name]
        if type_hash is None:
            type_hash = type_description_hash(type_name)
        channel = Channel(id=len(self._channels) + 1, topic=topic,
                          message_encoding=MESSAGE_ENCODING, schema_id=schema.id,
                          metadata={"offered_qos_profiles": dump_qos_profiles(offered_qos),
                                    "topic_type_hash": type_hash})
        records.append(channel)
        self._schemas[type_name] = schema
        self._channels.append(channel)
        self._topics[topic] = _Topic(TopicCount(topic, type_name, list(offered_qos), type_hash),
                                     channel.id)
        self._refresh_summary_room()
        self._append(_record(*records))

    def write(self, topic: str, data: bytes, log_time_ns: int | None = None,
              publish_time_ns: int | None = None, sequence: int = 0) -> None:
        """Append one serialized (CDR) message; times in ns since the Unix epoch.

        Raises:
            LogError: for a topic not added.
            WriteFailure: when the writer has stopped (this message is counted as lost).
        """
        if self.failure is not None:
            self._lose_one()
        self._check_open()
        record = self._topics.get(topic)
        if record is None:
            raise LogError(f"topic {topic} not added")
        log_ns = time.time_ns() if log_time_ns is None else int(log_time_ns)
        message = Message(channel_id=record.channel_id, log_time=log_ns, data=data,
                          publish_time=log_ns if publish_time_ns is None else int(publish_time_ns),
                          sequence=int(sequence) & 0xFFFFFFFF)
        chunk = self._chunk
        if chunk.messages and (
                log_ns - chunk.first_ns >= self.policy.max_s * 1e9
                or chunk.records.count + 31 + len(data) > self.policy.max_bytes):
            try:
                self._close_chunk()
            except WriteFailure:
                self._lose_one()
        self._chunk.add(message)
        record.pending += 1
        if self._chunk.records.count >= self.policy.max_bytes:
            self._close_chunk()

    def flush_due(self, now_ns: int | None = None) -> bool:
        """Close the chunk being filled if its first message is :attr:`ChunkPolicy.max_s` old
        at ``now_ns`` (default: now); True when a chunk was written."""
        if self._sink is None or not self._chunk.messages:
            return False
        now_ns = time.time_ns() if now_ns is None else now_ns
        if now_ns - self._chunk.first_ns < self.policy.max_s * 1e9:
            return False
        self._close_chunk()
        return True

    def _refresh_summary_room(self) -> None:
        """Re-estimate the room the closing metadata record needs (after the metadata grew:
        topics added, a bag's files)."""
        self._metadata_room = 2 * len(dump_metadata(self._metadata())) + SUMMARY_MARGIN

    def close(self) -> None:
        """Write the last chunk, the rosbag2 metadata record and the summary; close the file
        (idempotent).

        Raises:
            WriteFailure: when the file system refused (the file then ends with its last
                complete chunk).
        """
        if self._sink is None:
            return
        self._close_chunk()
        self._finish()

    # --- internals --------------------------------------------------------------------------

    def _lose_one(self) -> None:
        """Count a message refused after the failure, and raise the failure again."""
        self.lost += 1
        self.failure.lost = self.lost
        raise self.failure

    def _append(self, data: bytes) -> None:
        """Write records outside chunks (header, schemas, channels), or fail cleanly."""
        if not self._sink.room(len(data) + self._summary_room()):
            self._fail("no space left on the device for more data and the summary")
        try:
            self._sink.write(data)
        except OSError as exc:
            self._fail(f"write failed ({exc.strerror or exc})")

    def _close_chunk(self) -> None:
        chunk = self._chunk
        if not chunk.messages:
            return
        raw = chunk.records.end()
        name = COMPRESSIONS[self.policy.compression]
        data = _COMPRESS[name](raw)
        start = self._sink.offset
        body = _record(Chunk(compression=name, data=data, message_end_time=chunk.last_ns,
                             message_start_time=chunk.first_ns,
                             uncompressed_crc=zlib.crc32(raw), uncompressed_size=len(raw)))
        offsets, indexes = {}, RecordBuilder()
        for channel_id, entries in chunk.index.items():
            offsets[channel_id] = start + len(body) + indexes.count
            MessageIndex(channel_id, entries).write(indexes)
        index_bytes = indexes.end()
        entry = _record(ChunkIndex(
            chunk_length=len(body), chunk_start_offset=start, compression=name,
            compressed_size=len(data), message_end_time=chunk.last_ns,
            message_index_length=len(index_bytes), message_index_offsets=offsets,
            message_start_time=chunk.first_ns, uncompressed_size=len(raw)))
        self._append(body + index_bytes)
        self._chunk_indexes += entry
        self._chunks += 1
        counts = {t.count.name: t.pending for t in self._topics.values() if t.pending}
        for t in self._topics.values():
            t.count.count += t.pending
            t.pending = 0
        self.span.add(counts, chunk.first_ns, chunk.last_ns)
        self._chunk = _Chunk()

    def _summary_room(self) -> int:
        """Bytes the metadata record, summary and footer need if the file closed now, plus the
        next chunk's index entry."""
        channels = len(self._channels)
        return (self._metadata_room + len(self._chunk_indexes) + 512 + 24 * channels
                + sum(len(s.data) + len(s.name) + 40 for s in self._schemas.values())
                + sum(200 + len(c.topic) + sum(len(k) + len(v) + 8 for k, v in
                                               c.metadata.items()) for c in self._channels))

    def _fail(self, reason: str) -> None:
        """Stop for good: drop the chunk being filled, close the file with its summary if the
        file system takes it, raise :class:`WriteFailure`."""
        self.lost += self._chunk.messages
        for t in self._topics.values():
            t.pending = 0
        self._chunk = _Chunk()
        written = sum(self.topics.values())
        summary = False
        try:
            summary = self._write_summary()
        except OSError:
            pass
        finally:
            try:
                self._sink.close()
            except OSError:
                pass
            self._sink = None
        self.failure = WriteFailure(self.path, reason, written, self.lost, summary)
        raise self.failure

    def _finish(self) -> None:
        try:
            if not self._write_summary():
                self._fail("no space left on the device for the summary")
            self._sink.close()
        except OSError as exc:
            self._fail(f"closing failed ({exc.strerror or exc})")
        self._sink = None

    def _write_summary(self) -> bool:
        """Append metadata record, data end, summary and footer in one write; on a write error
        cut the file back to where it was. False when it did not fit."""
        end = self._sink.offset
        meta = _record(Metadata("rosbag2", {"serialized_metadata": dump_metadata(
            self._metadata())}))
        summary_start = end + len(meta) + 13  # 13: the DataEnd record
        groups = [(Opcode.SCHEMA, _record(*self._schemas.values())),
                  (Opcode.CHANNEL, _record(*self._channels)),
                  (Opcode.STATISTICS, _record(self._statistics())),
                  (Opcode.CHUNK_INDEX, bytes(self._chunk_indexes)),
                  (Opcode.METADATA_INDEX, _record(MetadataIndex(offset=end, length=len(meta),
                                                                name="rosbag2")))]
        summary, offsets = bytearray(), []
        for opcode, data in groups:
            if data:
                offsets.append(SummaryOffset(group_opcode=opcode,
                                             group_start=summary_start + len(summary),
                                             group_length=len(data)))
                summary += data
        offset_start = summary_start + len(summary)
        summary += _record(*offsets)
        footer_fields = struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offset_start)
        crc = zlib.crc32(footer_fields, zlib.crc32(summary))
        tail = (meta + _record(DataEnd(0)) + summary + footer_fields + struct.pack("<I", crc)
                + MAGIC)
        if not self._sink.room(len(tail)):
            return False
        try:
            self._sink.write(tail)  # cut back to the last chunk when it fails
        except OSError:
            return False
        return True

    def _statistics(self) -> Statistics:
        counts = {t.channel_id: t.count.count for t in self._topics.values() if t.count.count}
        return Statistics(
            attachment_count=0, channel_count=len(self._channels),
            channel_message_counts=counts, chunk_count=self._chunks,
            message_count=sum(counts.values()),
            message_end_time=self.span.last_ns, message_start_time=self.span.first_ns or 0,
            metadata_count=1, schema_count=len(self._schemas))

    def _check_open(self) -> None:
        if self._sink is None:
            raise self.failure or LogError(f"{self.path} is closed")

    def __enter__(self) -> "McapLogWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
