"""The recorder under load (``bearing-ros bench-recorder``).

:func:`soak`: a simulator at its defaults (25.6 kHz, two axes, 0.1 s chunks: 410 kB/s) and a
recorder with its defaults, as separate processes on loopback, for ``duration_s``. Every
``sample_s`` the recorder's resident memory (``VmRSS``) and the bag's size are read; the growth
is counted from the end of the warm-up (``warmup_s``: imports, DDS discovery and the allocator's
first arenas). At the end the recorder is stopped with SIGINT and the bag read back: messages,
vibration chunks, and gaps in their sequence (chunks lost between simulator and disk).

:func:`compression_table`: the recorder's chunk compressions on recorded vibration (in process,
no ROS): the default stream (noise-free model output) and one with 1 m/s^2 sensor noise, 20 s
each, written through :class:`~bearing_ros.io.mcap.McapLogWriter` with the default chunking;
ratio (raw message bytes over file bytes) and the writer's throughput on one core.
"""

from __future__ import annotations

import array
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..defaults import CHUNK_S, FS_HZ
from ..io.mcap import COMPRESSIONS, ChunkPolicy, McapLog, McapLogWriter, QosProfile, log_files
from ..io.mcap.vibration import iter_vibration
from ..io.stream import StreamMeta, layout_dims
from ..physics.bearing import get_bearing
from ..physics.integrator import StreamingSimulator
from ..physics.model import Operating, make_model


def _rss_kib(pid: int) -> int:
    with open(f"/proc/{pid}/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError(f"no VmRSS for process {pid}")


def _cpu_s(pid: int) -> float:
    with open(f"/proc/{pid}/stat", encoding="ascii") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _bytes(path: Path) -> int:
    return sum(p.stat().st_size for p in path.glob("*.mcap")) if path.is_dir() else 0


def _start(node: str, *ros_args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "bearing_ros.cli", "run", node, "--ros-args",
                             "--log-level", "warn", *ros_args], stdin=subprocess.DEVNULL)


def soak(duration_s: float, warmup_s: float = 60.0, sample_s: float = 10.0,
         output: Path | None = None, recorder_args: tuple[str, ...] = (),
         progress: Any = None) -> dict[str, Any]:
    """Run simulator and recorder for ``warmup_s + duration_s`` and measure (module docstring).

    Args:
        output: bag folder to write (kept); default a temporary one, removed at the end.
        recorder_args: extra ``-p name:=value`` arguments for the recorder.
        progress: called with each sample dict, if given.
    """
    tmp = None if output is not None else Path(tempfile.mkdtemp(prefix="bench_recorder_"))
    try:
        return _measure(Path(output) if output is not None else tmp / "soak", duration_s,
                        warmup_s, sample_s, recorder_args, progress)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def _measure(bag: Path, duration_s: float, warmup_s: float, sample_s: float,
             recorder_args: tuple[str, ...], progress: Any) -> dict[str, Any]:
    load_start = os.getloadavg()
    simulator = _start("simulator")
    recorder = _start("recorder", "-p", f"output:={bag}", *recorder_args)
    samples: list[dict[str, float]] = []
    try:
        t0 = time.monotonic()
        end = t0 + warmup_s + duration_s
        next_at = t0
        while time.monotonic() < end:
            for name, proc in (("simulator", simulator), ("recorder", recorder)):
                if proc.poll() is not None:
                    raise RuntimeError(f"{name} stopped (exit {proc.returncode})")
            now = time.monotonic()
            if now >= next_at:
                sample = {"t_s": round(now - t0, 1), "rss_mib": _rss_kib(recorder.pid) / 1024,
                          "bag_mb": _bytes(bag) / 1e6, "cpu_s": _cpu_s(recorder.pid)}
                samples.append(sample)
                if progress:
                    progress(sample)
                next_at += sample_s
            time.sleep(min(1.0, max(0.0, next_at - time.monotonic())))
        recorder.send_signal(signal.SIGINT)
        recorder_exit = recorder.wait(timeout=60)
    finally:
        for proc in (recorder, simulator):
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    proc.kill()
    log = McapLog(bag)
    messages = sum(1 for _ in log.messages())
    seqs = [c.chunk.sequence for c in iter_vibration(bag)]
    gaps = sum(b - a - 1 for a, b in zip(seqs, seqs[1:]) if b > a + 1)
    size = _bytes(bag)
    files = len(log_files(bag))
    base = next(s for s in samples if s["t_s"] >= warmup_s)
    last = samples[-1]
    hours = (last["t_s"] - base["t_s"]) / 3600
    return {
        "duration_s": duration_s, "warmup_s": warmup_s,
        "rss_after_warmup_mib": round(base["rss_mib"], 2),
        "rss_end_mib": round(last["rss_mib"], 2),
        "rss_max_mib": round(max(s["rss_mib"] for s in samples), 2),
        "rss_growth_mib": round(last["rss_mib"] - base["rss_mib"], 2),
        "rss_growth_mib_per_h": round((last["rss_mib"] - base["rss_mib"]) / hours, 2)
        if hours else None,
        "recorder_cpu_percent": round(100 * (last["cpu_s"] - base["cpu_s"])
                                      / (last["t_s"] - base["t_s"]), 1) if hours else None,
        "bag_mb": round(size / 1e6, 1), "files": files,
        "mb_per_h": round(size / 1e6 / ((last["t_s"]) / 3600), 1),
        "messages": messages, "vibration_chunks": len(seqs), "vibration_gaps": gaps,
        "recorder_exit": recorder_exit, "recorder_args": list(recorder_args),
        "loadavg_start": [round(x, 2) for x in load_start],
        "loadavg_end": [round(x, 2) for x in os.getloadavg()],
        "samples": samples,
    }


def _vibration_messages(seconds: float, noise_rms: float) -> tuple[bytes, list[bytes]]:
    """Serialized stream metadata and vibration chunks as the simulator publishes them."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

    fs, chunk_s = FS_HZ, CHUNK_S
    n = int(fs * chunk_s)
    sim = StreamingSimulator(make_model("6206", Operating()), fs_hz=fs, noise_rms=noise_rms,
                             seed=1)
    meta = StreamMeta.create(fs, get_bearing("6206"), Operating(), noise_rms=noise_rms,
                             chunk_s=chunk_s)
    out = []
    for k in range(int(seconds / chunk_s)):
        samples = np.ascontiguousarray(sim.next(n))
        msg = Float64MultiArray()
        msg.layout.dim = [MultiArrayDimension(label=a, size=b, stride=c)
                          for a, b, c in layout_dims(k * n, k, n)]
        msg.data = array.array("d", samples.tobytes())
        out.append(serialize_message(msg))
    return serialize_message(String(data=meta.to_json())), out


def compression_table(seconds: float = 20.0) -> list[dict[str, Any]]:
    """Ratio and throughput of each chunk compression on recorded vibration (module docstring)."""
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_compression_") as tmp:
        for noise in (0.0, 1.0):
            meta, chunks = _vibration_messages(seconds, noise)
            raw = len(meta) + sum(len(c) for c in chunks)
            for name in COMPRESSIONS:
                path = Path(tmp) / f"{name}_{noise:g}.mcap"
                t0 = 1_700_000_000_000_000_000
                start = time.process_time()
                with McapLogWriter(path, ChunkPolicy(compression=name)) as writer:
                    writer.add_topic("/vibration/meta", "std_msgs/msg/String",
                                     [QosProfile(depth=1, durability="transient_local")])
                    writer.add_topic("/vibration", "std_msgs/msg/Float64MultiArray",
                                     [QosProfile(depth=50)])
                    writer.write("/vibration/meta", meta, t0)
                    for k, data in enumerate(chunks):
                        writer.write("/vibration", data, t0 + k * 100_000_000)
                cpu = time.process_time() - start
                size = path.stat().st_size
                rows.append({"noise_rms": noise, "compression": name,
                             "ratio": round(raw / size, 3), "mb_per_h": round(
                                 size / 1e6 * 3600 / seconds, 0),
                             "write_mb_per_cpu_s": round(raw / 1e6 / cpu, 0)})
    return rows
