"""Calibration surfaces (issue 22): built per node on Dask, an interrupted build keeps what it
finished, interpolated between nodes in c / delta0(F); a node of a surface is the bank made on
demand at its point."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bearing_ros.analysis import calibration as cal
from bearing_ros.analysis.calibration.build import build_surface
from bearing_ros.analysis.calibration.surface import brackets, point_signature
from bearing_ros.physics.bearing import get_bearing
from bearing_ros.physics.version import MODEL_VERSION

B6206 = get_bearing("6206")
TINY = cal.CalibrationSettings(clearances_um=(0.0, 40.0), draws=2)


def tiny_point(**changes) -> cal.OperatingPoint:
    values = dict(bearing=B6206, rpm=1500.0, load_n=1600.0, fs_hz=25600.0, noise_rms=1.0,
                  window_s=0.25)
    values.update(changes)
    return cal.OperatingPoint(**values)


@pytest.fixture(scope="module")
def client():
    from distributed import Client

    with Client(processes=False, n_workers=1, threads_per_worker=1,
                dashboard_address=None) as c:
        yield c


class Stop(Exception):
    pass


def test_an_interrupted_build_keeps_its_nodes_and_the_next_makes_the_rest(tmp_path,
                                                                         client) -> None:
    out = tmp_path / "s.npz"
    done = []

    def interrupt(progress) -> None:
        done.append(progress.shards_done)
        raise Stop

    with pytest.raises(Stop):
        build_surface(tiny_point(), TINY, [1500.0], [800.0, 1600.0], out,
                      conditions=("normal",), client=client, progress=interrupt)
    parts = list(out.with_name(out.name + ".parts").glob("*.npz"))
    assert len(parts) == 1 and not out.exists()
    surface, stats = build_surface(tiny_point(), TINY, [1500.0], [800.0, 1600.0], out,
                                   conditions=("normal",), client=client)
    assert stats["nodes"] == 2 and stats["nodes_made"] == 1
    assert out.is_file() and not out.with_name(out.name + ".parts").exists()
    again = cal.Surface.load(out)
    np.testing.assert_array_equal(again.mu, surface.mu)
    assert again.meta["model_version"] == MODEL_VERSION
    assert again.meta["point"] == point_signature(tiny_point())
    assert again.covers(tiny_point(load_n=1131.0), TINY)
    assert not again.covers(tiny_point(load_n=3000.0), TINY)      # outside the loads
    assert not again.covers(tiny_point(noise_rms=0.5), TINY)      # another sensor
    assert not again.covers(tiny_point(), cal.CalibrationSettings(draws=3))
    # between the load nodes: both, scaled to this load's static deflection
    parts = again.parts(tiny_point(load_n=1131.0), "normal")
    assert [p[1] for p in parts] == pytest.approx([0.5, 0.5], abs=1e-3)
    assert [p[2] for p in parts] == pytest.approx([(800 / 1131) ** (2 / 3),
                                                   (1600 / 1131) ** (2 / 3)])


def test_a_surface_of_another_model_version_is_refused(tmp_path, client) -> None:
    out = tmp_path / "s.npz"
    surface, _ = build_surface(tiny_point(), TINY, [1500.0], [1600.0], out,
                               conditions=("outer",), client=client)
    surface.meta["model_version"] = MODEL_VERSION + 1
    surface.save(out)
    with pytest.raises(cal.SurfaceError, match="model version"):
        cal.Surface.load(out)
    (tmp_path / "junk.npz").write_text("no")
    with pytest.raises(cal.SurfaceError, match="not a calibration surface"):
        cal.Surface.load(tmp_path / "junk.npz")


def test_brackets() -> None:
    nodes = np.array([800.0, 1600.0, 3200.0])
    assert brackets(nodes, 1600.0, log=True) == [(1, 1.0)]
    (i, a), (j, b) = brackets(nodes, 2262.74, log=True)
    assert (i, j) == (1, 2) and a == pytest.approx(0.5, abs=1e-4) and a + b == 1.0
    assert brackets(nodes, 799.0) == [] and brackets(nodes, 3300.0) == []


def test_a_calibrator_judges_a_covered_point_from_the_surface_as_on_demand(tmp_path,
                                                                         client) -> None:
    """A point inside a surface is judged without simulating, and the surface's node (built on
    Dask) is the bank a calibrator simulates on demand at that point, to float32."""
    from bearing_ros.analysis.calibration.bank import Bank, simulate_node
    from bearing_ros.analysis.calibration.surface import named_surface

    out = tmp_path / "s.npz"
    build_surface(tiny_point(), TINY, [1500.0], [1600.0], out, conditions=("outer",),
                  client=client)
    surface = named_surface(str(out))
    assert named_surface("") is None and named_surface("none") is None
    calibrator = cal.Calibrator(TINY, surface=surface)
    m = calibrator.mixture(tiny_point(), "outer")
    j = m.judge(surface.mu[0, 0, 0, 0, 1].astype(float))
    assert math.isfinite(j.clearance_um) and calibrator.simulations == 0
    again = Bank.from_windows("outer", TINY.clearances_um,
                              simulate_node(tiny_point(), "outer", TINY, surface.draws))
    np.testing.assert_allclose(again.mu, surface.bank(0, 0, 0).mu, rtol=1e-6, atol=1e-6)
