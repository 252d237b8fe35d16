"""The recorder and player as processes over real DDS on loopback, with faults as users meet
them: a default bag folder, an existing output, SIGKILL then ``log recover``, a full disk (a
small tmpfs), a file-size limit; and the player on a bag folder. ``rosbags`` is the independent
reader throughout.

One simulator at its defaults (25.6 kHz, 0.1 s chunks) serves the module, in its own domain.
"""

from __future__ import annotations

import contextlib
import os
import resource
import signal
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from mcap.reader import make_reader
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64MultiArray, String

from bearing_ros.io import mcap as mcap_io
from bearing_ros.io.stream import parse_chunk
from bearing_ros.nodes.common import reliable_qos

from rosproc import NodeProcess, NodeSet, Probe, run_cli, use_domain
from test_bag import metadata_counts, rosbags_counts
from test_mcap_io import DIAG, diag_message

pytestmark = pytest.mark.ros

CHUNK_S = 0.1  # the simulator's default chunk


@pytest.fixture(scope="module")
def stream(tmp_path_factory):
    use_domain()
    tmp = tmp_path_factory.mktemp("ros_recorder")
    seen: list[tuple[int, float]] = []  # (sequence, arrival)
    statuses: list = []

    def on_chunk(msg: Float64MultiArray) -> None:
        c = parse_chunk([(d.label, d.size, d.stride) for d in msg.layout.dim],
                        msg.layout.data_offset, msg.data)
        seen.append((c.sequence, time.monotonic()))

    with Probe("recorder_probe") as probe, NodeSet(tmp) as nodes:
        probe.node.create_subscription(Float64MultiArray, "/vibration", on_chunk,
                                       reliable_qos(50))
        probe.node.create_subscription(DiagnosticArray, "/diagnostics",
                                       lambda m: statuses.extend(m.status), reliable_qos(50))
        nodes.start("simulator")
        probe.spin_until(lambda: len(seen) >= 10, 120, "the simulator's stream")
        yield {"probe": probe, "seen": seen, "statuses": statuses, "tmp": tmp}


def record_for(stream, seconds: float, *params: str, nodes: NodeSet) -> NodeProcess:
    """A recorder with ``params`` (``name:=value``), once it has recorded ``seconds``."""
    args = [a for p in params for a in ("-p", p)]
    recorder = nodes.start("recorder", *args)
    stream["probe"].spin_until(lambda: "recording /vibration " in recorder.output()
                               or recorder.proc.poll() is not None, 60, "the recorder")
    stream["probe"].spin_for(seconds)  # the recording's length under test
    return recorder


def vibration_sequences(path: Path) -> list[int]:
    return [c.chunk.sequence for c in mcap_io.iter_vibration(path)]


def test_default_output_is_a_bag_folder_read_by_rosbags(stream, tmp_path, ros_nodes) -> None:
    # the default output goes to the working directory: the recorder runs in tmp_path
    recorder = record_for(stream, 3.0, nodes=ros_nodes)
    assert recorder.stop(signal.SIGINT) == 0, recorder.log_path.read_text()
    (folder,) = tmp_path.glob("rosbag2_*")
    assert folder.is_dir() and str(folder) in recorder.log_path.read_text()
    assert sorted(p.name for p in folder.iterdir()) == ["metadata.yaml", f"{folder.name}_0.mcap"]
    counts, files = metadata_counts(folder)
    assert rosbags_counts(folder) == counts
    assert counts["/vibration"] >= 25 and counts["/vibration/meta"] == 1
    assert files[0]["message_count"] == sum(counts.values())
    seqs = vibration_sequences(folder)
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))


def test_existing_output_is_refused(stream, tmp_path, ros_nodes) -> None:
    folder = tmp_path / "taken"
    folder.mkdir()
    (folder / "metadata.yaml").write_text("precious")
    single = tmp_path / "taken.mcap"
    single.write_bytes(b"precious")
    for output in (folder, single):
        recorder = ros_nodes.start("recorder", "-p", f"output:={output}", expect_exit=2)
        recorder.proc.wait(timeout=60)
        assert recorder.stop() == 2
        lines = recorder.log_path.read_text().strip().splitlines()
        assert len(lines) == 1 and "exists" in lines[0] and "overwrite:=true" in lines[0], lines
    assert (folder / "metadata.yaml").read_text() == "precious"
    assert sorted(p.name for p in folder.iterdir()) == ["metadata.yaml"]
    assert single.read_bytes() == b"precious"


def test_sigkill_then_recover_loses_at_most_one_second(stream, tmp_path, ros_nodes) -> None:
    """A zstd-compressed recording killed, then recovered."""
    folder = tmp_path / "killed"
    recorder = record_for(stream, 4.0, f"output:={folder}", "compression:=zstd",
                          nodes=ros_nodes)
    seen = stream["seen"]
    last_seen = seen[-1][0]
    recorder.stop(signal.SIGKILL)
    fixed = tmp_path / "fixed"
    done = run_cli("log", "recover", str(folder), "-o", str(fixed))
    assert done.returncode == 0, done.stdout + done.stderr
    counts, _ = metadata_counts(fixed)
    assert rosbags_counts(fixed) == counts
    seqs = vibration_sequences(fixed)
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs))) and len(seqs) >= 20
    # what the probe had received before the kill and the file lacks: the chunk being filled
    # (at most 1 s of data: 10 chunks) and what DDS had not yet handed to the recorder (the
    # probe may be ahead of it by a chunk or two on a busy machine)
    lost = last_seen - seqs[-1]
    assert lost <= round(1.0 / CHUNK_S) + 2, (lost, seqs[-1], last_seen)
    info = run_cli("log", "info", str(folder))
    assert "cut short" in info.stdout and "log recover" in info.stdout, info.stdout
    assert "Chunk compression: zstd" in info.stdout, info.stdout


def wait_failure(stream, recorder: NodeProcess) -> dict[str, str]:
    """The exit (1) and the ERROR status of a recorder that runs out of room."""
    def error_statuses() -> list:
        return [s for s in stream["statuses"]
                if s.name == "/recorder: recording" and s.level == s.ERROR]

    stream["probe"].spin_until(lambda: recorder.proc.poll() is not None, 60,
                               "the recorder to stop")
    # the status went out before the exit (the recorder lingers for it); the probe may not have
    # taken it from its queue yet when the process is gone: spin until it has (or fail)
    stream["probe"].spin_until(lambda: bool(error_statuses()), 10,
                               "the recorder's ERROR status")
    output = recorder.log_path.read_text()
    assert recorder.stop() == 1, output
    errors = error_statuses()
    assert len(errors) == 1, output
    assert errors[0].message.startswith("recording stopped: no space left"), errors[0].message
    values = {kv.key: kv.value for kv in errors[0].values}
    log = [line for line in output.splitlines() if "recording stopped" in line]
    assert len(log) == 1
    assert f"{values['messages_written']} messages written, {values['messages_lost']} lost" \
        in log[0]
    return values


def test_full_disk_stops_with_exact_counts(stream, small_disk, ros_nodes) -> None:
    folder = small_disk / "full"
    stream["statuses"].clear()
    # chunks of 128 KiB: the stream's history (5 s, 2 MB, handed at once to a recorder that
    # joins late) would fill one MCAP chunk of the default 1 MiB larger than the whole disk.
    # Not vibration/speed: its history (5 s of per-sample speeds, 1 MB) alone fills the disk
    # when the recorder discovers it before /vibration, and no vibration chunk is left to check
    recorder = ros_nodes.start("recorder", "-p", f"output:={folder}", "-p", "chunk_size_kib:=128",
                               "-p", "topics:=[vibration, vibration/meta, /diagnostics]",
                               expect_exit=1)
    values = wait_failure(stream, recorder)
    counts, _ = metadata_counts(folder)
    # readable up to the failure, as it says (rosbags names only topics with messages: the
    # simulator's once-a-second /diagnostics may have none yet when the disk is full)
    assert rosbags_counts(folder) == {topic: n for topic, n in counts.items() if n}
    assert int(values["messages_written"]) == sum(counts.values()) > 0
    assert int(values["messages_lost"]) > 0 and values["summary_written"] == "true"
    seqs = vibration_sequences(folder)
    assert len(seqs) >= 5 and seqs == list(range(seqs[0], seqs[0] + len(seqs))), seqs


@contextlib.contextmanager
def file_size_limit(nbytes: int):
    """Processes started inside inherit RLIMIT_FSIZE ``nbytes`` (this one gets it back)."""
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))


def test_file_size_limit_stops_the_recorder(stream, tmp_path, ros_nodes) -> None:
    """The injected-error path that needs no root: the recorder process may write at most
    2 MB to a file."""
    path = tmp_path / "limited.mcap"
    stream["statuses"].clear()
    with file_size_limit(2_000_000):
        recorder = ros_nodes.start("recorder", "-p", f"output:={path}", expect_exit=1)
    values = wait_failure(stream, recorder)
    assert path.stat().st_size <= 2_000_000 and values["summary_written"] == "true"
    assert sum(rosbags_counts(path).values()) == int(values["messages_written"]) > 0


def test_player_replays_a_bag_folder_but_not_its_diagnostics(stream, tmp_path,
                                                             ros_nodes) -> None:
    folder = tmp_path / "replay"
    writer = mcap_io.BagWriter(folder, max_file_s=0.5)  # several files
    writer.add_topic("/replay_test", "std_msgs/msg/String", [mcap_io.QosProfile()])
    writer.add_topic("/diagnostics", DIAG, [mcap_io.QosProfile()])
    for i in range(10):
        writer.write("/replay_test", serialize_message(String(data=str(i))), 10**9 + i * 10**8)
        writer.write("/diagnostics", diag_message(), 10**9 + i * 10**8 + 1)
    writer.close()
    assert len(mcap_io.log_files(folder)) >= 2
    probe = stream["probe"]
    got: list[str] = []
    probe.node.create_subscription(String, "/replay_test", lambda m: got.append(m.data),
                                   reliable_qos(50))
    for topics, expect_status in (("['']", False), ("[/replay_test, /diagnostics]", True)):
        got.clear()
        stream["statuses"].clear()
        player = ros_nodes.start("player", "-p", f"file:={folder}", "-p", "delay_s:=5.0",
                                 "-p", f"topics:={topics}")
        probe.spin_until(lambda: probe.node.count_publishers("/replay_test") > 0, 30,
                         "the player")  # matched before its delay_s is over
        probe.spin_until(lambda p=player: p.proc.poll() is not None, 60, "the player to end")
        assert player.stop() == 0, player.log_path.read_text()
        probe.spin_for(0.5)  # what is replayed arrives; what is not (statuses) would by now
        assert got == [str(i) for i in range(10)], player.log_path.read_text()
        replayed = [s for s in stream["statuses"] if s.name == "m"]  # diag_message's status
        assert len(replayed) == (10 if expect_status else 0), player.log_path.read_text()


def test_overwrite_refuses_a_folder_that_is_no_bag_of_ours(stream, tmp_path, ros_nodes) -> None:
    """``overwrite:=true`` trusted a garbage ``metadata.yaml`` and deleted the ``.mcap`` beside
    it; now it is refused (exit 2, the reason in one line) and nothing is touched, and a bag of
    ours is still replaced."""
    user = tmp_path / "user"
    user.mkdir()
    (user / "metadata.yaml").write_text("my notes: not a bag\n")
    (user / "take1.mcap").write_bytes(b"a user's recording")
    ours = tmp_path / "ours"
    writer = mcap_io.BagWriter(ours)
    writer.close()
    (ours / "ours_7.mcap").write_bytes(b"not named by its metadata.yaml")
    def contents() -> dict[Path, bytes]:
        return {p: p.read_bytes() for folder in (user, ours) for p in folder.iterdir()}

    before = contents()
    for output, words in ((user, "not rosbag2 bag metadata"), (ours, "does not name (ours_7")):
        recorder = ros_nodes.start("recorder", "-p", f"output:={output}", "-p",
                                   "overwrite:=true", expect_exit=2)
        recorder.proc.wait(timeout=60)
        assert recorder.stop() == 2
        lines = recorder.log_path.read_text().strip().splitlines()
        assert len(lines) == 1 and words in lines[0] and "not overwritten" in lines[0], lines
    assert contents() == before
    (ours / "ours_7.mcap").unlink()
    recorder = record_for(stream, 1.0, f"output:={ours}", "overwrite:=true", nodes=ros_nodes)
    assert recorder.stop(signal.SIGINT) == 0, recorder.log_path.read_text()
    assert rosbags_counts(ours)["/vibration"] > 0


def test_player_skips_a_damaged_chunk_and_plays_the_rest(stream, tmp_path, ros_nodes) -> None:
    """A zstd chunk with its frame header overwritten made every reader raise ZstdError; the
    player replays every other chunk and says what it skipped."""
    from test_log_damage import damage

    whole, broken = tmp_path / "whole.mcap", tmp_path / "broken.mcap"
    policy = mcap_io.ChunkPolicy(max_bytes=2000, compression="zstd")
    with mcap_io.McapLogWriter(whole, policy) as writer:
        writer.add_topic("/damaged_test", "std_msgs/msg/String", [mcap_io.QosProfile()])
        for i in range(30):
            writer.write("/damaged_test", serialize_message(String(data=f"{i:03d}" * 60)),
                         10**9 + i * 10**7)
    with whole.open("rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    assert len(chunks) >= 4
    damage(whole, broken, chunks[1], 0, b"\xa5" * 8)
    wanted = [m.data for m in mcap_io.McapLog(broken).messages()]
    assert 0 < len(wanted) < 30
    probe = stream["probe"]
    got: list[str] = []
    probe.node.create_subscription(String, "/damaged_test", lambda m: got.append(m.data),
                                   reliable_qos(50))
    player = ros_nodes.start("player", "-p", f"file:={broken}", "-p", "delay_s:=3.0")
    probe.spin_until(lambda: player.proc.poll() is not None, 60, "the player to end")
    assert player.stop() == 0, player.log_path.read_text()
    probe.spin_for(0.5)
    assert len(got) == len(wanted) and got[0] == "000" * 60, player.log_path.read_text()
    assert "1 damaged chunk skipped (first: broken.mcap: chunk at byte" in player.output()


@pytest.mark.slow
def test_soak_memory_stays_flat() -> None:
    """Five minutes at the default rate through ``bench-recorder``'s soak (the hour's figures
    are in the README): the recorder's memory must not grow with the recording (the old
    recorder grew 0.5 MB a minute), and no chunk may go missing."""
    from bearing_ros.bench.recorder import soak

    domain = os.environ.get("ROS_DOMAIN_ID")
    use_domain()  # a fresh domain: its own simulator only
    try:
        result = soak(duration_s=300.0, warmup_s=30.0, sample_s=10.0)
    finally:
        if domain is not None:
            os.environ["ROS_DOMAIN_ID"] = domain
    assert result["recorder_exit"] == 0 and result["vibration_gaps"] == 0, result
    assert result["rss_growth_mib"] < 1.0, result
    assert result["vibration_chunks"] >= 0.9 * 330 / CHUNK_S, result
