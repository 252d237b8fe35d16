"""Signal files as users bring them (issue 15): integer PCM WAV without a scale (it came back
"none, 38 um, WARN" for an outer-race fault at 20 um), stray ``nan``/``inf``/text lines in a
header-less CSV (taken as the header and dropped), a comma-decimal CSV, a garbage ``.npz`` (the
error suggested loading it unsafely); and (issue 25) arrays whose headers claim absurd sizes, a
389 kB ``.npz`` that unpacks to 400 MB (read, it took 1.34 GB)."""

from __future__ import annotations

import io
import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scipy.io import wavfile

from bearing_ros import cli
from bearing_ros.io.records import MAX_RECORD_BYTES, read_record, write_record
from bearing_ros.physics.integrator import simulate
from bearing_ros.physics.model import Operating, make_model

FS = 25600.0


@pytest.fixture(scope="module")
def outer_20um() -> np.ndarray:
    """The load axis of an outer-race fault at 20 um, m/s^2 (2 s, 0.5 m/s^2 noise)."""
    model = make_model("6206", Operating(condition="outer", clearance_um=20.0))
    return simulate(model, 2.0, FS, noise_rms=0.5, seed=3, settle_s=0.3)[1]


def analyze_json(capsys, *args: str) -> dict:
    assert cli.main(["analyze", *args, "--json", "--calibration-cache", "memory"]) == 0
    return json.loads(capsys.readouterr().out)


def one_line_error(capsys, *args: str) -> str:
    assert cli.main(["analyze", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("bearing-ros analyze: error:") and "\n" not in err, err
    return err


@pytest.mark.slow  # 22 s: two calibrations
def test_integer_pcm_is_full_scale_and_judged_for_faults_only(tmp_path, capsys,
                                                              outer_20um) -> None:
    full_scale = 4 * float(np.abs(outer_20um).max())  # m/s^2 at PCM full scale
    path = tmp_path / "outer.wav"
    wavfile.write(path, int(FS), np.round(outer_20um / full_scale * 32767).astype(np.int16))
    record = read_record(path)
    assert record.raw == "full scale (16-bit PCM)"
    assert np.abs(record.channels[""]).max() <= 1.0
    raw = analyze_json(capsys, str(path), "--rpm", "1500")
    assert raw["fault"] == "outer" and raw["health"] == "ERROR"
    assert raw["clearance_um"] is None and raw["units"] == "full scale (16-bit PCM)"
    assert raw["reasons"][0].startswith("samples in full scale (16-bit PCM), not m/s^2: fault "
                                        "lines only, no clearance")
    assert raw["features"]["rms"] < 1.0  # a fraction of full scale, not m/s^2
    scaled = analyze_json(capsys, str(path), "--rpm", "1500", "--scale", str(full_scale))
    assert scaled["fault"] == "outer" and scaled["units"] == "m/s^2"
    assert scaled["clearance_um_low"] <= 20.0 <= scaled["clearance_um_high"]
    assert scaled["features"]["rms"] == pytest.approx(np.sqrt(np.mean(outer_20um**2)), rel=0.01)
    assert cli.main(["analyze", str(path), "--rpm", "1500", "--calibration-cache",
                     "memory"]) == 0
    assert "indicators rms" in capsys.readouterr().out


def test_unsigned_8_bit_pcm_and_integer_arrays(tmp_path) -> None:
    wav = tmp_path / "u8.wav"
    wavfile.write(wav, 8000, np.array([0, 128, 255], dtype=np.uint8))
    record = read_record(wav)
    assert record.raw == "full scale (8-bit PCM)"
    assert record.channels[""].tolist() == [-1.0, 0.0, 127 / 128]
    npy = tmp_path / "counts.npy"
    np.save(npy, np.arange(10, dtype=np.int16))
    assert read_record(npy).raw == "counts (int16)"
    np.save(npy, np.arange(10, dtype=float))
    assert read_record(npy).raw == ""


def write_column(path: Path, values: np.ndarray, stray: str | None = None, at: int = 0) -> None:
    lines = [repr(float(v)) for v in values]
    if stray is not None:
        lines.insert(at, stray)
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("stray, at, words", [
    ("nan", 0, "x.csv: signal holds 1 NaN/inf samples"),
    ("inf", 0, "x.csv: signal holds 1 NaN/inf samples"),
    ("-inf", 500, "x.csv: signal holds 1 NaN/inf samples"),
    ("oops", 500, "x.csv: line 501 is not a row of numbers: 'oops'"),
    ("1,2", 500, "x.csv: line 501 has 2 columns, the rows before 1"),
])
def test_a_stray_line_is_not_a_header(tmp_path, capsys, outer_20um, stray, at, words) -> None:
    path = tmp_path / "x.csv"
    write_column(path, outer_20um, stray, at)
    assert words in one_line_error(capsys, str(path), "--fs", "25600", "--rpm", "1500")


def test_one_header_line_is_still_a_header(tmp_path, outer_20um) -> None:
    path = tmp_path / "x.csv"
    write_column(path, outer_20um, "accel", 0)
    assert read_record(path).channels[""].size == outer_20um.size


def test_semicolon_csv_with_decimal_commas_reads_as_the_plain_one(tmp_path, outer_20um) -> None:
    t = np.arange(outer_20um.size) / FS
    plain, european = tmp_path / "plain.csv", tmp_path / "european.csv"
    plain.write_text("t_s,y_r_m_s2\n" + "".join(f"{a:.7f},{b:.6f}\n"
                                                 for a, b in zip(t, outer_20um)))
    european.write_text("t_s;y_r_m_s2\n" + "".join(f"{a:.7f};{b:.6f}\n".replace(".", ",")
                                                   for a, b in zip(t, outer_20um)))
    a, b = read_record(plain), read_record(european)
    assert np.array_equal(a.channels["y"], b.channels["y"])
    assert a.fs_hz == pytest.approx(FS) and b.fs_hz == pytest.approx(FS)


def test_comma_decimals_without_semicolons_are_named(tmp_path, capsys, outer_20um) -> None:
    path = tmp_path / "comma.csv"
    path.write_text("".join(f"{v:.4f}\n".replace(".", ",") for v in outer_20um))
    err = one_line_error(capsys, str(path), "--fs", "25600", "--rpm", "1500")
    assert "2 data columns and none named x or y (no header)" in err
    assert "if ',' is the decimal mark, separate the columns with ';'" in err


@pytest.mark.parametrize("suffix", [".npz", ".npy"])
def test_a_garbage_numpy_file_says_what_it_is_not(tmp_path, capsys, suffix) -> None:
    path = tmp_path / f"garbage{suffix}"
    path.write_bytes(b"this is not an archive at all" * 10)
    err = one_line_error(capsys, str(path), "--fs", "25600", "--rpm", "1500")
    assert f"cannot read (not a NumPy {suffix} file)" in err and "pickle" not in err


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_speed_field_reads_back(tmp_path, suffix) -> None:
    accel = np.random.default_rng(0).standard_normal((2, 50))
    speed = np.linspace(900.0, 1800.0, 50)
    path = tmp_path / f"r{suffix}"
    write_record(path, accel, 25600.0, {"fs_hz": 25600.0}, speed_rpm=speed)
    record = read_record(path)
    np.testing.assert_allclose(record.speed_rpm, speed, rtol=1e-8)
    np.testing.assert_allclose(record.channels["y"], accel[1], rtol=1e-8, atol=1e-9)
    with pytest.raises(ValueError, match="one value per sample"):
        write_record(tmp_path / f"s{suffix}", accel, 25600.0, {}, speed_rpm=speed[:-1])
    assert not (tmp_path / f"s{suffix}").exists()
    write_record(path, accel, 25600.0, {})
    assert read_record(path).speed_rpm is None


def npy_header(shape: tuple[int, ...]) -> bytes:
    out = io.BytesIO()
    np.lib.format.write_array_header_1_0(out, {"descr": "<f8", "fortran_order": False,
                                               "shape": shape})
    return out.getvalue()


def test_arrays_claiming_absurd_sizes_are_refused_before_they_are_read(tmp_path, capsys) -> None:
    """An ``.npy`` whose header claims 10^12 values (a traceback before), one claiming more than
    it holds, an ``.npz`` member whose header disagrees with the archive, and a 389 kB ``.npz``
    unpacking to 400 MB: one line each naming the file, in a process that stays small."""
    huge = tmp_path / "huge.npy"
    huge.write_bytes(npy_header((10**12,)) + bytes(80))
    short = tmp_path / "short.npy"
    short.write_bytes(npy_header((1000,)) + bytes(80))
    liar = tmp_path / "liar.npz"
    with zipfile.ZipFile(liar, "w") as archive:
        archive.writestr("accel_m_s2.npy", npy_header((2, 10**6)) + bytes(160))
    bomb = tmp_path / "bomb.npz"
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as archive:  # made piece by piece
        with archive.open("accel_m_s2.npy", "w", force_zip64=True) as member:
            member.write(npy_header((2, 25_000_000)))
            for _ in range(400):
                member.write(bytes(10**6))
    assert bomb.stat().st_size < 400_000
    for path, words in ((huge, f"claims 8000000000000 bytes, over the {MAX_RECORD_BYTES}"),
                        (short, "claims 8000 bytes of data, the file holds 80"),
                        (liar, "accel_m_s2.npy ((2, 1000000) float64) claims 16000000 bytes of "
                               "data, the file holds 160"),
                        (bomb, "claims 400000128 bytes, over the")):
        err = one_line_error(capsys, str(path), "--fs", "25600", "--rpm", "1500")
        assert f"{path}: cannot read (" in err and words in err, err
    # the peak RSS of a process reading them (before issue 25, the bomb's was 1.34 GB)
    code = ("import sys; from pathlib import Path; "
            "from bearing_ros.io.records import read_record\n"
            "try:\n    read_record(Path(sys.argv[1]))\nexcept ValueError:\n    pass\n"
            "print(next(line.split()[1] for line in open('/proc/self/status') "
            "if line.startswith('VmHWM:')))")  # kB; ru_maxrss would carry the parent's peak
    peaks = [int(subprocess.run([sys.executable, "-c", code, str(p)], capture_output=True,
                                text=True, check=True).stdout) / 1024 for p in (bomb, huge)]
    assert max(peaks) < 300, peaks  # MiB: nothing of the claimed sizes is allocated


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_a_record_is_never_written_through_a_link(tmp_path, suffix) -> None:
    """``simulate -o LINK``: the record replaces the link, the link's target is untouched."""
    target, link = tmp_path / f"users{suffix}", tmp_path / f"out{suffix}"
    target.write_text("a user's file")
    link.symlink_to(target)
    accel = np.random.default_rng(1).standard_normal((2, 40))
    write_record(link, accel, FS, {"fs_hz": FS})
    assert target.read_text() == "a user's file" and not link.is_symlink()
    assert np.allclose(read_record(link).channels["y"], accel[1], rtol=1e-8)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([target.name, link.name])


@pytest.mark.parametrize("time_column", ["time_s", "time", "t", "t_s", "Time_s"])
def test_csv_time_column_names_give_the_sample_rate(tmp_path, time_column) -> None:
    """Issue 24: ``time_s,accel`` was refused ("2 data columns and none named x or y"): the
    usual names of a time column are taken as one, and give the sample rate."""
    path = tmp_path / "record.csv"
    n = 64
    path.write_text(f"{time_column},accel\n" + "".join(f"{i / FS:.9f},{np.sin(i):.6f}\n"
                                                       for i in range(n)))
    record = read_record(path)
    assert list(record.channels) == [""]
    assert record.fs_hz == pytest.approx(FS, rel=1e-6)
    np.testing.assert_allclose(record.channels[""], np.round(np.sin(np.arange(n)), 6))
