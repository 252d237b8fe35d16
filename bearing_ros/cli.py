"""``bearing-ros``: the package's command line.

Each subcommand lives in ``bearing_ros/commands/<name>.py`` and exposes ``register(subparsers)``,
which adds its parser and sets ``func(args) -> int``. A command module imports at its top only
what its parser needs (the shared ranges and defaults, the facts its help states) and its cores
inside the function that runs it; :func:`main` builds only the parser of the command given
(every parser for ``bearing-ros --help`` or a mistyped command). So ``--help``, ``COMMAND --help``
and ``info`` load neither numba nor ROS, Dask, pyarrow or matplotlib (but ``run --help``, which
prints the parameters of the nodes, from the nodes; test/test_cli_imports.py). :func:`main` is the
one top-level handler:

- an error the user can fix (bad values, unreadable files, ROS refusing its arguments;
  :func:`bearing_ros.errors.expected`) is one line on stderr, exit status 2, as is a bad option
  (no usage dump: ``--help`` has it);
- Ctrl-C and SIGTERM stop the command with one line and exit status 130 / 143 (a command that
  must clean up catches :class:`KeyboardInterrupt`, which SIGTERM raises too);
- a closed output pipe (``bearing-ros analyze log.mcap | head``) ends quietly, status 141.

Values that begin with ``-`` and a digit, ``.``, ``inf`` or ``nan`` (``-1e3``, ``-inf``,
``-10:10:10``) are taken as values, not as options: no option of ours looks like that.
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import signal
import sys
from typing import NoReturn

from .errors import (EXIT_BROKEN_PIPE, EXIT_ERROR, expected, one_line, raise_terminated,
                     stop_status)

COMMANDS = ("info", "run", "param", "watch", "simulate", "bench", "analyze", "calibrate",
            "bench_monitor", "demo", "bench_pairs", "sweep", "log", "bench_recorder", "dataset",
            "fit_rig", "bench_real", "bench_transfer", "bench_rig", "bench_surface")


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line and that takes ``-1e3``, ``-inf`` or
    ``-10:10:10`` as values (subcommand parsers are of this class too)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-(?:\d|\.\d|inf|nan)", re.IGNORECASE)

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_ERROR, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def command_module(name: str) -> str | None:
    """The module of command ``name`` (``bench-monitor``: ``bench_monitor``), None for none."""
    module = name.replace("-", "_")
    return module if module in COMMANDS and "_" not in name else None


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The command line's parser, with every command's parser or only that of the command module
    ``only`` (importing only that module)."""
    parser = Parser(prog="bearing-ros",
                    description="Rolling-bearing vibration simulator and condition monitor.",
                    epilog="Start with: bearing-ros demo. Each command's options, with their "
                           "ranges and defaults: bearing-ros COMMAND --help; node parameters: "
                           "bearing-ros run --help.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS if only is None else (only,):
        importlib.import_module(f"bearing_ros.commands.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    signal.signal(signal.SIGTERM, raise_terminated)
    prog = "bearing-ros"
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        try:
            args = build_parser(command_module(argv[0]) if argv else None).parse_args(argv)
        except SystemExit as exc:  # --help, or a bad option (one line printed)
            return exc.code if isinstance(exc.code, int) else EXIT_ERROR
        prog = f"bearing-ros {args.command}"
        try:
            status = int(args.func(args) or 0)
            sys.stdout.flush()  # here, where a closed pipe is still ours to handle
            return status
        except BrokenPipeError:
            raise
        except Exception as exc:
            if not expected(exc):
                raise
            print(f"{prog}: error: {one_line(exc)}", file=sys.stderr)
            return EXIT_ERROR
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM (Terminated)
        what, status = stop_status(exc)
        print(f"{prog}: {what}", file=sys.stderr)
        return status
    except BrokenPipeError:
        # Nothing more can reach the reader; make the interpreter's final flush a no-op too.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BROKEN_PIPE


if __name__ == "__main__":
    sys.exit(main())
