"""Issue 25's stream faults, made and checked without ROS: metadata out of its limits, a stream
whose every chunk is refused, a replayed old chunk, a burst's accounting, refusals that cut long
values, files opened by name that are not regular files."""

from __future__ import annotations

import json
import os
import threading
import time

import numpy as np
import pytest

from bearing_ros.analysis.status import Events
from bearing_ros.config import MAX_YAML_BYTES, load_yaml
from bearing_ros.io.files import read_regular
from bearing_ros.io.stream import Chunk, MalformedChunk, StreamMeta
from bearing_ros.limits import LIMITS, SHOWN_CHARS, shown
from bearing_ros.physics.bearing import load_bearing_file
from bearing_ros.physics.model import Operating

from test_stream_monitor import FS, N, B6206, core, feed, judged, outer_chunks


def meta_json(**fields) -> str:
    meta = StreamMeta.create(FS, B6206, Operating(condition="outer"), stream_id="run1",
                             noise_rms=0.5, chunk_s=0.1)
    return json.dumps({**json.loads(meta.to_json()), **fields})


# --- metadata against limits.py ------------------------------------------------------------------

@pytest.mark.parametrize("fs_hz, shown_as", [(25.6, "25.6"), (1e-9, "1e-09"), (1e12, "1e+12")])
def test_a_sample_rate_out_of_its_limits_is_refused_with_the_reason(fs_hz, shown_as) -> None:
    with pytest.raises(ValueError) as info:
        StreamMeta.from_json(meta_json(fs_hz=fs_hz))
    interval = LIMITS["record_fs_hz"].interval()
    assert str(info.value).startswith(f"fs_hz must lie in {interval}, got {shown_as}")
    monitor, clock = core()
    events = monitor.meta(meta_json(fs_hz=fs_hz))
    assert monitor.counters["malformed_meta"] == 1
    assert events.notices == [f"skipping unusable stream metadata ({info.value}); further ones "
                              "are only counted"]
    # nothing taken: the stream is analysed with the facts in force, no chunk refused
    updates = feed(monitor, outer_chunks(), clock).updates
    assert len(updates) == 13 and monitor.counters["oversized_chunks"] == 0
    assert monitor.status().level == updates[-1].level != "STALE"  # the outer race's fault


@pytest.mark.parametrize("field, value, words", [
    ("chunk_s", 1e9, "chunk_s must lie in"),
    ("first_sample", -5, "first_sample must lie in"),
    ("noise_rms", float("nan"), "noise_rms must"),
    ("continuous", "yes", "continuous must be true or false"),
    ("operating", {"rpm": -3.0}, "operating: rpm must lie in"),
    ("rpm_profile", "0:900,x", "rpm_profile: expected T:RPM pairs"),
    ("stream_id", 7, "stream_id must be text"),
])
def test_every_numeric_and_text_field_is_checked(field, value, words) -> None:
    with pytest.raises(ValueError, match=words):
        StreamMeta.from_json(meta_json(**{field: value}))


def oversized(k: int, per_chunk: int = 12 * N) -> Chunk:
    """A chunk of 1.2 s at 25.6 kHz (longer than max_chunk_s = 1 s) at chunk slot ``k``."""
    return Chunk(k * N, k, np.zeros((2, per_chunk)) + np.arange(per_chunk) % 7)


def test_a_stream_whose_chunks_are_all_refused_is_stale_with_the_reason_never_ok() -> None:
    chunks = outer_chunks()
    monitor, clock = core(max_chunk_s=1.0)
    feed(monitor, chunks[:15], clock)
    assert monitor.status().level != "STALE"
    events = Events()
    for k in range(15, 40):  # every chunk from here on is refused, and keeps coming
        clock.t += 0.1
        monitor.arrived()
        events += monitor.chunk(oversized(k))
        status = monitor.status()
        assert status.key == ("STALE", "refused"), status
    assert status.message.startswith(f"refusing the chunks ({40 - 15} so far): refused chunk "
                                     "seq=39: 30720 samples per axis (1.2 s at 25600 Hz)")
    assert status.values["oversized_chunks"] == "25"
    # logged once, then counted
    assert [n for n in events.notices if "refused chunk" in n] == [
        "refused chunk seq=15: 30720 samples per axis (1.2 s at 25600 Hz), more than "
        "max_chunk_s = 1 s; further ones are only counted"]
    # the data stop: still not OK
    clock.t += 5.0
    assert monitor.status().key == ("STALE", "silent")


def test_malformed_chunks_alone_are_stale_with_the_reason() -> None:
    monitor, clock = core()
    feed(monitor, outer_chunks(15), clock)
    for seq in range(15, 30):
        clock.t += 0.1
        monitor.arrived()
        monitor.reject(MalformedChunk("nonfinite", "NaN in the samples", seq))
    status = monitor.status()
    assert status.key == ("STALE", "refused")
    assert "refusing the chunks (15 so far): skipping malformed chunk seq=29" in status.message


def test_good_metadata_recovers_at_once() -> None:
    """Metadata at a rate that makes every chunk too long (valid, wrong: 1 kHz), then the right
    one from the next chunk on: that chunk is taken, and windows come again from it."""
    chunks = outer_chunks()
    monitor, clock = core(max_chunk_s=1.0)
    monitor.meta(meta_json(fs_hz=1000.0))  # a 0.1 s chunk of 2560 samples: 2.56 s at 1 kHz
    events = feed(monitor, chunks[:5], clock)
    assert monitor.counters["oversized_chunks"] == 5 and not events.updates
    assert monitor.status().key == ("STALE", "refused")
    monitor.meta(meta_json(first_sample=5 * N))
    updates = feed(monitor, chunks[5:], clock).updates
    assert monitor.counters["oversized_chunks"] == 5  # the first chunk after it was taken
    assert updates[0].start_sample == 5 * N and monitor.counters["chunks"] == 40
    assert monitor.status().level != "STALE"


def test_a_backlog_caught_up_after_the_data_stopped_does_not_hide_the_silence() -> None:
    """The node's receipt clock (arrived()) keeps the data clock: the worker taking queued
    chunks after the source died (a calibration made it fall behind) is not data arriving."""
    chunks = outer_chunks()
    monitor, clock = core()
    feed(monitor, chunks[:15], clock)
    for _ in chunks[15:30]:  # received, queued; the source is then killed
        monitor.arrived()
    clock.t += 1.0
    for c in chunks[15:30]:  # the worker catches up
        clock.t += 0.01
        monitor.chunk(c)
    assert monitor.status().key == ("STALE", "silent")


# --- sample accounting -------------------------------------------------------------------------

def test_a_replayed_old_chunk_is_a_duplicate_not_a_loss_and_the_window_goes_on() -> None:
    chunks = list(outer_chunks())
    replayed = chunks[:30] + [chunks[2]] + chunks[30:]  # seq 2 again, 2.8 s after it was new
    monitor, _ = core()
    events = feed(monitor, replayed)
    reference, _ = core()
    assert judged(events.updates) == judged(feed(reference, chunks).updates)  # not restarted
    assert monitor.counters["duplicate_chunks"] == 1
    assert monitor.counters["dropped_samples"] == 0 and monitor.counters["dropped_chunks"] == 0
    assert monitor.counters["stream_starts"] == 1
    # one replayed last: a duplicate too
    last, _ = core()
    feed(last, chunks + [chunks[3]])
    last.flush()
    assert last.counters["duplicate_chunks"] == 1 and last.counters["stream_starts"] == 1


def test_every_chunk_of_a_burst_is_in_exactly_one_count() -> None:
    """200 chunks sent; of them lost (a queue overflowing: runs of 1 to 5), swapped with the
    next, malformed, non-finite and oversized ones: chunks + malformed + nonfinite +
    dropped_chunks = 200, and the samples of the lost ones, only those, are dropped."""
    rng = np.random.default_rng(25)
    fate = ["ok"] * 200
    k = 5
    while k < 185:
        run = int(rng.integers(1, 6))
        fate[k:k + run] = ["lost"] * run
        k += run + int(rng.integers(6, 15))
    free = [k for k in range(2, 197) if fate[k - 1:k + 3] == ["ok"] * 4]
    for kind, picks in zip(("range", "nonfinite", "oversized", "swap"),
                           np.array_split(rng.permutation(free)[:16:2], 4)):
        for k in picks:
            fate[k] = kind
    base = outer_chunks()
    lengths = [12 * N if f == "oversized" else N for f in fate]  # 1.2 s > max_chunk_s
    firsts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    sent = [Chunk(int(firsts[k]), k, np.tile(base[k % len(base)].samples, lengths[k] // N))
            for k in range(200)]
    order = list(range(200))
    for k in (k for k in range(200) if fate[k] == "swap"):
        order[k], order[k + 1] = order[k + 1], order[k]
    monitor, _ = core(max_chunk_s=1.0)
    for k in order:
        monitor.arrived()
        if fate[k] in ("range", "nonfinite"):
            monitor.reject(MalformedChunk(fate[k], "bad samples", k))
        elif fate[k] != "lost":
            monitor.chunk(sent[k])
    monitor.flush()
    got = monitor.counters
    assert (got["malformed_chunks"], got["nonfinite_chunks"], got["oversized_chunks"],
            got["reordered_chunks"]) == (2, 2, 2, 2)
    assert got["chunks"] + got["malformed_chunks"] + got["nonfinite_chunks"] \
        + got["dropped_chunks"] == 200, got
    assert got["dropped_chunks"] == fate.count("lost")
    # the samples of the lost chunks and of the malformed ones (their layout cannot say them)
    assert got["dropped_samples"] == N * (fate.count("lost") + 4)
    assert got["duplicate_chunks"] == 0 and got["stream_starts"] == 1


# --- refusals ------------------------------------------------------------------------------------

def test_a_refusal_cuts_a_long_value_to_its_head_and_length() -> None:
    long = "x" * 10_000_000
    assert shown(long) == repr("x" * SHOWN_CHARS) + "... (10000000 characters)"
    assert shown("short") == "'short'" and shown(0.2) == "0.2"
    assert shown(10**5000) == "an integer of 16610 bits"  # no 5000-digit text made
    reason = LIMITS["rpm"].reason("rpm", long)
    assert len(reason) < 200 and reason.endswith("... (10000000 characters)")
    with pytest.raises(ValueError) as info:
        StreamMeta.from_json(meta_json(stream_id=["y" * 100_000]))
    assert len(str(info.value)) < 200


# --- files opened by name ----------------------------------------------------------------------

def test_a_fifo_is_refused_at_once_naming_the_file(tmp_path) -> None:
    fifo = tmp_path / "bearing.yaml"
    os.mkfifo(fifo)
    started = time.monotonic()
    with pytest.raises(ValueError, match=f"^{fifo}: a FIFO, not a regular file$"):
        load_yaml(fifo)
    with pytest.raises(ValueError, match="a FIFO"):
        load_bearing_file(fifo)
    with pytest.raises(ValueError, match="a directory"):
        load_yaml(tmp_path)
    assert time.monotonic() - started < 1.0  # never opened for a read that blocks


def test_a_file_that_hangs_costs_the_wait_not_the_caller(tmp_path, monkeypatch) -> None:
    release = threading.Event()

    def hanging_open(path) -> int:
        release.wait(10)
        raise OSError("released")  # no descriptor: returning wait()'s True made fd 1 (stdout)

    monkeypatch.setattr("bearing_ros.io.files.open_regular", hanging_open)
    started = time.monotonic()
    with pytest.raises(ValueError, match="not read within 0.3 s"):
        read_regular(tmp_path / "x.yaml", 100, wait_s=0.3)
    assert time.monotonic() - started < 1.0
    release.set()


def test_a_large_file_and_a_file_with_a_secret_are_refused_without_its_values(tmp_path) -> None:
    big = tmp_path / "big.yaml"
    big.write_bytes(b"a: 1\n" * (MAX_YAML_BYTES // 5 + 1))
    with pytest.raises(ValueError, match=f"^{big}: larger than {MAX_YAML_BYTES} bytes$"):
        load_yaml(big)
    secret = tmp_path / "bearing.yaml"
    secret.write_text("balls: 9\nball_diameter_mm: hunter2-password\npitch_diameter_mm: 46\n"
                      "contact_angle_deg: 0\n")
    with pytest.raises(ValueError) as info:
        load_bearing_file(secret)
    assert str(secret) in str(info.value) and "ball_diameter_mm" in str(info.value)
    assert "hunter2" not in str(info.value)
    broken = tmp_path / "broken.yaml"
    broken.write_text("password: 'hunter2-password\nx: [")
    with pytest.raises(ValueError) as info:
        load_yaml(broken)
    assert str(broken) in str(info.value) and "hunter2" not in str(info.value)
