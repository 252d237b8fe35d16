"""``bearing-ros watch [NODE or NAMESPACE]``: the monitors' health, live, in a terminal.

Subscribes to ``/diagnostics`` (``diagnostic_msgs/DiagnosticArray``), where every monitor node
publishes its status ``<node>: bearing health`` at each update and at least once a second
(:mod:`bearing_ros.nodes.monitor`: the level, the fault and its confidence, the clearance and
its interval, the ISO class, the speed, the latency; STALE with the reason, and while it
calibrates, its progress). The ``health/*`` topics carry the same numbers one by one, for
plotting; this view needs only the status.

On a terminal the view is one row per monitor, redrawn in place; piped (or ``--lines``), one
line per update, per change of kind and per calibration step, with the time it was received.
A monitor whose statuses stop for :data:`SILENT_S` is shown STALE by the view itself (the node
stopped or is unreachable). Ctrl-C ends it with status 0.

Only the parser and :func:`row` / :class:`Monitors` (pure text) load with the command line;
ROS loads when it runs.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time
from dataclasses import dataclass, field

SILENT_S = 3.0
"""A monitor with no status for this long is shown STALE (its heartbeat is 1 s)."""
REDRAW_S = 0.25
"""How often the terminal view is redrawn (also when nothing came: the ages count)."""
STATUS_SUFFIX = ": bearing health"
"""What a monitor's status name ends with (:data:`bearing_ros.analysis.status.STATUS_TASK`)."""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "watch", help="live view of the monitors' health (level, fault, clearance, speed, "
                      "latency, STALE and calibration progress)",
        description="Shows the health every monitor node publishes on /diagnostics: level, "
                    "fault and confidence, clearance with its interval and ISO class, the speed "
                    "the window was judged at, latency, updates; STALE with the reason, and "
                    "the calibration's progress while a new operating point is calibrated. On a "
                    "terminal one row per monitor, updated in place; piped, one line per update. "
                    "Ctrl-C ends it (status 0).")
    p.add_argument("target", nargs="?", default="",
                   help="a monitor node (/monitor, /pair3/monitor) or a namespace (/pair3): only "
                        "its monitors (default: every monitor)")
    p.add_argument("--lines", action="store_true",
                   help="one line per update even on a terminal (the default when piped)")
    p.set_defaults(func=run)


def node_of(status_name: str) -> str | None:
    """The monitor node of a status name (``/pair3/monitor: bearing health``), or None for a
    status that is not a monitor's."""
    return status_name[:-len(STATUS_SUFFIX)] if status_name.endswith(STATUS_SUFFIX) else None


def matches(node: str, target: str) -> bool:
    """Whether ``node`` is ``target`` or lies in the namespace ``target`` (``""``: every
    node; a name without a leading ``/`` is taken from the root)."""
    if not target:
        return True
    target = "/" + target.strip("/")
    return node == target or node.startswith(target + "/")


def _num(values: dict[str, str], key: str, fmt: str = ".1f") -> str:
    try:
        value = float(values[key])
    except (KeyError, ValueError):
        return "-"
    return "-" if not math.isfinite(value) else format(value, fmt)


def speed_rpm(values: dict[str, str]) -> str:
    """The speed the window was judged at, rpm: the lines' (``shaft_hz_measured``), else the
    stream's."""
    try:
        return f"{float(values['shaft_hz_measured']) * 60:.0f}"
    except (KeyError, ValueError):
        return _num(values, "rpm", ".0f")


def row(level: str, message: str, values: dict[str, str]) -> str:
    """One monitor's state, without its name: the update's numbers, or STALE and why."""
    if level == "STALE":
        return f"STALE  {message}"
    clearance = (f"{_num(values, 'clearance_um')} um [{_num(values, 'clearance_um_low')}, "
                 f"{_num(values, 'clearance_um_high')}] {values.get('iso_class', '-')}"
                 if _num(values, "clearance_um") != "-" else "no clearance estimate")
    return (f"{level:<5}  {values.get('fault', '-')} ({_num(values, 'fault_confidence', '.2f')}), "
            f"{clearance}, {speed_rpm(values)} rpm, latency {_num(values, 'latency_ms', '.0f')} "
            f"ms, update {_num(values, 'updates', '.0f')}")


@dataclass
class Seen:
    """The latest status of one monitor."""

    level: str
    message: str
    values: dict[str, str]
    at_s: float
    token: tuple[str, ...] = ()


@dataclass
class Monitors:
    """The monitors seen and what to print of them.

    Attributes:
        target: the node or namespace watched (``""``: all).
        seen: the latest status of each monitor by node name.
    """

    target: str = ""
    seen: dict[str, Seen] = field(default_factory=dict)

    def take(self, name: str, level: str, message: str, values: dict[str, str],
             now_s: float) -> str | None:
        """Take one status (``name`` as published); the line to print in line mode when it is
        news (a new update, another kind of status, a calibration step), else None."""
        node = node_of(name)
        if node is None or not matches(node, self.target):
            return None
        token = (level, values.get("updates", ""), values.get("stale_reason", ""),
                 values.get("calibrating", ""), values.get("calibration_records_done", ""))
        old = self.seen.get(node)
        self.seen[node] = Seen(level, message, values, now_s, token)
        if old is not None and old.token == token and now_s - old.at_s <= SILENT_S:
            return None  # a heartbeat, or a message that only counts seconds
        return f"{time.strftime('%H:%M:%S')} {node}  {row(level, message, values)}"

    def silent(self, now_s: float) -> list[str]:
        """The monitors whose statuses stopped (none for :data:`SILENT_S`)."""
        return [n for n, s in self.seen.items() if now_s - s.at_s > SILENT_S]

    def board(self, now_s: float) -> list[str]:
        """The terminal view: a header and one row per monitor."""
        if not self.seen:
            what = f"monitors in {self.target}" if self.target else "monitor statuses"
            return [f"waiting for {what} on /diagnostics (Ctrl-C to stop)"]
        width = max(len(n) for n in self.seen)
        lines = [f"{'monitor':<{width}}  state (age of the last status)"]
        for node in sorted(self.seen):
            s = self.seen[node]
            age = now_s - s.at_s
            text = (f"STALE  no status for {age:.0f} s (the node stopped or is unreachable)"
                    if age > SILENT_S else row(s.level, s.message, s.values))
            lines.append(f"{node:<{width}}  {text}  ({age:.1f} s)")
        return lines


def _redraw(lines: list[str], drawn: int) -> int:
    """Overwrite the ``drawn`` lines printed last with ``lines`` (ANSI: cursor up, clear to the
    end of the screen); the count drawn now."""
    up = f"\x1b[{drawn}F" if drawn else ""
    sys.stdout.write(up + "\x1b[J" + "\n".join(lines) + "\n")
    sys.stdout.flush()
    return len(lines)


def run(args: argparse.Namespace) -> int:
    from ..nodes import init_client, loopback_env
    from ..nodes.common import stop_signals

    for note in loopback_env():
        print(f"watch: {note}", file=sys.stderr)
    monitors = Monitors(args.target)
    in_place = sys.stdout.isatty() and not args.lines
    init_client()
    with stop_signals() as stopped:  # Ctrl-C and SIGTERM only set a flag while the loop runs
        return _watch(monitors, in_place, stopped)


def _watch(monitors: Monitors, in_place: bool, stopped: list[int]) -> int:
    """:func:`run`'s loop, while ``stopped`` collects SIGINT and SIGTERM."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray

    from ..errors import Terminated
    from ..nodes.common import reliable_qos

    received: list[tuple[str, str, str, dict[str, str], float]] = []
    names = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
    node = None
    try:
        node = rclpy.create_node("bearing_ros_watch")

        def on_diagnostics(msg: DiagnosticArray) -> None:
            now = time.monotonic()
            for status in msg.status:
                level = names.get(ord(status.level), "STALE")
                received.append((status.name, level, status.message,
                                 {kv.key: kv.value for kv in status.values}, now))

        node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics,
                                 reliable_qos(50))
        drawn, drawn_at, told_silent = 0, -math.inf, set()
        while not stopped:
            rclpy.spin_once(node, timeout_sec=0.05)
            now = time.monotonic()
            for item in received:
                line = monitors.take(*item)
                if line and not in_place:
                    print(line, flush=True)
            received.clear()
            silent = set(monitors.silent(now))
            if not in_place:
                for name in sorted(silent - told_silent):
                    print(f"{time.strftime('%H:%M:%S')} {name}  STALE  no status for "
                          f"{SILENT_S:g} s (the node stopped or is unreachable)", flush=True)
                told_silent = silent
            elif now - drawn_at >= REDRAW_S:
                drawn, drawn_at = _redraw(monitors.board(now), drawn), now
        if signal.SIGTERM in stopped:
            raise Terminated()  # SIGTERM: 143, as every command
        return 0  # Ctrl-C is how a watch ends
    finally:
        if node is not None:  # its subscription gone before the context: a prompt exit
            node.destroy_node()
        rclpy.try_shutdown()
