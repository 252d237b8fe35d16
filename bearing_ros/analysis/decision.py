"""The fault decision: each fault family's evidence in the envelope lines, and the call.

Pure Python on :class:`~bearing_ros.analysis.lines.Line` values. Evidence and margins are in log
units of the lines' ratios (dimensionless), confidences in 0-1.

:func:`decide_fault` calls none / outer / inner / ball / unknown with a confidence, from each
family's fundamental (its ratio to the background and its depth, the share of the band's power it
carries: :func:`detection`, :func:`family_depth`) and its confirming lines (a line on a harmonic
or a sideband of a stronger family counts for that family only: :meth:`Evidence.explained`).
:class:`Evidence` is also what the speed refinement weighs
(:func:`~bearing_ros.analysis.speed.fault_lines`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

from .diagnostics_config import DiagnosticsConfig
from .lines import SIDEBANDS, Line

FAULTS: tuple[str, ...] = ("none", "outer", "inner", "ball", "unknown")
"""Values of the fault decision."""

FAULT_FAMILY = {"outer": "bpfo", "inner": "bpfi", "ball": "bsf2"}
"""The envelope line whose family identifies each fault (a ball defect strikes both races:
2 BSF)."""

FAULT_FUNDAMENTALS = {"outer": ("bpfo",), "inner": ("bpfi",), "ball": ("bsf2", "bsf", "ftf")}
"""The lines that can carry each fault's evidence; the strongest counts (:func:`fundamental`).
A ball defect strikes the outer and the inner race once each per ball revolution: 2 BSF when the
two strikes reach the sensor alike, 1x BSF (with 2 BSF its harmonic) when one path dominates;
and the cage carries the defective ball through the load zone once per revolution of the cage,
so its strikes come in bursts at FTF, whose line can be the strongest of all (the model's ball
records: FTF at depth 1.8, against at most 0.24 in its race and healthy records and in CWRU's)."""

FAULT_SUPPORT = {"outer": ("bpfo2",), "inner": ("bpfi2", "bpfi_sbl", "bpfi_sbu"),
                 "ball": ("bsf", "bsf2", "bsf2_sbl", "bsf2_sbu", "ftf2")}
"""Lines that confirm each fault (other than its :func:`fundamental`): second harmonic, inner-race
fr sidebands, ball 1x / 2x BSF, the cage (FTF) sidebands of 2 BSF and the cage's 2nd harmonic."""

HARMONICS_EXPLAINED = 4
"""A confirming line on one of the first this-many harmonics of a stronger family's fundamental
belongs to that family (e.g. 3 BPFO and 2 BPFI lie 0.4-0.7 % apart on the 6205 and 6206)."""

SIDEBANDS_EXPLAINED = {"outer": ("fr", 0), "inner": ("fr", 3), "ball": ("ftf", 2)}
"""Each family's modulation and how many of its sideband orders, on each side of every harmonic,
belong to that family: an inner-race spall turns with the shaft (BPFI -/+ k fr; on the 6206 at
900 rpm BPFI - 3 fr lies 1.2 % from BSF), a ball defect is carried by the cage (2 BSF -/+ k FTF)."""


def detection(line: Line, config: DiagnosticsConfig, depth: float | None = None) -> float:
    """How far a line clears detection, log units: the smaller of ``log(ratio / R_d)`` and
    ``log(depth / detect_depth)`` (positive: seen; ``depth``: instead of the line's own, e.g.
    :func:`family_depth`). Which of two lines *stands higher* is told by this margin."""
    depth = line.depth if depth is None else depth
    margin = math.log(max(line.ratio, 1e-300) / config.detect_ratio)
    if config.detect_depth > 0 and math.isfinite(depth):
        margin = min(margin, math.log(max(depth, 1e-300) / config.detect_depth))
    return margin


def family_depth(lines: Mapping[str, Line], name: str) -> float:
    """The depth of a line with its modulation sidebands
    (:data:`~bearing_ros.analysis.lines.SIDEBANDS`: BPFI -/+ fr around BPFI, 2 BSF -/+ FTF around
    2 BSF): the root sum square of their depths, the share of the band's power the modulated
    impacts carry (the modulation moves power from the line into its sidebands). Other lines:
    their own depth."""
    depths = [lines[name].depth] + [lines[sb].depth for sb, carrier, _, _ in SIDEBANDS
                                     if carrier == name and sb in lines]
    return math.sqrt(sum(d * d for d in depths)) if all(map(math.isfinite, depths)) \
        else lines[name].depth


class Evidence:
    """The family tests of one set of lines, each line's :func:`detection` computed once (the
    decision asks for them many times), a carrier's with its sidebands (:func:`family_depth`).
    ``skip``: fundamentals not to use (the speed search leaves out the cage line: at its low
    frequency the search finds it over a wide range of speeds, so it cannot tell them apart)."""

    def __init__(self, lines: Mapping[str, Line], config: DiagnosticsConfig,
                 skip: tuple[str, ...] = ()) -> None:
        self.lines, self.config = lines, config
        self.fundamentals = {f: tuple(n for n in names if n not in skip)
                             for f, names in FAULT_FUNDAMENTALS.items()}
        self.margin = {name: detection(line, config, family_depth(lines, name))
                       for name, line in lines.items()}
        self.strength = {f: max(self.margin[n] for n in names)
                         for f, names in self.fundamentals.items()}
        self._fundamental: dict[str, Line | None] = {}

    def explained(self, line: Line, fault: str, above: float) -> bool:
        """Whether ``line`` belongs to another family than ``fault`` whose strongest
        fundamental is seen and stands higher than ``above`` (a :func:`detection` margin): it
        sits (within ``fine_tolerance``, at least the line's bin) on a harmonic ``k f1`` or a
        sideband ``k f1 -/+ j f_m`` of it (:data:`HARMONICS_EXPLAINED`,
        :data:`SIDEBANDS_EXPLAINED`), or, for the ball family, where it was searched
        (``expected_hz``) is a harmonic of the cage frequency (the comb of the cage's bursts;
        BPFO is its N_b-th)."""
        lines, config = self.lines, self.config
        cage = lines["ftf"].expected_hz
        tolerance = max(config.fine_tolerance * line.freq_hz, line.bin_hz)
        for other in self.fundamentals:
            if other == fault or self.strength[other] <= max(above, 0):
                continue
            if other == "ball" and cage > 0 and line.expected_hz > 0.5 * cage and \
                    abs(line.expected_hz - cage * round(line.expected_hz / cage)) <= tolerance:
                return True  # (kinematically: BPFO = N_b FTF whatever the resolution)
            carrier = lines[FAULT_FAMILY[other]]  # where found if it stands out, else where due
            f1 = carrier.freq_hz if carrier.ratio >= config.confirm_ratio else carrier.expected_hz
            modulation, orders = SIDEBANDS_EXPLAINED[other]
            fm = lines[modulation].expected_hz
            for k in range(1, HARMONICS_EXPLAINED + 1):
                rest = line.freq_hz - k * f1  # the nearest sideband order j of harmonic k
                j = max(-orders, min(orders, round(rest / fm))) if fm > 0 else 0
                if abs(rest - j * fm) <= tolerance:
                    return True
        return False

    def fundamental(self, fault: str) -> Line | None:
        """The fault's fundamental that stands highest among those no other family explains
        (:meth:`explained`), None when there is none (module function :func:`fundamental`)."""
        if fault not in self._fundamental:
            own = [self.lines[n] for n in self.fundamentals[fault]
                   if not self.explained(self.lines[n], fault, self.margin[n])]
            self._fundamental[fault] = max(own, key=lambda ln: self.margin[ln.name]) \
                if own else None
        return self._fundamental[fault]

    def confirming_ratio(self, fault: str) -> float:
        """The best ratio among a fault's confirming lines, leaving out its fundamental and any
        line that another family whose fundamental stands higher explains
        (:meth:`explained`)."""
        own = self.fundamental(fault)
        if own is None:
            return 0.0
        above = self.margin[own.name]
        best = 0.0
        for name in FAULT_SUPPORT[fault]:
            line = self.lines[name]
            if name != own.name and not self.explained(line, fault, above):
                best = max(best, line.ratio)
        return best

    def line_score(self, fault: str) -> float:
        """Evidence for one fault: log of its fundamental's ratio (:func:`fundamental`), plus
        half the log of its best confirming line (:meth:`confirming_ratio`) when that passes
        ``confirm_ratio``."""
        own = self.fundamental(fault)
        if own is None:
            return 0.0
        r2 = self.confirming_ratio(fault)
        return math.log(max(own.ratio, 1.0)) + \
            (0.5 * math.log(r2) if r2 >= self.config.confirm_ratio else 0.0)


def fundamental(lines: Mapping[str, Line], fault: str,
                config: DiagnosticsConfig = DiagnosticsConfig()) -> Line | None:
    """The line of :data:`FAULT_FUNDAMENTALS` that stands highest (:func:`detection`) among
    those no other family explains (:meth:`Evidence.explained`); None when another family
    explains them all (the fault then has no evidence of its own)."""
    return Evidence(lines, config).fundamental(fault)


def _logistic(z: float) -> float:
    return 1.0 / (1.0 + math.exp(-max(min(z, 50.0), -50.0)))


@dataclass(frozen=True)
class FaultDecision:
    """The fault call.

    Attributes:
        fault: one of :data:`FAULTS`.
        confidence: 0-1, how clearly the lines support the call (for ``none``: how clearly no
            family stands out).
        scores: :meth:`Evidence.line_score` per fault.
    """

    fault: str
    confidence: float
    scores: dict[str, float]
    family: str = ""
    """The best-scoring fault whose fundamental is seen ("" when none is): for ``unknown`` the
    fault the lines lean to."""


def decide_fault(lines: Mapping[str, Line],
                 config: DiagnosticsConfig = DiagnosticsConfig()) -> FaultDecision:
    """The fault from the envelope lines against their background.

    Rules (``R_d`` = ``detect_ratio``, ``R_c`` = ``confirm_ratio``, ``D`` = ``dominance``):

    - A fault is *seen* when its fundamental (:func:`fundamental`: BPFO outer, BPFI inner, 2 BSF,
      1x BSF or FTF ball) reaches ``R_d`` times its background and, with its modulation
      sidebands (:func:`family_depth`), ``detect_depth`` times the envelope's mean
      (:func:`detection`). The depth is what tells impacts from modulation: a
      spall's impacts carry much of the demodulated band's power (measured depth 1.1-1.9: CWRU
      130 and 105, the model's spalls), while the ball-pass modulation that every loaded bearing
      shows, and that a long record lifts far above its background, carries little of it (CWRU
      118, a ball defect: a BPFO line 17 times its background at depth 0.22).
    - No family seen: ``none``.
    - The best-scoring seen family wins when its score beats every other family's by ``log D``
      and a confirming line (second harmonic, or a sideband: BPFI -/+ fr, 2 BSF -/+ FTF, or the
      other of 1x / 2x BSF; not one a stronger family explains) reaches ``R_c``; otherwise
      ``unknown`` (lines stand out but do not tell which fault). The ball family is weighed
      against the race families by the same scores and margin: a ball call needs its lines to
      beat the ball-pass lines of both races, and a race call the ball's.

    Confidence is a product of logistic terms in log-ratio units (scale 0.3, i.e. a factor of
    1.35): how far the fundamental clears detection, how far the score margin clears ``log D``,
    and how far the confirming line clears ``R_c``. For ``none`` it is how far the best
    fundamental stays below detection.
    """
    tests = Evidence(lines, config)
    scores = {f: tests.line_score(f) for f in FAULT_FUNDAMENTALS}
    own = {f: tests.fundamental(f) for f in FAULT_FUNDAMENTALS}
    margins = {f: -math.inf if ln is None else tests.margin[ln.name] for f, ln in own.items()}
    seen = [f for f, m in margins.items() if m >= 0]
    if not seen:
        top = max(margins.values())
        return FaultDecision("none", _logistic(-top / 0.3) if math.isfinite(top) else 1.0,
                             scores)
    best = max(seen, key=lambda f: scores[f])
    runner_up = max(s for f, s in scores.items() if f != best)
    margin = scores[best] - runner_up - math.log(config.dominance)
    confirm = tests.confirming_ratio(best)
    p_seen = _logistic(margins[best] / 0.3)
    p_margin = _logistic(margin / 0.3)
    p_confirm = _logistic((math.log(max(confirm, 1e-300)) - math.log(config.confirm_ratio)) / 0.3)
    if margin > 0 and confirm >= config.confirm_ratio:
        return FaultDecision(best, p_seen * p_margin * p_confirm, scores, best)
    return FaultDecision("unknown", p_seen * (1.0 - p_margin * p_confirm), scores, best)
