"""Geometry, kinematics, Hertz contact, defect depth and ISO classes against independent values."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy import special

from bearing_ros.physics import bearing as br
from bearing_ros.physics import hertz
from bearing_ros.physics.bearing import BearingError

# The paper's Table 4: rpm -> (shaft, cage, BPFO, BPFI) in Hz, for the 6206.
TABLE_4 = {
    500: (8.33, 3.33, 29.93, 45.07),
    1000: (16.67, 6.65, 59.85, 90.15),
    1500: (25.0, 9.98, 89.78, 135.22),
}


@pytest.mark.parametrize("rpm", sorted(TABLE_4))
def test_fault_frequencies_reproduce_paper_table_4(rpm: int) -> None:
    f = br.fault_frequencies(br.get_bearing("6206"), rpm)
    got = (f.fr_hz, f.ftf_hz, f.bpfo_hz, f.bpfi_hz)
    for value, expected in zip(got, TABLE_4[rpm]):
        assert abs(value - expected) <= 0.005 + 1e-9, (got, TABLE_4[rpm])


def test_cwru_6205_multipliers_match_published() -> None:
    """CWRU publishes BPFO 3.5848, BPFI 5.4152, FTF 0.39828, BSF 2.3568 x shaft speed."""
    f = br.fault_frequencies(br.get_bearing("6205"), 60.0)  # 1 Hz shaft
    assert f.bpfo_hz == pytest.approx(3.5848, abs=2e-4)
    assert f.bpfi_hz == pytest.approx(5.4152, abs=2e-4)
    assert f.ftf_hz == pytest.approx(0.39828, abs=5e-5)
    assert f.bsf_hz == pytest.approx(2.3568, abs=2e-4)


def test_negative_speed_is_rejected() -> None:
    with pytest.raises(BearingError, match="rpm"):
        br.fault_frequencies(br.get_bearing("6206"), -1.0)


def test_iso_table_row_of_paper_table_1() -> None:
    table = br.clearance_table(br.get_bearing("6206").bore)
    assert table == {"C2": (1, 11), "CN": (5, 20), "C3": (13, 28), "C4": (23, 41), "C5": (30, 53)}
    assert br.clearance_table(25e-3) == table  # 6205: same 24-30 mm row
    assert br.clearance_table(20e-3)["C5"] == (28, 48)


@pytest.mark.parametrize("clearance, classes", [
    (0.5, ["below C2"]), (3, ["C2"]), (8, ["C2", "CN"]), (16, ["CN", "C3"]),
    (25, ["C3", "C4"]), (45, ["C5"]), (53, ["C5"]), (60, ["beyond C5"]),
])
def test_clearance_maps_to_classes(clearance: float, classes: list[str]) -> None:
    assert br.clearance_classes(clearance, 30e-3) == classes


def test_defect_depth_from_ball_in_spall_geometry() -> None:
    d_b = br.get_bearing("6206").ball_diameter
    assert br.defect_depth(d_b, 0.8e-3, 0.1e-3) * 1e6 == pytest.approx(16.90, abs=0.005)
    assert br.defect_depth(d_b, 0.8e-3, 5e-6) == pytest.approx(5e-6)  # capped by the spall
    with pytest.raises(BearingError):
        br.defect_depth(d_b, 10e-3, 0.1e-3)


def test_elliptic_integrals_match_scipy() -> None:
    """The AGM's K(m), E(m) against ``scipy.special.ellipk/ellipe`` (an independent
    implementation, Cephes) over the whole range, and the closed forms at m = 0."""
    grid = np.r_[0.0, np.logspace(-12, -1, 23), np.linspace(0.1, 0.9, 17),
                 1 - np.logspace(-1, -12, 23)]
    for m in grid:
        big_k, big_e = hertz.elliptic_ke(float(m))
        assert big_k == pytest.approx(special.ellipk(m), rel=4e-15)
        assert big_e == pytest.approx(special.ellipe(m), rel=4e-15)
    assert hertz.elliptic_ke(0.0) == (math.pi / 2, math.pi / 2)
    with pytest.raises(ValueError, match=r"must lie in \[0, 1\)"):
        hertz.elliptic_ke(1.0)


def test_ellipticity_solves_the_curvature_difference() -> None:
    """The bisection's k gives back F(rho) computed with SciPy's integrals."""
    for f_rho in (0.01, 0.1, 0.5, 0.9, 0.99, 0.999):  # near 0 F(rho) cancels to rounding
        k = hertz.hertz_point_contact(1000.0, f_rho).ellipticity
        m = 1 - 1 / k**2
        big_k, big_e = special.ellipk(m), special.ellipe(m)
        assert ((k * k + 1) * big_e - 2 * big_k) / ((k * k - 1) * big_e) == pytest.approx(
            f_rho, rel=1e-9, abs=1e-13)


def test_hertz_circular_contact_matches_closed_form() -> None:
    """Sphere of radius R on a flat: Q = (4/3) E* sqrt(R) delta^1.5, 1/E* = 2 (1 - nu^2) / E."""
    radius, youngs, nu = 0.004, 2.08e11, 0.3
    contact = hertz.hertz_point_contact(2 / radius, 0.0, youngs, nu)
    e_star = youngs / (2 * (1 - nu**2))
    assert contact.stiffness == pytest.approx(4 / 3 * e_star * math.sqrt(radius), rel=1e-12)


def hamrock_brewe_stiffness(bearing: br.Bearing, race: str, youngs: float, nu: float) -> float:
    """Independent approximation (Hamrock & Brewe 1983) of K in Q = K delta^1.5."""
    d_b = bearing.ball_diameter
    if race == "inner":
        r_roll, r_groove = bearing.inner_raceway / 2, -bearing.inner_groove_ratio * d_b
    else:
        r_roll, r_groove = -bearing.outer_raceway / 2, -bearing.outer_groove_ratio * d_b
    inv_rx = 2 / d_b + 1 / r_roll
    inv_ry = 2 / d_b + 1 / r_groove
    rx, ry = 1 / inv_rx, 1 / inv_ry
    r_eff = 1 / (inv_rx + inv_ry)
    alpha = ry / rx
    k = 1.0339 * alpha**0.636
    e_int = 1.0003 + 0.5968 / alpha
    f_int = 1.5277 + 0.6023 * math.log(alpha)
    e_prime = 2 * youngs / (2 * (1 - nu**2))  # Hamrock's E' = 2 / ((1-nu1^2)/E1 + (1-nu2^2)/E2)
    # delta = F (9 / (2 E R)) ^(1/3) (Q / (pi k E'))^(2/3)
    return math.pi * k * e_prime * math.sqrt(2 * e_int * r_eff / 9) / f_int**1.5


@pytest.mark.parametrize("name", ["6206", "6205"])
def test_hertz_stiffness_against_hamrock_brewe(name: str) -> None:
    b = br.get_bearing(name)
    for race in ("inner", "outer"):
        exact = hertz.hertz_contact(b, race).stiffness
        approx = hamrock_brewe_stiffness(b, race, 2.08e11, 0.3)
        assert exact == pytest.approx(approx, rel=0.02), race
    total = hertz.ball_stiffness(b)
    k_i = hamrock_brewe_stiffness(b, "inner", 2.08e11, 0.3)
    k_o = hamrock_brewe_stiffness(b, "outer", 2.08e11, 0.3)
    assert total == pytest.approx((k_i ** (-2 / 3) + k_o ** (-2 / 3)) ** -1.5, rel=0.02)


def test_6206_stiffness_is_about_1_02e10() -> None:
    assert hertz.ball_stiffness(br.get_bearing("6206")) == pytest.approx(1.02e10, rel=0.01)


def test_exact_ellipticity_solves_the_ellipse_equation() -> None:
    contact = hertz.hertz_contact(br.get_bearing("6206"), "inner")
    k = contact.ellipticity
    m = 1 - 1 / k**2
    big_k, big_e = special.ellipk(m), special.ellipe(m)
    f = ((k * k + 1) * big_e - 2 * big_k) / ((k * k - 1) * big_e)
    assert f == pytest.approx(contact.curvature_difference, abs=1e-12)


def test_user_yaml_with_minimal_keys(tmp_path) -> None:
    path = tmp_path / "mine.yaml"
    path.write_text("balls: 9\nball_diameter_mm: 7.94\npitch_diameter_mm: 39.04\n"
                    "contact_angle_deg: 0\n")
    b = br.load_bearing_file(path)
    assert b.inner_raceway == pytest.approx(39.04e-3 - 7.94e-3)
    assert b.outer_raceway == pytest.approx(39.04e-3 + 7.94e-3)
    assert b.ball_mass == pytest.approx(7850 * math.pi * 7.94e-3**3 / 6)
    assert br.fault_frequencies(b, 60).bpfo_hz == pytest.approx(3.5848, abs=2e-4)


@pytest.mark.parametrize("text, message", [
    ("balls: [9\n", "malformed YAML"),
    ("balls: 9\nball_diameter_mm: 7.94\n", "missing"),
    ("balls: 9\nball_diameter_mm: 12\npitch_diameter_mm: 39\ncontact_angle_deg: 0\n"
     "inner_raceway_mm: 30\nouter_raceway_mm: 48\n", "larger than the raceway gap"),
    ("balls: 9\nball_diameter_mm: 7.94\npitch_diameter_mm: 39\ncontact_angle_deg: 0\nfoo: 1\n",
     "unknown key"),
    ("balls: 20\nball_diameter_mm: 7.94\npitch_diameter_mm: 39\ncontact_angle_deg: 0\n",
     "do not fit"),
])
def test_bad_bearing_files_are_reported_by_name(tmp_path, text: str, message: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(BearingError, match=message) as info:
        br.load_bearing_file(path)
    assert "bad.yaml" in str(info.value)


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "bearing_ros.cli", *args],
                          capture_output=True, text=True, timeout=120)


def test_info_json() -> None:
    out = run_cli("info", "--bearing", "6206", "--rpm", "1500", "--json")
    assert out.returncode == 0, out.stderr
    info = json.loads(out.stdout)
    assert info["bpfo_hz"] == pytest.approx(89.78, abs=0.005)
    assert info["bpfi_hz"] == pytest.approx(135.22, abs=0.005)
    assert info["defect_depth_um"] == pytest.approx(16.90, abs=0.005)
    assert info["stiffness_n_per_m1_5"] == pytest.approx(1.02e10, rel=0.01)
    assert info["clearance_classes_um"]["C4"] == [23, 41]
    for key in ("fr_hz", "ftf_hz", "bsf_hz"):
        assert key in info


@pytest.mark.parametrize("args, fragment", [
    (("--bearing", "nope"), "unknown bearing"),
    (("--rpm", "-5"), "rpm"),
])
def test_info_errors_are_one_line(args: tuple[str, ...], fragment: str) -> None:
    out = run_cli("info", *args)
    assert out.returncode != 0
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0]


def test_info_human_readable() -> None:
    out = run_cli("info", "--bearing", "6205", "--rpm", "1797")
    assert out.returncode == 0
    assert "BPFO" in out.stdout and "107.36" in out.stdout  # 3.5848 x 29.95 Hz


def test_geometric_drop_is_the_lowest_ball_over_the_pit() -> None:
    """defect_depth_at against brute force: the lowest centre height of a ball (radius r) that
    touches but does not cut a raceway with a rectangular pit (width W, floor at -d)."""
    d_b, width = 9.525e-3, 0.8e-3
    r = d_b / 2
    s = np.linspace(-3e-3, 3e-3, 600001)
    for depth in (0.1e-3, 8e-6):  # the floor out of reach, and in reach
        surface = np.where(np.abs(s) < width / 2, -depth, 0.0)
        x = np.linspace(-0.6e-3, 0.6e-3, 121)
        brute = []
        for xc in x:
            near = np.abs(s - xc) <= r
            height = np.max(surface[near] + np.sqrt(r * r - (s[near] - xc) ** 2))
            brute.append(r - height)
        np.testing.assert_allclose(br.defect_depth_at(d_b, width, depth, x), brute, atol=2e-9)
    assert br.defect_depth_at(d_b, width, 0.1e-3, 0.0) == br.defect_depth(d_b, width, 0.1e-3)


DATASHEET = ("balls: 16\nball_diameter_mm: 8.407\npitch_diameter_mm: 71.501\n"
             "contact_angle_deg: 15.17\n")
"""The four datasheet numbers of a bearing with a contact angle (issue 24: refused with "ball
(8.407 mm) is larger than the raceway gap (8.114 mm)": the raceways were taken at the pitch
-/+ d_b cos(alpha), a gap narrower than the ball)."""


def test_the_four_datasheet_numbers_make_a_bearing(tmp_path) -> None:
    sheet, full = tmp_path / "sheet.yaml", tmp_path / "full.yaml"
    sheet.write_text(DATASHEET)
    full.write_text(DATASHEET + "inner_raceway_mm: 63.094\nouter_raceway_mm: 79.908\n")
    b, given = br.load_bearing_file(sheet), br.load_bearing_file(full)
    assert b.inner_raceway == pytest.approx((71.501 - 8.407) * 1e-3)  # the groove bottoms
    assert b.outer_raceway == pytest.approx((71.501 + 8.407) * 1e-3)
    assert br.fault_frequencies(b, 60).as_dict() == pytest.approx(
        br.fault_frequencies(given, 60).as_dict())  # the angle enters the kinematics
    assert b.gamma == pytest.approx(8.407 * math.cos(math.radians(15.17)) / 71.501)
    for race in ("inner", "outer"):
        assert hertz.hertz_contact(b, race).stiffness == pytest.approx(
            hertz.hertz_contact(given, race).stiffness, rel=1e-12)
        assert hertz.hertz_contact(b, race).stiffness == pytest.approx(
            hamrock_brewe_stiffness(b, race, 2.08e11, 0.3), rel=0.02)
