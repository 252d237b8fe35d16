"""ROS 2 nodes: thin translators between DDS and the pure cores.

``simulator``, ``monitor``, ``recorder`` and ``player``, each a node class plus ``main(args=None)``
for ``ros2 run bearing_ros <name>`` or ``bearing-ros run <name>``; :mod:`.common` holds what they
share, :mod:`.stream_specs` the parameters whose defaults are the integrator's (apart, so that the
recorder and the player do not load numba). Nodes import the cores, :mod:`.common` and
:mod:`.stream_specs`, never each other. This module itself holds
only what the command line needs without loading ROS: the node names, the loopback
environment and :func:`init_client` (which loads ROS when called).
"""

from __future__ import annotations

import ctypes
import os
import signal

NODES = ("simulator", "monitor", "recorder", "player")

# Environment the nodes are started with by the bearing-ros command line (see loopback_env).
DISCOVERY_RANGE_VAR = "ROS_AUTOMATIC_DISCOVERY_RANGE"
DOMAIN_VAR = "ROS_DOMAIN_ID"
DEFAULT_DOMAIN_ID = "0"


def loopback_env(env: dict[str, str] | None = None) -> list[str]:
    """Make DDS discovery stay on this host unless the environment says otherwise.

    Sets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and ``ROS_DOMAIN_ID`` (0, ROS's own default,
    made explicit) in ``env`` (default ``os.environ``) where they are unset, and returns one note
    per variable set or left at a value that reaches beyond loopback.
    """
    env = os.environ if env is None else env
    notes = []
    if not env.get(DISCOVERY_RANGE_VAR):
        env[DISCOVERY_RANGE_VAR] = "LOCALHOST"
        notes.append(f"{DISCOVERY_RANGE_VAR} was unset: using LOCALHOST (DDS stays on loopback)")
    elif env[DISCOVERY_RANGE_VAR] != "LOCALHOST":
        notes.append(f"{DISCOVERY_RANGE_VAR}={env[DISCOVERY_RANGE_VAR]}: DDS discovery may "
                     "leave this host")
    if not env.get(DOMAIN_VAR):
        env[DOMAIN_VAR] = DEFAULT_DOMAIN_ID
        notes.append(f"{DOMAIN_VAR} was unset: using {DEFAULT_DOMAIN_ID}")
    return notes


def init_client() -> None:
    """``rclpy.init`` for a process that talks to nodes (``param``, ``demo``, ``bench-pairs``):
    Ctrl-C and SIGTERM stay Python's (a :class:`KeyboardInterrupt` the command cleans up after)
    rather than rclpy's, which shuts the context down under the running command (it then failed
    with "rcl node's context is invalid" or an ``ExternalShutdownException`` traceback)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)


PR_SET_PDEATHSIG = 1


def owned_child() -> None:
    """``preexec_fn`` of a node process a command starts and stops itself (Linux).

    The child gets a process group of its own, so a Ctrl-C at the terminal reaches only the
    command, which then stops each node with exactly one SIGINT (a second one could land while a
    node's interpreter is exiting, with Python's handlers already reset, and kill it by the
    signal); and it gets SIGTERM should the command die first, so no node outlives it.
    """
    os.setpgrp()
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
