"""Reading: :class:`McapLog`, a linear scan of an MCAP log (one file or a bag folder), complete
or cut short.

It needs no summary, so it reads complete, truncated and damaged files alike, as fast as the
disk delivers: a chunk whose size, CRC, compression or records are broken is skipped and
counted (:mod:`.chunk`: checked whole before any of its records is handed on, in memory of a
few blocks whatever its size), a file that ends inside a record ends there (:class:`FileScan`
says what was met). :meth:`McapLog.read_topics` uses the summaries when every file has one.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, DataEnd, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from ..files import open_regular
from .bag import log_files
from .chunk import ChunkDamage, chunk_records
from .definitions import LogError
from .metadata import parse_metadata, read_metadata_yaml
from .qos import QosProfile, parse_qos_profiles
from .sink import MAGIC

_DAMAGE = (McapError, struct.error, EOFError, ValueError, OSError, RuntimeError)
"""What a damaged or cut record raises in the mcap package's reader."""


@dataclass(frozen=True)
class LogTopic:
    """A channel of a log: topic, type and what rosbag2 recorded about its publishers."""

    topic: str
    type_name: str
    schema_encoding: str
    schema_text: str
    message_encoding: str
    offered_qos: tuple[QosProfile, ...]
    type_hash: str


@dataclass(frozen=True)
class LogMessage:
    """One message as stored: serialized bytes and its times (ns since the Unix epoch)."""

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes


@dataclass
class FileScan:
    """What a linear pass over one MCAP file met.

    Attributes:
        path: the file.
        size: its size, bytes.
        chunks: chunks read; ``bad_chunks`` of them skipped (size, CRC, compression or records
            broken), ``damage`` saying for each where it starts (byte offset) and why.
        compression: chunk compressions met (``''`` for none).
        complete_bytes: offset after the last complete record.
        footer: whether the file ends with its footer (closed by its writer).
        truncated: whether it ends before its footer (a killed writer: inside a record or
            between two) or is damaged past repair.
        metadata: the rosbag2 bag metadata record, when the file has one.
    """

    path: Path
    size: int = 0
    chunks: int = 0
    bad_chunks: int = 0
    damage: list[str] = field(default_factory=list)
    compression: set[str] = field(default_factory=set)
    complete_bytes: int = 0
    footer: bool = False
    truncated: bool = False
    metadata: dict[str, Any] | None = None


def check_magic(path: Path) -> None:
    """Raises :class:`LogError` unless ``path`` is a regular file (a FIFO would block the
    reader) that starts like an MCAP file."""
    try:
        with os.fdopen(open_regular(path), "rb") as f:
            magic = f.read(len(MAGIC))
    except OSError as exc:
        raise LogError(f"{path}: cannot read ({exc.strerror})") from exc
    except ValueError as exc:  # not a regular file
        raise LogError(str(exc)) from None
    if magic != MAGIC:
        raise LogError(f"{path}: not an MCAP file")


def scan_file(scan: FileScan) -> Iterator[Schema | Channel | Message | Metadata]:
    """The schema, channel, message and metadata records of ``scan.path`` in file order (those
    inside chunks too), filling ``scan`` as it goes, up to the data end or where the file is
    cut or damaged (the summary section is read for its footer only)."""
    path = scan.path
    scan.size = path.stat().st_size
    summary = False
    with path.open("rb") as f:
        records = StreamReader(f, emit_chunks=True, record_size_limit=scan.size).records
        while True:
            try:
                record = next(records)
            except StopIteration:
                return
            except _DAMAGE:  # cut inside a record (killed writer) or damaged there
                scan.truncated = True
                return
            start, scan.complete_bytes = scan.complete_bytes, f.tell()
            if isinstance(record, Footer):
                scan.footer = True
                return
            if summary:
                continue
            if isinstance(record, DataEnd):
                summary = True
            elif isinstance(record, Chunk):
                scan.chunks += 1
                scan.compression.add(record.compression)
                try:
                    yield from chunk_records(record)
                except ChunkDamage as exc:
                    scan.bad_chunks += 1
                    scan.damage.append(f"chunk at byte {start}: {exc}")
            elif isinstance(record, (Schema, Channel, Message)):
                yield record
            elif isinstance(record, Metadata):
                if record.name == "rosbag2":
                    scan.metadata = parse_metadata(record.metadata.get("serialized_metadata", ""))
                yield record


@dataclass
class McapLog:
    """Linear reader of an MCAP log, one file or a bag folder, complete or cut short.

    ``messages()`` yields the messages in file order (a folder's files in recording order);
    :attr:`topics` fills as channels are met; after a full pass :attr:`scans` says per file what
    was met, :attr:`truncated` whether a file ended early (a killed writer), and
    :attr:`metadata` holds the rosbag2 bag metadata (a folder's ``metadata.yaml``, else the
    file's ``rosbag2`` record) when there is one.
    """

    path: Path
    topics: dict[str, LogTopic] = field(default_factory=dict)
    metadata: dict[str, Any] | None = None
    scans: list[FileScan] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.path = Path(self.path)
        self.files = log_files(self.path)
        for file in self.files:
            check_magic(file)
        if self.path.is_dir():
            self.metadata = read_metadata_yaml(self.path)

    @property
    def truncated(self) -> bool:
        return any(s.truncated for s in self.scans)

    @property
    def damage_note(self) -> str | None:
        """After a pass: ``N damaged chunks skipped (first: FILE: chunk at byte B: why)``, or
        None when no chunk was damaged."""
        bad = sum(s.bad_chunks for s in self.scans)
        first = next((f"{s.path.name}: {s.damage[0]}" for s in self.scans if s.damage), "")
        return f"{bad} damaged chunk{'s' if bad > 1 else ''} skipped (first: {first})" \
            if bad else None

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[LogMessage]:
        """Messages in file order, optionally only those of ``topics``."""
        wanted = None if topics is None else set(topics)
        self.scans = []
        for file in self.files:
            scan = FileScan(file)
            self.scans.append(scan)
            schemas: dict[int, Schema] = {}
            channels: dict[int, Channel] = {}
            for record in scan_file(scan):
                if isinstance(record, Message):
                    channel = channels.get(record.channel_id)
                    if channel is None:
                        raise LogError(f"{file}: message on unknown channel "
                                       f"{record.channel_id}")
                    if wanted is None or channel.topic in wanted:
                        yield LogMessage(channel.topic, self.topics[channel.topic].type_name,
                                         record.log_time, record.publish_time, record.sequence,
                                         record.data)
                elif isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                    self._add_topic(record, schemas.get(record.schema_id))
            if not self.path.is_dir() and scan.metadata is not None:
                self.metadata = scan.metadata

    def read_topics(self) -> dict[str, LogTopic]:
        """Every topic of the log: from the summaries when every file has one, else by a
        scan."""
        summaries = []
        for file in self.files:
            try:
                with file.open("rb") as f:
                    summaries.append(make_reader(f).get_summary())
            except _DAMAGE:
                summaries.append(None)
        if any(s is None for s in summaries):
            for _ in self.messages():
                pass
        else:
            for summary in summaries:
                for channel in summary.channels.values():
                    self._add_topic(channel, summary.schemas.get(channel.schema_id))
        return self.topics

    def _add_topic(self, channel: Channel, schema: Schema | None) -> None:
        self.topics[channel.topic] = LogTopic(
            topic=channel.topic,
            type_name=schema.name if schema else "",
            schema_encoding=schema.encoding if schema else "",
            schema_text=schema.data.decode("utf-8", "replace") if schema else "",
            message_encoding=channel.message_encoding,
            offered_qos=tuple(parse_qos_profiles(channel.metadata.get("offered_qos_profiles", ""))),
            type_hash=channel.metadata.get("topic_type_hash", ""),
        )
