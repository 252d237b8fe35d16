"""``bearing-ros demo``: the main job in one command.

Starts ``simulator``, ``monitor`` and ``recorder`` as separate ROS 2 processes on loopback
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and ``ROS_DOMAIN_ID`` are set for them when unset,
and the demo says so), prints one line per monitor update (the clearance the simulator runs
at, the monitor's estimate with its interval and ISO class, the fault call and the health),
changes the clearance through the simulator's ``SetParameters`` service partway so that the
estimate visibly follows, then stops the three with SIGINT and leaves the recording (a rosbag2
bag folder of MCAP files, or one ``.mcap`` file with ``-o NAME.mcap``; in the working directory
unless ``-o`` says otherwise), with the commands that look at, replay and plot it.

The monitor takes its first window as the rig's baseline at the starting clearance (its
``baseline`` parameter: a new bearing whose clearance was measured when it was fitted), so the
estimate after the change is relative to it, and keeps it beside the recording
(:func:`baseline_path`, its ``baseline_file``) for the replay and the plot; ``--no-baseline``
shows the estimate without one.

Before its first update the demo waits as long as the monitor makes progress (its calibration's
steps, chunks analysed: :class:`Patience`), showing its status now and then
(:class:`WaitingLines`), and gives up after ``--timeout-s`` without progress, naming what was
running; the integrator's kernels are compiled before the nodes start
(:func:`prepare_kernels`). The updates the monitor works off right after its first calibration
(chunks queued meanwhile) are skipped with one line (:class:`Backlog`). Ctrl-C or SIGTERM stops
the nodes the same way and still prints the summary, then exits 130 / 143.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from ..limits import Limit
from ..nodes import init_client, loopback_env, owned_child
from ..physics.model import CONDITIONS, Operating
from .common import add_limited_argument

PATIENCE = Limit("seconds the monitor may make no progress (no status change, no calibration "
                 "step, no chunk analysed) before the demo gives up", 0.0, 86400.0, "s",
                 low_open=True)
PATIENCE_S = 180.0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "demo", help="simulator + monitor + recorder on loopback, with a live clearance change; "
                     "about 35 s",
        description="Starts simulator, monitor and recorder as ROS 2 processes on loopback, "
                    "prints a line per health update, changes the clearance after --before-s "
                    "and stops --after-s later (about 35 s in all; the first run on a machine "
                    "compiles the integrator and calibrates the monitor first, a minute or more, "
                    "several on a loaded machine, with its progress shown). Leaves the "
                    "recording in "
                    "the working directory and prints the commands that look at, replay and plot "
                    "it. Ctrl-C stops it early with the same summary.")
    p.add_argument("--condition", choices=CONDITIONS, default="outer",
                   help="bearing condition (default outer: a race fault to find)")
    add_limited_argument(p, "clearance_um", Operating.clearance_um,
                         help_text="clearance at the start")
    add_limited_argument(p, "clearance_um", 60.0, option="--to-clearance-um",
                         help_text="clearance after the change")
    add_limited_argument(p, "duration_s", 10.0, option="--before-s",
                         help_text="seconds of health updates before the change")
    add_limited_argument(p, "duration_s", 15.0, option="--after-s",
                         help_text="seconds of health updates after the change")
    p.add_argument("--no-baseline", dest="baseline", action="store_false",
                   help="no baseline: by default the monitor takes its first window as the rig's "
                        "baseline at the starting clearance (as if measured when the bearing was "
                        "fitted) and estimates relative to it")
    add_limited_argument(p, "noise_rms", 1.0, help_text="sensor noise, RMS")
    add_limited_argument(p, "seed", 1, help_text="noise seed (-1: fresh entropy)")
    add_limited_argument(p, "timeout_s", PATIENCE_S, limit=PATIENCE,
                         help_text=PATIENCE.description + ": the first calibration takes minutes "
                         "on a loaded machine, and is waited for as long as it progresses")
    p.add_argument("-o", "--output", help="bag folder to record (default bearing_demo_<time> in "
                                          "the working directory), or a single file NAME.mcap")
    p.set_defaults(func=run)


def baseline_path(output: Path) -> Path:
    """Where the demo's monitor keeps its baseline: ``NAME_baseline.json`` beside the recording
    ``NAME`` (a bag folder) or ``NAME.mcap``."""
    return output.with_name(f"{output.stem}_baseline.json")


def _start(node: str, *ros_args: str) -> subprocess.Popen:
    command = [sys.executable, "-m", "bearing_ros.cli", "run", node, "--ros-args",
               "--log-level", "warn", *ros_args]
    return subprocess.Popen(command, stdin=subprocess.DEVNULL, preexec_fn=owned_child)


def recorded_topics() -> tuple[str, ...]:
    """What the demo records: the stream, the health, and the scalar topics the viewers' layouts
    (``config/foxglove_layout.json``, ``config/plotjuggler_layout.xml``) plot, so that its log
    opens in them as the live demo does."""
    from ..nodes.common import HEALTH_LEVEL_TOPIC, HEALTH_SCALARS, SET_CLEARANCE_TOPIC, health_topic

    return ("vibration", "vibration/meta", "vibration/speed", "/diagnostics",
            *(health_topic(n) for n in HEALTH_SCALARS), HEALTH_LEVEL_TOPIC,
            SET_CLEARANCE_TOPIC.replace("~", "/simulator"))


STOP_WAIT_S = 15.0
"""How long a node may take to stop after SIGINT, s."""


def _stop(children: dict[str, subprocess.Popen]) -> None:
    """SIGINT to every child still running, then wait; one that does not stop is sent SIGUSR1
    (it prints its threads' stacks: where it hangs) and killed a second later (also when Ctrl-C
    comes again meanwhile, without the stacks: no child is left behind). A child that did not end
    with status 0 is named on stderr (its own messages above say why)."""
    for child in children.values():
        if child.poll() is None:
            child.send_signal(signal.SIGINT)
    for name, child in children.items():
        try:
            child.wait(timeout=STOP_WAIT_S)
        except (subprocess.TimeoutExpired, KeyboardInterrupt) as exc:
            if isinstance(exc, subprocess.TimeoutExpired):
                print(f"demo: {name} did not stop on SIGINT; its stacks, then killing it",
                      file=sys.stderr, flush=True)
                child.send_signal(signal.SIGUSR1)
                try:
                    child.wait(timeout=1.0)
                except subprocess.TimeoutExpired:
                    pass
            child.kill()
            child.wait()
    for name, child in children.items():
        if child.returncode != 0:
            print(f"demo: {name} exited with status {child.returncode}; see its messages above",
                  file=sys.stderr)


WAITING_EVERY_S = 15.0
"""While the monitor has given no update, a status of a kind already shown is repeated at most
this often (its message counts seconds; printing each would scroll a line a second)."""


class WaitingLines:
    """The monitor's STALE statuses before its first update, as the demo prints them: each kind
    once when it first comes, then at most every :data:`WAITING_EVERY_S`."""

    def __init__(self) -> None:
        self._shown: dict[str, float] = {}
        self._last = ""

    def take(self, now: float, kind: str, message: str) -> str | None:
        """The line to print for the latest STALE status (``now`` monotonic s), or None."""
        if message == self._last:
            return None
        if kind in self._shown and now - self._shown[kind] < WAITING_EVERY_S:
            return None
        self._shown[kind], self._last = now, message
        return f"demo: monitor: {message}"


class Patience:
    """Whether the monitor still makes progress before its first update (the demo waits as long
    as it does): a new kind of status, a calibration step (``calibration_progress``, records
    done), a chunk analysed (``chunks``). A message that only counts seconds is no progress.

    Args:
        timeout_s: how long nothing may progress.
        start_s: monotonic s the monitor was started.
    """

    def __init__(self, timeout_s: float, start_s: float) -> None:
        self.timeout_s = timeout_s
        self._since = start_s
        self._token: tuple[str, ...] | None = None
        self._message = ""

    def see(self, now: float, kind: str, values: dict[str, str], message: str) -> None:
        """A STALE status of the monitor at ``now``."""
        token = (kind, *(values.get(k, "") for k in ("calibrating", "calibration_records_done",
                                                     "calibration_progress", "chunks")))
        if token != self._token:
            self._token, self._since = token, now
        self._message = message

    def check(self, now: float) -> None:
        """Raises ValueError naming what was running when nothing progressed for
        ``timeout_s``."""
        if now - self._since <= self.timeout_s:
            return
        if self._token is None:
            raise ValueError(f"no status from the monitor within {self.timeout_s:g} s (it was "
                             "starting: see its messages above; --timeout-s to wait longer)")
        raise ValueError(f"the monitor made no progress for {self.timeout_s:g} s; its last "
                         f"status: {self._message} (--timeout-s to wait longer)")


def prepare_kernels() -> None:
    """Compile the integrator's kernels into numba's cache (or load them), in a child, before
    the nodes start: the first run of an install compiles for about a minute of CPU, which no
    node could report progress on. Says so when it takes longer than a few seconds.

    Raises:
        ValueError: when compiling failed (the child's last line).
    """
    from ..physics.warm import kernel_processes

    children = kernel_processes()
    deadline = time.monotonic() + 3.0
    try:
        for child in children:
            child.wait(timeout=max(0.0, deadline - time.monotonic()))
    except subprocess.TimeoutExpired:
        print("demo: loading the integrator's kernels (the first run of this install compiles "
              "them: about a minute of CPU, several on a loaded machine; cached after)",
              flush=True)
    for child in children:
        _, err = child.communicate()
        if child.returncode != 0:
            raise ValueError("compiling the integrator failed: "
                             + (err.strip().splitlines() or ["(no message)"])[-1])


BACKLOG_LATENCY_S = 1.0
"""An update further than this behind its data is backlog: chunks the monitor queued while it
calibrated, analysed at once when it is done."""
BACKLOG_PATIENCE_S = 10.0
"""How long backlog is skipped before updates are shown whatever their latency (a monitor that
stays behind is shown as it is)."""


class Backlog:
    """Which monitor updates the demo shows: the backlog after a calibration is skipped, then
    summed up in one line, instead of scrolling by stale lines (latency 21 s down to 8 ms)."""

    def __init__(self) -> None:
        self.skipped: list[float] = []
        self._since: float | None = None
        self._done = False

    def take(self, now: float, values: dict[str, str]) -> tuple[bool, str | None]:
        """Whether to show the update received at ``now`` (monotonic s), and a line to print
        first (the summary of what was skipped) or None."""
        if self._done:
            return True, None
        try:
            latency_s = float(values["latency_ms"]) / 1e3
        except (KeyError, ValueError):
            latency_s = 0.0
        if self._since is None:
            self._since = now
        if latency_s > BACKLOG_LATENCY_S and now - self._since < BACKLOG_PATIENCE_S:
            self.skipped.append(latency_s)
            return False, None
        self._done = True
        if not self.skipped:
            return True, None
        return True, (f"demo: skipped {len(self.skipped)} updates the monitor worked off after "
                      f"it calibrated (latency {self.skipped[0]:.1f} s down to "
                      f"{self.skipped[-1]:.1f} s); live from here")


def _values(status: Any) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def _set_clearance(metas: list[Any], v: dict[str, str]) -> str:
    """The simulator's clearance over the update's window ("20>60" when it changed inside)."""
    try:
        start, end = float(v["start_sample"]), float(v["end_sample"])
    except (KeyError, ValueError):
        return "-"
    in_force = [m for m in metas if m.first_sample < end]
    if not in_force:
        return "-"
    values = [m.operating["clearance_um"] for m in in_force if m.first_sample > start]
    first = [m for m in in_force if m.first_sample <= start]
    values = ([first[-1].operating["clearance_um"]] if first else []) + values
    return ">".join(f"{c:g}" for c in dict.fromkeys(values))


def _line(elapsed: float, set_um: str, v: dict[str, str]) -> str:
    def num(key: str, fmt: str = ".1f") -> str:
        try:
            value = float(v[key])
        except (KeyError, ValueError):
            return "-"
        return "-" if math.isnan(value) else format(value, fmt)  # NaN: no estimate this window

    return (f"{elapsed:6.1f} {set_um:>7} {num('clearance_um'):>9}  "
            f"[{num('clearance_um_low')}, {num('clearance_um_high')}]".ljust(44)
            + f"{v.get('iso_class', '-'):<21} {v.get('fault', '-'):>7} "
            f"({num('fault_confidence', '.2f')})  {v.get('health', '-'):<6}"
            f"{num('latency_ms', '.0f'):>6}")


def run(args: argparse.Namespace) -> int:
    output = Path(args.output or time.strftime("bearing_demo_%Y_%m_%d-%H_%M_%S")).resolve()
    kept = baseline_path(output) if args.baseline else None
    for path in (output, kept):
        if path is not None and path.exists():
            raise ValueError(f"{path} exists; give another --output")
    for note in loopback_env():
        print(f"demo: {note}")
    print(f"demo: ROS_DOMAIN_ID {os.environ['ROS_DOMAIN_ID']}, "
          f"ROS_AUTOMATIC_DISCOVERY_RANGE {os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']}")

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from std_msgs.msg import String

    from ..analysis.status import status_name
    from ..io.stream import META_TOPIC, VIBRATION_TOPIC, StreamMeta
    from ..nodes.common import latched_qos, reliable_qos
    from .param import call_service

    prepare_kernels()
    children: dict[str, subprocess.Popen] = {}
    interrupted: KeyboardInterrupt | None = None
    init_client()
    try:
        node = rclpy.create_node("bearing_ros_demo")
        updates: list[tuple[float, dict[str, str]]] = []
        stale: list[tuple[float, str, dict[str, str], str]] = []  # (when, kind, values, message)
        monitor_status = status_name("/monitor")
        meta: list[StreamMeta] = []

        def on_diagnostics(msg: DiagnosticArray) -> None:
            for status in msg.status:
                if status.name == monitor_status:
                    values = _values(status)
                    if status.level == status.STALE:
                        stale.append((time.monotonic(), values.get("stale_reason", ""), values,
                                      status.message))
                    elif not updates or updates[-1][1].get("updates") != values.get("updates"):
                        updates.append((time.monotonic(), values))  # not a heartbeat

        node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics,
                                 reliable_qos(50))
        node.create_subscription(String, META_TOPIC,
                                 lambda m: meta.append(StreamMeta.from_json(m.data)),
                                 latched_qos())
        set_client = node.create_client(SetParameters, "/simulator/set_parameters")

        print(f"demo: starting simulator ({args.condition}, clearance {args.clearance_um:g} um, "
              f"noise {args.noise_rms:g} m/s^2 RMS), monitor, and recorder -> {output}")
        children["simulator"] = _start(
            "simulator", "-p", f"condition:={args.condition}",
            "-p", f"clearance_um:={float(args.clearance_um)}",
            "-p", f"noise_rms:={float(args.noise_rms)}", "-p", f"seed:={args.seed}")
        children["monitor"] = _start("monitor", *(
            ("-p", f"baseline:={float(args.clearance_um)}", "-p", f"baseline_file:={kept}")
            if kept else ()))
        if kept:
            print(f"demo: the monitor takes its first window as the baseline at "
                  f"{args.clearance_um:g} um (--no-baseline: without one)")
        children["recorder"] = _start("recorder", "-p", f"output:={output}",
                                      "-p", f"topics:=[{', '.join(recorded_topics())}]")

        start = time.monotonic()
        shown, seen, changed_at, first_at, baseline = 0, 0, None, None, ""
        recording = False  # the recorder subscribed: updates are shown (and Ctrl-C keeps a log)
        patience = Patience(args.timeout_s, start)
        waiting = WaitingLines()
        backlog = Backlog()
        print(f"{'t_s':>6} {'set_um':>7} {'est_um':>9}  {'interval_um':<16}"
              f"{'ISO':<21} {'fault':>7} (conf)  health  lat_ms")
        while True:
            rclpy.spin_once(node, timeout_sec=0.1)
            dead = [n for n, c in children.items() if c.poll() is not None]
            if dead:
                raise ValueError(f"{', '.join(dead)} stopped unexpectedly (exit "
                                 f"{children[dead[0]].returncode}); see its messages above")
            now = time.monotonic()
            if not updates:
                for stamp, kind, values, message in stale[seen:]:
                    patience.see(stamp, kind, values, message)
                seen = len(stale)
                line = waiting.take(now, stale[-1][1], stale[-1][3]) if stale else None
                if line:
                    print(line, flush=True)
                patience.check(now)
            recording = recording or any(
                info.node_name == "recorder"  # the node is named as its executable, started above
                for info in node.get_subscriptions_info_by_topic(VIBRATION_TOPIC))
            if updates and not recording and now - updates[0][0] > args.timeout_s:
                raise ValueError(f"the recorder has not subscribed to {VIBRATION_TOPIC} within "
                                 f"{args.timeout_s:g} s of the monitor's first update")
            for stamp, values in (updates[shown:] if recording else ()):
                if values.get("baseline", "") != baseline:  # set (or refused: the monitor says)
                    baseline = values.get("baseline", "")
                    print(f"demo: monitor's baseline: {baseline or 'none'}", flush=True)
                show, note = backlog.take(now, values)
                if note:
                    print(note)
                if show:
                    print(_line(stamp - start, _set_clearance(meta, values), values), flush=True)
                    first_at = now if first_at is None else first_at
            shown = len(updates) if recording else shown
            if first_at is not None and changed_at is None and now - first_at >= args.before_s:
                request = SetParameters.Request(parameters=[Parameter(
                    "clearance_um", Parameter.Type.DOUBLE,
                    float(args.to_clearance_um)).to_parameter_msg()])
                result = call_service(node, set_client, request, 10.0).results[0]
                if not result.successful:
                    raise ValueError(f"simulator refused the change: {result.reason}")
                print(f"demo: >>> clearance_um {args.clearance_um:g} -> "
                      f"{args.to_clearance_um:g} um (SetParameters on /simulator)", flush=True)
                changed_at = now
            if changed_at is not None and now - changed_at >= args.after_s:
                break
    except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM: stop the nodes, then the summary
        interrupted = exc
    finally:
        _stop(children)
        rclpy.try_shutdown()
    _summary(output, len(updates), interrupted is not None, kept)
    if interrupted is not None:
        raise interrupted  # bearing-ros prints "interrupted" and exits 130 (143 on SIGTERM)
    return 0


def _summary(output: Path, updates: int, interrupted: bool, kept: Path | None) -> None:
    """What the recorder left and the commands that replay and plot it (against the baseline
    the monitor kept in ``kept``, when it did)."""
    from ..io.mcap import iter_vibration

    if not output.exists():
        if interrupted:
            print(f"demo: stopped before the recorder wrote {output}")
            return
        raise ValueError(f"the recorder left no log at {output}")
    chunks = list(iter_vibration(output))
    if not chunks:  # no summary that looks like a run: say what is wrong
        message = (f"the recorder's log {output} holds no vibration chunk: the recorder never "
                   "got the stream (see its lines above)")
        if interrupted:
            print(f"demo: {message}", file=sys.stderr)
            return
        raise ValueError(message)
    gaps = sum(b.chunk.sequence != a.chunk.sequence + 1 for a, b in zip(chunks, chunks[1:]))
    fs = next((c.fs_hz for c in chunks if c.fs_hz), None)  # the first may precede the meta
    seconds = sum(c.chunk.n for c in chunks) / fs if fs else 0.0
    print(f"demo: log {output}: {len(chunks)} vibration chunks ({seconds:.1f} s, "
          f"{gaps} gaps), {updates} health updates")
    print(f"demo: look at it: bearing-ros log info {output}")
    against = kept is not None and kept.exists()
    print(f"demo: replay it:  bearing-ros run player --ros-args -p file:={output}")
    print(f"demo: plot it:    bearing-ros log plot {output} -o {output.with_suffix('.png')}"
          + (f" --baseline {kept}" if against else ""))
    if against:
        print(f"demo: the monitor's baseline is kept in {kept} (a monitor replaying the log "
              f"takes it with -p baseline_file:={kept})")
