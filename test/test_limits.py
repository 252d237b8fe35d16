"""One table of ranges: every command option and node parameter refuses the same values with the
same one-line reason (issue 15: simulate took --fs 100 that the node refused, rpm 0 was taken by
some commands and refused by others, range errors printed a dataclass repr)."""

from __future__ import annotations

import numpy as np
import pytest

from bearing_ros import cli
from bearing_ros.limits import ANALYSED_RPM, LIMITS, Limit
from bearing_ros.nodes import monitor, player, recorder, simulator
from bearing_ros.physics.model import Operating


def one_line_error(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    assert cli.main(list(argv)) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    assert err.startswith(f"bearing-ros {argv[0]}: error:"), err
    return err


def test_limit_texts() -> None:
    limit = Limit("thing", 0.0, 1e5, "N", low_open=True, note="why")
    assert limit.interval() == "(0, 100000] N"
    assert limit.reason("load_n", 0.0) == "load_n must lie in (0, 100000] N, got 0 (why)"
    assert limit.reason("load_n", 1e-9) is None
    assert "must be a number" in limit.reason("load_n", "5")
    assert "must be a number" in limit.reason("load_n", True)
    assert limit.reason("load_n", float("nan")) is not None
    assert LIMITS["seed"].reason("seed", 1.0) == \
        "seed must be a whole number in [-1, 2147483647], got 1.0"
    assert LIMITS["seed"].reason("seed", np.int64(7)) is None


def test_node_parameters_read_the_table() -> None:
    specs = {s.name: s for s in simulator.PARAMETERS}
    for name in ("rpm", "load_n", "clearance_um", "defect_width_mm", "defect_depth_mm", "fs_hz",
                 "noise_rms", "cage_slip", "chunk_s", "seed"):
        assert specs[name].limit is LIMITS[name], name
        assert (specs[name].low, specs[name].high) == (LIMITS[name].low, LIMITS[name].high)
    mon = {s.name: s for s in monitor.PARAMETERS}
    assert mon["fs_hz"].limit is LIMITS["record_fs_hz"]  # a real sensor: 12 kHz is fine
    for name in ("window_s", "hop_s", "max_chunk_s", "hysteresis_updates"):
        assert mon[name].limit is LIMITS[name], name
    for module in (recorder, player):
        for spec in module.PARAMETERS:
            if isinstance(spec.default, (int, float)) and not isinstance(spec.default, bool):
                assert spec.limit is LIMITS[spec.name], spec.name


def test_operating_errors_are_one_line_without_repr() -> None:
    with pytest.raises(ValueError) as err:
        Operating(rpm=-100.0)
    assert str(err.value) == "rpm must lie in [0, 20000] rev/min, got -100"
    with pytest.raises(ValueError, match=r"^condition must be one of normal, outer, inner, ball, "
                                         r"got 'cracked'$"):
        Operating(condition="cracked")


def test_the_same_value_is_refused_with_the_same_reason(capsys, tmp_path) -> None:
    reason = "must lie in [0, 20000] rev/min, got -100"
    assert reason in one_line_error(capsys, "simulate", "--rpm", "-100", "-o",
                                    str(tmp_path / "x.npz"))
    assert reason in one_line_error(capsys, "info", "--rpm", "-100")
    spec = {s.name: s for s in simulator.PARAMETERS}["rpm"]
    assert spec.check(-100.0) == f"rpm {reason}"
    with pytest.raises(ValueError, match=reason.replace("[", r"\[")):
        Operating(rpm=-100.0)


@pytest.mark.parametrize("fs, taken", [("100", False), ("1e7", False), ("12800", True)])
def test_simulate_takes_the_sample_rates_the_node_takes(capsys, tmp_path, fs, taken) -> None:
    spec = {s.name: s for s in simulator.PARAMETERS}["fs_hz"]
    assert (spec.check(float(fs)) is None) is taken
    if not taken:
        err = one_line_error(capsys, "simulate", "--fs", fs, "-o", str(tmp_path / "x.npz"))
        assert "--fs: must lie in [1000, 204800] Hz" in err and "fault lines" in err
    assert not (tmp_path / "x.npz").exists()


def test_rpm_zero_is_a_stopped_machine_that_is_not_analysed(capsys, tmp_path) -> None:
    """Simulating and streaming a stopped machine is allowed (the monitor says "machine
    stopped"); analysing one is refused, by every command, with the same reason."""
    assert {s.name: s for s in simulator.PARAMETERS}["rpm"].check(0.0) is None
    assert cli.main(["info", "--rpm", "0", "--json"]) == 0
    capsys.readouterr()
    note = ANALYSED_RPM.note
    record = tmp_path / "x.npy"
    np.save(record, np.random.default_rng(0).standard_normal(30000))
    assert note in one_line_error(capsys, "analyze", str(record), "--fs", "25600", "--rpm", "0")
    assert note in one_line_error(capsys, "sweep", "--quick", "--rpm", "0,500", "-o",
                                  str(tmp_path / "out"))


def test_option_help_shows_the_range(capsys) -> None:
    assert cli.main(["simulate", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for part in ("shaft speed (0: a stopped machine); [0, 20000] rev/min (default 1500.0)",
                 "sample rate; [1000, 204800] Hz", "(0, 100000] N"):
        assert part in text, part
