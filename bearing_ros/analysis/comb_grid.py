"""A comb's geometry and its compiled loops (:meth:`~bearing_ros.analysis.lines.LineField.comb`
over one speed grid for every row, or at one speed per row).

The geometry (:func:`speed_grid`, :func:`odd_lines`) depends on the window's bins and the speed
range only, which a stream repeats window after window: it is kept (``lru_cache``, read-only
arrays). The loops (:func:`grid_comb`: the slots' p-values, Fisher's statistic per set of first
bins, the best speed, its lines and tail; :func:`row_comb`: the same at one speed per row, both
built on one slot (:func:`_slot`) and one statistic (:func:`_fisher`); :func:`line_maxima` and
:func:`tail_model`: a line population; :func:`line_tail`: its tail; :func:`chi2_tail`) are
numba, ``cache=True``: compiled on the first call of a process whose cache lacks them (about 3 s
of CPU, once per install), loaded from the cache after, never on import. Without ``fastmath``,
compiled and cached code give the same bits, so, unlike the simulation's kernels
(:mod:`~bearing_ros.physics.warm`), they need no warm-up for records to agree across processes.
Their arithmetic is NumPy's and Python's, operation for operation, so that the result is the same
to the bit: the tail's count and exponential, ``-ln u``, the sums in NumPy's pairwise order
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
def _tail(ordered: np.ndarray, count: int, q_t: float, s_t: float, beta: float,
          q: float) -> float:
    """``S(q)`` of one row's line population (``ordered`` ascending, -inf first; ``count``
    bins; the exponential beyond ``q_t``, share ``s_t``, scale ``beta``)."""
    above = ordered.size - np.searchsorted(ordered, q, side="left")
    tail = max(above, 1) / count
    if q > q_t:
        tail = min(s_t * math.exp(-(q - q_t) / beta), tail)
    return tail


@njit(cache=True)
def line_tail(ordered: np.ndarray, count: np.ndarray, q_t: np.ndarray, s_t: np.ndarray,
              beta: np.ndarray, q: np.ndarray) -> np.ndarray:
    """:func:`_tail` of each value of row ``r`` of ``q`` (rows x values) in row ``r``'s
    population."""
    out = np.empty(q.shape)
    for r in range(q.shape[0]):
        for i in range(q.shape[1]):
            out[r, i] = _tail(ordered[r], count[r], q_t[r], s_t[r], beta[r], q[r, i])
    return out


@njit(cache=True)
def _slot(q: np.ndarray, exclude: np.ndarray, r: int, b: int, ordered: np.ndarray,
          count: np.ndarray, q_t: np.ndarray, s_t: np.ndarray, beta: np.ndarray,
          slot_bins: float) -> tuple[float, int, float, float]:
    """The slot ``b, b + 1`` of row ``r`` (``exclude``d bins read 0): its stronger bin's ``q``
    (of two equal, the first), that bin, its ``u`` and ``-ln u``."""
    v0 = 0.0 if exclude[b] else q[r, b]
    v1 = 0.0 if exclude[b + 1] else q[r, b + 1]
    second = v1 > v0
    strong = v1 if second else v0
    u = min(1.0, slot_bins * _tail(ordered[r], count[r], q_t[r], s_t[r], beta[r], strong))
    return strong, b + 1 if second else b, u, -math.log(max(u, 1e-300))


@njit(cache=True)
def _fisher(lines: np.ndarray, picked: np.ndarray, off: np.ndarray, limits: np.ndarray
            ) -> float:
    """Fisher's statistic of the lines' ``-ln u`` (the strongest counting as the second; 0 for
    one line), zero where the lines of a row of ``off`` do not reach the matching ``limits`` by
    themselves; ``picked``: scratch of the lines' size."""
    n_lines = lines.size
    if n_lines > 1:  # no single line makes a comb: the strongest counts as the second
        top1, top0 = -np.inf, -np.inf
        for k in range(n_lines):
            v = lines[k]
            if v > top1:
                top0, top1 = top1, v
            elif v > top0:
                top0 = v
        x = 2.0 * (pairwise_sum(lines) - top1 + top0)
    else:
        x = 0.0
    for t in range(off.shape[0]):
        m = 0
        for k in range(n_lines):
            if off[t, k]:
                picked[m] = lines[k]
                m += 1
        if not 2.0 * pairwise_sum(picked[:m]) >= limits[t]:
            x = 0.0
    return x


@njit(cache=True)
def grid_comb(q: np.ndarray, exclude: np.ndarray, bins: np.ndarray, cols: np.ndarray,
              group: np.ndarray, allowed: np.ndarray, ordered: np.ndarray, count: np.ndarray,
              q_t: np.ndarray, s_t: np.ndarray, beta: np.ndarray, off: np.ndarray,
              limits: np.ndarray, slot_bins: float, log_factorials: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                         np.ndarray]:
    """Per row of ``q`` (rows x bins): each slot ``bins[j], bins[j] + 1`` (:func:`_slot`,
    against the row's line population: ``ordered`` ascending, -inf first; ``count`` bins; the
    exponential tail beyond ``q_t`` with share ``s_t`` and scale ``beta``); Fisher's statistic
    (:func:`_fisher`) per set of first bins (the rows of ``cols``, columns into ``bins``); and
    at the speed (its set: ``group``) of the largest statistic among the ``allowed`` ones (the
    first of equal ones; the others count 0) its lines' ``q``, bins and ``u`` (rows x lines),
    the speed, the statistic and its chi-square tail (:func:`chi2_tail`)."""
    rows = q.shape[0]
    n_slots, n_sets, n_lines = bins.size, cols.shape[0], cols.shape[1]
    qbest = np.empty(n_slots)
    chosen = np.empty(n_slots, dtype=np.int64)
    u = np.empty(n_slots)
    e = np.empty(n_slots)
    x = np.zeros(n_sets)
    q_at, bin_at, u_at = np.empty((rows, n_lines)), np.empty((rows, n_lines), dtype=np.int64), \
        np.empty((rows, n_lines))
    best = np.zeros(rows, dtype=np.int64)
    x_best, log10_tail = np.zeros(rows), np.empty(rows)
    lines = np.empty(n_lines)
    picked = np.empty(n_lines)
    for r in range(rows):
        for j in range(n_slots):
            qbest[j], chosen[j], u[j], e[j] = _slot(q, exclude, r, bins[j], ordered, count,
                                                    q_t, s_t, beta, slot_bins)
        for g in range(n_sets):
            for k in range(n_lines):
                lines[k] = e[cols[g, k]]
            x[g] = _fisher(lines, picked, off, limits)
        top = x[group[0]] if allowed[0] else 0.0
        for i in range(1, group.size):
            v = x[group[i]] if allowed[i] else 0.0
            if v > top:
                top, best[r] = v, i
        x_best[r] = top
        log10_tail[r] = chi2_tail(top, log_factorials)
        for k in range(n_lines):
            j = cols[group[best[r]], k]
            q_at[r, k], bin_at[r, k], u_at[r, k] = qbest[j], chosen[j], u[j]
    return q_at, bin_at, u_at, best, x_best, log10_tail


@njit(cache=True)
def row_comb(q: np.ndarray, exclude: np.ndarray, first: np.ndarray, allowed: np.ndarray,
             ordered: np.ndarray, count: np.ndarray, q_t: np.ndarray, s_t: np.ndarray,
             beta: np.ndarray, off: np.ndarray, limits: np.ndarray, slot_bins: float,
             log_factorials: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`grid_comb` at one speed per row: row ``r``'s slots start at the bins
    ``first[r]``; its lines' ``q``, bins and ``u`` (rows x lines), Fisher's statistic (0 where
    not ``allowed``) and its chi-square tail per row."""
    rows, n_lines = first.shape
    q_at, bin_at, u_at = np.empty((rows, n_lines)), np.empty((rows, n_lines), dtype=np.int64), \
        np.empty((rows, n_lines))
    x, log10_tail = np.zeros(rows), np.empty(rows)
    lines = np.empty(n_lines)
    picked = np.empty(n_lines)
    for r in range(rows):
        for k in range(n_lines):
            q_at[r, k], bin_at[r, k], u_at[r, k], lines[k] = _slot(
                q, exclude, r, first[r, k], ordered, count, q_t, s_t, beta, slot_bins)
        x[r] = _fisher(lines, picked, off, limits) if allowed[r] else 0.0
        log10_tail[r] = chi2_tail(x[r], log_factorials)
    return q_at, bin_at, u_at, x, log10_tail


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
def line_maxima(q: np.ndarray, lo: int, hi: np.ndarray, out: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per row ``r`` of ``q`` the bins ``lo .. hi[r] - 1`` that are local maxima (at least both
    neighbours) and not in ``out`` (rows x bins; of no rows: none left out), in bin order and
    -inf after them (rows x the most any row has, at least 1); their count; and the bins in
    range not left out (at least 1)."""
    rows = q.shape[0]
    found = np.empty((rows, max(hi.max() - lo if rows else 1, 1)))
    size = np.zeros(rows, dtype=np.int64)
    count = np.empty(rows, dtype=np.int64)
    for r in range(rows):
        left_out = 0
        width = max(hi[r] - lo, 0)
        for i in range(lo, hi[r]):
            if out.shape[0] and out[r, i]:
                left_out += 1
                continue
            v = q[r, i]
            if v >= q[r, i - 1] and v >= q[r, i + 1]:
                found[r, size[r]] = v
                size[r] += 1
        count[r] = max(1, width - left_out)
    vals = np.full((rows, max(1, size.max() if rows else 1)), -np.inf)
    for r in range(rows):
        vals[r, :size[r]] = found[r, :size[r]]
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
