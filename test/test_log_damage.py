"""Damaged and oversized MCAP chunks (issue 25): skipped and counted by ``log info``, ``log
recover`` and ``analyze``, the rest of the log read; a chunk's stated sizes checked before any
of it is decompressed; memory of a few blocks, not of a chunk, whatever its size. Outputs never
written through a link or over a file that is not one of ours.

The faults are made in the bytes of files our writer wrote (a zstd or lz4 frame header
overwritten, a chunk's stated size changed); the recovered files are opened by ``rosbags`` and the
``mcap`` package's indexed reader.
"""

from __future__ import annotations

import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, DataEnd, Footer, Header, Message, Schema

from bearing_ros import cli
from bearing_ros.io import mcap as mcap_io
from bearing_ros.io.files import replacing, write_replacing
from bearing_ros.io.mcap.chunk import MAX_CHUNK_BYTES, ChunkDamage, chunk_records
from bearing_ros.io.mcap.sink import MAGIC

from test_bag import (add_stream_topics, mcap_indexed_counts, rosbags_counts, run_cli_json,
                      write_stream)
from test_mcap_io import ARRAY, vibration_message

CHUNKS_PER_LOG = 11
CHUNK_HEAD = 1 + 8 + 8 + 8 + 8 + 4  # opcode, length, start and end time, size, CRC


def chunk_indexes(path: Path) -> list:
    with path.open("rb") as f:
        return make_reader(f).get_summary().chunk_indexes


def written_log(path: Path, compression: str, messages: int = 300) -> list:
    """A closed log of ``messages`` vibration chunks (3 s at 25.6 kHz with 300) in about
    :data:`CHUNKS_PER_LOG` MCAP chunks; its chunk indexes."""
    policy = mcap_io.ChunkPolicy(max_bytes=messages * 4200 // CHUNKS_PER_LOG,
                                 compression=compression)
    with mcap_io.McapLogWriter(path, policy) as writer:
        add_stream_topics(writer)
        write_stream(writer, messages)
    return chunk_indexes(path)


def damage(path: Path, out: Path, chunk, offset: int, data: bytes) -> None:
    """``out``: ``path`` with ``data`` written at ``offset`` into ``chunk``'s data (past its
    compression name)."""
    raw = bytearray(path.read_bytes())
    at = chunk.chunk_start_offset + CHUNK_HEAD + 4 + len(chunk.compression) + 8 + offset
    raw[at:at + len(data)] = data
    out.write_bytes(bytes(raw))


def messages_in(path: Path, chunk) -> int:
    """Messages of ``path`` logged within ``chunk``'s time span."""
    return sum(1 for m in mcap_io.McapLog(path).messages()
               if chunk.message_start_time <= m.log_time_ns <= chunk.message_end_time)


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_a_damaged_chunk_is_skipped_and_counted_the_rest_read(tmp_path, compression,
                                                              capsys) -> None:
    """8 bytes of chunk 2's frame header overwritten: every reader skips that chunk, says so,
    and reads all the others; the recovered log opens in rosbags and the mcap package."""
    whole, broken = tmp_path / "whole.mcap", tmp_path / "broken.mcap"
    chunks = written_log(whole, compression)
    assert len(chunks) >= CHUNKS_PER_LOG - 1
    damage(whole, broken, chunks[2], 0, b"\xa5" * 8)
    total = sum(1 for _ in mcap_io.McapLog(whole).messages())
    lost = messages_in(whole, chunks[2])
    log = mcap_io.McapLog(broken)
    assert sum(1 for _ in log.messages()) == total - lost > 0
    assert log.scans[0].bad_chunks == 1 and not log.truncated
    assert f"chunk at byte {chunks[2].chunk_start_offset}: {compression} data broken" in \
        log.damage_note
    info = run_cli_json("log", "info", str(broken), "--json")
    assert info["files"][0]["bad_chunks"] == 1 and not info["complete"]
    assert info["messages"] == total - lost
    assert cli.main(["log", "info", str(broken)]) == 0
    assert "Damaged chunks:" in capsys.readouterr().out
    fixed = tmp_path / "fixed.mcap"
    result = run_cli_json("log", "recover", str(broken), "-o", str(fixed), "--json")
    assert result["messages"] == total - lost and result["files"][0]["bad_chunks"] == 1
    vibration = sum(1 for m in mcap_io.McapLog(whole).messages() if m.topic == "/vibration")
    lost_vibration = sum(1 for m in mcap_io.McapLog(whole).messages() if m.topic == "/vibration"
                         and chunks[2].message_start_time <= m.log_time_ns
                         <= chunks[2].message_end_time)
    assert rosbags_counts(fixed)["/vibration"] == vibration - lost_vibration
    assert mcap_indexed_counts(fixed)["/vibration"] == vibration - lost_vibration
    report = run_cli_json("analyze", str(broken), "--no-model", "--json")
    assert any("1 damaged chunk skipped" in n for n in report["notices"]), report["notices"]
    assert report["counters"]["dropped_samples"] > 0  # the chunks lost with it


def test_stated_sizes_are_checked_before_anything_is_decompressed(tmp_path) -> None:
    """A chunk stating more than the limit, one whose frame yields more than it states, and one
    whose data is cut: each refused in one line, nothing allocated for what they claim."""
    records = RecordBuilder()
    for k in range(3):
        Message(channel_id=1, sequence=k, log_time=k, publish_time=k,
                data=bytes(1000)).write(records)
    raw = records.end()
    packed = zstandard.compress(raw)

    def chunk(data: bytes, size: int, compression: str = "zstd") -> Chunk:
        return Chunk(compression=compression, data=data, message_start_time=0,
                     message_end_time=2, uncompressed_crc=zlib.crc32(raw),
                     uncompressed_size=size)

    assert [m.sequence for m in chunk_records(chunk(packed, len(raw)))] == [0, 1, 2]
    for bad, words in ((chunk(packed, 10**12), f"over the {MAX_CHUNK_BYTES}"),
                       (chunk(packed, len(raw) - 100), "decompresses to more than"),
                       (chunk(packed[:len(packed) // 2], len(raw)), "decompresses to 0 bytes"),
                       (chunk(raw[:-10] + b"\xff" * 10, len(raw), ""), "CRC"),
                       (chunk(packed, len(raw), "bz2"), "not one this reader knows")):
        with pytest.raises(ChunkDamage, match=words):
            list(chunk_records(bad))
    # a record stating more than the chunk holds, with the chunk's CRC right
    lying = bytearray(raw)
    struct.pack_into("<Q", lying, 1, 10**9)
    honest = Chunk(compression="", data=bytes(lying), message_start_time=0, message_end_time=2,
                   uncompressed_crc=zlib.crc32(bytes(lying)), uncompressed_size=len(lying))
    with pytest.raises(ChunkDamage, match="a record states 1000000000 bytes"):
        list(chunk_records(honest))


def one_chunk_log(path: Path, messages: int, samples: int) -> int:
    """A closed MCAP file of one zstd chunk holding ``messages`` zero vibration chunks of
    ``samples`` samples (compressed as they are made: the test never holds the chunk); the
    chunk's uncompressed size."""
    compressor = zstandard.ZstdCompressor().compressobj()
    packed, crc, size = [], 0, 0
    for k in range(messages):
        builder = RecordBuilder()
        Message(channel_id=1, sequence=k, log_time=10**9 + k, publish_time=10**9 + k,
                data=vibration_message(k * samples, k, np.zeros((2, samples)))).write(builder)
        record = builder.end()
        crc, size = zlib.crc32(record, crc), size + len(record)
        packed.append(compressor.compress(record))
    packed.append(compressor.flush())
    out = RecordBuilder()
    Header(profile="ros2", library="test").write(out)
    Schema(id=1, name=ARRAY, encoding="ros2msg",
           data=mcap_io.message_definition(ARRAY).encode()).write(out)
    Channel(id=1, topic="/vibration", message_encoding="cdr", schema_id=1,
            metadata={}).write(out)
    Chunk(compression="zstd", data=b"".join(packed), message_start_time=10**9,
          message_end_time=10**9 + messages, uncompressed_crc=crc,
          uncompressed_size=size).write(out)
    DataEnd(0).write(out)
    Footer(summary_start=0, summary_offset_start=0, summary_crc=0).write(out)
    path.write_bytes(MAGIC + out.end() + MAGIC)
    return size


def peak_rss_mib(*args: str) -> float:
    """Peak RSS of ``bearing-ros ARGS`` run in a child process, MiB (it must exit 0)."""
    code = ("import resource, subprocess, sys; "
            "p = subprocess.run([sys.executable, '-m', 'bearing_ros.cli', *sys.argv[1:]], "
            "capture_output=True, text=True); "
            "assert p.returncode == 0, p.stdout + p.stderr; "
            "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
    out = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    return int(out.stdout.split()[-1]) / 1024


def test_reading_and_recovering_take_memory_of_blocks_not_of_the_chunk(tmp_path) -> None:
    """A log of one 256 MB zstd chunk (under 100 kB on disk) is described and recovered in
    little more than a small log takes: the chunk is checked and parsed as a stream. Before
    issue 25 the reader held the chunk twice (a 820 MB chunk: 1.7 GB)."""
    big, small = tmp_path / "big.mcap", tmp_path / "small.mcap"
    size = one_chunk_log(big, 625, 25_600)
    one_chunk_log(small, 5, 25_600)
    assert size > 250e6 and big.stat().st_size < 200_000
    base = peak_rss_mib("log", "info", str(small))
    info = peak_rss_mib("log", "info", str(big))
    recovered = peak_rss_mib("log", "recover", str(big), "-o", str(tmp_path / "fixed.mcap"))
    assert info - base < 48 and recovered - base < 48, (base, info, recovered)
    assert rosbags_counts(tmp_path / "fixed.mcap")["/vibration"] == 625


# --- outputs: never through a link, never over a file that is not ours --------------------------

def test_files_are_replaced_whole_and_never_written_through_a_link(tmp_path) -> None:
    target = tmp_path / "elsewhere.txt"
    target.write_text("a user's file")
    link = tmp_path / "named.txt"
    link.symlink_to(target)
    write_replacing(link, "ours")
    assert target.read_text() == "a user's file" and not link.is_symlink()
    assert link.read_text() == "ours"
    with pytest.raises(RuntimeError, match="midway"):
        with replacing(link) as handle:
            handle.write(b"half")
            raise RuntimeError("midway")
    assert link.read_text() == "ours" and sorted(p.name for p in tmp_path.iterdir()) == \
        ["elsewhere.txt", "named.txt"]


def test_overwrite_removes_only_what_a_bag_of_ours_holds(tmp_path) -> None:
    """``overwrite`` (the recorder's ``overwrite:=true``, ``log recover --overwrite``): a garbage
    metadata.yaml, rosbag2 metadata of another storage, a link for the output, and a file that
    is not MCAP are refused with the reason, every file left as it was."""
    user = tmp_path / "user"
    user.mkdir()
    (user / "metadata.yaml").write_text("just: notes\n")
    (user / "data.mcap").write_bytes(b"a user's recording")
    other = tmp_path / "sqlite"
    mcap_io.BagWriter(other).close()
    (other / "metadata.yaml").write_text((other / "metadata.yaml").read_text()
                                         .replace("storage_identifier: mcap",
                                                  "storage_identifier: sqlite3"))
    target = tmp_path / "target.mcap"
    with mcap_io.McapLogWriter(target) as writer:
        add_stream_topics(writer)
        write_stream(writer, 3)
    link, text = tmp_path / "link.mcap", tmp_path / "text.mcap"
    link.symlink_to(target)
    text.write_text("not a log")
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    for output, words in ((user, "not rosbag2 bag metadata"), (other, "not an MCAP bag's"),
                          (link, "is a link"), (text, "is not an MCAP file")):
        with pytest.raises(mcap_io.OutputExists, match=words):
            mcap_io.open_writer(output, overwrite=True)
        assert cli.main(["log", "recover", str(target), "-o", str(output), "--overwrite"]) == 2
    assert {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()} == before
    assert link.is_symlink()
