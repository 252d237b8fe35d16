"""``bearing-ros bench-surface`` (issue 22): the bare batch integrator and the surface build
time the same records, and the ratios are those of the figures (tiny calibration settings)."""

from __future__ import annotations

import pytest

from bearing_ros.analysis import calibration as cal
from bearing_ros.bench import surface as bench

pytestmark = pytest.mark.slow


def test_the_bench_times_the_same_records_bare_and_built() -> None:
    settings = cal.CalibrationSettings(clearances_um=(0.0, 40.0), draws=2)
    r = bench.measure(2, settings)
    per_node = 2 * 2
    assert r["nodes"] == 4 and r["records"] == 4 * per_node
    assert set(r["build"]) == {1, 2}
    for b in r["build"].values():
        assert b["records_per_s"] == pytest.approx(r["records"] / b["wall_s"])
        assert 0 < b["tasks_wall_s"] < b["wall_s"]  # the cluster's start-up is in the whole
    assert r["build_vs_bare"] == pytest.approx(r["bare_records_per_s"]
                                               / r["build"][2]["records_per_s"])
    assert r["target_met"] == (r["build_vs_bare"] <= bench.TARGET)
    assert r["scaling"] == pytest.approx(r["build"][1]["wall_s"] / r["build"][2]["wall_s"])
    assert "bare / build" in bench.text(r) and "2 workers" in bench.text(r)
