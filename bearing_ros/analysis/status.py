"""What the stream monitor gives out: an update per judged window, the events of a call, a status
at any time.

Pure Python, no ROS. An :class:`Update` is one judged window (the report, the published level,
the facts and counters it was judged with); :class:`Events` what one call of the monitor gave
(its updates, notices and changes); a :class:`Status` what the monitor says now (the last
update's level, or :data:`STALE` with the reason). Both give their values as text, as a
``diagnostic_msgs/KeyValue`` list carries them; :func:`status_name` is the status's name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .estimator import HealthReport
from .stream_facts import StreamFacts

STATUS_TASK = "bearing health"
"""The status's task name; the full name is ``<node>: bearing health`` as diagnostic_updater
writes it (with ``use_fqn``: the node's fully qualified name, e.g. ``/pair3/monitor``)."""
STALE = "STALE"

COUNTERS: tuple[str, ...] = ("chunks", "updates", "dropped_samples", "dropped_chunks",
                             "reordered_chunks", "duplicate_chunks", "malformed_chunks",
                             "nonfinite_chunks", "oversized_chunks", "malformed_speed_chunks",
                             "malformed_meta", "stream_starts")
"""The counters every status carries: chunks received (well-formed), updates published, samples
that never came and the chunks they were sent in, chunks that came late (after a later one),
chunks received again, chunks whose layout or values are broken, chunks with NaN/inf, chunks
refused as longer than ``max_chunk_s``, speed chunks that could not be used, metadata messages
that could not be used, stream starts (a source run begun). The chunks the source sent add up
(:mod:`~bearing_ros.analysis.chunk_order`): ``chunks + malformed_chunks + nonfinite_chunks +
dropped_chunks``."""
REFUSED_COUNTERS: tuple[str, ...] = ("malformed_chunks", "nonfinite_chunks", "oversized_chunks")
"""The counters of the vibration chunks refused."""


def status_name(node_name: str) -> str:
    """The status name of a monitor node (its fully qualified name, e.g. ``/monitor``)."""
    return f"{node_name}: {STATUS_TASK}"


def _text(value: float | int) -> str:
    if isinstance(value, int):
        return str(value)
    return repr(float(value)) if math.isfinite(value) else "nan"


@dataclass(frozen=True)
class Update:
    """One judged window.

    Attributes:
        report: the estimator's report of the window (its ``health`` is the window's own).
        level: the published level after hysteresis (OK / WARN / ERROR).
        note: why ``level`` differs from the window's own (``""`` when it does not).
        message: one line for a status message.
        start_sample, end_sample: the window, stream sample indices (end exclusive).
        sequence: sequence number of the chunk that completed the window.
        stamp_ns: the stamp that chunk was handed in with (e.g. its publication time).
        facts: the operating facts the window was judged with.
        counters: the counters when the window was judged.
        baseline: the baseline the window was judged against, one line (``""``: none).
    """

    report: HealthReport
    level: str
    note: str
    message: str
    start_sample: int
    end_sample: int
    sequence: int
    stamp_ns: int
    facts: StreamFacts
    counters: dict[str, int]
    baseline: str = ""

    def text_values(self) -> dict[str, str]:
        return {"fault": self.report.fault, "iso_class": self.report.iso_class,
                "health": self.level,
                "health_window": self.report.health, "line_fault": self.report.line_fault,
                "bearing": self.facts.bearing.name, "baseline": self.baseline,
                "inputs": self.report.inputs}

    def numeric_values(self) -> dict[str, float]:
        r, f = self.report, self.facts
        out = {"fault_confidence": r.fault_confidence, "clearance_um": r.clearance_um,
               "clearance_um_low": r.clearance_um_low, "clearance_um_high": r.clearance_um_high,
               "model_fit": r.model_fit, "spall_width_mm": r.spall_width_mm,
               "spall_width_mm_low": r.spall_width_mm_low,
               "spall_width_mm_high": r.spall_width_mm_high}
        out.update(r.features)
        out.update({"start_sample": float(self.start_sample), "end_sample": float(self.end_sample),
                    "sequence": float(self.sequence), "fs_hz": f.fs_hz, "rpm": f.rpm,
                    "load_n": f.load_n, "noise_rms": f.noise_rms,
                    "defect_width_mm": f.defect_width_mm, "defect_depth_mm": f.defect_depth_mm})
        out.update({k: float(v) for k, v in self.counters.items()})
        return out

    def values(self) -> dict[str, str]:
        """Everything the status carries, as text (numbers exactly: ``repr``)."""
        out = self.text_values()
        out.update({k: _text(v) for k, v in self.numeric_values().items()})
        return out


@dataclass(frozen=True)
class Status:
    """What the monitor says now.

    Attributes:
        level: OK / WARN / ERROR from the last update, or STALE.
        message: one line.
        values: key/value pairs (text).
        key: what kind of status it is (the level and, when STALE, the reason's kind): a
            publisher sends a status at once when the key changes.
        update: the update a status of that level repeats (None when STALE): a publisher
            that publishes every update itself sends no repeat of one it has not published yet.
    """

    level: str
    message: str
    values: dict[str, str]
    key: tuple[str, str]
    update: Update | None = None


@dataclass
class Events:
    """What one call of :class:`~bearing_ros.analysis.stream_monitor.StreamMonitor` gave (see
    that module's docstring).

    Attributes:
        updates: the update of every window the call judged, in order.
        notices: one line per trouble: the first of each kind (then only counted), every
            baseline refused (the caller logs a warning).
        changes: one line per change asked for and made, a baseline set (the caller logs
            information).
        baseline_taken: whether the last baseline mark the call judged was taken (None: it
            judged none): a node puts its ``baseline`` parameter back when it was refused.
    """

    updates: list[Update] = field(default_factory=list)
    notices: list[str] = field(default_factory=list)
    changes: list[str] = field(default_factory=list)
    baseline_taken: bool | None = None

    def __iadd__(self, other: Events) -> Events:
        """Append the events of a later call (e.g. to collect those of a whole log)."""
        self.updates += other.updates
        self.notices += other.notices
        self.changes += other.changes
        if other.baseline_taken is not None:
            self.baseline_taken = other.baseline_taken
        return self


def clearance_text(report: HealthReport, before_class: str = " ") -> str:
    """``clearance 20.3 um [12.1, 28.0] CN`` (``before_class`` before the ISO class), or ``no
    clearance estimate`` (never a NaN)."""
    if not math.isfinite(report.clearance_um):
        return "no clearance estimate"
    return (f"clearance {report.clearance_um:.1f} um [{report.clearance_um_low:.1f}, "
            f"{report.clearance_um_high:.1f}]{before_class}{report.iso_class}")


def summary(level: str, report: HealthReport, note: str) -> str:
    """One line: the level, the fault, the clearance, the reasons."""
    reasons = ([note] if note else []) + list(report.reasons)
    return (f"{level}: fault {report.fault} ({report.fault_confidence:.2f}), "
            f"{clearance_text(report)}"
            + (f"; {'; '.join(reasons)}" if reasons else ""))
