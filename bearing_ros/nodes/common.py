"""What the nodes share: QoS profiles, the topics viewers plot, parameter specs and declaration,
recorded QoS, message classes, and the process runner with SIGINT/SIGTERM handling.

No node imports another node; each imports this module and the pure cores.
"""

from __future__ import annotations

import contextlib
import importlib
import inspect
import math
import os
import faulthandler
import signal
import sys
import threading
from dataclasses import dataclass
from typing import Any, Callable, Iterator, Sequence

from ..config import load_yaml
from ..errors import EXIT_ERROR, expected, one_line
from ..io.stream import VIBRATION_QOS_DEPTH
from ..limits import LIMITS, Limit, shown
from ..physics.bearing import Bearing, bearing_file_entries, get_bearing, load_bearing_file
from ..physics.model import Operating, make_model


def reliable_qos(depth: int) -> Any:
    """Reliable, volatile, keep-last ``depth``."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)


def stream_qos() -> Any:
    """The vibration stream's publishers: reliable, transient local, keep-last
    :data:`~bearing_ros.io.stream.VIBRATION_QOS_DEPTH`. A subscriber asking for transient local
    (a recorder: rosbag2's rule takes it when every publisher offers it) gets the chunks sent
    before it matched, up to that depth: a recording started just before or after the source
    holds the stream from sample 0, and a restarted source's first chunks, sent before the
    recorder's subscription matched the new publisher, are not lost. Volatile subscribers (the
    monitor) get only what comes after they matched."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=VIBRATION_QOS_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def latched_qos() -> Any:
    """Reliable, transient local, keep-last 1: the last message reaches late subscribers."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def multiarray_layout(dims: Sequence[tuple[str, int, int]]) -> Any:
    """A ``std_msgs/MultiArrayLayout`` from (label, size, stride) per dimension."""
    from std_msgs.msg import MultiArrayDimension, MultiArrayLayout

    return MultiArrayLayout(dim=[MultiArrayDimension(label=label, size=size, stride=stride)
                                 for label, size, stride in dims])


def recorded_qos(profile: Any) -> Any:
    """An rclpy ``QoSProfile`` as :class:`bearing_ros.io.mcap.QosProfile` (what rosbag2 stores)."""
    from ..io.mcap import QosProfile

    return QosProfile(
        history=profile.history.name.lower(), depth=int(profile.depth),
        reliability=profile.reliability.name.lower(), durability=profile.durability.name.lower(),
        deadline_ns=profile.deadline.nanoseconds, lifespan_ns=profile.lifespan.nanoseconds,
        liveliness=profile.liveliness.name.lower(),
        liveliness_lease_duration_ns=profile.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


def message_class(type_name: str) -> Any:
    """The Python class of ``pkg/msg/Type``.

    Raises:
        ValueError: when the package or type is not installed.
    """
    package, _, name = type_name.split("/")
    try:
        return getattr(importlib.import_module(f"{package}.msg"), name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"message type {type_name} is not installed") from exc


# --- topics for viewers ---------------------------------------------------------------------------

HEALTH_SCALARS = ("clearance_um", "clearance_um_low", "clearance_um_high", "fault_confidence",
                  "rms", "kurtosis", "latency_ms")
"""Update values the monitor also publishes one by one, as ``std_msgs/Float64`` on
``health/<name>`` (PlotJuggler drops arrays over 100 elements by default; Foxglove and
PlotJuggler plot a scalar topic as it is)."""
HEALTH_LEVEL_TOPIC = "health/level"
"""The published level as ``std_msgs/Float64``: 0 OK, 1 WARN, 2 ERROR, 3 STALE (the
``DiagnosticStatus`` byte values), with every status the monitor sends."""
SET_CLEARANCE_TOPIC = "~/clearance_um"
"""The simulator's clearance setting as ``std_msgs/Float64`` (``/simulator/clearance_um``), once a
second and at every change: the truth an estimate is plotted against (vibration/meta says it too,
as JSON, which plots cannot read)."""


def health_topic(name: str) -> str:
    """``health/<name>``: the topic of one of :data:`HEALTH_SCALARS`."""
    return f"health/{name}"


# --- parameters ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class ParamSpec:
    """A node parameter: default, description and the allowed values.

    ``limit`` (a :class:`~bearing_ros.limits.Limit` of the shared table; :meth:`limited` makes
    such a spec) or ``low``/``high`` (both inclusive) bound a number, declared as the
    descriptor's range; ``choices`` bound a string. The default's Python type is the parameter's
    type. A ``read_only`` parameter is set at start (``-p``, ``--params-file``) and refused
    afterwards.
    """

    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    read_only: bool = False
    limit: Limit | None = None

    @classmethod
    def limited(cls, name: str, default: Any, description: str | None = None, *,
                read_only: bool = False, limit: Limit | None = None) -> "ParamSpec":
        """The parameter ``name`` with the range of :data:`~bearing_ros.limits.LIMITS`
        (or ``limit``), described by the table unless ``description`` is given."""
        limit = limit or LIMITS[name]
        return cls(name, default, description or limit.label, limit.low, limit.high,
                   read_only=read_only, limit=limit)

    def descriptor(self) -> Any:
        from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

        text = self.description
        if self.choices:
            text += f" (one of: {', '.join(self.choices)})"
        elif self.limit is not None and self.limit.low_open:
            text += f" {self.limit.interval()}"  # the descriptor's range cannot say "open"
        desc = ParameterDescriptor(name=self.name, description=text, read_only=self.read_only)
        if self.low is not None and self.high is not None:
            if isinstance(self.default, float):
                desc.floating_point_range = [FloatingPointRange(
                    from_value=float(self.low), to_value=float(self.high), step=0.0)]
            elif isinstance(self.default, int) and not isinstance(self.default, bool):
                desc.integer_range = [IntegerRange(from_value=int(self.low),
                                                   to_value=int(self.high), step=1)]
        return desc

    def check(self, value: Any) -> str | None:
        """Why ``value`` is not allowed (None when it is). Types are rclpy's business."""
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        if self.limit is not None and number:
            return self.limit.reason(self.name, value)
        if isinstance(value, float) and not math.isfinite(value):
            return f"{self.name} must be finite, got {value}"
        if self.low is not None and number and not self.low <= value <= self.high:
            return f"{self.name} must lie in [{self.low:g}, {self.high:g}], got {shown(value)}"
        if self.choices and value not in self.choices:
            return f"{self.name} must be one of {', '.join(self.choices)}, got {shown(value)}"
        return None

    def help_line(self) -> str:
        """``name (type, default D, range R): description``, for ``bearing-ros run --help``."""
        kind = {bool: "bool", int: "integer", float: "double", str: "string",
                list: "string array"}.get(type(self.default), type(self.default).__name__)
        allowed = (self.limit.interval() if self.limit is not None else
                   f"[{self.low:g}, {self.high:g}]" if self.low is not None else
                   " | ".join(self.choices))
        return (f"{self.name} ({kind}, default {self.default!r}"
                + (f", {allowed}" if allowed else "") + (", read-only" if self.read_only else "")
                + f"): {self.description}")


def operating_spec(name: str) -> ParamSpec:
    """The parameter of an :class:`~bearing_ros.physics.model.Operating` field: its default
    from the model, its range and description from the shared table."""
    return ParamSpec.limited(name, float(getattr(Operating(), name)))


BEARING_SPEC = ParamSpec("bearing", inspect.signature(make_model).parameters["bearing"].default,
                         "bearing designation from config/bearings.yaml")
BEARING_FILE_SPEC = ParamSpec(
    "bearing_file", "", "YAML file of a bearing geometry, flat or keyed by name as "
    "config/bearings.yaml ('bearing' picks the entry when it holds several); '': the catalogue")
STRUCTURE_FILE_SPEC = ParamSpec(
    "structure_file", "", "YAML structure file of the rig (keys: the fields of "
    "physics.model.Structure and sensor_gain); '': the paper's rig, gain 1")
"""The parameters that simulator and monitor share (default, range, description); those whose
defaults are the integrator's are in :mod:`.stream_specs`."""


def bearing_of(values: dict[str, Any]) -> Bearing:
    """The bearing of the ``bearing`` and ``bearing_file`` parameters: the catalogue's
    ``bearing``, or the file's geometry (its ``bearing`` entry when it holds several).

    Raises:
        BearingError: naming the file or the designation.
    """
    if not values["bearing_file"]:
        return get_bearing(values["bearing"])
    entries = bearing_file_entries(values["bearing_file"])
    return load_bearing_file(values["bearing_file"],
                             None if len(entries) == 1 else values["bearing"])


def _as_declared(spec: ParamSpec, param: Any) -> Any:
    """``param`` converted to the type ``spec`` declares where that loses nothing a person meant:
    an integer for a double (``-p rpm:=1000``, ``ros2 param set ... rpm 1000``), a number or
    bool for a string (``-p bearing:=6205``: YAML reads 6205 as an integer)."""
    from rclpy.parameter import Parameter

    value, kind = param.value, param.type_
    if isinstance(spec.default, float) and kind == Parameter.Type.INTEGER:
        return Parameter(param.name, Parameter.Type.DOUBLE, float(value))
    if isinstance(spec.default, str) and kind == Parameter.Type.BOOL:
        return Parameter(param.name, Parameter.Type.STRING, str(value).lower())
    if isinstance(spec.default, str) and kind in (Parameter.Type.INTEGER, Parameter.Type.DOUBLE):
        return Parameter(param.name, Parameter.Type.STRING, str(value))
    return param


def declare(node: Any, specs: Sequence[ParamSpec]) -> dict[str, Any]:
    """Declare every parameter (overrides from ``--params-file``/``-p`` apply) and check them.

    Integer literals are taken for doubles, numbers for strings (:func:`_as_declared`), both in
    the start values and in later ``SetParameters`` requests (a pre-set callback), so ``-p
    rpm:=1000`` and ``ros2 param set simulator rpm 1000`` work as ``1000.0`` does.

    Raises:
        ValueError: naming the first parameter whose start value is not allowed.
    """
    from rclpy.parameter import Parameter

    by_name = {s.name: s for s in specs}
    overrides = node._parameter_overrides  # rclpy keeps -p and --params-file values here
    for name, param in list(overrides.items()):
        if name in by_name:
            overrides[name] = _as_declared(by_name[name], param)
            value, kind = overrides[name].value, overrides[name].type_
            wanted = Parameter.Type.from_parameter_value(by_name[name].default)
            if kind != wanted:  # rclpy's refusal would echo the whole value
                raise ValueError(f"{name} must be of type {wanted.name.lower()}, got "
                                 f"{shown(value)} of type {kind.name.lower()}")
            reason = by_name[name].check(value)  # the table's words, not rclpy's
            if reason:
                raise ValueError(reason)
    node.add_pre_set_parameters_callback(
        lambda params: [_as_declared(by_name[p.name], p) if p.name in by_name else p
                        for p in params])
    values = {}
    for spec in specs:
        values[spec.name] = node.declare_parameter(spec.name, spec.default,
                                                   spec.descriptor()).value
        reason = spec.check(values[spec.name])
        if reason:
            raise ValueError(reason)
    return values


def check_changes(specs: Sequence[ParamSpec], params: Sequence[Any]) -> str | None:
    """The reason to refuse a SetParameters request, or None (the callback's first gate)."""
    by_name = {s.name: s for s in specs}
    for param in params:
        spec = by_name.get(param.name)
        if spec is not None:
            reason = spec.check(param.value)
            if reason:
                return reason
    return None


# --- running a node -----------------------------------------------------------------------------

class StoppableNode:
    """Mixin: a node the runner stops cleanly.

    ``finished`` may be set by the node itself (a player at the end of its file); ``shutdown``
    runs after SIGINT/SIGTERM or ``finished``, with the executor still usable for draining;
    ``exit_code`` is the process's exit status (a recorder that could not write sets 1).
    """

    finished: threading.Event
    exit_code: int = 0

    def shutdown(self, executor: Any) -> None:
        """Release resources; ``executor`` can still spin to drain queued messages."""


def _check_params_files(args: Sequence[str]) -> None:
    """Refuse a ``--params-file`` that is not a readable YAML file before rcl does (rcl logs an
    extra line and names source locations)."""
    for flag, path in zip(args, args[1:]):
        if flag == "--params-file":
            try:
                load_yaml(path)
            except ValueError as exc:
                raise ValueError(f"--params-file {exc}") from None


def _print_stacks(signum: int, frame: Any) -> None:
    """Every thread's stack to stderr (the SIGUSR1 handler of :func:`run`)."""
    faulthandler.dump_traceback(file=sys.stderr, all_threads=True)


@contextlib.contextmanager
def stop_signals() -> Iterator[list[int]]:
    """While the block runs, SIGINT and SIGTERM only append their number to the list it is
    given (the previous handlers are put back after): a spin loop polls it and ends cleanly.
    Raised inside rclpy's take of a message, a KeyboardInterrupt would come out as pybind11's
    RuntimeError (a traceback, exit 1)."""
    stopped: list[int] = []
    previous = {sig: signal.signal(sig, lambda signum, _: stopped.append(signum))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stopped
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def run(factory: Callable[[], Any], args: list[str] | None = None) -> int:
    """Start rclpy, build the node, spin until SIGINT/SIGTERM or the node finishes.

    rclpy's own signal handlers are replaced so that the context stays valid while the node
    shuts down (a recorder still drains and closes its file). SIGUSR1 prints every thread's stack
    to stderr (the demo sends it to a node that does not stop before it kills it, so a hang in
    the shutdown shows where it hangs): :func:`faulthandler.dump_traceback` from a Python signal
    handler, so in the main thread with the GIL held, at its next bytecode (rclpy's waits return
    every 0.1 s; lock waits are interrupted). Not ``faulthandler.register``: its dump reads the
    other threads' frames while they run and can crash the process (CPython issue 116008; a
    player segfaulted so while a thread was reading YAML). A node that cannot start (bad
    parameter values, an unreadable ``--params-file``, ROS arguments rcl refuses) prints one line
    (:func:`bearing_ros.errors.one_line`) and returns 2; otherwise the node's ``exit_code``.
    """
    argv = sys.argv if args is None else args
    prog = os.path.basename((argv or ["node"])[0])
    with stop_signals() as stopped:
        return _spin(factory, argv, prog, stopped)


def _spin(factory: Callable[[], Any], argv: list[str], prog: str, stopped: list[int]) -> int:
    """:func:`run`'s body, while ``stopped`` collects SIGINT and SIGTERM."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    previous = signal.signal(signal.SIGUSR1, _print_stacks)
    node = executor = None
    try:
        try:
            _check_params_files(argv)
            rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
            node = factory()
        except Exception as exc:  # bad parameters, unreadable files: one line, no traceback
            if not expected(exc):
                raise
            print(f"{prog}: error: {one_line(exc)}", file=sys.stderr)
            return EXIT_ERROR
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        finished = getattr(node, "finished", threading.Event())
        while not stopped and not finished.is_set():
            executor.spin_once(timeout_sec=0.1)
        node.shutdown(executor)
        return int(getattr(node, "exit_code", 0))
    finally:
        if executor is not None:  # before rclpy's shutdown: its __del__ after it printed an
            executor.shutdown()  # InvalidHandle traceback ("Exception ignored in ...__del__")
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        signal.signal(signal.SIGUSR1, previous)
