"""Nodes stopped while they are busy end cleanly (built in-process; no DDS traffic)."""

from __future__ import annotations

import threading
import time

import pytest
import rclpy

from bearing_ros.analysis.status import Events
from bearing_ros.nodes import monitor

from rosproc import use_domain

pytestmark = pytest.mark.ros


def test_a_monitor_stopped_during_an_update_publishes_nothing_after(monkeypatch) -> None:
    """An update that outlasts the shutdown wait (a calibration) must not publish once the
    node is shut down: its publishers are destroyed next (the worker thread used to die on the
    destroyed publisher, a traceback at every Ctrl-C during a first calibration)."""
    monkeypatch.setattr(monitor, "SHUTDOWN_WAIT_S", 0.1)
    use_domain()
    rclpy.init(args=["test"])
    try:
        node = monitor.MonitorNode()
        published: list[str] = []
        busy = threading.Event()

        def update(name: str, seconds: float) -> Events:
            busy.set()
            time.sleep(seconds)  # the update's length under test
            return Events(updates=[name])

        monkeypatch.setattr(node._core, "chunk", update)
        monkeypatch.setattr(node, "_publish", published.append)
        node._queue.put(("chunk", "quick", 0.0))
        end = time.monotonic() + 10
        while not published:
            assert time.monotonic() < end, "the quick update was never published"
            time.sleep(0.01)
        busy.clear()
        node._queue.put(("chunk", "slow", 0.5))  # outlasts SHUTDOWN_WAIT_S
        assert busy.wait(10)
        node.shutdown(None)
        node.destroy_node()
        node._thread.join(timeout=10)
        assert not node._thread.is_alive()
        assert published == ["quick"]
    finally:
        rclpy.try_shutdown()
