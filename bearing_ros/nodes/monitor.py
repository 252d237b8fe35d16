"""``monitor``: rolling fault and clearance analysis of a vibration stream.

Parse -> queue -> core -> publish: the subscriptions parse ``vibration`` chunks and
``vibration/speed`` chunks (the shaft speed of every sample, where the source sends it) and take
``vibration/meta`` (layout in :mod:`bearing_ros.io.stream`), a worker thread hands them, in the
order they came, to :class:`bearing_ros.analysis.stream_monitor.StreamMonitor` (the metadata
rule, sample accounting, the window's life cycle, health with hysteresis, staleness: all there,
shared with ``bearing-ros analyze``), and publishes what it gives:

``/diagnostics`` (``diagnostic_msgs/DiagnosticArray``)
    One status named as diagnostic_updater names it, ``<node>: bearing health`` (the node's fully
    qualified name, e.g. ``/monitor: bearing health``), ``hardware_id`` the ``hardware_id``
    parameter or else the bearing's designation. Per update (every hop): level OK / WARN / ERROR
    after hysteresis, values ``fault``, ``fault_confidence``, ``clearance_um`` and its interval,
    ``iso_class``, ``health`` (published level) and ``health_window`` (the window's own), every
    indicator and line feature, the window (``start_sample``, ``end_sample``, ``sequence`` of the
    chunk that completed it), the facts it was judged with (``fs_hz``, ``rpm``, ``load_n``,
    ``noise_rms``, ``defect_width_mm``, ``defect_depth_mm``, ``bearing``), the counters of
    :data:`~bearing_ros.analysis.status.COUNTERS` and ``latency_ms`` (from the chunk's
    publication to this update). When no update comes when due, level STALE with the reason (no
    data, machine stopped, constant windows, calibrating, window filling, cannot analyse) within
    two hops; while calibrating, with its progress (the message, ``calibration_*`` values:
    :class:`~bearing_ros.analysis.calibration.CalibrationProgress`). A status goes out at every
    update, at every change of kind, and at least once a second (a heartbeat).
``health/indicators`` (``std_msgs/Float64MultiArray``)
    The numeric values of each update in a fixed order; the one dimension's label lists the
    names, comma-separated.
``health/envelope`` (``std_msgs/Float64MultiArray``)
    The latest squared envelope spectrum, 2 x m: row 0 frequency in Hz, row 1 amplitude
    ((m/s^2)^2); labels ``"row: freq_hz,amplitude"`` and ``"bin"``.
``health/<name>`` (``std_msgs/Float64``), name in :data:`~.common.HEALTH_SCALARS`
    ``clearance_um`` (NaN: no estimate), its interval, ``fault_confidence``, ``rms``,
    ``kurtosis``, ``latency_ms``, per update; and ``health/level`` (0 OK, 1 WARN, 2 ERROR, 3
    STALE) with every status: for plots in Foxglove or PlotJuggler (``config/``'s layouts).

The console (ROS's logger) has a line at start, the calibration's progress (each batch of
records, at least every :data:`CONSOLE_PROGRESS_S`), its end, and every change of the published
level.

The stream's facts come from its metadata; the parameters ``fs_hz``, ``bearing`` (or
``bearing_file``), ``rpm``,
``load_n``, ``noise_rms``, ``defect_width_mm`` and ``defect_depth_mm`` hold until metadata
arrives, or always with ``use_stream_meta: false`` (a real sensor). ``structure_file`` is the
rig the monitor assumes (:mod:`bearing_ros.physics.rig`; no stream states it). Setting
``baseline`` (``bearing-ros param set /monitor baseline 12.5``, or ``CN``) marks the next window
as the rig's baseline at that clearance (:mod:`bearing_ros.analysis.estimator`): later windows of
the same condition are estimated relative to it; the status's ``baseline`` value says which one
is in force, the log whether the model took or refused it; ``baseline_file`` keeps it across
restarts. A value refused at once (not a clearance, a class the bearing lacks) leaves the
parameter as it was; one the model refuses at the window it marks puts the parameter back to the
value in force (logged): a refused value is never what ``param get`` shows. A slow update
(calibrating a new operating point) delays results but loses no chunk; a message the core
cannot take is counted and logged once per kind; nothing stops the node. Under Fast DDS (the
default RMW) the process loads ``config/fastdds_monitor.xml`` unless the user configures Fast
DDS: readers then free every message once taken, so an oversized chunk leaves no memory behind.
"""

from __future__ import annotations

import array
import os
import queue
import threading
import time
from dataclasses import replace
from pathlib import Path
from typing import Any, Callable, MutableMapping

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from std_msgs.msg import Float64, Float64MultiArray, String

from ..analysis.calibration import Baseline, Calibrator
from ..analysis.estimator import baseline_clearance
from ..config import config_dir
from ..analysis.calibration.store import open_store
from ..analysis.calibration.surface import named_surface
from ..analysis.status import STALE, Events, Status, Update, status_name
from ..analysis.stream_facts import MonitorSettings, StreamFacts
from ..analysis.stream_monitor import StreamMonitor
from ..cache import MEMORY_ONLY
from ..io.stream import (CHANNELS, META_TOPIC, SPEED_TOPIC, VIBRATION_QOS_DEPTH,
                         VIBRATION_TOPIC, MalformedChunk, parse_chunk, parse_speed_chunk)
from ..limits import LIMITS, shown
from ..physics.model import Operating
from ..physics.rig import load_rig_file
from .common import (BEARING_FILE_SPEC, BEARING_SPEC, HEALTH_LEVEL_TOPIC, HEALTH_SCALARS,
                     STRUCTURE_FILE_SPEC, ParamSpec, StoppableNode, bearing_of, check_changes,
                     declare, health_topic, latched_qos, multiarray_layout, operating_spec,
                     reliable_qos, run)
from .stream_specs import FS_SPEC, NOISE_SPEC

HEARTBEAT_S = 1.0
"""Longest time between two statuses, s."""
CONSOLE_PROGRESS_S = 15.0
"""While calibrating, the console gets a progress line at every batch of records and at least
this often, s."""
SHUTDOWN_WAIT_S = 2.0
LEVELS = {"OK": DiagnosticStatus.OK, "WARN": DiagnosticStatus.WARN,
          "ERROR": DiagnosticStatus.ERROR, STALE: DiagnosticStatus.STALE}
_SETTINGS = MonitorSettings()


def _fallback(name: str, what: str) -> ParamSpec:
    return replace(operating_spec(name), description=f"{what} without stream metadata",
                   read_only=True)


PARAMETERS = (
    ParamSpec("use_stream_meta", True, "take the stream's facts (fs, bearing, speed, load, "
              "noise, spall size) from vibration/meta", read_only=True),
    ParamSpec.limited("fs_hz", FS_SPEC.default, "sample rate without stream metadata, Hz",
                      read_only=True, limit=LIMITS["record_fs_hz"]),
    replace(BEARING_SPEC, description="bearing without stream metadata", read_only=True),
    replace(BEARING_FILE_SPEC, description=f"{BEARING_FILE_SPEC.description} (without stream "
            "metadata)", read_only=True),
    _fallback("rpm", "shaft speed, rev/min,"),
    _fallback("load_n", "radial load, N,"),
    replace(NOISE_SPEC, description="sensor noise without stream metadata, RMS m/s^2 (enters "
            "the calibration)", read_only=True),
    _fallback("defect_width_mm", "spall width the fault curves assume, mm,"),
    _fallback("defect_depth_mm", "spall depth the fault curves assume, mm,"),
    ParamSpec("channel", CHANNELS[_SETTINGS.channel], "sensor axis analysed", choices=CHANNELS,
              read_only=True),
    ParamSpec.limited("window_s", float(_SETTINGS.window_s), read_only=True),
    ParamSpec.limited("hop_s", float(_SETTINGS.hop_s), read_only=True),
    ParamSpec.limited("max_chunk_s", float(_SETTINGS.max_chunk_s), read_only=True),
    ParamSpec.limited("hysteresis_updates", _SETTINGS.hysteresis_updates, read_only=True),
    ParamSpec("hardware_id", "", "hardware_id of the status ('': the bearing's designation)",
              read_only=True),
    replace(STRUCTURE_FILE_SPEC, description="YAML structure file of the rig assumed: its "
            "structure makes the curves, its sensor_gain divides the samples; '': the paper's "
            "rig, gain 1", read_only=True),
    ParamSpec("baseline", "", "mark the next window as the baseline, the rig's clearance "
              "estimates relative to it: its clearance in um (measured, e.g. 12.5) or its ISO "
              "class (e.g. CN: the class's range assumed); '': no baseline"),
    ParamSpec("baseline_file", "", "JSON file the baseline is kept in across restarts: read at "
              "start, written when a baseline is set, removed when it is dropped (only a "
              "baseline file: another file or a link there is left alone); '': not kept",
              read_only=True),
    ParamSpec("surface_file", "",
              "calibration surface (bearing-ros calibrate): an operating point inside it is "
              "judged at once, a load or speed change followed without calibrating; '' or "
              "'none': none, each operating point calibrated on demand (kept in the "
              "calibration cache)", read_only=True),
    ParamSpec("calibration_cache", "",
              "directory of the cache of calibrations made on demand (points outside the "
              "surface), shared with other processes; '': "
              f"$BEARING_ROS_CACHE, else ~/.cache/bearing_ros; '{MEMORY_ONLY}': in memory only",
              read_only=True),
)


class MonitorNode(Node, StoppableNode):
    """Runs :class:`~bearing_ros.analysis.stream_monitor.StreamMonitor` on the stream (see the
    module docstring)."""

    def __init__(self) -> None:
        super().__init__("monitor")
        self.finished = threading.Event()
        p = declare(self, PARAMETERS)
        Operating(rpm=p["rpm"], load_n=p["load_n"], defect_width_mm=p["defect_width_mm"],
                  defect_depth_mm=p["defect_depth_mm"])  # checks them together
        fallback = StreamFacts(p["fs_hz"], bearing_of(p), p["rpm"], p["load_n"],
                               p["noise_rms"], p["defect_width_mm"], p["defect_depth_mm"])
        settings = MonitorSettings(p["window_s"], p["hop_s"], CHANNELS.index(p["channel"]),
                                   p["max_chunk_s"], p["hysteresis_updates"],
                                   rig=load_rig_file(p["structure_file"]))
        store = open_store(p["calibration_cache"])
        calibrator = Calibrator(store=store, surface=named_surface(p["surface_file"]))
        self._core = StreamMonitor(settings, calibrator,
                                   fallback=fallback, use_stream_meta=p["use_stream_meta"])
        self._baseline_file = Path(p["baseline_file"]) if p["baseline_file"] else None
        self._kept = self._load_baseline()
        self._hardware_id = p["hardware_id"]
        self._name = status_name(self.get_fully_qualified_name())
        self._stop = threading.Event()
        self._publishing = threading.Lock()  # the worker's publishing against shutdown()
        self._queue: queue.Queue[tuple[Any, ...] | None] = queue.Queue()
        self._sent_key: tuple[str, str] | None = None
        self._published: Update | None = None  # the last update the worker published
        self._published_latency = "nan"  # its latency_ms as published
        self._sent_at = -np.inf
        # the baseline parameter: the value in force and the one marked (worker), and a refused
        # one to put back (worker -> executor: a single reference)
        self._baseline_in_force = self._baseline_marked = ""
        self._put_back: tuple[str, str] | None = None  # (refused, in force)
        self._putting_back = False
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", reliable_qos(50))
        self._indicator_pub = self.create_publisher(Float64MultiArray, "health/indicators",
                                                    reliable_qos(10))
        self._envelope_pub = self.create_publisher(Float64MultiArray, "health/envelope",
                                                   reliable_qos(2))
        self._scalar_pubs = {name: self.create_publisher(Float64, health_topic(name),
                                                         reliable_qos(10))
                             for name in HEALTH_SCALARS}
        self._level_pub = self.create_publisher(Float64, HEALTH_LEVEL_TOPIC, reliable_qos(10))
        # metadata first: when both are ready at once, the executor serves them in this order
        self.create_subscription(String, META_TOPIC, self._on_meta, latched_qos())
        # the speed before the vibration: the simulator sends a chunk's speed first
        self.create_subscription(Float64MultiArray, SPEED_TOPIC, self._on_speed,
                                 reliable_qos(VIBRATION_QOS_DEPTH))
        self.create_subscription(Float64MultiArray, VIBRATION_TOPIC, self._on_chunk,
                                 reliable_qos(VIBRATION_QOS_DEPTH))
        self.create_timer(settings.hop_s / 2, self._heartbeat)
        self.add_on_set_parameters_callback(self._check)
        self.add_post_set_parameters_callback(self._accept)
        if p["baseline"]:
            self._queue.put(("baseline", p["baseline"]))
        self._thread = threading.Thread(target=self._work, name="monitor", daemon=True)
        self._thread.start()
        self._logged_level: str | None = None  # the console's: level changes
        self._logged_step: tuple[str, str] | None = None  # and calibration progress
        self._logged_at = -np.inf
        self._calibrating_since: float | None = None
        where = getattr(store, "directory", None)
        self.get_logger().info(
            f"monitoring {self.resolve_topic_name(VIBRATION_TOPIC)} (window "
            f"{settings.window_s:g} s, hop {settings.hop_s:g} s): status '{self._name}' on "
            f"/diagnostics, health/* topics; calibration banks "
            + (f"cached in {where}" if where else "in memory only"))

    # --- the baseline file ------------------------------------------------------------------------

    def _load_baseline(self) -> Baseline | None:
        """The baseline of ``baseline_file``, handed to the core (None: no file, or a broken one,
        which is logged by name: the monitor starts without a baseline)."""
        path = self._baseline_file
        if path is None or not path.exists():
            return None
        try:
            self._core.baseline = Baseline.load(path)
        except (OSError, ValueError) as exc:
            self.get_logger().error(f"baseline not loaded, starting without one: {exc}")
            return None
        self.get_logger().info(f"baseline loaded from {path}: {self._core.baseline.describe()}")
        return self._core.baseline

    def _keep_baseline(self) -> None:
        """Write (or remove) ``baseline_file`` when the core's baseline changed; a write that
        fails is logged and tried again at the next change."""
        baseline = self._core.baseline
        if self._baseline_file is None or baseline is self._kept:
            return
        try:
            if baseline is None:
                Baseline.remove(self._baseline_file)
            else:
                baseline.save(self._baseline_file)
        except (OSError, ValueError) as exc:  # ValueError: a file there that is no baseline's
            self.get_logger().error(f"baseline not kept in {self._baseline_file}: {exc}")
            return
        self._kept = baseline

    # --- parameters (executor thread) -----------------------------------------------------------

    def _check(self, params: list[Any]) -> SetParametersResult:
        reason = check_changes(PARAMETERS, params)
        for param in params:
            if reason is None and param.name == "baseline":
                facts = self._core.facts
                try:
                    baseline_clearance(param.value, facts.bearing if facts else None)
                except ValueError as exc:
                    reason = str(exc)
        if reason is not None:
            self.get_logger().warning(f"refused: {reason}")
        return SetParametersResult(successful=reason is None, reason=reason or "")

    def _accept(self, params: list[Any]) -> None:
        """A new ``baseline``: the worker marks the next window (in order with the chunks)."""
        for param in params:
            if param.name == "baseline" and not self._putting_back:
                self._queue.put(("baseline", param.value))

    def _put_baseline_back(self) -> None:
        """The model refused the baseline marked: the parameter goes back to the value in force
        (unless it was set again since)."""
        put_back, self._put_back = self._put_back, None
        if put_back is None or self.get_parameter("baseline").value != put_back[0]:
            return
        from rclpy.parameter import Parameter

        self._putting_back = True
        try:
            result = self.set_parameters([Parameter("baseline", value=put_back[1])])[0]
        finally:
            self._putting_back = False
        if result.successful:
            self.get_logger().warning(f"baseline parameter put back to {shown(put_back[1])}: "
                                      f"{shown(put_back[0])} was refused")

    # --- executor thread: parse and queue -------------------------------------------------------

    def _on_meta(self, msg: String) -> None:
        self._queue.put(("meta", msg.data))

    def _parsed(self, msg: Float64MultiArray, parse: Callable[..., Any],
                speed: bool = False) -> Any:
        """``parse`` (a chunk or speed parser of io.stream) of the message, or None when it is
        malformed (the refusal queued for the core to count)."""
        try:
            return parse([(d.label, d.size, d.stride) for d in msg.layout.dim],
                         msg.layout.data_offset, msg.data)
        except MalformedChunk as exc:
            self._queue.put(("reject", exc, speed))
            return None

    def _on_chunk(self, msg: Float64MultiArray, info: dict[str, Any]) -> None:
        self._core.arrived()  # every message: a stream of refused chunks is not silent
        chunk = self._parsed(msg, parse_chunk)
        if chunk is not None:
            self._queue.put(("chunk", chunk, info["source_timestamp"]))

    def _on_speed(self, msg: Float64MultiArray) -> None:
        speed = self._parsed(msg, parse_speed_chunk, speed=True)
        if speed is not None:
            self._queue.put(("speed", speed.first_sample, speed.samples[0]))

    def _heartbeat(self) -> None:
        self._put_baseline_back()
        status = self._core.status()
        self._log_calibration(status)
        if status.update is not None and status.update is not self._published:
            return  # the worker publishes it next (with its latency): no repeat before that
        if status.key != self._sent_key or time.monotonic() - self._sent_at >= HEARTBEAT_S:
            values = status.values
            if status.update is not None:  # a repeat of the update: with its latency as sent
                values = {**values, "latency_ms": self._published_latency}
            self._send(status.level, status.message, values, status.key)

    def _log_calibration(self, status: Status) -> None:
        """The calibration on the console: its start, each batch of records done, a line at
        least every :data:`CONSOLE_PROGRESS_S` (its end: :meth:`_log_update`)."""
        if status.values.get("stale_reason") != "calibrating":
            return
        now = time.monotonic()
        step = (status.values["calibrating"], status.values["calibration_records_done"])
        if self._calibrating_since is None:
            self._calibrating_since = now
        if step != self._logged_step or now - self._logged_at >= CONSOLE_PROGRESS_S:
            self._logged_step, self._logged_at = step, now
            self.get_logger().info(status.message)

    def _log_update(self, update: Update) -> None:
        """The end of a calibration, and every change of the published level, on the
        console."""
        since = self._calibrating_since
        if since is not None:
            self._calibrating_since = self._logged_step = None
            self.get_logger().info(f"calibrated in {time.monotonic() - since:.0f} s; first "
                                   f"update: {update.message}")
        if update.level != self._logged_level:
            line = f"health {self._logged_level or 'none yet'} -> {update.level}: {update.message}"
            if update.level == "OK":  # (rclpy: one severity per call site)
                self.get_logger().info(line)
            else:
                self.get_logger().warning(line)
            self._logged_level = update.level

    # --- worker thread: the core ------------------------------------------------------------------

    def _work(self) -> None:
        while not self._stop.is_set():
            item = self._queue.get()
            if item is None:
                return
            self._handle(*item)
            del item  # a large chunk must not wait here for the next message to be freed

    def _handle(self, kind: str, *args: Any) -> None:
        handler = {"meta": self._core.meta, "reject": self._core.reject,
                   "chunk": self._core.chunk, "speed": self._core.speed,
                   "baseline": self._core.set_baseline}[kind]
        if kind == "baseline":
            self._baseline_marked = args[0]
        try:  # a baseline asked for gives no events: the call that judges its window does
            events = handler(*args) or Events()
        except Exception as exc:  # a bug must not stop the monitor: say so, go on
            self.get_logger().error(f"{kind} message not analysed: {type(exc).__name__}: "
                                    f"{shown(str(exc), False)}")
            events = Events(baseline_taken=False if kind == "baseline" else None)
        if kind == "baseline" and not args[0] and events.baseline_taken is None:
            self._baseline_in_force = ""  # dropped
        if events.baseline_taken:
            self._baseline_in_force = self._baseline_marked
        elif events.baseline_taken is False:  # the parameter goes back (executor thread)
            self._put_back = (self._baseline_marked, self._baseline_in_force)
        for line in events.notices:
            self.get_logger().warning(line)
        for line in events.changes:
            self.get_logger().info(line)
        self._keep_baseline()
        with self._publishing:
            if self._stop.is_set():  # shut down while this ran: the publishers may be gone
                return
            for update in events.updates:
                self._publish(update)

    def _publish(self, update: Update) -> None:
        values = update.values()
        latency_ms = (time.time_ns() - update.stamp_ns) / 1e6
        values["latency_ms"] = repr(latency_ms)
        self._send(update.level, update.message, values, (update.level, ""))
        self._published_latency = values["latency_ms"]  # first: the heartbeat reads both
        self._published = update  # sent: the heartbeat may repeat it from now on
        self._log_update(update)
        numeric = dict(update.numeric_values(), latency_ms=latency_ms)
        names = list(numeric)
        self._indicator_pub.publish(Float64MultiArray(
            layout=multiarray_layout([(",".join(names), len(names), len(names))]),
            data=array.array("d", [numeric[k] for k in names])))
        for name, pub in self._scalar_pubs.items():
            pub.publish(Float64(data=float(numeric[name])))
        report = update.report
        envelope = np.ascontiguousarray(
            np.vstack([report.envelope_freqs_hz, report.envelope_amplitude]), dtype=np.float64)
        m = envelope.shape[1]
        self._envelope_pub.publish(Float64MultiArray(
            layout=multiarray_layout([("row: freq_hz,amplitude", 2, 2 * m), ("bin", m, m)]),
            data=array.array("d", envelope.tobytes())))

    def _send(self, level: str, message: str, values: dict[str, str],
              key: tuple[str, str]) -> None:
        facts = self._core.facts
        status = DiagnosticStatus(
            level=LEVELS[level], name=self._name, message=message,
            hardware_id=self._hardware_id or (facts.bearing.name if facts else ""),
            values=[KeyValue(key=k, value=v) for k, v in values.items()])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._sent_key, self._sent_at = key, time.monotonic()
        self._diag_pub.publish(msg)
        self._level_pub.publish(Float64(data=float(ord(LEVELS[level]))))

    def shutdown(self, executor: Any) -> None:
        """Stop at once: queued chunks are dropped; an update in progress (a calibration) may
        finish in the background for up to :data:`SHUTDOWN_WAIT_S`, but nothing is published
        after this call (the publishers are destroyed next)."""
        with self._publishing:  # an update being published goes out first, none after
            self._stop.set()
        self._queue.put(None)
        self._thread.join(timeout=SHUTDOWN_WAIT_S)


FASTDDS_PROFILE = "fastdds_monitor.xml"
"""The Fast DDS profile of ``config/`` the monitor process loads unless the user gives one."""


def reader_memory_env(env: MutableMapping[str, str]) -> list[str]:
    """Have Fast DDS free each received message once taken (see ``config/fastdds_monitor.xml``;
    rmw_fastrtps' default keeps the largest buffer ever received, e.g. 160 MB after one 10 M
    sample chunk). Nothing is set when another RMW is chosen or the user configures Fast DDS
    (a profiles file or ``RMW_FASTRTPS_USE_QOS_FROM_XML``). Returns what was set."""
    if env.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") != "rmw_fastrtps_cpp" or any(
            name in env for name in ("FASTDDS_DEFAULT_PROFILES_FILE",
                                     "FASTRTPS_DEFAULT_PROFILES_FILE",
                                     "RMW_FASTRTPS_USE_QOS_FROM_XML")):
        return []
    env["FASTDDS_DEFAULT_PROFILES_FILE"] = str(config_dir() / FASTDDS_PROFILE)
    env["RMW_FASTRTPS_USE_QOS_FROM_XML"] = "1"
    return ["FASTDDS_DEFAULT_PROFILES_FILE", "RMW_FASTRTPS_USE_QOS_FROM_XML"]


def main(args: list[str] | None = None) -> int:
    reader_memory_env(os.environ)
    return run(MonitorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())

