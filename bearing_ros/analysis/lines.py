"""The envelope lines: what is measured (:class:`Line`), where (:func:`nominal_lines`,
:data:`SIDEBANDS`) and how (:class:`LineSearch`: a peak search with the mains masked and a median
background).

Pure NumPy. Frequencies in Hz; a line's amplitude is in the unit of the spectrum it was found in
(the squared envelope spectrum: the signal's unit squared), its ratio to the background and its
depth are dimensionless; tolerances are relative to the line's frequency.

The lines are the amplitude of fr, FTF, BPFO, BPFI, BSF and their second harmonics, the
inner-race sidebands BPFI -/+ fr and the cage sidebands 2 BSF -/+ FTF, each also as a ratio to the
local background (median of the envelope spectrum around the line). Bins within
``mains_tolerance`` (0.2 %, at least the nearest bin) of a harmonic of the mains (50 and 60 Hz)
are never taken as a bearing line (:func:`mains_mask`), so a mains line 1 % from BPFI is not
called a fault; a bearing line closer than that to a mains harmonic is lost with it (set
``mains_hz=()`` where there is no mains pick-up). The search of every line with the refinement of
the shaft speed, :func:`~bearing_ros.analysis.speed.fault_lines`, weighs the fault families'
evidence and so lives beside it, in :mod:`~bearing_ros.analysis.speed`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from ..physics.bearing import FaultFrequencies
from .diagnostics_config import DiagnosticsConfig
from .spectra import Spectrum

LINE_FAMILIES: tuple[str, ...] = ("fr", "ftf", "bpfo", "bpfi", "bsf")
"""Kinematic frequencies whose envelope lines are measured (harmonics 1 and 2 of each)."""

SIDEBANDS: tuple[tuple[str, str, str, int], ...] = (
    ("bpfi_sbl", "bpfi", "fr", -1), ("bpfi_sbu", "bpfi", "fr", +1),
    ("bsf2_sbl", "bsf2", "ftf", -1), ("bsf2_sbu", "bsf2", "ftf", +1),
)
"""Sidebands as (name, carrier line, modulating family, sign): BPFI -/+ fr, 2 BSF -/+ FTF."""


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


class LineSearch:
    """Peak search in one spectrum, up to ``f_max_hz``, with masked mains bins (:func:`mains_mask`)
    and a median background."""

    def __init__(self, spectrum: Spectrum, config: DiagnosticsConfig, f_max_hz: float) -> None:
        self.df = spectrum.resolution_hz
        top = min(spectrum.freqs_hz.size, int(f_max_hz / self.df) + 2)
        self.f = spectrum.freqs_hz[:top]
        self.a = spectrum.amplitude[:top]
        self.config = config
        self.mean = spectrum.mean
        self.masked = mains_mask(self.f, config.mains_hz, config.mains_tolerance, self.df)
        self.floor = max(float(spectrum.amplitude.max()) * 1e-12, np.finfo(float).tiny)

    def peak(self, name: str, f0: float, tolerance: float) -> Line:
        """The highest unmasked bin within ``tolerance`` (relative, at least 1.5 bins) of ``f0``
        Hz, as the :class:`Line` ``name`` (ratio to the upper median within
        ``background_width``, at least 15 bins; zeros where nothing is found)."""
        half = max(tolerance * f0, 1.5 * self.df)
        lo = max(1, int(math.ceil((f0 - half) / self.df)))
        hi = min(self.f.size, int(math.floor((f0 + half) / self.df)) + 1)
        if hi <= lo:  # beyond the spectrum's range
            return Line(name, f0, f0, 0.0, 0.0, 0.0, self.df)
        cand = np.where(self.masked[lo:hi], -np.inf, self.a[lo:hi])
        i = lo + int(np.argmax(cand))
        if not np.isfinite(cand[i - lo]):  # the whole window sits on a mains harmonic
            return Line(name, f0, f0, 0.0, 0.0, 0.0, self.df)
        bw = max(self.config.background_width * f0, 15 * self.df)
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


def line_search(ses: Spectrum, freqs: FaultFrequencies, config: DiagnosticsConfig) -> LineSearch:
    """The :class:`LineSearch` of an envelope spectrum that reaches every line of ``freqs``: the
    highest nominal line with its search and background windows, an fr sideband beyond, and 20
    bins."""
    nominal = nominal_lines(freqs)
    reach = (1 + config.tolerance + config.background_width) * max(nominal.values()) \
        + freqs.fr_hz
    return LineSearch(ses, config, reach + 20 * ses.resolution_hz)


def first_pass(ses: Spectrum, freqs: FaultFrequencies, config: DiagnosticsConfig,
               search: LineSearch | None = None) -> list[Line]:
    """The wide (``tolerance``) search of the fault families' harmonics, at nominal speed
    (``search``: the :func:`line_search` of ``ses``, when the caller made it already)."""
    search = search or line_search(ses, freqs, config)
    return [search.peak(name, f0, config.tolerance) for name, f0 in nominal_lines(freqs).items()
            if not name.startswith(("fr", "ftf"))]


def lines_at(search: LineSearch, freqs: FaultFrequencies, nominal: Mapping[str, float],
             speed: float, config: DiagnosticsConfig) -> dict[str, Line]:
    """Every line of :func:`line_names`, searched within ``fine_tolerance`` of its position at
    speed factor ``speed`` (``nominal``: :func:`nominal_lines` of ``freqs``); a sideband around
    its carrier's peak where the carrier reaches ``confirm_ratio``, else around its expected
    position."""
    lines = {name: search.peak(name, speed * f0, config.fine_tolerance)
             for name, f0 in nominal.items()}
    fr = speed * freqs.fr_hz
    for name, carrier, family, sign in SIDEBANDS:
        offset = fr if family == "fr" else speed * freqs.ftf_hz
        centre = lines[carrier]
        f0 = (centre.freq_hz if centre.ratio >= config.confirm_ratio else centre.expected_hz)
        lines[name] = search.peak(name, f0 + sign * offset, config.fine_tolerance)
    return lines
