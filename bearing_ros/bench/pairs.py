"""How many simulator + monitor pairs run in real time here (``bearing-ros bench-pairs``).

For each count N (``--pairs``), N simulators and N monitors are started as separate processes,
pair k in namespace ``/pairk`` (25.6 kHz, outer-race fault, sensor noise), all on loopback in one
domain. The calibration curves are made beforehand so that the monitors start from the disk
cache (a monitor that misses it calibrates itself; all N doing that at once makes a slow start,
bounded by ``CATCH_UP_TIMEOUT_S``). Once every monitor has caught up (an update less than a
second after its chunk), the bench listens to ``/diagnostics`` for ``--duration-s`` and
measures:

- ``latency_ms_*``: from the publication of the chunk that completes a window (DDS source
  timestamp) to the monitor's health update (its own clock at publication), over all pairs;
- ``sim_lag_ms_max``: how far the slowest simulator fell behind its sample clock;
- ``updates_per_s_min``: the slowest monitor's update rate (4/s expected: hop 0.25 s);
- ``dropped_samples``: samples the monitors never received (holes in the stream).

N pairs are *sustained* when no sample is dropped, every simulator stays within one chunk
(100 ms) of its sample clock, every monitor makes at least 90 % of its updates and the 95th
percentile latency is under 500 ms. Timings share the machine with whatever else runs on it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from typing import Any

import numpy as np

from ..nodes import owned_child
from ..physics.model import Operating

NOISE_RMS = 1.0
CONDITION = "outer"
CATCH_UP_TIMEOUT_S = 240.0


def defaults() -> dict[str, Any]:
    from ..nodes.monitor import PARAMETERS as MONITOR
    from ..nodes.simulator import PARAMETERS as SIMULATOR

    return {p.name: p.default for p in (*SIMULATOR, *MONITOR)}


def prewarm() -> None:
    """Make the monitors' calibration curves once, into the default disk cache (the monitors
    build the same operating point from the stream metadata and their defaults)."""
    from ..analysis.calibration import Calibrator
    from ..analysis.monitor import RollingMonitor
    from ..analysis.calibration.store import open_store
    from ..io.stream import CHANNELS

    d = defaults()
    op = Operating(condition=CONDITION)
    RollingMonitor(d["fs_hz"], d["bearing"], op.rpm, op.load_n, d["window_s"], d["hop_s"],
                   channel=CHANNELS.index(d["channel"]),
                   noise_rms=NOISE_RMS,
                   calibrator=Calibrator(store=open_store())
                   ).prepare(("normal", CONDITION))


def measure(n: int, duration_s: float) -> dict[str, Any]:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray

    from ..analysis.status import STATUS_TASK
    from ..nodes import init_client
    from ..nodes.common import reliable_qos

    spaces = [f"/pair{k}" for k in range(1, n + 1)]
    procs = []
    for ns in spaces:
        for node, extra in (("simulator", ["-p", f"condition:={CONDITION}", "-p",
                                           f"noise_rms:={NOISE_RMS}", "-p", "seed:=1"]),
                            ("monitor", [])):
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "bearing_ros.cli", "run", node, "--ros-args",
                 "--log-level", "warn", "-r", f"__ns:={ns}", *extra],
                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, preexec_fn=owned_child))
    init_client()
    try:
        node = rclpy.create_node("bearing_ros_bench_pairs")
        monitor: dict[str, list[tuple[float, dict[str, str]]]] = {ns: [] for ns in spaces}
        lag: dict[str, list[tuple[float, float]]] = {ns: [] for ns in spaces}

        def on_diag(msg: DiagnosticArray) -> None:
            now = time.monotonic()
            for s in msg.status:
                ns, _, name = s.name.rpartition("/")
                values = {kv.key: kv.value for kv in s.values}
                if name == f"monitor: {STATUS_TASK}" and ns in monitor and "latency_ms" in values:
                    updates = monitor[ns]
                    if not updates or updates[-1][1]["updates"] != values["updates"]:
                        updates.append((now, values))  # an update, not a heartbeat
                elif name == "simulator" and ns in lag and "lag_ms" in values:
                    lag[ns].append((now, float(values["lag_ms"])))

        node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, reliable_qos(1000))
        start = time.monotonic()

        def caught_up() -> bool:
            return all(u and float(u[-1][1]["latency_ms"]) < 1000 for u in monitor.values())

        while not caught_up():
            rclpy.spin_once(node, timeout_sec=0.1)
            dead = [p for p in procs if p.poll() is not None]
            if dead:
                raise ValueError(f"{len(dead)} node process(es) exited during start-up")
            if time.monotonic() - start > CATCH_UP_TIMEOUT_S:
                late = [ns for ns, u in monitor.items()
                        if not u or float(u[-1][1]["latency_ms"]) >= 1000]
                return {"pairs": n, "sustained": False, "startup_s": None,
                        "error": f"{len(late)} monitors not caught up after "
                                 f"{CATCH_UP_TIMEOUT_S:g} s"}
        startup_s = time.monotonic() - start
        t0 = time.monotonic()
        dropped0 = {ns: float(u[-1][1]["dropped_samples"]) for ns, u in monitor.items()}
        while time.monotonic() - t0 < duration_s:
            rclpy.spin_once(node, timeout_sec=0.1)
        t1 = time.monotonic()
        window = {ns: [v for t, v in u if t0 <= t <= t1] for ns, u in monitor.items()}
        latencies = np.array([float(v["latency_ms"]) for u in window.values() for v in u])
        lags = [x for u in lag.values() for t, x in u if t0 <= t <= t1]
        rates = [len(u) / (t1 - t0) for u in window.values()]
        dropped = sum(float(u[-1]["dropped_samples"]) - dropped0[ns]
                      for ns, u in window.items() if u)
        load1, _, _ = os.getloadavg()
        result = {
            "pairs": n,
            "startup_s": round(startup_s, 1),
            "latency_ms_p50": round(float(np.percentile(latencies, 50)), 1),
            "latency_ms_p95": round(float(np.percentile(latencies, 95)), 1),
            "latency_ms_max": round(float(latencies.max()), 1),
            "sim_lag_ms_max": round(max(lags), 1) if lags else None,
            "updates_per_s_min": round(min(rates), 2),
            "dropped_samples": int(dropped),
            "load_average_1min": round(load1, 2),
        }
        d = defaults()
        result["sustained"] = bool(dropped == 0 and lags and max(lags) < d["chunk_s"] * 1e3
                                   and min(rates) >= 0.9 / d["hop_s"]
                                   and result["latency_ms_p95"] < 500)
        return result
    finally:
        rclpy.try_shutdown()
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
