"""A grid comb's geometry and its compiled inner loop (:meth:`~bearing_ros.analysis.lines.
LineField.comb` over one speed grid for every row).

The geometry (:func:`speed_grid`, :func:`odd_lines`) depends on the window's bins and the speed
range only, which a stream repeats window after window: it is kept (``lru_cache``, read-only
arrays). The loop (:func:`grid_comb`: the slots' p-values, Fisher's statistic per set of first
bins and the best speed; :func:`line_maxima` and :func:`tail_model`: a line population;
:func:`chi2_tail`) is numba, ``cache=True``: compiled on the first call of a process whose cache
lacks it (about 3 s of CPU, once per install), loaded from the cache after, never on import.
Without ``fastmath``, compiled and cached code give the same bits, so, unlike the simulation's
kernels (:mod:`~bearing_ros.physics.warm`), they need no warm-up for records to agree across
processes. Its arithmetic is NumPy's and Python's, operation for operation, so that the result is
the same to the bit: the tail's count and exponential, ``-ln u``, the sums in NumPy's pairwise order
(:func:`pairwise_sum`), the strongest line counting as the second. Units: see
:mod:`~bearing_ros.analysis.lines`.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit

GRID_CACHE = 512
"""Speed grids (:func:`speed_grid`) and odd-line sets (:func:`odd_lines`) kept: they depend on
the window's geometry and the speed range only, which a stream repeats window after window."""


def _read_only(*arrays: np.ndarray) -> None:
    for a in arrays:
        a.flags.writeable = False


@functools.lru_cache(maxsize=GRID_CACHE)
def speed_grid(speed_lo: float, speed_hi: float, multiples: tuple[float, ...], f0_hz: float,
               df: float, n_bins: int
               ) -> tuple[np.ndarray, float, np.ndarray, np.ndarray, np.ndarray]:
    """The speed factors :meth:`LineField.comb` tries over ``speed_lo .. speed_hi`` (steps of
    half a bin ``df`` at the top line of ``multiples * f0_hz``), the independent speeds among
    them, the first bins of the slots they meet (each once: neighbouring speeds often share
    theirs; ``n_bins`` bins), per distinct set of first bins the columns of its slots among
    those, and per speed its set. Read-only arrays."""
    mult = np.array(multiples)
    top = float(mult.max()) * f0_hz
    step = df / (2.0 * top)
    speeds = (np.arange(speed_lo, speed_hi + 0.5 * step, step) if speed_hi > speed_lo
              else np.array([speed_lo]))
    trials = max(1.0, (speed_hi - speed_lo) * top / df)
    grid = np.clip(np.floor(speeds[:, None] * (mult * f0_hz) / df).astype(int), 1, n_bins - 2)
    new = np.r_[True, (grid[1:] != grid[:-1]).any(axis=1)]
    group = np.cumsum(new) - 1
    grid = grid[new]
    start = int(grid.min())
    met = np.zeros(int(grid.max()) + 1 - start, dtype=bool)
    met[grid - start] = True
    bins = np.flatnonzero(met) + start
    cols = np.cumsum(met)[grid - start] - 1
    _read_only(speeds, bins, cols, group)
    return speeds, trials, bins, cols, group


@functools.lru_cache(maxsize=256)
def chi2_quantile(p: float, dof: int) -> float:
    """The ``x`` at which the chi-square tail with ``dof`` degrees of freedom is ``p``."""
    from scipy.stats import chi2
    return float(chi2.isf(p, dof))


@functools.lru_cache(maxsize=GRID_CACHE)
def odd_lines(multiples: tuple[float, ...], odd_tail: float,
              index: tuple[float, ...] | None) -> tuple[np.ndarray, np.ndarray]:
    """For a comb at 2x and at 3x the spacing (where one could fit), the lines of
    ``multiples`` (harmonic ``index``, default the rounded multiples; only whole multiples
    count then) it lacks (a row of a bool mask each) and the Fisher statistic they must reach
    by themselves (``odd_tail``; none for 0). Read-only arrays."""
    mult = np.array(multiples)
    h = np.rint(mult) if index is None else np.array(index)
    whole = np.isclose(mult, np.rint(mult)) if index is None else np.ones(h.size, dtype=bool)
    masks, limits = [], []
    for k in (2, 3):
        off = (h % k != 0) & whole
        if odd_tail > 0 and off.any() and (h >= k).any():
            masks.append(off)
            limits.append(chi2_quantile(odd_tail, 2 * int(off.sum())))
    out = np.array(masks, dtype=bool).reshape(len(masks), mult.size), np.array(limits, dtype=float)
    _read_only(*out)
    return out


@njit(cache=True)
def pairwise_sum(a: np.ndarray) -> float:
    """``a.sum()`` of a 1-D float64 array in NumPy's order (its pairwise sum below 128 terms,
    added to the reduction's start, +0): sequential below eight terms, else eight running sums
    combined in pairs, then the rest."""
    n = a.size
    if n < 8:
        res = -0.0
        for i in range(n):
            res += a[i]
        return 0.0 + res
    r0, r1, r2, r3 = a[0], a[1], a[2], a[3]
    r4, r5, r6, r7 = a[4], a[5], a[6], a[7]
    i = 8
    while i < n - n % 8:
        r0 += a[i]
        r1 += a[i + 1]
        r2 += a[i + 2]
        r3 += a[i + 3]
        r4 += a[i + 4]
        r5 += a[i + 5]
        r6 += a[i + 6]
        r7 += a[i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[i]
        i += 1
    return 0.0 + res


@njit(cache=True)
def grid_comb(q: np.ndarray, exclude: np.ndarray, bins: np.ndarray, cols: np.ndarray,
              group: np.ndarray, allowed: np.ndarray, ordered: np.ndarray, count: np.ndarray,
              q_t: np.ndarray, s_t: np.ndarray, beta: np.ndarray, off: np.ndarray,
              limits: np.ndarray, slot_bins: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per row of ``q`` (rows x bins): each slot ``bins[j], bins[j] + 1`` (``exclude``d bins
    read 0): its stronger bin's ``q`` (of two equal, the first), that bin and its p-value ``u``
    against the row's line population (``ordered`` ascending, -inf first; ``count`` bins; the
    exponential tail beyond ``q_t`` with share ``s_t`` and scale ``beta``); Fisher's statistic
    per set of first bins (the rows of ``cols``, columns into ``bins``), zero where the lines
    of a row of ``off`` do not reach the matching ``limits`` by themselves; and the speed (its
    set: ``group``) of the largest statistic among the ``allowed`` ones (the first of equal
    ones; the others count 0) and that statistic."""
    rows = q.shape[0]
    n_slots, n_sets, n_lines = bins.size, cols.shape[0], cols.shape[1]
    width = ordered.shape[1]
    qbest = np.empty((rows, n_slots))
    chosen = np.empty((rows, n_slots), dtype=np.int64)
    u = np.empty((rows, n_slots))
    x = np.zeros(n_sets)
    best = np.zeros(rows, dtype=np.int64)
    x_best = np.zeros(rows)
    e = np.empty(n_slots)
    lines = np.empty(n_lines)
    picked = np.empty(n_lines)
    for r in range(rows):
        for j in range(n_slots):
            b = bins[j]
            v0 = 0.0 if exclude[b] else q[r, b]
            v1 = 0.0 if exclude[b + 1] else q[r, b + 1]
            second = v1 > v0
            strong = v1 if second else v0
            above = width - np.searchsorted(ordered[r], strong, side="left")
            tail = max(above, 1) / count[r]
            if strong > q_t[r]:
                tail = min(s_t[r] * math.exp(-(strong - q_t[r]) / beta[r]), tail)
            uj = min(1.0, slot_bins * tail)
            qbest[r, j] = strong
            chosen[r, j] = b + 1 if second else b
            u[r, j] = uj
            e[j] = -math.log(max(uj, 1e-300))
        for g in range(n_sets):
            for k in range(n_lines):
                lines[k] = e[cols[g, k]]
            if n_lines > 1:  # no single line makes a comb: the strongest counts as the second
                top1, top0 = -np.inf, -np.inf
                for k in range(n_lines):
                    v = lines[k]
                    if v > top1:
                        top0, top1 = top1, v
                    elif v > top0:
                        top0 = v
                xg = 2.0 * (pairwise_sum(lines) - top1 + top0)
            else:
                xg = 0.0
            for t in range(off.shape[0]):
                m = 0
                for k in range(n_lines):
                    if off[t, k]:
                        picked[m] = lines[k]
                        m += 1
                if not 2.0 * pairwise_sum(picked[:m]) >= limits[t]:
                    xg = 0.0
            x[g] = xg
        top = x[group[0]] if allowed[0] else 0.0
        for i in range(1, group.size):
            v = x[group[i]] if allowed[i] else 0.0
            if v > top:
                top, best[r] = v, i
        x_best[r] = top
    return qbest, chosen, u, best, x_best


@njit(cache=True)
def chi2_tail(x: float, log_factorials: np.ndarray) -> float:
    """log10 of the upper tail of the chi-square law with ``2 n`` degrees of freedom at ``x``
    (``log_factorials``: ``ln k!`` for ``k < n``): ``exp(-x/2) sum_k (x/2)^k / k!`` summed in
    order from its largest term (Python's arithmetic, term for term)."""
    half = 0.5 * max(x, 0.0)
    if half == 0.0:
        return 0.0
    log_half = math.log(half)
    top = -math.inf
    for k in range(log_factorials.size):
        top = max(top, k * log_half - log_factorials[k])
    total = 0.0
    for k in range(log_factorials.size):
        total += math.exp((k * log_half - log_factorials[k]) - top)
    return (-half + top + math.log(total)) / math.log(10.0)


@njit(cache=True)
def line_maxima(q: np.ndarray, lo: int, hi: int, out: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per row of ``q`` the bins ``lo .. hi - 1`` that are local maxima (at least both
    neighbours) and not in ``out`` (rows x bins; of no rows: none left out), -inf elsewhere
    (rows x (hi - lo)); their count; and the bins in range not left out (at least 1)."""
    rows, width = q.shape[0], hi - lo
    vals = np.full((rows, width), -np.inf)
    size = np.zeros(rows, dtype=np.int64)
    count = np.empty(rows, dtype=np.int64)
    for r in range(rows):
        left_out = 0
        for i in range(lo, hi):
            if out.shape[0] and out[r, i]:
                left_out += 1
                continue
            v = q[r, i]
            if v >= q[r, i - 1] and v >= q[r, i + 1]:
                vals[r, i - lo] = v
                size[r] += 1
        count[r] = max(1, width - left_out)
    return vals, size, count


@njit(cache=True)
def tail_model(ordered: np.ndarray, size: np.ndarray, count: np.ndarray, pot_share: float,
               ln2: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per row of a line population (``ordered`` ascending, -inf first; ``size`` lines of
    ``count`` bins) the exponential tail's threshold, share and scale: the top ``pot_share``
    (at least 5, at most all but one), scale the median excess over ``ln2`` (at least 1)."""
    rows, width = ordered.shape
    q_t, s_t, beta = np.empty(rows), np.empty(rows), np.empty(rows)
    for r in range(rows):
        k = min(max(5, int(np.rint(pot_share * size[r]))), max(1, size[r] - 1))
        q_t[r] = ordered[r, max(width - k - 1, 0)] if size[r] > k else 0.0
        s_t[r] = k / count[r]
        # the median excess of the top k: the mean of its middle two (one, twice, for an odd k)
        mid = (ordered[r, width - k + (k - 1) // 2] - q_t[r]) \
            + (ordered[r, width - k + k // 2] - q_t[r])
        beta[r] = max(1.0, mid / 2 / ln2) if size[r] > 0 else 1.0
    return q_t, s_t, beta
