"""Helpers of the end-to-end ROS tests: nodes as processes and an in-process probe.

Every ROS participant a test makes stays on loopback in a domain of its own:
:func:`use_domain` puts ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and ``ROS_DOMAIN_ID`` into
``os.environ`` (inherited by the node processes) before anything calls ``rclpy.init``;
:func:`separate_domain` gives part of a test another one.

Start node processes through a :class:`NodeSet`: when the test (or fixture) ends it stops each
one still running with SIGINT and fails the test if one ignored it, exited with a status other
than expected (0) or left a traceback in its output. :class:`Probe` is the test's own node.
"""

from __future__ import annotations

import contextlib
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable, Collection, Iterator, Sequence

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from conftest import NOT_A_ROS_TEST

DOMAINS_VAR = "BEARING_ROS_TEST_DOMAINS"
"""``LOW-HIGH``: the ROS domain ids the tests may draw from (default 100-199), so that test runs
sharing a machine can be given ranges that do not overlap."""


def domain_range() -> tuple[int, int]:
    """The lowest and highest domain id :data:`DOMAINS_VAR` allows."""
    low, _, high = os.environ.get(DOMAINS_VAR, "100-199").partition("-")
    return int(low), int(high)


def use_domain(domain: int | None = None, *, exclude: Collection[int] = ()) -> int:
    """Loopback discovery and a fresh domain id (random in :data:`DOMAINS_VAR`'s range and not
    in ``exclude``, unless given). Refused (AssertionError) in a test not marked ``ros``
    (:data:`conftest.NOT_A_ROS_TEST`)."""
    if os.environ.get("ROS_DOMAIN_ID") == NOT_A_ROS_TEST:
        raise AssertionError("this test starts ROS participants: mark it ros "
                             "(@pytest.mark.ros, see test/conftest.py)")
    if domain is None:
        low, high = domain_range()
        free = [d for d in range(low, high + 1) if d not in exclude]
        if not free:
            raise ValueError(f"{DOMAINS_VAR}={low}-{high} has no domain besides {exclude}")
        domain = random.choice(free)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    return domain


@contextlib.contextmanager
def separate_domain() -> Iterator[int]:
    """A domain other than the current one for the body (processes and probes started in it
    meet none of the others); the current one again afterwards."""
    previous = os.environ.get("ROS_DOMAIN_ID")
    try:
        yield use_domain(exclude={int(previous)} if previous else ())
    finally:
        if previous is None:
            del os.environ["ROS_DOMAIN_ID"]
        else:
            use_domain(int(previous))


TRACEBACK = "Traceback (most recent call last)"


def _die_with_parent() -> None:
    """In the child before exec: SIGTERM when the test process dies (Linux), so that a killed
    pytest leaves no node running."""
    if sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL(None).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


class NodeProcess:
    """``bearing-ros run <node> --ros-args ...`` in a child process, output to a log file.

    The child runs in ``log_dir`` (a node's default output, e.g. a recorder's, lands there, not
    in the checkout). ``command`` replaces ``bearing-ros run`` (e.g. an installed executable);
    ``expect_exit`` is the exit status :meth:`check` accepts when the node ends on its own or on
    SIGINT/SIGTERM (2 for a node that must refuse its parameters). Start nodes through a
    :class:`NodeSet` so that each one is stopped and checked when the test ends.
    """

    def __init__(self, node: str, *ros_args: str, log_dir: Path,
                 command: Sequence[str] | None = None, expect_exit: int = 0) -> None:
        if command is not None and ros_args:
            raise TypeError("give ros_args or a command, not both")
        self.name = node
        self.expect_exit = expect_exit
        self.signal: int | None = None
        """The last signal :meth:`stop` sent, None if it sent none."""
        self.log_path = log_dir / f"{node}-{time.monotonic_ns()}.log"
        self._log = self.log_path.open("w")
        if command is None:
            command = [sys.executable, "-m", "bearing_ros.cli", "run", node, "--ros-args",
                       *ros_args]
        self.proc = subprocess.Popen(list(command), stdin=subprocess.DEVNULL, stdout=self._log,
                                     stderr=subprocess.STDOUT, env=dict(os.environ),
                                     cwd=log_dir, preexec_fn=_die_with_parent)

    def output(self) -> str:
        """What the process printed so far (stdout and stderr)."""
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text()

    def stop(self, sig: int = signal.SIGINT, timeout: float = 20.0) -> int:
        """Send ``sig`` (if still running) and wait; return the exit status. A process that
        does not exit within ``timeout`` seconds is sent SIGUSR1 (a node prints its threads'
        stacks), killed a second later and fails the test, its output holding the stacks."""
        if self.proc.poll() is None:
            self.signal = sig
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.send_signal(signal.SIGUSR1)  # the node prints its threads' stacks
                try:
                    self.proc.wait(timeout=1.0)
                except subprocess.TimeoutExpired:
                    pass
                self.proc.kill()
                self.proc.wait()
                raise AssertionError(f"{self.name} ignored signal {sig} for {timeout:g} s "
                                     f"(stacks, then killed):\n{self.output()}") from None
        self._log.close()
        return self.proc.returncode

    def check(self) -> None:
        """Fail (AssertionError with the log) if the stopped process ended with an exit status
        other than :attr:`expect_exit` (``-SIGKILL`` after :meth:`stop` sent SIGKILL) or left a
        traceback in its output."""
        expected = -signal.SIGKILL if self.signal == signal.SIGKILL else self.expect_exit
        found = []
        if self.proc.returncode != expected:
            how = f"after signal {self.signal}" if self.signal is not None else "on its own"
            found.append(f"exited {self.proc.returncode} {how}, expected {expected}")
        if TRACEBACK in self.output():
            found.append("left a traceback in its output")
        if found:
            raise AssertionError(f"{self.name} {'; '.join(found)}:\n{self.output()}")


class NodeSet:
    """The node processes of a test, stopped and checked when it ends.

    ::

        with NodeSet(tmp_path) as nodes:
            sim = nodes.start("simulator", "-p", "seed:=7")
            ...
        # every node still running got SIGINT; each must have exited 0 (or as expected)
        # and left no traceback, else AssertionError (in a fixture: an error at teardown)

    A test may stop a node itself (:meth:`NodeProcess.stop`) to look at what it left; it is
    still checked at the end. A test that may end before its nodes are up waits for them
    (:meth:`Probe.wait_for_nodes`). When the body fails, the nodes are stopped all the same and
    what is wrong with them is added to that failure as a note.
    """

    def __init__(self, log_dir: Path, stop_timeout: float = 20.0) -> None:
        self.log_dir = log_dir
        self.stop_timeout = stop_timeout
        self.procs: list[NodeProcess] = []

    def start(self, node: str, *ros_args: str, **options: Any) -> NodeProcess:
        """A :class:`NodeProcess` (same arguments; ``log_dir`` is the set's)."""
        proc = NodeProcess(node, *ros_args, log_dir=self.log_dir, **options)
        self.procs.append(proc)
        return proc

    def close(self) -> list[str]:
        """Stop (SIGINT) every node still running, the last started first; what is wrong with
        any of them, one entry per node (with its log)."""
        found = []
        for proc in reversed(self.procs):
            try:
                proc.stop(signal.SIGINT, self.stop_timeout)
                proc.check()
            except AssertionError as exc:
                found.append(str(exc))
            except Exception as exc:  # a broken log file, ...: the others are stopped all the same
                found.append(f"{proc.name}: {exc!r}")
            finally:
                if proc.proc.poll() is None:  # never leave a node running into later tests
                    proc.proc.kill()
                    proc.proc.wait()
        return found

    def __enter__(self) -> NodeSet:
        return self

    def __exit__(self, exc_type: Any, exc: BaseException | None, tb: Any) -> None:
        found = self.close()
        if not found:
            return
        if exc is None:
            raise AssertionError("\n\n".join(found))
        note = "node processes at teardown:\n" + "\n\n".join(found)
        if hasattr(exc, "add_note"):  # Python >= 3.11
            exc.add_note(note)
        else:
            print(note, file=sys.stderr)


def run_cli(*args: str, timeout: float = 60.0,
            cwd: Path | None = None) -> subprocess.CompletedProcess:
    """``bearing-ros ARGS`` with the test's environment (in ``cwd``: give a temporary directory
    to a command that writes a default output there)."""
    return subprocess.run([sys.executable, "-m", "bearing_ros.cli", *args], capture_output=True,
                          text=True, timeout=timeout, env=dict(os.environ), cwd=cwd)


class Probe:
    """An rclpy node of the test itself, in its own context."""

    def __init__(self, name: str = "test_probe") -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, done: Callable[[], bool], timeout: float, what: str) -> None:
        """Spin until ``done()``; fail naming ``what`` after ``timeout`` seconds."""
        end = time.monotonic() + timeout
        while not done():
            if time.monotonic() > end:
                raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.05)

    def spin_while_progressing(self, done: Callable[[], bool],
                               statuses: Callable[[], Sequence[tuple[str, dict, str]]],
                               stall_s: float, what: str) -> None:
        """Spin until ``done()`` for as long as the monitor progresses; fail naming ``what`` and
        the monitor's last status when ``statuses()`` (its statuses so far, in order, as
        (stale_reason or ``update``, values, message)) showed no progress for ``stall_s``
        seconds, by the demo's rule (:class:`~bearing_ros.commands.demo.Patience`: a new kind of
        status, a calibration step, a chunk analysed). A cold calibration takes one to several
        minutes by the machine's load, and the backlog after it more: no total time fits every
        load, a calibration that stops progressing is a failure at any."""
        from bearing_ros.commands.demo import Patience

        patience = Patience(stall_s, time.monotonic())
        fed = 0
        while not done():
            now, seen = time.monotonic(), statuses()
            for kind, values, message in seen[fed:]:
                patience.see(now, kind, values, message)
            fed = len(seen)
            try:
                patience.check(now)
            except ValueError as exc:
                raise AssertionError(f"waiting for {what}: {exc}") from None
            self.executor.spin_once(timeout_sec=0.05)

    def wait_for_nodes(self, *names: str, timeout: float = 60.0) -> None:
        """Spin until nodes of these fully qualified names (``/simulator``, ``/ns/monitor``) are
        in the graph. From then on SIGINT stops them cleanly; one stopped while still starting
        exits 130, which :meth:`NodeProcess.check` counts as a failure."""
        self.spin_until(
            lambda: set(names) <= set(self.node.get_fully_qualified_node_names()), timeout,
            "nodes " + ", ".join(names))

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)

    def call(self, service_type: Any, name: str, request: Any, timeout: float = 20.0) -> Any:
        client = self.node.create_client(service_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise AssertionError(f"service {name} not available")
            future = client.call_async(request)
            self.spin_until(future.done, timeout, name)
            return future.result()
        finally:
            self.node.destroy_client(client)

    def set_parameter(self, node: str, name: str, type_: Parameter.Type, value: Any) -> Any:
        from rcl_interfaces.srv import SetParameters

        param = Parameter(name, type_, value).to_parameter_msg() if type_ is not None else None
        return self.call(SetParameters, f"{node}/set_parameters",
                         SetParameters.Request(parameters=[param])).results[0]

    def get_parameter(self, node: str, name: str) -> Any:
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python

        answer = self.call(GetParameters, f"{node}/get_parameters",
                           GetParameters.Request(names=[name]))
        return parameter_value_to_python(answer.values[0])

    def __enter__(self) -> Probe:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
