"""Issue 22's compiled comb search (``analysis/comb_grid.py``) does NumPy's arithmetic to the bit:
its sums are NumPy's (pairwise order), its chi-square tail Python's, and a grid comb equals the
per-row NumPy path of the same field at the grid speed it picked."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bearing_ros.analysis.comb_grid import chi2_tail, pairwise_sum
from bearing_ros.analysis.lines import ODD_LINE_TAIL, LineField, families, normalised, row_reach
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


def numpy_row_comb(field: LineField, multiples: np.ndarray, f0_hz: float, speeds: np.ndarray,
                   exclude: np.ndarray, odd_tail: float, index: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The per-row comb in NumPy (the code before its kernel): each row's slots at its speed,
    their q, bins and u, and Fisher's statistic."""
    from bearing_ros.analysis.comb_grid import odd_lines

    first = np.clip(np.floor(speeds[:, None] * (multiples * f0_hz) / field.df).astype(int),
                    1, field.q.shape[1] - 2)
    r = np.arange(field.q.shape[0])[:, None]
    v0 = np.where(exclude[first], 0.0, field.q[r, first])
    v1 = np.where(exclude[first + 1], 0.0, field.q[r, first + 1])
    second = v1 > v0
    qbest = np.where(second, v1, v0)
    above = np.array([s.size - np.searchsorted(s, qb, side="left")
                      for s, qb in zip(field.sorted, qbest)])
    tail = np.maximum(above, 1) / field.n[:, None]
    far = qbest > field.q_t[:, None]
    row = np.nonzero(far)[0]
    tail[far] = np.minimum(field.s_t[row] * np.exp(-(qbest[far] - field.q_t[row])
                                                   / field.beta[row]), tail[far])
    u = np.minimum(1.0, 2 * tail)
    e = -np.log(np.maximum(u, 1e-300))
    top2 = np.sort(e, axis=1)[:, -2:]
    x = 2.0 * (e.sum(axis=1) - top2[:, 1] + top2[:, 0])
    for off, limit in zip(*odd_lines(tuple(multiples.tolist()), odd_tail,
                                     tuple(index.tolist()))):
        x = np.where(2.0 * e[:, off].sum(axis=1) >= limit, x, 0.0)
    return qbest, (first + second) * field.df, u, x


@pytest.mark.parametrize("family", ["outer", "inner", "ball", "cage"])
def test_the_per_row_comb_kernel_is_numpys_to_the_bit(family: str) -> None:
    """One speed per row, with excluded bins, strong lines beyond the exponential threshold and
    the odd-line rule: the kernel's slots, p-values and statistic equal NumPy's bit for bit."""
    nom = fault_frequencies(get_bearing("6206"), 1500.0)
    fam = families(nom)[family]
    rng = np.random.default_rng(7)
    df, n = 1.0, 2000
    power = rng.exponential(size=(4, n))
    for m in fam.multiples:  # a strong comb in row 1, a weak one in row 3
        k = int(m * 0.99 * fam.f0_hz / df)
        power[1, k] += 60.0 / m
        power[3, k] += 4.0
    exclude = np.zeros(n, dtype=bool)
    exclude[rng.integers(1, n - 1, 200)] = True
    field = LineField(normalised(power, 30), df, 20.0, 1500.0, exclude)
    speeds = np.array([1.0, 0.99, 1.02, 0.99])
    combs = field.comb(family, fam.multiples, fam.f0_hz, speeds, None, exclude, ODD_LINE_TAIL,
                       fam.h)
    q, freqs, u, x = numpy_row_comb(field, fam.multiples, fam.f0_hz, speeds, exclude,
                                    ODD_LINE_TAIL, fam.h)
    assert combs[1].log10_p < -5 and combs[1].x > 0
    for b, c in enumerate(combs):
        assert c.speed == speeds[b] and c.x == x[b] and c.trials == 1.0
        assert c.log10_tail == python_tail(float(x[b]), 2 * fam.multiples.size)
        for got, want in ((c.q, q[b]), (c.freqs_hz, freqs[b]), (c.u, u[b])):
            assert got.tobytes() == want.tobytes()


def test_a_rows_spectrum_ends_at_its_reach() -> None:
    """A row that holds its band's spectrum only up to bin ``R`` (zero beyond: a narrow band's
    squared envelope) is normalised and counted as the row cut at ``R``: the running median
    over its own bins, ``q`` 0 beyond, and a line population (the tail) of its own bins only,
    not of zeros that would make every line look rarer."""
    rng = np.random.default_rng(5)
    power = rng.exponential(size=(2, 1200))
    power[1, 700:] = 0.0
    reach = row_reach(power)
    assert reach.tolist() == [1200, 700] and row_reach(np.zeros((1, 9))).tolist() == [0]
    q = normalised(power, 30, reach)
    np.testing.assert_array_equal(q[0], normalised(power[:1], 30)[0])
    np.testing.assert_array_equal(q[1, :700], normalised(power[1:, :700], 30)[0])
    assert not q[1, 700:].any()
    field = LineField(q, 1.0, 20.0, 1100.0, reach=reach)
    cut = LineField(q[1:, :701], 1.0, 20.0, 1100.0)  # (its last bin: a neighbour, not a line)
    assert field.n[1] == cut.n[0] == 700 - 20
    assert field.sorted[1][np.isfinite(field.sorted[1])].tolist() == \
        cut.sorted[0][np.isfinite(cut.sorted[0])].tolist()
    assert field.tail(np.array([[3.0], [3.0]]))[1, 0] == cut.tail(np.array([[3.0]]))[0, 0]
    whole = LineField(q, 1.0, 20.0, 1100.0)  # without the reach: the zeros count
    assert whole.tail(np.array([[3.0], [3.0]]))[1, 0] < field.tail(np.array([[3.0], [3.0]]))[1, 0]
