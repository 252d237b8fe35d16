"""``bearing-ros analyze``'s report says where each value comes from (issue 24: "1600 N" for a
CWRU record at 0 hp, as if the file stated it; the speed the fault lines give called "measured";
the table's ``<`` marks never explained; ``--plot`` titled a record without an estimate
"clearance nan um [nan, nan]")."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bearing_ros import cli
from bearing_ros.physics.model import Operating
from bearing_ros.study import plots

from monitor_support import FS, RPM, simulated
from test_analyze import use_coarse_calibrator  # noqa: F401 (the coarse calibration)

DEFAULT = "(default: not in the file)"


@pytest.fixture(scope="module")
def outer_npy(tmp_path_factory) -> Path:
    """A bare ``.npy`` of an outer-race fault: the file states nothing."""
    path = tmp_path_factory.mktemp("report") / "outer.npy"
    np.save(path, simulated("outer", 20.0))
    return path


def report_of(capsys, *args: str) -> str:
    capsys.readouterr()
    assert cli.main(["analyze", *args]) == 0
    return capsys.readouterr().out


def test_defaults_and_inferred_values_are_marked(outer_npy, capsys) -> None:
    text = report_of(capsys, str(outer_npy), "--fs", f"{FS:g}", "--rpm", f"{RPM:g}",
                     "--no-model")
    head = text.splitlines()[0]
    assert head.startswith(f"bearing 6206 {DEFAULT}, {RPM:g} rpm, 1600 N {DEFAULT}, "
                           f"fs {FS:g} Hz"), head
    spall = f"spall {Operating.defect_width_mm:g} x {Operating.defect_depth_mm:g} mm {DEFAULT}"
    assert f"noise 0 m/s^2 RMS {DEFAULT}" in text and spall in text
    speed = next(line for line in text.splitlines() if line.startswith("speed "))
    assert speed.endswith("rpm from the fault lines"), speed
    assert "measured" not in text
    legend = next(line for line in text.splitlines() if line.startswith("  <"))
    assert "fault family" in legend and "ratio" in legend
    given = report_of(capsys, str(outer_npy), "--fs", f"{FS:g}", "--rpm", f"{RPM:g}",
                      "--no-model", "--bearing", "6206", "--load-n", "1600", "--noise-rms", "0",
                      "--defect-width-mm", "0.6", "--defect-depth-mm", "0.1")
    assert "default" not in given  # given, so not marked


def test_a_file_that_states_its_facts_has_no_default_marks(tmp_path, capsys) -> None:
    out = tmp_path / "rec.npz"
    assert cli.main(["simulate", "--condition", "outer", "--duration-s", "1.5", "--seed", "5",
                     "-o", str(out)]) == 0
    assert "default" not in report_of(capsys, str(out), "--no-model")


def test_a_plot_without_an_estimate_says_so(outer_npy, capsys, monkeypatch, tmp_path) -> None:
    titles: list[str] = []
    monkeypatch.setattr(plots, "save_figure",
                        lambda fig, path, option: titles.extend(a.get_title() for a in fig.axes))
    report_of(capsys, str(outer_npy), "--fs", f"{FS:g}", "--rpm", f"{RPM:g}", "--no-model",
              "--plot", str(tmp_path / "plot.png"))
    assert "no clearance estimate" in titles[0] and "nan" not in titles[0], titles[0]
    assert "measured" not in " ".join(titles)
