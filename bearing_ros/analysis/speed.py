"""The shaft speed from the envelope lines, and every line at that speed: :func:`fault_lines`.

Pure NumPy. Speeds are factors (measured over nominal shaft speed, dimensionless), frequencies
in Hz, evidence in log units of the lines' ratios.

The lines are first searched within +/- ``tolerance`` (1.5 %) of nominal
(:func:`~bearing_ros.analysis.lines.first_pass`), the shaft speed is refined from the lines that
stand out (:func:`speed_candidates`: the candidate at which a fault family's evidence,
:class:`~bearing_ros.analysis.decision.Evidence`, is strongest), and the lines are searched again
within +/- ``fine_tolerance`` of the refined positions (:func:`~bearing_ros.analysis.lines.
lines_at`).
"""

from __future__ import annotations

import math
from typing import Iterable, Mapping, Sequence

import numpy as np

from ..physics.bearing import FaultFrequencies
from .decision import FAULT_FUNDAMENTALS, Evidence
from .diagnostics_config import DiagnosticsConfig
from .lines import Line, first_pass, line_search, lines_at, nominal_lines
from .spectra import Spectrum

SPEED_AGREEMENT = 0.003
"""Relative difference below which two speed factors are the same speed."""


def speed_candidates(lines: Iterable[Line], nominal: Mapping[str, float], min_ratio: float,
                     agreement: float = SPEED_AGREEMENT, most: int = 3) -> list[float]:
    """Speed factors (measured / nominal shaft speed) the lines that stand out propose, the
    best supported first (at most ``most``; ``[1.0]`` when no line stands out).

    Each line with ``ratio >= min_ratio`` proposes ``freq / nominal``, weighted by
    ``log(ratio)``; each proposal's cluster (the proposals within ``agreement``, relative) gives
    its weighted mean, ranked by the cluster's total weight.
    """
    props = [(ln.freq_hz / nominal[ln.name], math.log(ln.ratio)) for ln in lines
             if ln.ratio >= min_ratio and nominal.get(ln.name, 0) > 0]
    if not props:
        return [1.0]
    s = np.array([p[0] for p in props])
    w = np.array([p[1] for p in props])
    near = np.abs(s[:, None] - s[None, :]) <= agreement * s[:, None]
    support = (near * w[None, :]).sum(axis=1)
    out: list[float] = []
    for i in np.argsort(-support, kind="stable"):
        members = near[i]
        centre = float((s[members] * w[members]).sum() / w[members].sum())
        if all(abs(centre - c) > agreement * c for c in out):
            out.append(centre)
    return out[:most]


PROPOSING = ("bpfo", "bpfo2", "bpfi", "bpfi2", "bsf2")
"""The lines whose positions propose the speed: each fault family's identifying line and its
second harmonic. Not 1x BSF: on the 6206 it lies 1.2 % from BPFI - 3 fr, a strong inner-race
sideband that pulled the speed 1 % off in 1 s windows of inner-race records."""

SPEED_TIE = 0.05
"""How much more evidence (log units) a later speed candidate needs to replace an earlier one:
a near tie (the same peaks found) goes to the better supported proposal, the nominal speed
(last) wins only when it is clearly better."""


def fault_lines(ses: Spectrum, freqs: FaultFrequencies,
                config: DiagnosticsConfig = DiagnosticsConfig(), *,
                refine: bool = True, first: Sequence[Line] | None = None
                ) -> tuple[dict[str, Line], float]:
    """Every line of :func:`~bearing_ros.analysis.lines.line_names` in an envelope spectrum, and
    the refined speed factor.

    The speed factor multiplies the nominal shaft frequency to give the measured one: of the
    :func:`speed_candidates` the first pass proposes and the nominal speed, the one at which a
    fault family's evidence (:meth:`~bearing_ros.analysis.decision.Evidence.line_score`: its
    fundamental and its best confirming line) is strongest. One line can propose a wrong speed
    where it sits on another family's harmonic or sideband (on the 6206 at 900 rpm BPFI - 3 fr
    lies 1.2 % from BSF, on the 6205 2 BPFI 0.4 % from 3 BPFO); a family's fundamental with its
    confirming lines rarely can. With ``refine`` False (the speed was measured: a speed channel)
    it is 1 and the lines are searched within ``fine_tolerance`` of the nominal positions.
    ``first``: the :func:`~bearing_ros.analysis.lines.first_pass` of ``ses``, when the caller
    made it already.
    """
    search = line_search(ses, freqs, config)
    nominal = nominal_lines(freqs)
    candidates = [1.0]
    if refine:  # the first pass only proposes speeds
        if first is None:
            first = first_pass(ses, freqs, config, search)
        proposing = [ln for ln in first if ln.name in PROPOSING]
        candidates = speed_candidates(proposing, nominal, config.detect_ratio)
    if all(abs(c - 1.0) > SPEED_AGREEMENT for c in candidates):  # the nominal speed too
        candidates.append(1.0)
    best = None
    for speed in candidates:
        lines = lines_at(search, freqs, nominal, speed, config)
        if len(candidates) == 1:
            return lines, speed
        tests = Evidence(lines, config, skip=("ftf",))
        evidence = max(tests.line_score(fault) for fault in FAULT_FUNDAMENTALS)
        if best is None or evidence > best[0] + SPEED_TIE:
            best = (evidence, lines, speed)
    return best[1], best[2]
