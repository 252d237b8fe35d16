"""The evidence of one window: every fault family's best-aligned comb of envelope lines over a
few bands (:func:`envelope_evidence`), at the speed the shaft lines give or, without them, at
the speed the most significant family gives (:func:`evidence_from_spectra`).

Pure NumPy. Inputs are squared-envelope power spectra (one row per band, bin ``df`` Hz, signal
units to the fourth), their bands' mean squared envelope (signal units squared) and the shaft
(:class:`~bearing_ros.analysis.speed.Shaft`); significances are log10 p-values after the
Bonferroni factors (speeds, bands, families), depths dimensionless.

Per band and family: the comb search (:meth:`~bearing_ros.analysis.lines.LineField.comb`) over
the family's speed range; at the best speed, the lines' p-values again against the population
without the family's own line forest (and its kin's), so that a strong fault's own sidebands do
not make its comb look like chance. The population is that of the bins from half the comb's
lowest line to :data:`POPULATION_SPAN` times its top line (at least :data:`POPULATION_MIN_HZ`).
Shared lines: the families are taken strongest first; each weaker one is searched again without
the bins of the stronger ones' forests. A family's *impact depth* is the largest depth (line
amplitude over the band's mean squared envelope) of its fundamental group (h = 1 and its
sidebands) over the bands where its comb stands out by itself.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..physics.bearing import FaultFrequencies
from .diagnostics_config import DiagnosticsConfig
from .lines import (KIN, ODD_LINE_TAIL, Comb, LineField, families, forest, mains_bins,
                    normalised, row_reach)
from .speed import Shaft

POPULATION_SPAN = 3.0
"""The population's top, times the comb's top line (simulated study: with the whole spectrum the
cage comb of the diagnosis grid's 900-rpm ball records was lost among the ball's harmonics)."""

POPULATION_MIN_HZ = 500.0
"""The population reaches at least this, Hz."""

REFERENCE_HZ = 1500.0
"""The envelope spectra searched reach at least this, Hz."""

BACKGROUND_ORDERS = 0.5
"""Half-width of the running median of the normalised power, shaft orders."""

CAGE_FOREST_HARMONICS = 12.5
"""A standing-out cage comb explains the lines up to this many FTF (BPFO is about 9 FTF)."""


@dataclass
class FamilyEvidence:
    """One family's evidence: its best comb (over the bands), ``log10_p`` after the speeds,
    bands and families searched, the impact depth and its band's row, and the stronger
    families whose lines it lost (``explained_by``)."""

    family: str
    comb: Comb
    log10_p: float
    best_depth: float
    best_depth_band: int
    explained_by: str = ""


@dataclass
class Evidence:
    """The evidence of a window: the shaft, each family's, the kinematic frequencies at the
    stated speed, and (only when the shaft is not near the stated speed but the wide search
    found one) the families searched at the wide factor (``elsewhere``)."""

    shaft: Shaft
    families: dict[str, FamilyEvidence]
    nominal: FaultFrequencies
    elsewhere: dict[str, FamilyEvidence] | None = None

    def speed(self, alpha: float) -> float:
        """The speed factor used: the shaft's where measured, else that of the most significant
        family standing out at ``alpha``, else 1."""
        if self.shaft.found:
            return self.shaft.speed
        best = min(self.families.values(), key=lambda e: e.log10_p)
        return best.comb.speed if best.log10_p <= math.log10(alpha) else 1.0


def normalised_powers(powers: np.ndarray, df: float, nom: FaultFrequencies) -> np.ndarray:
    """The normalised power (:func:`~bearing_ros.analysis.lines.normalised`) of each row of
    ``powers`` (bin ``df`` Hz), over :data:`BACKGROUND_ORDERS` shaft orders, each over its own
    band's reach (:func:`~bearing_ros.analysis.lines.row_reach`)."""
    return normalised(powers, max(15, int(BACKGROUND_ORDERS * nom.fr_hz / df)), row_reach(powers))


@functools.lru_cache(maxsize=1024)
def own_bins(nom: FaultFrequencies, name: str, speed: float, f_hi: float, fr_hz: float | None,
             n_bins: int, df: float) -> np.ndarray:
    """The bins (of ``n_bins``, ``df`` Hz) of family ``name``'s line forest and its kin's at
    speed factor ``speed`` below ``f_hi``, with the shaft harmonics of ``fr_hz`` (None: those
    of the speed factor); read-only (a stream's windows meet the same speeds again)."""
    fams = families(nom)
    frs = nom.fr_hz * speed if fr_hz is None else fr_hz
    pos = [forest(fams[name], speed, f_hi, frs)] + [forest(fams[n], speed, f_hi, frs)
                                                     for n in KIN.get(name, ())]
    m = np.zeros(n_bins, dtype=bool)
    m[np.clip(np.rint(np.concatenate(pos) / df).astype(int), 0, n_bins - 1)] = True
    m.flags.writeable = False
    return m


def envelope_evidence(powers: np.ndarray, means: np.ndarray, df: float, nom: FaultFrequencies,
                      shaft: Shaft, config: DiagnosticsConfig,
                      anchor: tuple[float, float] | None = None,
                      qs: np.ndarray | None = None) -> dict[str, FamilyEvidence]:
    """Every family's evidence (see the module docstring) in the bands of ``powers`` (rows)
    with mean squared envelope ``means``. The speed range: ``anchor`` (centre, half-width) where
    given, else ``family_slip`` around the measured shaft speed, else ``speed_search +
    family_slip`` around the stated one. Where the shaft is measured its harmonics are masked.
    ``qs``: :func:`normalised_powers` of ``powers``, where the caller has them."""
    fams = families(nom)
    fr = nom.fr_hz * shaft.speed
    if anchor is not None:
        lo, hi = anchor[0] - anchor[1], anchor[0] + anchor[1]
    elif shaft.found:
        lo, hi = shaft.speed * (1 - config.family_slip), shaft.speed * (1 + config.family_slip)
    else:
        lo = 1 - config.speed_search - config.family_slip
        hi = 1 + config.speed_search + config.family_slip
    nb, n_bins = powers.shape
    freqs = np.arange(n_bins) * df
    base_mask = mains_bins(n_bins, df, tuple(config.mains_hz), config.mains_tolerance)
    if shaft.found:  # known to half a bin at its top harmonic: k fr to k / H of that
        k = np.rint(freqs / fr)
        base_mask = base_mask | ((k >= 1)
                                 & (np.abs(freqs - k * fr) <= 1.5 * df + k * 0.5 * df / 8))
    if qs is None:
        qs = normalised_powers(powers, df, nom)
    reach = row_reach(powers)
    f_hi = max(REFERENCE_HZ, 1.05 * max(f.multiples.max() * f.f0_hz for f in fams.values()) * hi)
    f_hi = min(f_hi, (n_bins - 2) * df)
    f_lo = 0.3 * nom.ftf_hz
    bonf = math.log10(nb * len(fams))
    la = math.log10(config.alpha)

    def search(name: str, exclude: np.ndarray) -> FamilyEvidence:
        fam = fams[name]
        mult = fam.multiples
        p_lo = max(f_lo, 0.5 * float(mult.min()) * fam.f0_hz * lo)
        p_hi = min(f_hi, max(POPULATION_SPAN * float(mult.max()) * fam.f0_hz * hi,
                             POPULATION_MIN_HZ))
        field = LineField(qs, df, p_lo, p_hi, exclude, reach)
        combs = field.comb(name, mult, fam.f0_hz, lo, hi, exclude, ODD_LINE_TAIL, fam.h)
        found = [c.x > 0 for c in combs]
        if any(found):  # again at its speed, without its own forest in the population
            own = np.array([own_bins(nom, name, c.speed, f_hi, fr if shaft.found else None,
                                      n_bins, df) | exclude for c in combs])
            again = field.without(own).comb(name, mult, fam.f0_hz,
                                            np.array([c.speed for c in combs]), None, exclude,
                                            ODD_LINE_TAIL, fam.h)
            for b, c2 in enumerate(again):
                if found[b] and c2.x > 0:
                    c2.trials = combs[b].trials
                    combs[b] = c2
        best = min(combs, key=lambda c: c.log10_p)
        first = fam.h == 1
        depth, where = 0.0, best.band
        for c in combs:  # the fundamental group's depth where the comb stands out by itself
            if c.log10_p + math.log10(len(fams)) <= la and c.u[first].min() < 0.05:
                bins = np.rint(c.freqs_hz[first] / df).astype(int)
                d = float(np.sqrt(powers[c.band][bins]).max() / means[c.band])
                if d > depth:
                    depth, where = d, c.band
        return FamilyEvidence(name, best, best.log10_p + bonf, depth, where)

    out = {f: search(f, base_mask) for f in fams}
    done: list[str] = []
    for name in sorted(out, key=lambda f: out[f].log10_p):  # strongest first
        strong = [s for s in done if out[s].log10_p <= la]
        if strong:
            mask = base_mask.copy()
            for s in strong:
                sf, e = fams[s], out[s]
                top = f_hi if s != "cage" else min(f_hi, CAGE_FOREST_HARMONICS * sf.f0_hz
                                                   * e.comb.speed)
                idx = np.rint(forest(sf, e.comb.speed, top, fr, shaft=False,
                                     orders=min(2, sf.forest_orders)) / df).astype(int)
                for o in (-1, 0, 1):
                    mask[np.clip(idx + o, 0, n_bins - 1)] = True
            again = search(name, mask)
            if again.log10_p > out[name].log10_p + 1e-9:
                again.explained_by = ",".join(strong)
            out[name] = again
        done.append(name)
    return out


def evidence_from_spectra(raw_shaft: Shaft, powers: np.ndarray, means: np.ndarray, df: float,
                          nom: FaultFrequencies, config: DiagnosticsConfig) -> Evidence:
    """The :class:`Evidence` of a window from its shaft search and its bands' envelope power
    spectra. Without a measured shaft, the most significant family that stands out sets the
    others' speed (to half a slot at its top line); where the wide search found shaft lines
    elsewhere, the families are searched there too (the input check compares the two)."""
    qs = normalised_powers(powers, df, nom)
    fams = envelope_evidence(powers, means, df, nom, raw_shaft, config, qs=qs)
    la = math.log10(config.alpha)
    if not raw_shaft.found:
        stand = [f for f, e in fams.items() if e.log10_p <= la]
        if stand:
            lead = min(stand, key=lambda f: fams[f].log10_p)
            c = fams[lead].comb
            precision = 0.5 * df / float(c.freqs_hz.max())
            again = envelope_evidence(powers, means, df, nom, raw_shaft, config,
                                      anchor=(c.speed, config.family_slip + precision), qs=qs)
            again[lead] = fams[lead]
            fams = again
    ev = Evidence(raw_shaft, fams, nom)
    if not raw_shaft.found and raw_shaft.wide_log10_p <= la:
        there = Shaft(True, raw_shaft.wide_factor, raw_shaft.wide_log10_p)
        ev.elsewhere = envelope_evidence(powers, means, df, nom, there, config, qs=qs)
    return ev
