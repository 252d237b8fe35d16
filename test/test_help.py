"""``bearing-ros --help`` and each command's help say what a new user needs (issue 15: bench,
bench-monitor --grid and bench-pairs gave no run time, run --help listed no node parameters,
analyze --help did not say --rpm is required for .npy/.csv/.wav)."""

from __future__ import annotations

import argparse
import re

import pytest

from bearing_ros import cli

COMMANDS = ("info", "run", "param", "watch", "simulate", "bench", "analyze", "bench-monitor",
            "demo", "bench-pairs", "sweep", "log", "bench-recorder", "fit-rig")


def help_of(capsys, *argv: str) -> str:
    assert cli.main([*argv, "--help"]) == 0
    return " ".join(capsys.readouterr().out.split())


def test_every_command_has_help(capsys) -> None:
    top = help_of(capsys)
    for name in COMMANDS:
        assert re.search(rf"\b{name}\b", top), name
        assert help_of(capsys, name).startswith(f"usage: bearing-ros {name}")
    assert "bearing-ros COMMAND --help" in top and "bearing-ros demo" in top


@pytest.mark.parametrize("argv, words", [
    (("bench",), "about 30 s"),
    (("bench-monitor",), "about 20 s"),
    (("bench-rig",), "about 10 s"),
    (("bench-monitor",), "--grid instead: fault call and clearance accuracy over 108 simulated "
                         "records (about 1 min"),
    (("bench-pairs",), "about 3 min with the defaults"),
    (("bench-recorder",), "1 h and a 1 min warm-up"),
    (("demo",), "about 35 s"),
    (("calibrate",), "about 40 CPU s per node"),
    (("sweep",), "--quick 5-10 s"),
    (("log", "plot"), "seconds with the calibration cached"),
])
def test_long_commands_say_how_long(capsys, argv, words) -> None:
    """In the command's own help or in its line of ``bearing-ros --help``."""
    assert words in help_of(capsys, *argv) + " " + help_of(capsys)


def test_analyze_help_says_what_a_plain_file_needs(capsys) -> None:
    text = help_of(capsys, "analyze")
    assert "--rpm RPM shaft speed; required for .npy, .csv and .wav unless the file states it" \
        in text
    assert "--fs FS sample rate; required for .npy, .wav" in text
    assert "Integer samples (PCM WAV, integer arrays) without --scale or --units have no " \
           "physical scale" in text


def _parsers(parser: argparse.ArgumentParser):
    """``parser`` and every parser below it (commands and their verbs)."""
    yield parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                yield from _parsers(sub)


def test_help_texts_render_their_percent_signs() -> None:
    """Issue 24: ``log plot --help`` printed "95 %%" (a description is not %-formatted, an
    argument's help is): every help renders, and no rendered help shows a doubled sign."""
    parsers = list(_parsers(cli.build_parser()))
    assert len(parsers) > len(COMMANDS)
    for parser in parsers:
        text = parser.format_help()  # an unescaped % in an argument's help raises here
        assert "%%" not in text, (parser.prog, text[text.index("%%") - 60:][:120])
