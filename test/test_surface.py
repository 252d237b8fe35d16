"""Calibration surfaces (issue 22): built per node on Dask, an interrupted build keeps what it
finished, interpolated between nodes in c / delta0(F); the shipped surface covers the paper's
rig and is what its command makes (the slow test rebuilds a slice of it)."""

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


def test_the_shipped_surface_covers_the_paper_rig_and_states_how_it_was_made() -> None:
    surface = cal.shipped_surface()
    assert surface is not None, f"{cal.SHIPPED_SURFACE} missing or refused"
    point = cal.OperatingPoint(B6206, 1500.0, 1600.0, 25600.0, noise_rms=1.0)
    settings = cal.CalibrationSettings()
    assert surface.covers(point, settings)
    assert surface.rpm[0] == 900.0 and surface.rpm[-1] == 1800.0
    assert surface.load_n[0] == 800.0 and surface.load_n[-1] == 3200.0
    assert set(surface.conditions) == {"normal", "outer", "inner"}
    assert surface.meta["build"]["command"].startswith("bearing-ros calibrate")
    assert cal.SHIPPED_SURFACE.stat().st_size < 4e6
    calibrator = cal.Calibrator(settings)
    m = calibrator.mixture(point, "outer")
    j = m.judge(surface.mu[0, 0, 1, 0, 3].astype(float))
    assert math.isfinite(j.clearance_um) and calibrator.simulations == 0


@pytest.mark.slow
def test_surface_slice() -> None:
    """A slice of the shipped surface made again by today's code (the same seeds): every mean
    within 5 % of the window scatter of the shipped one. A physics change that moves records
    fails here: bump MODEL_VERSION and rebuild the surface (docs/monitor.md)."""
    from bearing_ros.analysis.calibration.bank import Bank, simulate_node

    surface = cal.shipped_surface()
    settings = cal.CalibrationSettings()
    i = int(np.argmin(np.abs(surface.rpm - 1500.0)))
    j = int(np.argmin(np.abs(surface.load_n - 1600.0)))
    q = surface.conditions.index("outer")
    point = cal.OperatingPoint(B6206, float(surface.rpm[i]), float(surface.load_n[j]), 25600.0,
                               noise_rms=1.0)
    assert point_signature(point) == surface.meta["point"]
    again = Bank.from_windows("outer", settings.clearances_um,
                              simulate_node(point, "outer", settings, surface.draws))
    shipped = surface.bank(i, j, q)
    scale = np.sqrt(np.einsum("ckk->ck", shipped.sw))[None]
    assert np.all(np.abs(again.mu - shipped.mu) <= 0.05 * scale + 1e-6)
