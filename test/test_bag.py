"""Bag folders, bounded loss, no overwrite, full disks and recovery, without ROS processes.

The independent readers are ``rosbags`` (``AnyReader`` on a bag folder, ``Reader`` on a file)
and the ``mcap`` package's indexed reader; faults are made as users meet them: a writer that
never closes (the file as a SIGKILL leaves it), files cut at every kind of offset, a flipped
byte, a full tmpfs, a write error injected into the writer's file, a process file-size limit.
"""

from __future__ import annotations

import errno
import json
import os
import resource
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader

from bearing_ros import cli
from bearing_ros.io import mcap as mcap_io
from bearing_ros.io.mcap.recover import recover
from bearing_ros.io.mcap.sink import FileSink

from test_mcap_io import ARRAY, DIAG, LATCHED, STRING, diag_message, meta_message, \
    vibration_message

T0 = 1_700_000_000_000_000_000
STEP_NS = 100_000_000  # 0.1 s between chunks, as the simulator sends them


def add_stream_topics(writer) -> None:
    writer.add_topic("/vibration/meta", STRING, [LATCHED])
    writer.add_topic("/vibration", ARRAY, [mcap_io.QosProfile(depth=50)])
    writer.add_topic("/diagnostics", DIAG, [mcap_io.QosProfile()])


def write_stream(writer, n: int, samples: int = 256, start: int = 0) -> list[int]:
    """``n`` vibration chunks 0.1 s apart (a status every 10th); returns the log times."""
    rng = np.random.default_rng(start)
    times = []
    if start == 0:
        writer.write("/vibration/meta", meta_message()[1], T0)
    for k in range(start, start + n):
        t = T0 + k * STEP_NS + 1
        writer.write("/vibration", vibration_message(k * samples, k,
                                                     rng.standard_normal((2, samples))), t)
        times.append(t)
        if k % 10 == 9:
            writer.write("/diagnostics", diag_message(), t + 1)
    return times


def rosbags_counts(path: Path) -> dict[str, int]:
    """Messages per topic as rosbags reads them (every message deserialized)."""
    counts: dict[str, int] = {}
    with AnyReader([path]) as reader:
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    return counts


def mcap_indexed_counts(path: Path) -> dict[str, int]:
    """Messages per topic through the mcap package's summary and chunk indexes."""
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes, path
        counts: dict[str, int] = {}
        for _, channel, _ in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    stats = {summary.channels[c].topic: n
             for c, n in summary.statistics.channel_message_counts.items()}
    assert stats == counts
    return counts


def metadata_counts(folder: Path) -> tuple[dict[str, int], list[dict]]:
    info = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in info["topics_with_message_count"]}
    assert info["message_count"] == sum(counts.values())
    return counts, info["files"]


def test_bag_folder_opens_in_rosbags_with_metadata_counts(tmp_path) -> None:
    """Split by size into several files; metadata.yaml, every file's own record and its
    summary agree with what rosbags and mcap read."""
    folder = tmp_path / "run1"
    writer = mcap_io.BagWriter(folder, mcap_io.ChunkPolicy(max_bytes=64 * 1024),
                               max_file_bytes=1_000_000)
    add_stream_topics(writer)
    write_stream(writer, 120, samples=2048)  # 32 kB a chunk
    writer.close()
    files = [folder / f"run1_{k}.mcap" for k in range(len(list(folder.glob("*.mcap"))))]
    assert all(f.is_file() for f in files) and len(files) >= 3
    counts, file_entries = metadata_counts(folder)
    assert counts == rosbags_counts(folder) == {"/vibration/meta": 1, "/vibration": 120,
                                                "/diagnostics": 12}
    assert [e["path"] for e in file_entries] == [f.name for f in files]
    for file, entry in zip(files, file_entries):
        per_file = mcap_indexed_counts(file)
        assert entry["message_count"] == sum(per_file.values())
        with Reader(file) as reader:  # each file alone, as rosbags reads a storage file
            assert reader.message_count == entry["message_count"]
        assert file.stat().st_size < 1_000_000 + 2 * 64 * 1024
    # the rosbag2 record in the last file holds the whole bag's metadata, as rosbag2 writes it
    log = mcap_io.McapLog(files[-1])
    list(log.messages())
    assert log.scans[0].metadata["message_count"] == 133
    assert log.scans[0].metadata["relative_file_paths"] == [f.name for f in files]
    # the player's reader gets the folder's messages in recording order
    assert [m.log_time_ns for m in mcap_io.McapLog(folder).messages()
            if m.topic == "/vibration"] == sorted(T0 + k * STEP_NS + 1 for k in range(120))


def test_split_by_duration_and_iter_vibration_across_files(tmp_path) -> None:
    folder = tmp_path / "timed"
    with_limits = mcap_io.BagWriter(folder, max_file_s=2.0)
    add_stream_topics(with_limits)
    write_stream(with_limits, 65)
    with_limits.close()
    _, files = metadata_counts(folder)
    assert len(files) == 4  # 6.5 s in files of at most 2 s
    assert all(f["duration"]["nanoseconds"] < 2e9 for f in files)
    assert [c.chunk.sequence for c in mcap_io.iter_vibration(folder)] == list(range(65))


def test_existing_output_is_never_overwritten(tmp_path) -> None:
    single = tmp_path / "old.mcap"
    with mcap_io.McapLogWriter(single) as writer:
        add_stream_topics(writer)
        write_stream(writer, 30)
    before = single.read_bytes()
    with pytest.raises(mcap_io.OutputExists, match="exists; not overwritten"):
        mcap_io.open_writer(single)
    folder = tmp_path / "bag"
    mcap_io.BagWriter(folder).close()
    with pytest.raises(mcap_io.OutputExists, match="exists"):
        mcap_io.open_writer(folder)
    assert single.read_bytes() == before
    # overwrite: a file is replaced; a bag folder's files are removed (those its metadata.yaml
    # names, and the next split a killed recorder opened); a folder holding more is not touched
    mcap_io.open_writer(single, overwrite=True).close()
    assert sum(rosbags_counts(single).values()) == 0
    (folder / "bag_1.mcap").write_bytes(b"opened by a recorder killed before it listed it")
    replaced = mcap_io.open_writer(folder, overwrite=True)
    replaced.close()
    assert sorted(p.name for p in folder.iterdir()) == ["bag_0.mcap", "metadata.yaml"]
    for name, content in (("notes.txt", "keep me"), ("bag_7.mcap", "not this bag's")):
        (folder / name).write_text(content)
        with pytest.raises(mcap_io.OutputExists, match=f"does not name .{name}"):
            mcap_io.open_writer(folder, overwrite=True)
        assert (folder / name).read_text() == content and (folder / "bag_0.mcap").exists()
        (folder / name).unlink()
    with pytest.raises(mcap_io.LogError, match="cannot be split"):
        mcap_io.open_writer(tmp_path / "x.mcap", max_file_bytes=10)


def test_chunks_hold_at_most_their_size_and_age(tmp_path) -> None:
    path = tmp_path / "chunks.mcap"
    policy = mcap_io.ChunkPolicy(max_bytes=100_000, max_s=0.5)
    with mcap_io.McapLogWriter(path, policy) as writer:
        add_stream_topics(writer)
        write_stream(writer, 40, samples=1024)  # 16 kB every 0.1 s: the age limit closes them
        write_stream(writer, 40, samples=4096, start=40)  # 64 kB: the size limit closes them
        assert writer.pending > 0
        assert not writer.flush_due(T0 + 80 * STEP_NS)  # the last chunk is young
        assert writer.flush_due(T0 + 90 * STEP_NS)
        assert writer.pending == 0
    with path.open("rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    spans = [c.message_end_time - c.message_start_time for c in chunks]
    assert max(spans) < 0.5e9
    big = [c.uncompressed_size for c in chunks if c.message_start_time > T0 + 40 * STEP_NS]
    assert max(big) <= 100_000 and len(big) >= 20
    assert mcap_indexed_counts(path)["/vibration"] == 80


def test_unclosed_writer_loses_at_most_one_chunk_and_recovers(tmp_path) -> None:
    """The file as a SIGKILL leaves it: readable linearly, refused by indexed readers, and
    after recovery read by rosbags, with at most the last second missing."""
    folder = tmp_path / "killed"
    writer = mcap_io.BagWriter(folder, max_file_bytes=1_500_000)  # 1 s or 1 MiB chunks
    add_stream_topics(writer)
    times = write_stream(writer, 95, samples=2560)  # 41 kB chunks, as the simulator's
    assert 0 < writer.pending
    left = tmp_path / "left"
    shutil.copytree(folder, left)  # what is on disk now; the writer never closes
    writer.close()
    on_disk = [m.log_time_ns for m in mcap_io.McapLog(left).messages() if m.topic == "/vibration"]
    assert on_disk == times[:len(on_disk)]
    assert times[-1] - on_disk[-1] <= 1e9  # at most 1 s lost
    with pytest.raises(Exception):  # noqa: B017 - rosbags refuses a file without summary
        rosbags_counts(left)
    info = run_cli_json("log", "info", str(left), "--json")
    assert not info["complete"] and info["metadata_agrees"] is False
    assert info["topics"]["/vibration"]["count"] == len(on_disk)

    fixed = tmp_path / "fixed"
    out = run_cli_json("log", "recover", str(left), "-o", str(fixed), "--json")
    assert out["topics"]["/vibration"] == len(on_disk)
    assert len(mcap_io.log_files(fixed)) == len(mcap_io.log_files(left)) == 3
    counts, _ = metadata_counts(fixed)
    assert counts == rosbags_counts(fixed) == {"/vibration/meta": 1, "/vibration": len(on_disk),
                                               "/diagnostics": len(on_disk) // 10}
    single = tmp_path / "fixed.mcap"
    assert run_cli_json("log", "recover", str(left), "-o", str(single),
                        "--json")["messages"] == sum(counts.values())
    assert mcap_indexed_counts(single) == counts  # a bag folder into one file


def run_cli_json(*args: str) -> dict:
    from contextlib import redirect_stdout
    from io import StringIO

    out = StringIO()
    with redirect_stdout(out):
        assert cli.main(list(args)) == 0, out.getvalue()
    return json.loads(out.getvalue())


def test_recover_from_any_cut_and_a_damaged_chunk(tmp_path) -> None:
    """Every cut offset gives a valid file holding exactly the complete chunks before it (their
    message indexes may be cut: they are rebuilt); a chunk with a flipped byte is skipped, the
    chunks after it are kept."""
    path = tmp_path / "whole.mcap"
    policy = mcap_io.ChunkPolicy(max_bytes=20_000)
    with mcap_io.McapLogWriter(path, policy) as writer:
        add_stream_topics(writer)
        write_stream(writer, 60)
    with path.open("rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    data = path.read_bytes()
    ends = [c.chunk_start_offset + c.chunk_length for c in chunks]  # indexes are rebuilt
    complete = [sum(1 for m in mcap_io.McapLog(path).messages()  # messages per chunk prefix
                    if m.topic == "/vibration" and m.log_time_ns <= c.message_end_time)
                for c in chunks]
    for k, cut in enumerate((chunks[0].chunk_start_offset - 3, ends[2] - 1, ends[2], ends[2] + 5,
                             ends[-1] + 40, len(data) - 10)):  # header, chunk, index, summary
        broken = tmp_path / f"cut{k}.mcap"
        broken.write_bytes(data[:cut])
        result = recover(broken, tmp_path / f"fixed{k}.mcap")
        expected = max([n for c, n in zip(ends, complete) if c <= cut], default=0)
        assert result.topics.get("/vibration", 0) == expected, (k, cut)
        assert rosbags_counts(result.output).get("/vibration", 0) == expected
    damaged = bytearray(data)
    middle = chunks[3]
    damaged[middle.chunk_start_offset + middle.chunk_length // 2] ^= 0xFF
    (tmp_path / "damaged.mcap").write_bytes(bytes(damaged))
    log = mcap_io.McapLog(tmp_path / "damaged.mcap")
    got = [m for m in log.messages() if m.topic == "/vibration"]
    assert log.scans[0].bad_chunks == 1 and not log.truncated
    assert len(got) == 60 - (complete[3] - complete[2])
    result = recover(log.path, tmp_path / "undamaged.mcap")
    assert rosbags_counts(result.output)["/vibration"] == len(got)


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_compressed_chunks_read_by_rosbags_and_mcap(tmp_path, compression) -> None:
    folder = tmp_path / compression
    writer = mcap_io.BagWriter(folder, mcap_io.ChunkPolicy(compression=compression))
    add_stream_topics(writer)
    write_stream(writer, 30)
    writer.close()
    assert rosbags_counts(folder)["/vibration"] == 30
    assert mcap_indexed_counts(folder / f"{compression}_0.mcap")["/vibration"] == 30
    info = run_cli_json("log", "info", str(folder), "--json")
    assert info["files"][0]["compression"] == [compression] and info["metadata_agrees"]


def test_log_info_finds_gaps_in_the_sample_index(tmp_path) -> None:
    path = tmp_path / "gappy.mcap"
    with mcap_io.McapLogWriter(path) as writer:
        add_stream_topics(writer)
        write_stream(writer, 10)
        write_stream(writer, 5, start=13)  # chunks 10-12 lost: 768 samples
        write_stream(writer, 2, start=2)  # the source restarted
    stream = run_cli_json("log", "info", str(path), "--json")["streams"]["/vibration"]
    assert stream["chunks"] == 17 and stream["fs_hz"] == 25600.0
    assert [(g["first_sample"], g["missing"]) for g in stream["gaps"]] == [
        (13 * 256, 3 * 256), (2 * 256, 2 * 256 - 18 * 256)]
    assert stream["missing_samples"] == 768


# --- full disks and write errors -----------------------------------------------------------

def fill(writer, samples: int = 2560) -> tuple[int, mcap_io.WriteFailure]:
    """Write until the writer fails; returns the messages given to it and the failure."""
    given = 0
    write = writer.write

    def counted(*args, **kwargs) -> None:
        nonlocal given
        given += 1
        write(*args, **kwargs)

    writer.write = counted
    with pytest.raises(mcap_io.WriteFailure) as failure:
        add_stream_topics(writer)
        write_stream(writer, 10_000, samples=samples)
    return given, failure.value


def test_full_tmpfs_stops_cleanly_with_exact_counts(small_disk) -> None:
    folder = small_disk / "full"
    writer = mcap_io.BagWriter(folder)
    given, failure = fill(writer)
    assert failure.summary and "no space left" in failure.reason
    counts, _ = metadata_counts(folder)
    assert counts == rosbags_counts(folder) == mcap_indexed_counts(folder / "full_0.mcap")
    assert failure.written == sum(counts.values()) > 0
    assert failure.lost == given - failure.written > 0
    lost = failure.lost
    with pytest.raises(mcap_io.WriteFailure):  # stopped for good, and counting
        writer.write("/vibration", b"", T0)
    assert writer.failure.lost == lost + 1
    writer.close()  # closing a stopped writer changes nothing
    assert rosbags_counts(folder) == counts


def test_injected_write_error_cuts_back_to_the_last_chunk(tmp_path, monkeypatch) -> None:
    """A write that fails halfway (EIO): the half-written chunk is cut off, the summary
    written behind the last complete chunk."""
    real = FileSink.write
    budget = {"bytes": 1_000_000}

    def failing(self, data) -> None:
        if budget["bytes"] is not None and self.offset + len(data) > budget["bytes"]:
            budget["bytes"] = None  # once: the summary write succeeds
            os.write(self.fd, bytes(data[: len(data) // 2]))
            self.offset += len(data) // 2
            try:
                self.cut(self.offset - len(data) // 2)
            finally:
                raise OSError(errno.EIO, "Input/output error")
        real(self, data)

    monkeypatch.setattr(FileSink, "write", failing)
    path = tmp_path / "eio.mcap"
    given, failure = fill(mcap_io.McapLogWriter(path))
    assert failure.summary and "Input/output error" in failure.reason
    assert path.stat().st_size < 1_000_000
    assert sum(mcap_indexed_counts(path).values()) == failure.written
    assert failure.written + failure.lost == given


def test_persistent_write_error_leaves_a_recoverable_file(tmp_path, monkeypatch) -> None:
    real = FileSink.write
    broken = []

    def failing(self, data) -> None:
        if broken or self.offset + len(data) > 1_000_000:
            broken.append(len(data))  # the device is gone: every later write fails too
            raise OSError(errno.EIO, "Input/output error")
        real(self, data)

    monkeypatch.setattr(FileSink, "write", failing)
    path = tmp_path / "dead.mcap"
    given, failure = fill(mcap_io.McapLogWriter(path))
    assert not failure.summary and "log recover" in str(failure) and len(broken) == 2
    monkeypatch.undo()
    log = mcap_io.McapLog(path)
    assert sum(1 for _ in log.messages()) == failure.written
    assert log.scans[0].complete_bytes == path.stat().st_size  # cut back to a chunk's end
    fixed = recover(path, tmp_path / "fixed.mcap")
    assert sum(rosbags_counts(fixed.output).values()) == failure.written


def test_file_size_limit_is_respected(tmp_path) -> None:
    """RLIMIT_FSIZE on the writing process: it stops below the limit, summary included."""
    path = tmp_path / "limited.mcap"
    limit = 600_000
    code = (
        "import sys; sys.path.insert(0, sys.argv[2])\n"
        "import test_bag as t; from bearing_ros.io import mcap as m\n"
        "w = m.McapLogWriter(sys.argv[1])\n"
        "try:\n"
        "    t.add_stream_topics(w); t.write_stream(w, 10_000, samples=2560)\n"
        "except m.WriteFailure as f:\n"
        "    print(f.written, f.lost, f.summary)\n")

    def limit_size() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    done = subprocess.run([sys.executable, "-c", code, str(path), str(Path(__file__).parent)],
                          capture_output=True, text=True, preexec_fn=limit_size, timeout=120)
    assert done.returncode == 0, done.stderr
    written, lost, summary = done.stdout.split()
    assert summary == "True" and int(lost) > 0
    assert path.stat().st_size <= limit
    assert sum(mcap_indexed_counts(path).values()) == int(written)


def test_unwritable_metadata_yaml_stops_the_bag(tmp_path) -> None:
    folder = tmp_path / "meta"
    writer = mcap_io.BagWriter(folder)
    add_stream_topics(writer)
    write_stream(writer, 5)
    (folder / "metadata.yaml").unlink()
    (folder / "metadata.yaml").mkdir()  # a folder where the new metadata.yaml would go
    with pytest.raises(mcap_io.WriteFailure, match="metadata.yaml not written") as failure:
        writer.close()
    assert failure.value.summary and failure.value.written == 6
    assert mcap_indexed_counts(folder / "meta_0.mcap") == {"/vibration/meta": 1,
                                                           "/vibration": 5}


def test_analyze_reads_a_split_bag_folder_as_one_stream(tmp_path) -> None:
    folder, single = tmp_path / "split", tmp_path / "whole.mcap"
    for writer in (mcap_io.BagWriter(folder, max_file_s=1.0), mcap_io.McapLogWriter(single)):
        add_stream_topics(writer)
        write_stream(writer, 300)  # 3 s at 25.6 kHz
        writer.close()
    assert len(mcap_io.log_files(folder)) == 30
    folder_report = run_cli_json("analyze", str(folder), "--no-model", "--json")
    assert folder_report == run_cli_json("analyze", str(single), "--no-model", "--json")
    assert len(folder_report["updates"]) == 9  # 1 s windows every 0.25 s
