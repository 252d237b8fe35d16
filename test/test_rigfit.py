"""``bearing-ros fit-rig`` (:mod:`bearing_ros.analysis.rigfit`): a fit on a synthetic record of a
known rig recovers its modes and noise floor; bad records are refused with the reason; on the
real healthy records (CWRU 97, HIT-SM SQ_Normal_900) the rig it writes simulates a healthy
bearing at the real record's level, and the kurtosis of both is reported."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
import yaml
from scipy import stats

from bearing_ros import cli
from bearing_ros.analysis.rigfit import PRIOR_SURFACE, Healthy, fit_rig, refusal, welch_psd
from bearing_ros.io.records import STANDARD_GRAVITY
from bearing_ros.physics.integrator import simulate
from bearing_ros.physics.model import Operating, make_model
from bearing_ros.physics.rig import Daq, Mode, Realism, Rig, Tone, load_rig_file

from conftest import SHARED_DATA

FS = 12000.0
OPERATING = Operating(rpm=1797, load_n=400, clearance_um=10)
KNOWN = Realism(surface=PRIOR_SURFACE, modes=(Mode(800.0, 0.03, 0.3), Mode(2500.0, 0.02, -0.1),
                                              Mode(3800.0, 0.015, 0.05)),
                daq=Daq(noise_m_s2_per_rthz=2e-3))


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    """6 s of the known rig's healthy bearing (y) and the .npz ``simulate`` writes of it."""
    path = tmp_path_factory.mktemp("rig") / "known.yaml"
    path.write_text(yaml.safe_dump(Rig(realism=KNOWN).as_dict()))
    record = path.with_suffix(".npz")
    assert cli.main(["simulate", "--bearing", "6205", "--rpm", "1797", "--load-n", "400",
                     "--clearance-um", "10", "--fs", str(FS), "--duration-s", "6",
                     "--settle-s", "0.2", "--seed", "9", "--structure-file", str(path),
                     "-o", str(record)]) == 0
    return record


def test_a_fit_on_a_known_rig_recovers_its_modes_and_noise(synthetic, tmp_path, capsys) -> None:
    out = tmp_path / "fitted.yaml"
    assert cli.main(["fit-rig", str(synthetic), "--bearing", "6205", "--rpm", "1797",
                     "--load-n", "400", "--clearance-um", "10", "--modes", "3", "--json",
                     "-o", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    rig = load_rig_file(out)  # what simulate takes
    fitted = sorted(rig.realism.modes, key=lambda m: m.f_hz)
    for truth, got, row in zip(KNOWN.modes, fitted, summary["modes"]):
        assert got.f_hz == pytest.approx(truth.f_hz, rel=0.03)
        assert got.zeta == pytest.approx(truth.zeta, rel=0.5)
        assert abs(got.participation_m_s2_per_n) == pytest.approx(
            abs(truth.participation_m_s2_per_n), rel=0.5)
        assert row["identified"]
    assert rig.realism.daq.noise_m_s2_per_rthz == pytest.approx(2e-3, rel=0.3)
    assert summary["fit_rms_db"] < 2.0
    assert any("impact level is not predicted" in line for line in rig.not_identified)
    assert json.loads(rig.fitted_on)["record"] == synthetic.name


@pytest.mark.parametrize("make, words", [
    (lambda: (np.random.default_rng(0).standard_normal(500), 1000.0), "less than 1 s"),
    (lambda: (np.random.default_rng(0).standard_normal(5000), 800.0), "below 1 kHz"),
    (lambda: (np.clip(np.random.default_rng(0).standard_normal(20000), -1, 1), 12000.0),
     "clipped"),
    (lambda: (np.zeros(20000), 12000.0), "zero throughout"),
])
def test_a_record_that_cannot_be_fitted_is_refused_with_the_reason(make, words) -> None:
    x, fs = make()
    assert words in refusal(x, fs)
    with pytest.raises(ValueError, match=words):
        fit_rig([Healthy(x, fs, make_model("6205", OPERATING))])


def test_a_bad_band_is_refused() -> None:
    x = np.random.default_rng(0).standard_normal(24000)
    with pytest.raises(ValueError, match="band must satisfy"):
        fit_rig([Healthy(x, FS, make_model("6205", OPERATING))], band=(100.0, 6000.0))


def kurtosis_and_rms(x: np.ndarray, fs: float, band: tuple[float, float]) -> tuple[float, float]:
    spectrum = np.fft.rfft(x - x.mean())
    f = np.fft.rfftfreq(x.size, 1 / fs)
    spectrum[(f < band[0]) | (f > band[1])] = 0
    b = np.fft.irfft(spectrum, x.size)
    return float(stats.kurtosis(b, fisher=False)), float(np.sqrt(np.mean(b * b)))


@pytest.mark.parametrize("name, fs, rpm, load_n, scale", [
    ("cwru/cwru_97_Normal_0_DE.npy", 48000.0, 1797.0, 400.0, STANDARD_GRAVITY),
    ("hit_sm/SQ_Normal_900.npy", 51200.0, 900.0, 50.0, 1.0)], ids=["CWRU 97", "SQ_Normal_900"])
def test_a_rig_fitted_on_a_real_healthy_record_simulates_its_level(name, fs, rpm, load_n,
                                                                     scale) -> None:
    path = SHARED_DATA / name
    if not path.is_file():
        pytest.skip(f"{name} not found under {SHARED_DATA}")
    x = np.load(path).astype(float) * scale
    model = make_model("6205", Operating(rpm=rpm, load_n=load_n, clearance_um=10))
    fit = fit_rig([Healthy(x, fs, model)])
    work = fit.work_fs_hz
    sim = simulate(model, 4.0, work, settle_s=0.2, seed=2, realism=fit.rig.realism)[1]
    band = (200.0, 0.4 * work)
    real = x[:int(4 * fs)]
    k_real, rms_real = kurtosis_and_rms(real, fs, band)
    k_sim, rms_sim = kurtosis_and_rms(sim, work, band)
    print(f"{name}: band {band[0]:g}-{band[1]:g} Hz, RMS real {rms_real:.4g} sim {rms_sim:.4g}, "
          f"kurtosis real {k_real:.2f} sim {k_sim:.2f}, fit {fit.fit_rms_db:.2f} dB")
    assert 1 / 1.3 < rms_sim / rms_real < 1.3  # the healthy target
    assert 1 / 1.5 < k_sim / k_real < 1.5
    _, p = welch_psd(sim, work)
    assert math.isfinite(p.sum())


def test_records_at_two_speeds_share_the_modes_and_keep_only_the_tones_of_both(tmp_path,
                                                                              capsys) -> None:
    """Two records of one rig at 1200 and 1797 rpm: one fit recovers the modes; a line at the
    sensor in both records (2950 Hz) is a tone of the rig, a line in one only (3333 Hz) is
    not."""
    files = []
    for rpm, extra, seed in ((1200.0, (), 3), (1797.0, (Tone(3333.0, 0.4),), 4)):
        realism = replace(KNOWN, tones=(Tone(2950.0, 0.4),) + extra)
        model = make_model("6205", replace(OPERATING, rpm=rpm))
        x = simulate(model, 4.0, FS, settle_s=0.2, seed=seed, realism=realism)[1]
        files.append(tmp_path / f"healthy_{rpm:g}.npy")
        np.save(files[-1], x)
    out = tmp_path / "fitted.yaml"
    argv = ["fit-rig", *map(str, files), "--fs", str(FS), "--bearing", "6205", "--load-n", "400",
            "--clearance-um", "10", "--modes", "3", "-o", str(out)]
    assert cli.main(argv + ["--rpm", "1200", "1797"]) == 0
    capsys.readouterr()
    rig = load_rig_file(out)
    for truth, got in zip(KNOWN.modes, sorted(rig.realism.modes, key=lambda m: m.f_hz)):
        assert got.f_hz == pytest.approx(truth.f_hz, rel=0.03)
    assert [round(t.f_hz) for t in rig.realism.tones] == [2950]
    fitted = json.loads(rig.fitted_on)
    assert fitted["record"] == "healthy_1200.npy, healthy_1797.npy"
    assert fitted["rpm"] == [1200.0, 1797.0]
    assert out.read_text().startswith("# bearing-ros fit-rig: a rig fitted on 2 healthy records")
    # one speed per file or one for all; a record that cannot be fitted is named
    assert cli.main(argv + ["--rpm", "1200", "1797", "900"]) == 2
    assert "one speed for all the files or one per file (2), got 3" in capsys.readouterr().err
    np.save(files[1], np.zeros(48000))
    assert cli.main(argv + ["--rpm", "1500"]) == 2
    assert f"{files[1]}: " in capsys.readouterr().err
