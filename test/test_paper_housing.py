"""The paper's housing equations as printed (issue 11): ``Structure(paper_housing=True)`` drops
the sensor's reaction on the housing, in the kernels and, written separately, in the reference."""

from __future__ import annotations

import numpy as np
import pytest

from bearing_ros.physics.decimation import decimate_from_start, oversample_for
from bearing_ros.physics.integrator import simulate
from bearing_ros.physics.model import Operating, Structure, make_model
from bearing_ros.physics.reference import solve_reference
from bearing_ros.physics.rig import load_rig_file

FS = 25600.0
M = oversample_for(FS)


def relative_rms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2) / np.mean(b**2)))


@pytest.mark.parametrize("condition", [  # each a reference solve, about 5 s
    pytest.param("normal", marks=pytest.mark.slow), "outer"])
def test_the_printed_form_matches_its_reference_and_differs_from_ours(condition) -> None:
    op = Operating(condition=condition, clearance_um=20.0)
    printed = make_model("6206", op, Structure(paper_housing=True))
    ref = decimate_from_start(solve_reference(printed, 0.04, FS * M, rtol=1e-9).accel, M)
    fast = simulate(printed, 0.04, FS)[:, :ref.shape[1]]
    for axis in (0, 1):
        assert relative_rms(fast[axis], ref[axis]) < 2e-3
    ours = simulate(make_model("6206", op), 0.04, FS)[:, :ref.shape[1]]
    assert relative_rms(ours[1], ref[1]) > 0.05


def test_a_structure_file_takes_the_switch(tmp_path) -> None:
    path = tmp_path / "paper.yaml"
    path.write_text("paper_housing: true\n")
    assert load_rig_file(path).structure.paper_housing is True
    path.write_text("paper_housing: 1\n")
    with pytest.raises(ValueError, match=r"paper\.yaml: paper_housing must be true or false"):
        load_rig_file(path)
