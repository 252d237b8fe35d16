"""The fault decision: from the evidence of a window (:class:`~bearing_ros.analysis.evidence.
Evidence`) to none / outer / inner / ball / unknown (:func:`decide`), and the check of the stated
inputs against the signal (:func:`input_check`).

Pure Python. Significances are log10 p-values, depths dimensionless, confidences in 0-1. The
rules, in order (constants: :class:`~bearing_ros.analysis.diagnostics_config.DiagnosticsConfig`,
their origins there):

1. Inputs the signal contradicts (:func:`input_check`): ``unknown``, with the reason.
2. A family *stands out* when its comb's p-value (alignment null, Bonferroni over the speeds,
   bands and families searched) is at most ``alpha``. None does: ``none``.
3. A family that stands out *carries impacts* when its fundamental group's impact depth reaches
   ``impact_depth`` (the cage comb counts for ``ball``: the cage carries the defective ball). No
   impact family: ``none``, the families that stand out without impacts named in the summary
   (ball-pass modulation, slight wear, the other bearing: CWRU 97's BPFI comb at log10 p -8.7,
   depth 0.11).
4. Impact families of one fault: that fault. Of several: the one whose impacts are
   ``depth_ratio`` times deeper than every other's; else the one ``dominance_decades`` more
   significant; else ``unknown`` (lines stand out but do not tell which fault).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .diagnostics_config import DiagnosticsConfig
from .evidence import Evidence, FamilyEvidence
from .lines import FAMILY_CALL

FAULTS: tuple[str, ...] = ("none", "outer", "inner", "ball", "unknown")
"""Values of the fault decision."""
FAULT_CALLS: tuple[str, ...] = ("outer", "inner", "ball")
"""The values that name a fault (a false alarm on a healthy bearing)."""
RIGHT_CALL: dict[str, str] = {"normal": "none", "outer": "outer", "inner": "inner", "ball": "ball"}
"""The right call on a record of each condition (:data:`~bearing_ros.physics.model.CONDITIONS`):
what the benchmarks count right."""

FAULT_FAMILY = {"outer": "bpfo", "inner": "bpfi", "ball": "bsf2"}
"""The named envelope line of each fault's family (a ball defect strikes both races: 2 BSF)."""

CONTRADICTION_MARGIN = 0.02
"""A wide shaft comb within ``speed_search + family_slip`` plus this of a race fault's order (or
half, or twice it) is that fault's comb, not a shaft (outer-race impacts show in the raw
spectrum)."""

INPUTS_OK, SPEED_NOT_MEASURED, CONTRADICTED = "ok", "speed not measured", "contradicted"
"""The input check's verdicts (the contradicted one carries its reason after a colon)."""


@dataclass(frozen=True)
class FaultDecision:
    """The fault call.

    Attributes:
        fault: one of :data:`FAULTS`.
        confidence: 0-1: for a call ``1 - p / alpha`` of its comb; for ``none`` how clearly no
            family stands out (``1 / (1 + alpha / p)``) or, where some do, how far their impact
            depth stays below ``impact_depth`` (``1 - depth / impact_depth``); 0.5 for an
            ``unknown`` between faults, 0 for contradicted inputs.
        scores: ``-log10 p`` of each family's comb (outer, inner, ball, cage).
        family: the family a fault call rests on, or an ``unknown`` leans to ("" for ``none``:
            the summary names the families that stand out without impacts).
        speed_factor: the shaft speed used over the stated one (1: not measured).
        speed_measured: the shaft lines gave it.
        inputs: ``ok``, ``speed not measured``, or ``contradicted: <reason>``.
        summary: each family's log10 p and impact depth.
    """

    fault: str
    confidence: float
    scores: dict[str, float] = field(default_factory=dict)
    family: str = ""
    speed_factor: float = 1.0
    speed_measured: bool = False
    inputs: str = INPUTS_OK
    summary: str = ""

    @property
    def contradicted(self) -> bool:
        """The signal contradicts the stated sample rate or speed (no clearance is given)."""
        return self.inputs.startswith(CONTRADICTED)


def decide(ev: Evidence, config: DiagnosticsConfig = DiagnosticsConfig()) -> FaultDecision:
    """The fault from the evidence (rules: see the module docstring)."""
    la = math.log10(config.alpha)
    fams = ev.families
    stand = {f: e for f, e in fams.items() if e.log10_p <= la}
    inputs = input_check(ev, config)
    summary = ", ".join(f"{f} {e.log10_p:.1f}/{e.best_depth:.2f}" for f, e in fams.items())
    base = dict(scores={f: -e.log10_p for f, e in fams.items()},
                speed_factor=ev.speed(config.alpha), speed_measured=ev.shaft.found,
                inputs=inputs, summary=summary)
    if inputs.startswith(CONTRADICTED):
        return FaultDecision("unknown", 0.0, **base)
    if not stand:
        best = min(e.log10_p for e in fams.values())
        return FaultDecision("none", 1.0 / (1.0 + 10 ** (la - best)), **base)
    impact = {f: e for f, e in stand.items() if e.best_depth >= config.impact_depth}
    if impact:
        best = pick(impact, config)
        if best:
            conf = 1.0 - 10 ** (impact[best].log10_p - la)
            return FaultDecision(FAMILY_CALL[best], conf, family=best, **base)
        lean = min(impact, key=lambda f: impact[f].log10_p)
        return FaultDecision("unknown", 0.5, family=lean, **base)
    lean = min(stand, key=lambda f: stand[f].log10_p)
    base["summary"] += f" ({lean} lines without impacts)"
    deepest = max(e.best_depth for e in stand.values())
    return FaultDecision("none", max(0.0, 1.0 - deepest / max(config.impact_depth, 1e-12)),
                         **base)


def pick(impact: dict[str, FamilyEvidence], config: DiagnosticsConfig) -> str:
    """The impact family that dominates the others ("" when none does): by depth
    (``depth_ratio``), else by significance (``dominance_decades``). Families of one fault (ball,
    cage) do not compete: each fault is represented by its most significant family."""
    best: dict[str, str] = {}
    for f, e in impact.items():
        call = FAMILY_CALL[f]
        if call not in best or e.log10_p < impact[best[call]].log10_p:
            best[call] = f
    if len(best) == 1:
        return next(iter(best.values()))
    depth = {c: max(impact[f].best_depth for f in impact if FAMILY_CALL[f] == c) for c in best}
    by_p = sorted(best, key=lambda c: impact[best[c]].log10_p)
    by_d = sorted(best, key=lambda c: -depth[c])
    if depth[by_d[0]] >= config.depth_ratio * depth[by_d[1]]:
        return best[by_d[0]]
    if impact[best[by_p[1]]].log10_p - impact[best[by_p[0]]].log10_p >= config.dominance_decades:
        return best[by_p[0]]
    return ""


def input_check(ev: Evidence, config: DiagnosticsConfig = DiagnosticsConfig()) -> str:
    """``ok`` (the shaft lines are near the stated speed); ``speed not measured`` (they are not,
    and nothing says the inputs are wrong); or ``contradicted: ...``: no shaft comb near the
    stated speed, one at another factor F of it that is no race fault's comb, and the fault
    families fit F at least as well as the stated speed (or nothing fits the stated speed). A
    wrong sample rate scales every frequency; a wrong speed moves the shaft and the lines."""
    sh = ev.shaft
    if sh.found:
        return INPUTS_OK
    la = math.log10(config.alpha)
    if ev.elsewhere is None or sh.wide_log10_p > la:
        return SPEED_NOT_MEASURED
    nom = ev.nominal
    reach = config.speed_search + config.family_slip + CONTRADICTION_MARGIN
    if any(abs(sh.wide_factor / (k * f / nom.fr_hz) - 1) <= reach
           for f in (nom.bpfo_hz, nom.bpfi_hz) for k in (0.5, 1, 2)):
        return SPEED_NOT_MEASURED
    here = min(e.log10_p for e in ev.families.values())
    there = min(e.log10_p for e in ev.elsewhere.values())
    if here <= la and there >= here:
        return SPEED_NOT_MEASURED
    fit = [f for f, e in ev.elsewhere.items() if e.log10_p <= la]
    what = f"; {', '.join(fit)} lines fit that speed" if fit else ""
    return (f"{CONTRADICTED}: no shaft line at the stated speed, the signal's shaft lines sit "
            f"at {sh.wide_factor:.3g}x it{what} (check the sample rate and the speed)")
