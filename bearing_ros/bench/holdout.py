"""Leave one rig out (``bearing-ros bench-real --holdout``): the constants of
:class:`~bearing_ros.analysis.diagnostics_config.DiagnosticsConfig` that were chosen on real
records, chosen again on the records of every rig but one and applied to that one.

The constants (:data:`GRID`): ``bands`` (kurtogram cells searched), ``impact_depth`` (the depth
that counts as impacts) and ``depth_ratio`` (how much deeper one fault must be to win); the
others are conventions or closed forms (their origins: the class's docstring). For each record
(its faulted bearing's sensor, at the stated speed) the evidence is computed once per ``bands``
value (:func:`~bearing_ros.analysis.diagnostics.analyze`) and decided
(:func:`~bearing_ros.analysis.decision.decide`) at every other pair. On the training rigs the
constants with the most records right win; of equals, the nearest the defaults (in grid steps).
The held-out rig is then judged with them and with the defaults.
"""

from __future__ import annotations

import itertools
from dataclasses import replace
from typing import Sequence

from ..analysis.decision import RIGHT_CALL, decide
from ..analysis.diagnostics import analyze
from ..analysis.diagnostics_config import DiagnosticsConfig
from ..io.labelled import LabelledRecord
from .real import process_map

GRID: dict[str, tuple[float, ...]] = {
    "bands": (1, 3, 6),
    "impact_depth": (0.3, 0.4, 0.5, 0.6, 0.8),
    "depth_ratio": (1.25, 1.5, 2.0, 3.0),
}
"""The values tried for each constant chosen on real records (the defaults among them)."""

Setting = tuple[float, ...]
"""One value of each constant of :data:`GRID`, in its order."""


def settings() -> list[Setting]:
    """Every combination of :data:`GRID`."""
    return list(itertools.product(*GRID.values()))


def config_of(setting: Setting) -> DiagnosticsConfig:
    """The default config with ``setting``'s constants."""
    values = dict(zip(GRID, setting))
    return replace(DiagnosticsConfig(), bands=int(values["bands"]),
                   impact_depth=values["impact_depth"], depth_ratio=values["depth_ratio"])


def calls(record: LabelledRecord) -> dict[Setting, str]:
    """``record``'s call at its stated speed under every setting."""
    x = record.samples()
    out = {}
    for bands in GRID["bands"]:
        ev = analyze(x, record.fs_hz, record.bearing, record.rpm,
                     replace(DiagnosticsConfig(), bands=int(bands))).evidence
        for setting in settings():
            if setting[0] == bands:
                out[setting] = decide(ev, config_of(setting)).fault
    return out


def _distance(setting: Setting) -> int:
    default = DiagnosticsConfig()
    return sum(abs(values.index(v) - values.index(getattr(default, name)))
               for (name, values), v in zip(GRID.items(), setting))


def choose(records: Sequence[tuple[LabelledRecord, dict[Setting, str]]]) -> Setting:
    """The setting with the most of ``records`` right; of equals, the nearest the defaults."""
    return max(settings(), key=lambda s: (sum(c[s] == RIGHT_CALL[r.condition] for r, c in records),
                                          -_distance(s)))


def holdout(records: Sequence[LabelledRecord], workers: int = 1) -> list[dict]:
    """Per rig (``LabelledRecord.rig``) held out: the constants chosen on the others, and the
    held-out rig's records right with them and with the defaults, per condition. Only
    ``target`` records count."""
    targets = [r for r in records if r.role == "target"]
    judged = list(zip(targets, process_map(calls, targets, workers)))
    default = tuple(getattr(DiagnosticsConfig(), name) for name in GRID)
    out = []
    for rig in sorted({r.rig for r in targets}):
        train = [(r, c) for r, c in judged if r.rig != rig]
        test = [(r, c) for r, c in judged if r.rig == rig]
        if not train:
            continue
        chosen = choose(train)
        rows = {}
        for condition in RIGHT_CALL:
            these = [(r, c) for r, c in test if r.condition == condition]
            if these:
                rows[condition] = {
                    "n": len(these),
                    "right_chosen": sum(c[chosen] == RIGHT_CALL[condition] for _, c in these),
                    "right_default": sum(c[default] == RIGHT_CALL[condition] for _, c in these)}
        out.append({"held_out": rig, "trained_on": sorted({r.rig for r, _ in train}),
                    "chosen": dict(zip(GRID, chosen)),
                    "train_right_chosen": sum(c[chosen] == RIGHT_CALL[r.condition]
                                              for r, c in train),
                    "train_right_default": sum(c[default] == RIGHT_CALL[r.condition]
                                               for r, c in train),
                    "train_n": len(train), "conditions": rows})
    return out


def holdout_text(rows: Sequence[dict]) -> list[str]:
    """The holdout's rows as text lines."""
    lines = []
    for h in rows:
        chosen = ", ".join(f"{k} {v:g}" for k, v in h["chosen"].items())
        lines.append(f"held out {h['held_out']}: chosen on {'+'.join(h['trained_on'])} "
                     f"({h['train_right_chosen']}/{h['train_n']} right there, defaults "
                     f"{h['train_right_default']}): {chosen}")
        for condition, c in h["conditions"].items():
            lines.append(f"  {condition:<7} {c['right_chosen']:>3}/{c['n']:<3} right with them, "
                         f"{c['right_default']:>3}/{c['n']:<3} with the defaults")
    return lines
