"""Issue 22's compiled comb search (``analysis/comb_grid.py``) does NumPy's arithmetic to the bit:
its sums are NumPy's (pairwise order), its chi-square tail Python's, and a grid comb equals the
per-row NumPy path of the same field at the grid speed it picked."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bearing_ros.analysis.comb_grid import chi2_tail, pairwise_sum
from bearing_ros.analysis.lines import ODD_LINE_TAIL, LineField, families, normalised
from bearing_ros.physics.bearing import fault_frequencies, get_bearing


@pytest.mark.parametrize("n", [0, 1, 2, 7, 8, 9, 12, 15, 16, 17, 31, 64, 100])
def test_pairwise_sum_is_numpys_to_the_bit(n: int) -> None:
    rng = np.random.default_rng(n)
    for _ in range(200):
        a = rng.exponential(size=n) * 10.0 ** rng.uniform(-4, 4, size=n)
        assert pairwise_sum(a) == a.sum()
    zeros = -np.zeros(n)  # (NumPy's sum of -0s is +0)
    assert math.copysign(1.0, pairwise_sum(zeros)) == math.copysign(1.0, zeros.sum())


def python_tail(x: float, dof: int) -> float:
    """The closed form in Python (the code before the kernel)."""
    half = 0.5 * max(x, 0.0)
    if half == 0.0:
        return 0.0
    terms = [k * math.log(half) - math.lgamma(k + 1) for k in range(dof // 2)]
    top = max(terms)
    return (-half + top + math.log(sum(math.exp(t - top) for t in terms))) / math.log(10.0)


@pytest.mark.parametrize("dof", [2, 8, 16, 24])
def test_chi2_tail_is_pythons_to_the_bit(dof: int) -> None:
    lf = np.array([math.lgamma(k + 1) for k in range(dof // 2)])
    for x in np.random.default_rng(dof).exponential(40.0, 2000):
        assert chi2_tail(float(x), lf) == python_tail(float(x), dof)
    assert chi2_tail(0.0, lf) == 0.0


def test_a_grid_comb_is_the_per_row_comb_at_its_speed() -> None:
    """Each row's best comb over a speed grid (the kernel) has the slots, p-values and statistic
    the NumPy path gives at that one speed, bit for bit."""
    nom = fault_frequencies(get_bearing("6206"), 1500.0)
    fam = families(nom)["outer"]
    rng = np.random.default_rng(22)
    df, n = 1.0, 2000
    power = rng.exponential(size=(3, n))
    for h in range(1, 9):  # a comb at 1.01 x BPFO in rows 0 and 2
        k = int(h * 1.01 * fam.f0_hz / df)
        power[[0, 2], k] += 40.0 / h
    field = LineField(normalised(power, 45), df, 40.0, 1500.0)
    grid = field.comb("outer", fam.multiples, fam.f0_hz, 0.95, 1.05, None, ODD_LINE_TAIL, fam.h)
    at = field.comb("outer", fam.multiples, fam.f0_hz, np.array([c.speed for c in grid]), None,
                    None, ODD_LINE_TAIL, fam.h)
    assert grid[0].log10_p < -5 and grid[2].log10_p < -5 and grid[1].log10_p > grid[0].log10_p
    for g, a in zip(grid, at):
        assert g.speed == a.speed and g.x == a.x and g.log10_tail == a.log10_tail
        for name in ("freqs_hz", "q", "u"):
            assert np.array_equal(getattr(g, name), getattr(a, name))
