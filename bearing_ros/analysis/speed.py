"""The shaft speed from the raw spectrum: :func:`find_shaft`, and the wide search that tells
where the signal's shaft lines are when they are not near the stated speed (the input check of
:func:`~bearing_ros.analysis.decision.input_check`).

Pure NumPy. Speeds are factors (measured over stated shaft speed, dimensionless), frequencies in
Hz, significances log10 p-values of the comb test (:class:`~bearing_ros.analysis.lines.
LineField`).

The shaft comb is ``fr * 1..SHAFT_HARMONICS`` in the raw power spectrum (the window's ``rfft``,
mains masked) over ``1 +/- speed_search`` of the stated speed. It is rejected when a comb at 1/2,
1/3 or 1/4 of it stands out (then the shaft is there). Not found, a wide search over 0.25-4x
(less the stated range, and less the factors near a race fault's order, whose impacts show in the
raw spectrum as a comb too) gives the lowest factor whose comb stands out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .diagnostics_config import DiagnosticsConfig
from .lines import LineField, mains_bins, normalised

SHAFT_HARMONICS = 8
"""Shaft harmonics in the shaft comb (design; the comb is rejected without its odd lines)."""

RAW_REFERENCE_HZ = 1500.0
"""The raw spectrum's line population reaches at least this, Hz."""

WIDE_PIECES = ((0.25, 0.4), (0.4, 0.64), (0.64, None), (None, 1.6), (1.6, 2.56), (2.56, 4.0))
"""The wide search's ranges of speed factors (``None``: the edge of the stated search, widened
by the family slip)."""


@dataclass(frozen=True)
class Shaft:
    """The shaft speed found in a window.

    Attributes:
        found: a shaft comb stands out near the stated speed.
        speed: its factor on the stated speed (1 when not found).
        log10_p: significance of the best comb near the stated speed.
        wide_factor: the lowest factor of the wide search whose comb stands out (NaN: none
            searched or none found).
        wide_log10_p: its significance (0: none).
    """

    found: bool
    speed: float
    log10_p: float
    wide_factor: float = math.nan
    wide_log10_p: float = 0.0


KNOWN = Shaft(True, 1.0, -math.inf)
"""The shaft of a window with a speed channel: known, no search."""


def find_shaft(raw_power: np.ndarray, df: float, rpm: float, config: DiagnosticsConfig,
               fault_orders: tuple[float, ...] = (), wide: bool = True) -> Shaft:
    """The shaft comb in ``raw_power`` (``|rfft|^2``, bin ``df`` Hz) near the stated ``rpm``;
    with ``wide`` and not found, also the wide search (see the module docstring) leaving out
    the factors within the search of ``fault_orders`` (BPFO / fr, BPFI / fr), half and twice."""
    fr = rpm / 60.0
    la = math.log10(config.alpha)
    mult = np.arange(1, SHAFT_HARMONICS + 1, dtype=float)
    top_hz = (SHAFT_HARMONICS + 1) * fr * (1 + config.speed_search)
    n = min(raw_power.size, int(max(4.2 * top_hz, RAW_REFERENCE_HZ) / df) + 2)
    q = normalised(raw_power[:n], max(15, int(0.25 * fr / df)))
    masked = mains_bins(n, df, tuple(config.mains_hz), config.mains_tolerance)
    near = LineField(q, df, 0.5 * fr, max(top_hz, RAW_REFERENCE_HZ), masked)
    c = near.comb("shaft", mult, fr, 1 - config.speed_search, 1 + config.speed_search,
                  odd_tail=0.01)[0]
    found = c.log10_p <= la
    sub = math.nan
    if found:  # a comb at k times the shaft rate has every k-th shaft line: look below it
        for k in (2, 3, 4):
            between = np.array([h for h in range(1, k * SHAFT_HARMONICS + 1) if h % k]
                               [:SHAFT_HARMONICS], dtype=float)
            cs = near.comb("sub", between, fr * c.speed / k, 1.0, 1.0)[0]
            if cs.log10_tail <= la:
                sub, found = c.speed / k, False
                break
    if found or not wide:
        return Shaft(found, c.speed if found else 1.0, c.log10_p)
    reach = config.speed_search + config.family_slip
    forbid = tuple((k * m * (1 - reach - 0.02), k * m * (1 + reach + 0.02))
                   for m in fault_orders for k in (0.5, 1, 2))
    best = (0.0, math.nan)
    for lo, hi in WIDE_PIECES:
        lo = 1 + reach if lo is None else lo
        hi = 1 - reach if hi is None else hi
        field = LineField(q, df, 0.5 * fr * lo, (n - 2) * df, masked)
        cw = field.comb("shaft", mult, fr, lo, hi, odd_tail=0.01, forbid=forbid)[0]
        lp = cw.log10_p + math.log10(len(WIDE_PIECES))
        # the lowest factor whose comb stands out is the fundamental
        if lp <= la and not (math.isfinite(best[1]) and best[0] <= la):
            best = (lp, cw.speed)
        elif not math.isfinite(best[1]) and lp < best[0]:
            best = (lp, cw.speed)
    if math.isfinite(sub) and not (best[0] <= la and best[1] < sub * 1.02):
        best = (c.log10_p, sub)
    return Shaft(False, 1.0, c.log10_p, best[1], best[0])
