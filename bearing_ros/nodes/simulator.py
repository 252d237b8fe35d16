"""``simulator``: streams the 6-DOF model's sensor acceleration in real time.

Publishes ``vibration`` (chunks, layout in :mod:`bearing_ros.io.stream`; reliable, transient
local, keep-last :data:`~bearing_ros.io.stream.VIBRATION_QOS_DEPTH`: a recorder that matches
late still gets the first chunks, :func:`~.common.stream_qos`), ``vibration/speed`` (the shaft
speed of every sample, rev/min, just before each chunk; the same QoS), ``vibration/meta`` (latched
JSON metadata,
re-sent at every change), its own status on ``/diagnostics`` once a second, and its clearance
setting as ``std_msgs/Float64`` on ``~/clearance_um`` (``/simulator/clearance_um``) with both,
for plots.

Pacing: a chunk goes out when the sample clock says its last sample is due: chunk ``k`` of ``n``
samples at ``t0 + (k + 1) n / fs`` on the monotonic clock. A late chunk is followed at once by
the next (catch-up), so the stream neither drifts nor skips, however the OS schedules us.
``realtime: false`` streams as fast as the integrator runs.

Parameters (defaults: :class:`bearing_ros.physics.model.Operating`, the integrator's and
:func:`bearing_ros.physics.model.make_model`'s own defaults, and :data:`STREAM_DEFAULTS`; the same
values are in ``config/simulator.yaml``): every one may be changed while running
(``SetParameters``, e.g. ``bearing-ros param set simulator clearance_um 40``) and takes effect
at the next chunk. Operating conditions change in the running integrator (state carries over);
a new ``rpm`` is reached over ``rpm_ramp_s`` (linear ramp from the speed in force; 0: at once),
the stream metadata's ``rpm_profile`` giving the speed over the sample clock;
``defect_growth_mm_per_h`` grows the spall from the width in force (the metadata, re-sent every
``GROWTH_META_MM`` of growth, holds the width in force; a load or speed change keeps the grown
width, a new ``defect_width_mm`` starts again from it);
``bearing`` (or ``bearing_file``: a user's geometry), ``fs_hz``, ``noise_rms``, ``cage_slip`` and
``seed`` and ``structure_file`` (the rig: :mod:`bearing_ros.physics.rig`, its sources and
measurement chain simulated by the integrator) restart it from
static equilibrium (the sample index runs on; the metadata says from
which sample the change holds and, with ``continuous: false``, that the signal does not run on
across it). ``sensor_gain`` scales the acceleration from the next chunk on (no restart): the
stream is ``sensor_gain`` times the structure file's own gain times the acceleration, plus the
noise (:func:`~bearing_ros.physics.rig.sensor_output`; the noise drawn by the node, seeded apart
from the integrator).

Start-up: the integrator runs :data:`SETTLE_S` from static equilibrium before sample 0, and again
after every restart, so the start-up transient never goes on the wire.
A value out of range, of the wrong type, NaN or not physical is refused with the reason and the
stream goes on unchanged: a refused parameter keeps its old value. ``bearing_file`` and
``structure_file`` are read when set, in the parameter callback through
:func:`bearing_ros.config.load_yaml` (a regular file of at most 1 MiB, read in a thread of its own
and waited for at most 2 s: a FIFO, a device or a directory is refused at once, a file system that
hangs costs the callback 2 s, never the node); a file that cannot be read, or does not make a
bearing or a rig, refuses the parameter with a reason naming the file and the key, never the
file's values.

Stopping (SIGINT, SIGTERM): the stream ends after the chunk in progress; the publishers wait up to
:data:`ACK_WAIT_S` for their subscribers to acknowledge what was sent (a reader behind the stream
then still gets the last chunks, so the hole before them is counted, not missed), and the last
line of the log says how many chunks and samples went out.
"""

from __future__ import annotations

import array
import inspect
import math
import threading
import time
import uuid
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration
from rclpy.node import Node
from std_msgs.msg import Float64, Float64MultiArray, String

from ..analysis.calibration import CalibrationSettings
from ..defaults import CHUNK_S
from ..io.stream import (META_TOPIC, SPEED_TOPIC, VIBRATION_TOPIC, StreamMeta, layout_dims,
                         speed_layout_dims)
from ..physics.bearing import Bearing
from ..physics.integrator import StreamingSimulator
from ..physics.model import (CONDITIONS, DEFECT_PROFILES, OPERATING_DESCRIPTIONS, OPERATING_LIMITS,
                             Operating, make_model, static_equilibrium)
from ..physics.rig import Rig, load_rig_file, noise_generator, sensor_output
from .common import (BEARING_FILE_SPEC, BEARING_SPEC, SET_CLEARANCE_TOPIC, STRUCTURE_FILE_SPEC,
                     ParamSpec, StoppableNode, bearing_of, check_changes, declare, latched_qos,
                     multiarray_layout, operating_spec, reliable_qos, run, stream_qos)
from .stream_specs import FS_SPEC, NOISE_SPEC, SIMULATOR_DEFAULTS

_OPERATING = Operating()
STREAM_DEFAULTS = {"chunk_s": CHUNK_S, "seed": -1, "realtime": True}
RAMP_DEFAULT_S = float(inspect.signature(StreamingSimulator.set_operating)
                       .parameters["rpm_ramp_s"].default)
"""The integrator's own default ramp (0: a new speed at once)."""
"""Defaults that belong to the node alone (everything else comes from the cores)."""
STATUS_PERIOD_S = 1.0
ACK_WAIT_S = 2.0
"""Longest wait at the stop for the subscribers to acknowledge the chunks sent, s."""
GROWTH_META_MM = 0.01
"""A growing spall's metadata is re-sent whenever its width has grown by this much, mm."""
SETTLE_S = CalibrationSettings.settle_s
"""Simulated time run from static equilibrium and discarded before the first sample and after
every restart of the integrator, s: as long as the calibration's runs settle, so the stream
starts where the monitor's curves were made."""

PARAMETERS: tuple[ParamSpec, ...] = (
    *(operating_spec(name) for name in OPERATING_LIMITS),
    ParamSpec("condition", _OPERATING.condition, OPERATING_DESCRIPTIONS["condition"],
              choices=CONDITIONS),
    ParamSpec("defect_profile", _OPERATING.defect_profile,
              OPERATING_DESCRIPTIONS["defect_profile"], choices=DEFECT_PROFILES),
    ParamSpec.limited("rpm_ramp_s", RAMP_DEFAULT_S),
    BEARING_SPEC,
    BEARING_FILE_SPEC,
    FS_SPEC,
    ParamSpec.limited("chunk_s", STREAM_DEFAULTS["chunk_s"]),
    NOISE_SPEC,
    ParamSpec.limited("cage_slip", float(SIMULATOR_DEFAULTS["cage_slip"].default)),
    ParamSpec.limited("defect_growth_mm_per_h",
                      float(SIMULATOR_DEFAULTS["defect_growth_mm_per_h"].default)),
    ParamSpec.limited("seed", STREAM_DEFAULTS["seed"]),
    ParamSpec("realtime", STREAM_DEFAULTS["realtime"],
              "pace the stream by the sample clock (false: as fast as possible)"),
    STRUCTURE_FILE_SPEC,
    ParamSpec.limited("sensor_gain", Rig.sensor_gain, "sensor gain, times the structure "
                      "file's (1: as the file says)"),
)


@dataclass(frozen=True)
class Settings:
    """One consistent set of the simulator's parameters, checked.

    ``source`` is the ``bearing`` and ``bearing_file`` parameters the bearing was read from (a
    file is read again only when one of them changes); ``filed_rig`` the rig of the
    ``structure_file`` ``rig_file`` (likewise read again only when it changes).
    """

    operating: Operating
    bearing: Bearing
    fs_hz: float
    chunk_s: float
    noise_rms: float
    cage_slip: float
    seed: int
    realtime: bool
    rpm_ramp_s: float = RAMP_DEFAULT_S
    defect_growth_mm_per_h: float = 0.0
    source: tuple[str, str] = ("", "")
    filed_rig: Rig = Rig()
    rig_file: str = ""
    sensor_gain: float = Rig.sensor_gain

    @classmethod
    def from_values(cls, values: dict[str, Any], previous: "Settings | None" = None
                    ) -> "Settings":
        """Raises ValueError with the reason when the values do not make a simulator."""
        operating = Operating(**{k: values[k] for k in Operating.__dataclass_fields__
                                 if k in values})
        source = (values["bearing"], values["bearing_file"])
        bearing = previous.bearing if previous is not None and previous.source == source \
            else bearing_of(values)  # raises with the list of known bearings, or the file's
        rig_file = values["structure_file"]
        if previous is not None and previous.rig_file == rig_file:
            filed = previous.filed_rig
        else:
            filed = load_rig_file(rig_file)
        settings = cls(operating, bearing, values["fs_hz"], values["chunk_s"],
                       values["noise_rms"], values["cage_slip"], values["seed"],
                       values["realtime"], values["rpm_ramp_s"],
                       values["defect_growth_mm_per_h"], source, filed, rig_file,
                       values["sensor_gain"])
        if settings.chunk_n < 1:
            raise ValueError(f"chunk_s {settings.chunk_s} s holds no sample at "
                             f"{settings.fs_hz} Hz")
        return settings

    @property
    def gain(self) -> float:
        """The output's gain: the structure file's times ``sensor_gain``."""
        return self.filed_rig.sensor_gain * self.sensor_gain

    @property
    def chunk_n(self) -> int:
        return int(round(self.chunk_s * self.fs_hz))

    def restarts(self, other: "Settings") -> bool:
        """Whether going from ``other`` to these settings needs a new integrator."""
        keep = ("bearing", "fs_hz", "noise_rms", "cage_slip", "seed", "filed_rig")
        return any(getattr(self, k) != getattr(other, k) for k in keep)

    def simulator(self) -> StreamingSimulator:
        """A new integrator, settled: :data:`SETTLE_S` already run and discarded."""
        sim = StreamingSimulator(make_model(self.bearing, self.operating,
                                            self.filed_rig.structure), self.fs_hz,
                                 seed=None if self.seed < 0 else self.seed,
                                 cage_slip=self.cage_slip,
                                 defect_growth_mm_per_h=self.defect_growth_mm_per_h,
                                 realism=self.filed_rig.realism,
                                 sensor_gain=self.filed_rig.sensor_gain)
        sim.next(int(round(SETTLE_S * self.fs_hz)))
        return sim

    def noise(self) -> np.random.Generator:
        """The output noise's generator of a new integrator."""
        return noise_generator(None if self.seed < 0 else self.seed)


class SimulatorNode(Node, StoppableNode):
    """Streams simulated vibration (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__("simulator")
        self.finished = threading.Event()
        self._values = declare(self, PARAMETERS)
        self._settings = Settings.from_values(self._values)
        self._sim = self._settings.simulator()
        self._noise = self._settings.noise()
        self._pending: Settings | None = None
        self._checked: Settings | None = None  # what _check accepted, for _accept
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._stream_id = uuid.uuid4().hex[:12]
        self._continuous = True  # False once the integrator restarted, until the metadata says so
        self._meta_width = self._settings.operating.defect_width_mm  # as last published
        self._emitted = 0
        self._chunks = 0
        self._lag_s = 0.0
        self._max_lag_s = 0.0
        self._pub = self.create_publisher(Float64MultiArray, VIBRATION_TOPIC, stream_qos())
        self._speed_pub = self.create_publisher(Float64MultiArray, SPEED_TOPIC, stream_qos())
        self._meta_pub = self.create_publisher(String, META_TOPIC, latched_qos())
        self._clearance_pub = self.create_publisher(Float64, SET_CLEARANCE_TOPIC, latched_qos())
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", reliable_qos(10))
        self.add_on_set_parameters_callback(self._check)
        self.add_post_set_parameters_callback(self._accept)
        self.create_timer(STATUS_PERIOD_S, self._status)
        self._thread = threading.Thread(target=self._stream, name="simulator", daemon=True)
        self._thread.start()
        self.get_logger().info(f"streaming {self._settings.fs_hz:g} Hz in chunks of "
                               f"{self._settings.chunk_n} samples on "
                               f"{self.resolve_topic_name(VIBRATION_TOPIC)}")

    # --- parameters (executor thread) -----------------------------------------------------------

    def _candidate(self, params: list[Any]) -> Settings:
        values = dict(self._values)
        values.update({p.name: p.value for p in params})
        settings = Settings.from_values(values, self._settings)
        if settings.bearing != self._settings.bearing or \
                settings.operating != self._settings.operating or \
                settings.filed_rig != self._settings.filed_rig:
            try:  # the integrator starts or carries on from here: refuse what has no equilibrium
                static_equilibrium(make_model(settings.bearing, settings.operating,
                                              settings.filed_rig.structure))
            except RuntimeError as exc:
                raise ValueError(f"no static equilibrium for {settings.operating}: {exc}") \
                    from None
        return settings

    def _check(self, params: list[Any]) -> SetParametersResult:
        self._checked = None
        reason = check_changes(PARAMETERS, params)
        if reason is None:
            try:
                self._checked = self._candidate(params)
            except ValueError as exc:  # includes BearingError
                reason = str(exc)
        if reason is not None:
            self.get_logger().warning(f"refused: {reason}")
        return SetParametersResult(successful=reason is None, reason=reason or "")

    def _accept(self, params: list[Any]) -> None:
        """Runs right after a successful :meth:`_check` of the same ``params``."""
        self._values.update({p.name: p.value for p in params})
        with self._lock:
            self._pending = self._checked

    # --- the stream (worker thread) ---------------------------------------------------------

    def _apply_pending(self) -> bool | None:
        """Switch to pending settings: None if there were none, else whether the sample clock
        restarts (new rate, or pacing switched)."""
        with self._lock:
            new, self._pending = self._pending, None
        if new is None:
            return None
        old = self._settings
        if new.restarts(old):
            self._sim, self._noise = new.simulator(), new.noise()
            self._continuous = False
        else:
            if new.operating != old.operating:
                grown = self._sim.model.operating.defect_width_mm  # kept unless set anew
                self._sim.set_operating(
                    new.operating if new.operating.defect_width_mm !=
                    old.operating.defect_width_mm else
                    replace(new.operating, defect_width_mm=grown), new.rpm_ramp_s)
            if new.defect_growth_mm_per_h != old.defect_growth_mm_per_h:
                self._sim.set_defect_growth(new.defect_growth_mm_per_h)
        self._settings = new
        self.get_logger().info(f"from sample {self._emitted}: {new.operating}, fs "
                               f"{new.fs_hz:g} Hz, chunk {new.chunk_n}")
        return new.fs_hz != old.fs_hz or new.realtime != old.realtime

    def _publish_meta(self) -> None:
        s = self._settings
        profile = self._sim.rpm_profile
        shift_s = (self._sim.samples_emitted - self._emitted) / s.fs_hz  # settling, restarts
        varying = profile.constant_over(shift_s, math.inf) != s.operating.rpm
        self._meta_width = self._sim.model.operating.defect_width_mm
        meta = StreamMeta.create(s.fs_hz, self._sim.model.bearing, self._sim.model.operating,
                                 first_sample=self._emitted, chunk_s=s.chunk_n / s.fs_hz,
                                 stream_id=self._stream_id, noise_rms=s.noise_rms, seed=s.seed,
                                 continuous=self._continuous or self._emitted == 0,
                                 rpm_profile=profile.shifted(shift_s).as_text()
                                 if varying else "",
                                 defect_growth_mm_per_h=self._sim.defect_growth_mm_per_h)
        self._meta_pub.publish(String(data=meta.to_json()))
        self._clearance_pub.publish(Float64(data=s.operating.clearance_um))
        self._continuous = True

    def _stream(self) -> None:
        origin_t: float | None = None  # set when the first chunk is out (after the JIT load)
        origin_sample = 0
        self._publish_meta()
        while not self._stop.is_set():
            s = self._settings
            if origin_t is None:
                due = time.monotonic()
            else:
                due = origin_t + (self._emitted + s.chunk_n - origin_sample) / s.fs_hz
            if s.realtime and self._stop.wait(max(0.0, due - time.monotonic())):
                return
            try:
                restart = self._apply_pending()  # changes made until now hold from this chunk
                if restart is not None:
                    if restart:
                        origin_t, origin_sample = time.monotonic(), self._emitted
                    self._publish_meta()
                    continue
                samples = sensor_output(self._sim.next(s.chunk_n), s.gain, s.noise_rms,
                                        self._noise)
                if not np.isfinite(samples).all():
                    raise FloatingPointError("integrator output not finite")
            except Exception as exc:  # keep streaming: restart the integrator, say why
                self.get_logger().error(f"{exc}: restarting the integrator from static "
                                        "equilibrium")
                try:
                    self._sim, self._noise = self._settings.simulator(), self._settings.noise()
                    self._continuous = False
                    self._publish_meta()
                except Exception as again:  # try again a chunk later
                    self.get_logger().error(f"cannot restart the integrator: {again}")
                    self._stop.wait(s.chunk_s)
                continue
            self._publish_chunk(samples)
            if abs(self._sim.model.operating.defect_width_mm - self._meta_width) >= \
                    GROWTH_META_MM:
                self._publish_meta()  # the width in force
            if origin_t is None:  # the sample clock starts with the first chunk's last sample
                origin_t, origin_sample = time.monotonic(), self._emitted
                due = origin_t
            if s.realtime:
                self._lag_s = max(0.0, time.monotonic() - due)
                self._max_lag_s = max(self._max_lag_s, self._lag_s)

    def _publish_chunk(self, samples: np.ndarray) -> None:
        n = samples.shape[1]
        speed = self._sim.speed_rpm(self._sim.samples_emitted - n, n)
        self._speed_pub.publish(Float64MultiArray(
            layout=multiarray_layout(speed_layout_dims(self._emitted, self._chunks, n)),
            data=array.array("d", speed.tobytes())))
        msg = Float64MultiArray(
            layout=multiarray_layout(layout_dims(self._emitted, self._chunks, n)),
            data=array.array("d", np.ascontiguousarray(samples).tobytes()))
        self._pub.publish(msg)
        self._emitted += samples.shape[1]
        self._chunks += 1

    def _status(self) -> None:
        s = self._settings
        behind = s.realtime and self._lag_s > s.chunk_s
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if behind else DiagnosticStatus.OK,
            name=self.get_fully_qualified_name(),
            message=(f"behind the sample clock by {self._lag_s * 1e3:.0f} ms" if behind else
                     f"streaming {s.fs_hz:g} Hz" + ("" if s.realtime else " (not paced)")),
            hardware_id=s.bearing.name,
            values=[KeyValue(key=k, value=str(v)) for k, v in (
                ("samples", self._emitted), ("chunks", self._chunks),
                ("lag_ms", round(self._lag_s * 1e3, 3)),
                ("max_lag_ms", round(self._max_lag_s * 1e3, 3)),
                ("fs_hz", s.fs_hz), ("realtime", s.realtime),
                *((k, v) for k, v in vars(s.operating).items()))])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(msg)
        self._clearance_pub.publish(Float64(data=s.operating.clearance_um))

    def shutdown(self, executor: Any) -> None:
        self._stop.set()
        self._thread.join()
        for pub in (self._speed_pub, self._pub):
            pub.wait_for_all_acked(Duration(seconds=ACK_WAIT_S))
        self.get_logger().info(f"stopped after {self._chunks} chunks, {self._emitted} samples")


def main(args: list[str] | None = None) -> int:
    return run(SimulatorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
