"""The records of one MCAP chunk, read in bounded memory, each size checked before it is trusted.

A chunk states its uncompressed size and (unless 0) the CRC-32 of its uncompressed records.
:func:`chunk_records` refuses a stated size above :data:`MAX_CHUNK_BYTES` before anything is
decompressed, then decompresses the chunk as a stream (zstd's ``stream_reader``, lz4's
``LZ4FrameDecompressor`` with ``max_length``: reads of at most :data:`READ_BYTES`, so the
libraries allocate no more than that whatever a damaged frame header says) and checks that it
yields exactly the stated size and CRC. Only then are its records parsed, from a second pass
over the stream: nothing of a damaged chunk is handed on, and the memory is a few read blocks
and the record being parsed, not the chunk (a chunk that fits in :data:`WHOLE_BYTES` is kept
from the first pass instead of being decompressed twice). Every record's stated length is
checked against what is left of the chunk before it is read.

Anything wrong raises :class:`ChunkDamage` (one line): the caller skips the chunk and counts it.
"""

from __future__ import annotations

import io
import struct
import zlib
from typing import IO, Iterator

import lz4.frame
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Message, Schema

from ...limits import LIMITS

MAX_CHUNK_BYTES = 2 * int(LIMITS["chunk_size_kib"].high) * 1024
"""The largest uncompressed chunk read, bytes (2 GiB): twice the largest chunk the recorder
writes (``chunk_size_kib``'s limit, 1 GiB), room for the message that closes a chunk and for
other writers. A chunk stating more is skipped as damaged, before any of it is decompressed."""
READ_BYTES = 1 << 20
"""Uncompressed bytes asked of the decompressor at a time."""
WHOLE_BYTES = 16 << 20
"""A chunk up to this size is kept in memory from the check to the parse (decompressed once);
a larger one is decompressed again for the parse."""
_HEADER = struct.Struct("<BQ")  # a record's opcode and length
_MESSAGE = struct.Struct("<HIQQ")  # a message's channel id, sequence, log and publish times
_LIBRARY_ERRORS = (zstandard.ZstdError, RuntimeError, EOFError, OSError, ValueError)
"""What zstandard and lz4 raise for data they cannot decompress."""
_PARSE_ERRORS = (McapError, struct.error, UnicodeDecodeError, ValueError)


class ChunkDamage(ValueError):
    """A chunk whose size, compression, CRC or records are broken (one line)."""


class _Lz4Reader:
    """An lz4 frame as a stream: each read decompresses at most what it asks for
    (``LZ4FrameDecompressor.decompress``'s ``max_length``)."""

    def __init__(self, data: bytes) -> None:
        self._decompressor = lz4.frame.LZ4FrameDecompressor()
        self._data = data

    def read(self, n: int) -> bytes:
        if self._decompressor.eof:
            return b""
        out = self._decompressor.decompress(self._data, max_length=n)
        self._data = b""
        if not out and self._decompressor.needs_input:
            raise EOFError("the lz4 frame is cut short")
        return out

    def __enter__(self) -> "_Lz4Reader":
        return self

    def __exit__(self, *exc: object) -> None:
        pass


def _stream(chunk: Chunk) -> IO[bytes]:
    """The chunk's uncompressed bytes as a stream (no copy of an uncompressed chunk)."""
    if chunk.compression == "":
        return io.BytesIO(chunk.data)
    if chunk.compression == "zstd":
        return zstandard.ZstdDecompressor().stream_reader(chunk.data)
    if chunk.compression == "lz4":
        return _Lz4Reader(chunk.data)  # type: ignore[return-value]
    raise ChunkDamage(f"compression {chunk.compression!r} is not one this reader knows")


def _read(stream: IO[bytes], n: int) -> bytes:
    """Exactly ``n`` bytes of ``stream`` (fewer only at its end)."""
    parts, left = [], n
    while left:
        part = stream.read(min(left, READ_BYTES))
        if not part:
            break
        parts.append(part)
        left -= len(part)
    return parts[0] if len(parts) == 1 else b"".join(parts)


def _checked(chunk: Chunk) -> bytes | None:
    """Decompress the chunk once, checking its size and CRC; its bytes when it fits in
    :data:`WHOLE_BYTES`, else None (the parse decompresses it again)."""
    size = chunk.uncompressed_size
    if size > MAX_CHUNK_BYTES:
        raise ChunkDamage(f"states {size} bytes uncompressed, over the {MAX_CHUNK_BYTES} a "
                          "chunk may hold")
    keep = size <= WHOLE_BYTES
    kept, crc, n = [], 0, 0
    try:
        with _stream(chunk) as stream:
            while n <= size:
                block = stream.read(min(READ_BYTES, size + 1 - n))
                if not block:
                    break
                n += len(block)
                crc = zlib.crc32(block, crc)
                if keep:
                    kept.append(block)
    except _LIBRARY_ERRORS as exc:
        raise ChunkDamage(f"{chunk.compression} data broken ({exc})") from None
    if n != size:
        raise ChunkDamage(f"decompresses to {'more than ' if n > size else ''}{n} bytes, it "
                          f"states {size}")
    if chunk.uncompressed_crc and crc != chunk.uncompressed_crc:
        raise ChunkDamage(f"CRC {crc:08x}, it states {chunk.uncompressed_crc:08x}")
    return b"".join(kept) if keep else None


def chunk_records(chunk: Chunk) -> Iterator[Schema | Channel | Message]:
    """The schema, channel and message records of ``chunk`` (others are skipped), once the
    whole chunk has been checked (see the module docstring).

    Raises:
        ChunkDamage: for a chunk that is not whole (before any record), or a record in it that
            is broken (the records before it have been yielded).
    """
    whole = _checked(chunk)
    size = chunk.uncompressed_size
    try:
        with io.BytesIO(whole) if whole is not None else _stream(chunk) as stream:
            left = size
            while left:
                head = _read(stream, _HEADER.size)
                if len(head) < _HEADER.size:
                    raise ChunkDamage("a record is cut at the chunk's end")
                opcode, length = _HEADER.unpack(head)
                left -= _HEADER.size
                if length > left:
                    raise ChunkDamage(f"a record states {length} bytes, the chunk holds {left} "
                                      "more")
                left -= length
                if opcode == Opcode.MESSAGE:  # its fields, then its data read as they are
                    if length < _MESSAGE.size:
                        raise ChunkDamage(f"a message of {length} bytes, shorter than its "
                                          "fields")
                    channel, sequence, log_time, publish_time = _MESSAGE.unpack(
                        _read(stream, _MESSAGE.size))
                    data = _read(stream, length - _MESSAGE.size)
                    if len(data) < length - _MESSAGE.size:
                        raise ChunkDamage("a message is cut at the chunk's end")
                    yield Message(channel_id=channel, sequence=sequence, log_time=log_time,
                                  publish_time=publish_time, data=data)
                    continue
                body = _read(stream, length)
                if opcode == Opcode.CHANNEL:
                    yield Channel.read(ReadDataStream(io.BytesIO(body)))
                elif opcode == Opcode.SCHEMA:
                    yield Schema.read(ReadDataStream(io.BytesIO(body)))
    except _LIBRARY_ERRORS + _PARSE_ERRORS as exc:
        if isinstance(exc, ChunkDamage):
            raise
        raise ChunkDamage(f"a record is broken ({type(exc).__name__}: {exc})") from None
