"""The lines of a spectrum and their statistics: the normalised power (:func:`normalised`), the
alignment null of a comb (:class:`LineField`, :class:`Comb`), the fault families' combs
(:class:`Family`, :func:`families`, :func:`forest`), and the named lines the features report
(:class:`Line`, :func:`measure_lines`).

Pure NumPy. Frequencies in Hz; powers in the unit of the spectrum they come from; ``q``, p-values,
ratios and depths are dimensionless; tolerances are relative to a line's frequency.

- **Normalised power.** One periodogram bin of Gaussian noise (the raw spectrum ``|rfft|^2``, or
  the squared envelope spectrum: one FFT of the whole window) has two degrees of freedom, so it
  is exponential: ``q = P / (running median / ln 2)`` is Exp(1) where the spectrum is locally
  flat.
- **Alignment null.** Real spectra are full of machine lines; against Gaussian noise each would
  be "significant". A comb slot (the two bins bracketing its position) gets the p-value
  ``u = min(1, 2 S(q))``, ``S(q)`` the share of the spectrum's bins holding a line (a local
  maximum) at least as strong: how likely a slot put at random meets such a line *in this
  spectrum*. Beyond the population's top 1 % the empirical tail goes on as an exponential (peaks
  over threshold with shape 0, the exact tail of Gaussian noise; scale: the median excess over
  ln 2), so a line far above every other counts as such.
- **Comb.** Fisher's ``X = -2 sum ln u`` is chi-square with ``2 J`` degrees of freedom
  (:func:`chi2_log10_tail`, exact), the strongest line counting no more than the second (one line
  is no comb), and zero unless the lines a comb at 2x or 3x the spacing lacks carry evidence by
  themselves (tail <= :data:`ODD_LINE_TAIL`: no sub-harmonic comb). The speed factor maximises
  ``X`` over its range in steps of half a bin at the top line; the tail is multiplied by the
  number of independent speeds (Bonferroni).

Constants of the families (lines, forests; their origin: research r20, table 3.2 and 3.5) are
module constants, not settings. Bins within ``mains_tolerance`` of a harmonic of the mains are
never lines (:func:`mains_mask`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping, Sequence

import numpy as np
from scipy.ndimage import median_filter

from ..physics.bearing import FaultFrequencies
from .spectra import Spectrum

LN2 = math.log(2.0)

ODD_LINE_TAIL = 0.01
"""Fisher tail the lines a comb at 2x (3x) the spacing lacks must reach by themselves
(convention; needed by HIT-SM SB_Normal_600, whose 1200-rpm lines fit a 600-rpm BPFO comb's even
harmonics)."""

POT_SHARE = 0.01
"""Share of the line population beyond which its tail is the exponential (peaks over threshold
convention)."""

SLOT_BINS = 2
"""Bins of a comb slot: a line at a fractional bin leaks into the two bins bracketing it."""

_NO_ROWS = np.zeros((0, 0), dtype=bool)
"""No bins left out of a line population."""

# --- statistics ---------------------------------------------------------------------------------


def normalised(power: np.ndarray, half_width: int, reach: np.ndarray | None = None
               ) -> np.ndarray:
    """``q = P / (running median / ln 2)`` along the last axis (``2 half_width + 1`` bins): Exp(1)
    where ``P`` is locally the periodogram of Gaussian noise. ``reach``: per row (of ``power``
    as 2-D), the bins its spectrum holds (:func:`row_reach`); the median runs over those only,
    and ``q`` is 0 beyond them. A bin that is its window's median reads ``ln 2`` exactly, in
    any unit (``P / P`` is 1; ``P / (P / ln 2)`` is ``ln 2`` give or take the last bit, and
    which way followed the unit)."""
    rows = power.reshape(-1, power.shape[-1])
    ends = np.full(len(rows), rows.shape[1]) if reach is None else reach
    bg = np.zeros(rows.shape)
    # row by row: scipy's filter with a (1, k) footprint is some 10x slower than k on 1-D
    for r, b, end in zip(rows, bg, ends):
        b[:end] = median_filter(r[:end], size=2 * half_width + 1, mode="nearest")
    return LN2 * (power / np.maximum(bg.reshape(power.shape), np.finfo(float).tiny))


def row_reach(power: np.ndarray) -> np.ndarray:
    """Per row of ``power`` (rows x bins), one past its last nonzero bin: where the spectrum of
    its band ends (a band of ``W`` bins has a squared envelope whose spectrum is zero from bin
    ``W`` on, :func:`~bearing_ros.analysis.spectra.squared_envelope_spectrum`)."""
    nonzero = power != 0
    return np.where(nonzero.any(axis=1), power.shape[1] - np.argmax(nonzero[:, ::-1], axis=1), 0)


def chi2_log10_tail(x: float, dof: int) -> float:
    """log10 of the upper tail of the chi-square law with an even ``dof`` at ``x``: exactly
    ``exp(-x/2) sum_{k < dof/2} (x/2)^k / k!``, without underflow
    (:func:`~bearing_ros.analysis.comb_grid.chi2_tail`)."""
    from .comb_grid import chi2_tail  # (numba: loaded on the first comb)
    return chi2_tail(float(x), _log_factorials(int(dof) // 2))


@functools.lru_cache(maxsize=64)
def _log_factorials(n: int) -> np.ndarray:
    """``ln k!`` for ``k < n``, read-only."""
    out = np.array([math.lgamma(k + 1) for k in range(n)], dtype=float)
    out.flags.writeable = False
    return out


@dataclass
class Comb:
    """The best-aligned comb of one family in one spectrum.

    Attributes:
        family: its name. speed: factor on the family's frequency at the stated speed.
        freqs_hz: where each line was taken, Hz. q: their normalised power. u: their p-values.
        x: Fisher's statistic. log10_tail: its chi-square tail (one speed), log10.
        trials: independent speeds searched. band: row of the band (envelope combs).
    """

    family: str
    speed: float
    freqs_hz: np.ndarray
    q: np.ndarray
    u: np.ndarray
    x: float
    log10_tail: float
    trials: float
    band: int = -1

    @property
    def log10_p(self) -> float:
        """log10 of the tail times the speeds searched."""
        return min(0.0, self.log10_tail + math.log10(self.trials))


class LineField:
    """Normalised spectra ``q`` (rows: one per band; bin width ``df``, Hz) and the tail ``S(q)``
    of each row's line population over ``[lo_hz, hi_hz)``, ``masked`` bins (1-D, every row) set
    to 0 (see the module docstring); ``reach``: per row, the bins its spectrum holds
    (:func:`row_reach`); the bins beyond are no part of its population. The rows are searched at
    once (:meth:`comb`)."""

    def __init__(self, q: np.ndarray, df: float, lo_hz: float, hi_hz: float,
                 masked: np.ndarray | None = None, reach: np.ndarray | None = None) -> None:
        q = np.atleast_2d(q)
        self.q = q if masked is None else np.where(masked, 0.0, q)
        self.df = df
        n = q.shape[1]
        self.lo = max(1, int(lo_hz / df))
        ends = np.full(q.shape[0], min(n - 1, int(hi_hz / df) + 1), dtype=np.int64)
        self.ends = ends if reach is None else np.minimum(ends, reach)  # each row's own
        self._population(None)

    def _population(self, out: np.ndarray | None) -> None:
        """Per row the local maxima of the bins in range not in ``out`` (rows x bins; a line
        leaks into its neighbour bins: it is one line), ascending at the end of the row of
        ``sorted`` (-inf before them); ``n`` the bins in range; the tail's threshold ``q_t``,
        share ``s_t`` and scale ``beta`` (:func:`~bearing_ros.analysis.comb_grid.tail_model`).
        """
        from .comb_grid import line_maxima, tail_model  # (numba: loaded on the first field)
        vals, size, self.n = line_maxima(self.q, self.lo, self.ends,
                                         _NO_ROWS if out is None else out)
        self.sorted = np.sort(vals, axis=1)
        self.q_t, self.s_t, self.beta = tail_model(self.sorted, size, self.n, POT_SHARE, LN2)

    def without(self, bins: np.ndarray) -> "LineField":
        """The same spectra whose line populations leave out ``bins`` (rows x bins, bool)."""
        out = LineField.__new__(LineField)
        out.q, out.df, out.lo, out.ends = self.q, self.df, self.lo, self.ends
        out._population(bins)
        return out

    def tail(self, q: np.ndarray) -> np.ndarray:
        """``S(q)`` of each row for ``q`` (rows x ..., at least 0): the empirical share of lines
        at least ``q``, the exponential beyond the top :data:`POT_SHARE`
        (:func:`~bearing_ros.analysis.comb_grid.line_tail`)."""
        from .comb_grid import line_tail  # (numba: loaded on the first tail)
        q = np.asarray(q, dtype=float)
        flat = np.ascontiguousarray(q.reshape(q.shape[0], -1))
        return line_tail(self.sorted, self.n, self.q_t, self.s_t, self.beta, flat).reshape(q.shape)

    def comb(self, family: str, multiples: np.ndarray, f0_hz: float,
             speed_lo: float | np.ndarray, speed_hi: float | np.ndarray,
             exclude: np.ndarray | None = None, odd_tail: float = 0.0,
             index: np.ndarray | None = None,
             forbid: Sequence[tuple[float, float]] = ()) -> list[Comb]:
        """Each row's best comb of lines at ``multiples * speed * f0_hz`` over the speed
        factors ``speed_lo .. speed_hi`` (where they are arrays, one speed per row); ``exclude``:
        bins never a line; ``odd_tail`` > 0: a speed counts only where the lines whose harmonic
        ``index`` (default: the rounded multiples) a comb at 2x / 3x the spacing lacks reach
        that tail by themselves; ``forbid``: speed ranges another explanation owns."""
        from .comb_grid import grid_comb, odd_lines, row_comb, speed_grid  # (numba: on 1st comb)
        n_bins = self.q.shape[1]
        odd = odd_lines(tuple(multiples.tolist()), odd_tail,
                        None if index is None else tuple(index.tolist()))
        if exclude is None:
            exclude = np.zeros(n_bins, dtype=bool)
        elif not exclude.flags.writeable:  # (one compiled variant: writeable arrays)
            exclude = exclude.copy()
        stats = (self.sorted, self.n, self.q_t, self.s_t, self.beta, *odd, float(SLOT_BINS),
                 _log_factorials(multiples.size))
        if np.ndim(speed_lo) > 0:  # one speed per row: a slot each
            speeds = np.asarray(speed_lo, dtype=float)
            trials = 1.0
            first = np.minimum(np.maximum(np.floor(speeds[:, None] * (multiples * f0_hz)
                                                   / self.df).astype(int), 1), n_bins - 2)
            *lines, x, tails = row_comb(self.q, exclude, first, _allowed(speeds, forbid), *stats)
        else:  # one grid for every row (the window's geometry: kept across windows)
            grid, trials, bins, cols, group = speed_grid(
                float(speed_lo), float(speed_hi), tuple(multiples.tolist()), float(f0_hz),
                self.df, n_bins)
            *lines, best, x, tails = grid_comb(self.q, exclude, bins, cols, group,
                                               _allowed(grid, forbid), *stats)
            speeds = grid[best]
        q_at, bin_at, u_at = lines
        freqs = bin_at * self.df
        return [Comb(family, float(speeds[b]), freqs[b], q_at[b], u_at[b], float(x[b]),
                     float(tails[b]), trials, b) for b in range(x.size)]


def _allowed(speeds: np.ndarray, forbid: Sequence[tuple[float, float]]) -> np.ndarray:
    """Which of ``speeds`` lie in none of the ranges of ``forbid``."""
    allowed = np.ones(speeds.size, dtype=bool)
    for a, b in forbid:
        allowed &= ~((speeds >= a) & (speeds <= b))
    return allowed


# --- the fault families -------------------------------------------------------------------------

FAMILY_CALL = {"outer": "outer", "inner": "inner", "ball": "ball", "cage": "ball"}
"""The fault each family's comb points to: the cage comb (FTF harmonics) is a ball defect's (the
cage carries the defective ball through the load zone once per revolution)."""

KIN = {"cage": ("ball",), "ball": ("cage",)}
"""Families whose forests are one defect's (a ball defect's strikes and their bursts at the cage
rate): a family's line population leaves out its kin's forest too."""


@dataclass(frozen=True)
class Family:
    """A family's lines ``h f0 + j fm``: fundamental ``f0_hz`` and modulation ``fm_hz`` at the
    stated speed; ``forest_orders`` sideband orders of its own line forest; ``shaft_lines``: the
    shaft harmonics belong to its forest (the defect turns with the shaft)."""

    name: str
    f0_hz: float
    fm_hz: float
    h: np.ndarray
    j: np.ndarray
    forest_orders: int
    shaft_lines: bool

    @functools.cached_property
    def multiples(self) -> np.ndarray:
        """The lines' frequencies over ``f0_hz`` (read-only)."""
        out = self.h + self.j * self.fm_hz / self.f0_hz
        out.flags.writeable = False
        return out


def _lines(harmonics: int, sidebands: dict[int, int] | None = None
           ) -> tuple[np.ndarray, np.ndarray]:
    """(h, j) of harmonics 1..harmonics and, per harmonic in ``sidebands``, orders -k..k."""
    h, j = list(range(1, harmonics + 1)), [0] * harmonics
    for hh, orders in (sidebands or {}).items():
        for jj in range(1, orders + 1):
            h += [hh, hh]
            j += [-jj, jj]
    return np.array(h, dtype=float), np.array(j, dtype=float)


@functools.lru_cache(maxsize=64)
def families(nom: FaultFrequencies) -> Mapping[str, Family]:
    """The four families (research r20, table 3.2): BPFO h = 1..8 (forest: +/- 2 FTF, uneven
    balls); BPFI h = 1..6 and BPFI +/- fr at h = 1..3 (forest: +/- 3 fr and the shaft
    harmonics); the ball strike rate 2 BSF (a spot meets both races once per spin) h = 1..4 with
    +/- 1, 2 FTF at h = 1, 2 (forest: +/- 4 FTF, the load zone windows the strikes at the cage
    rate); the cage FTF h = 1..6. Read-only, kept per ``nom`` (every window asks again)."""
    return MappingProxyType({
        "outer": Family("outer", nom.bpfo_hz, nom.ftf_hz, *_lines(8), 2, False),
        "inner": Family("inner", nom.bpfi_hz, nom.fr_hz, *_lines(6, {1: 1, 2: 1, 3: 1}), 3,
                        True),
        "ball": Family("ball", 2 * nom.bsf_hz, nom.ftf_hz, *_lines(4, {1: 2, 2: 2}), 4, False),
        "cage": Family("cage", nom.ftf_hz, nom.ftf_hz, *_lines(6), 0, False),
    })


def forest(fam: Family, speed: float, f_hi: float, fr_hz: float, shaft: bool = True,
           orders: int | None = None) -> np.ndarray:
    """Every position of the family's line forest at speed factor ``speed`` below ``f_hi``, Hz:
    its harmonics with ``orders`` sideband orders (default its forest's) and, for a family that
    turns with the shaft and ``shaft``, the shaft harmonics of ``fr_hz``."""
    f0, fm = fam.f0_hz * speed, fam.fm_hz * speed
    orders = fam.forest_orders if orders is None else orders
    hs = np.arange(1, int(f_hi / f0) + 2)[:, None]
    js = np.arange(-orders, orders + 1)[None, :]
    pos = (hs * f0 + js * fm).ravel()
    if fam.shaft_lines and shaft:
        pos = np.r_[pos, np.arange(1, int(f_hi / fr_hz) + 2) * fr_hz]
    return pos[(pos > 0) & (pos < f_hi)]


# --- the named lines of the features ------------------------------------------------------------

LINE_FAMILIES: tuple[str, ...] = ("fr", "ftf", "bpfo", "bpfi", "bsf")
"""Kinematic frequencies whose envelope lines are measured (harmonics 1 and 2 of each)."""

SIDEBANDS: tuple[tuple[str, str, str, int], ...] = (
    ("bpfi_sbl", "bpfi", "fr", -1), ("bpfi_sbu", "bpfi", "fr", +1),
    ("bsf2_sbl", "bsf2", "ftf", -1), ("bsf2_sbu", "bsf2", "ftf", +1),
)
"""Sidebands as (name, carrier line, modulating family, sign): BPFI -/+ fr, 2 BSF -/+ FTF."""

LINE_TOLERANCE = 0.005
"""Half-width of a named line's search around its position at the speed used, relative."""

BACKGROUND_WIDTH = 0.1
"""Half-width of a named line's background window (median), relative (at least 15 bins)."""

CARRIER_RATIO = 3.0
"""Ratio above which a carrier's peak (rather than its expected position) centres its
sidebands' search."""


def line_names() -> tuple[str, ...]:
    """Names of every measured envelope line: ``fr, fr2, ftf, ftf2, ..., bpfi_sbl, ...``."""
    names = [f"{fam}{h if h > 1 else ''}" for fam in LINE_FAMILIES for h in (1, 2)]
    return tuple(names) + tuple(s[0] for s in SIDEBANDS)


@dataclass(frozen=True)
class Line:
    """One envelope-spectrum line.

    Attributes:
        name: e.g. ``bpfo``, ``bpfo2`` (second harmonic), ``bpfi_sbl`` (BPFI - fr).
        expected_hz: where it was searched (after speed refinement), Hz.
        freq_hz: where its peak was found, Hz.
        amplitude: peak amplitude, units of the spectrum.
        ratio: amplitude over the local background (median around the line).
        depth: amplitude over the spectrum's mean
            (:attr:`~bearing_ros.analysis.spectra.Spectrum.mean`; for the squared envelope: twice
            the modulation index of the band's power at this line); ``inf`` where the spectrum
            does not know its mean.
        bin_hz: the spectrum's resolution, Hz (0: not known).
    """

    name: str
    expected_hz: float
    freq_hz: float
    amplitude: float
    ratio: float
    depth: float = math.inf
    bin_hz: float = 0.0


def mains_mask(freqs_hz: np.ndarray, mains_hz: Sequence[float], tolerance: float,
               resolution_hz: float) -> np.ndarray:
    """True where a bin lies within ``tolerance`` (relative, at least half a bin: the nearest
    bin) of a mains harmonic k * f_mains.

    Narrow on purpose: a bearing line 1 % from a mains harmonic must survive. A bearing line
    closer than that to a mains harmonic cannot be told from it and is not used.
    """
    mask = np.zeros(freqs_hz.size, dtype=bool)
    for base in mains_hz:
        k = np.maximum(np.round(freqs_hz / base), 1.0)
        harmonic = k * base
        mask |= np.abs(freqs_hz - harmonic) <= np.maximum(tolerance * harmonic,
                                                          0.5 * resolution_hz)
    return mask


@functools.lru_cache(maxsize=64)
def mains_bins(n_bins: int, df: float, mains_hz: tuple[float, ...], tolerance: float
               ) -> np.ndarray:
    """:func:`mains_mask` of the bins ``0, df, ..., (n_bins - 1) df`` (read-only: a stream's
    windows share it)."""
    mask = mains_mask(np.arange(n_bins) * df, mains_hz, tolerance, df)
    mask.flags.writeable = False
    return mask


class LineSearch:
    """Peak search in one spectrum, up to ``f_max_hz``, with masked mains bins (:func:`mains_mask`
    of ``mains_hz``, ``mains_tolerance``) and a median background."""

    def __init__(self, spectrum: Spectrum, f_max_hz: float, mains_hz: Sequence[float] = (),
                 mains_tolerance: float = 0.0) -> None:
        self.df = spectrum.resolution_hz
        top = min(spectrum.freqs_hz.size, int(f_max_hz / self.df) + 2)
        self.f = spectrum.freqs_hz[:top]
        self.a = spectrum.amplitude[:top]
        self.mean = spectrum.mean
        self.masked = mains_mask(self.f, mains_hz, mains_tolerance, self.df)
        self.floor = max(float(spectrum.amplitude.max()) * 1e-12, np.finfo(float).tiny)

    def peak(self, name: str, f0: float, tolerance: float) -> Line:
        """The highest unmasked bin within ``tolerance`` (relative, at least 1.5 bins) of ``f0``
        Hz, as the :class:`Line` ``name`` (ratio to the upper median within
        :data:`BACKGROUND_WIDTH`, at least 15 bins; zeros where nothing is found)."""
        half = max(tolerance * f0, 1.5 * self.df)
        lo = max(1, int(math.ceil((f0 - half) / self.df)))
        hi = min(self.f.size, int(math.floor((f0 + half) / self.df)) + 1)
        if hi <= lo:  # beyond the spectrum's range
            return Line(name, f0, f0, 0.0, 0.0, 0.0, self.df)
        cand = np.where(self.masked[lo:hi], -np.inf, self.a[lo:hi])
        i = lo + int(np.argmax(cand))
        if not np.isfinite(cand[i - lo]):  # the whole window sits on a mains harmonic
            return Line(name, f0, f0, 0.0, 0.0, 0.0, self.df)
        bw = max(BACKGROUND_WIDTH * f0, 15 * self.df)
        b_lo = max(1, int(math.ceil((f0 - bw) / self.df)))
        b_hi = min(self.f.size, int(math.floor((f0 + bw) / self.df)) + 1)
        around = self.a[b_lo:b_hi]
        background = max(float(np.partition(around, around.size // 2)[around.size // 2]),
                         self.floor)  # the (upper) median
        amp = float(self.a[i])
        depth = amp / self.mean if self.mean > 0 else math.inf
        return Line(name, f0, float(self.f[i]), amp, amp / background, depth, self.df)


def nominal_lines(freqs: FaultFrequencies) -> dict[str, float]:
    """Nominal frequency of every harmonic line of :data:`LINE_FAMILIES`, Hz."""
    base = freqs.as_dict()
    return {f"{fam}{h if h > 1 else ''}": h * base[f"{fam}_hz"]
            for fam in LINE_FAMILIES for h in (1, 2)}




def measure_lines(spectrum: Spectrum, freqs: FaultFrequencies, speed: float = 1.0,
                  mains_hz: Sequence[float] = (), mains_tolerance: float = 0.0,
                  tolerance: float = LINE_TOLERANCE) -> dict[str, Line]:
    """Every line of :func:`line_names` in ``spectrum``, searched within ``tolerance`` of its
    position at speed factor ``speed`` (on ``freqs``, the kinematic frequencies at the stated
    speed); a sideband around its carrier's peak where the carrier reaches
    :data:`CARRIER_RATIO`, else around its expected position. These are the features' lines; the
    fault call rests on the combs (:mod:`~bearing_ros.analysis.evidence`)."""
    nominal = nominal_lines(freqs)
    reach = (1 + tolerance + BACKGROUND_WIDTH) * speed * max(nominal.values()) + freqs.fr_hz
    search = LineSearch(spectrum, reach + 20 * spectrum.resolution_hz, mains_hz, mains_tolerance)
    lines = {name: search.peak(name, speed * f0, tolerance) for name, f0 in nominal.items()}
    for name, carrier, family, sign in SIDEBANDS:
        offset = speed * (freqs.fr_hz if family == "fr" else freqs.ftf_hz)
        centre = lines[carrier]
        f0 = centre.freq_hz if centre.ratio >= CARRIER_RATIO else centre.expected_hz
        lines[name] = search.peak(name, f0 + sign * offset, tolerance)
    return lines
