"""Sim-to-real: a reference classifier trained on a simulated dataset only, tested on every window
of real records (``bearing-ros bench-transfer``).

**Windows.** The real records are cut into windows as long as the simulated records (the spec's
``duration_s``; 1 s in the shipped specs), back to back from the start, the tail left out, so that
every feature is measured on the same length of signal on both sides.

**Rate.** Every window, simulated or real, is analysed at :data:`ANALYSIS_FS_HZ` (12 kHz, the
rate of CWRU's drive-end records and the one the CWRU rig was fitted at): a record at another rate
is first resampled to it (:func:`scipy.signal.resample_poly`, its anti-alias filter), so the
kurtogram's bands, the spectral centroid and the envelope lines cover the same frequencies
whatever the DAQ's rate. A record below it is refused.

**Features** (:data:`FEATURES`, :func:`window_features`): what the monitor computes on the
window (:func:`~bearing_ros.analysis.diagnostics.analyze` with the default settings, at the
stated speed, with the stated geometry), each independent of the signal's unit and scale, so
that neither a record in g nor one whose unit is not stated needs a calibration (the analysis
reads the same in any unit: :func:`~bearing_ros.analysis.spectra.squared_envelope_spectrum`):

- ``kurtosis``, ``crest_factor``: of the window;
- ``entropy``, ``centroid_hz``: spectral shape (0-2 kHz);
- ``log10_<line>_ratio``: every envelope line at the fault orders (fr, ftf, bsf, bpfo, bpfi, their
  second harmonics and the sidebands) over its local background, log10 (floored at 1e-3);
- ``score_<family>``: the monitor's comb evidence for outer, inner, ball and cage (-log10 of the
  alignment null's p, :class:`~bearing_ros.analysis.decision.FaultDecision`), capped at
  :data:`SCORE_CAP` (beyond it a comb is certain);
- ``called_<fault>``: the monitor's own fault call (1 where it calls outer, inner or ball, else
  0; :attr:`~bearing_ros.analysis.decision.FaultDecision.fault`), the rules that weigh those
  scores against each other, the speed and the impacts' depth.

The RMS, the peak and the demodulation band are left out: the first two carry the unit and the
gain, the last the rig's resonances, none the bearing's condition.

**Classifier** (:func:`reference_classifier`): a scikit-learn Pipeline, StandardScaler then a
RandomForestClassifier of :data:`TREES` trees with ``random_state`` :data:`RANDOM_STATE` and one
job, so the same dataset gives the same model and the same calls to the last digit. It needs the
``ml`` extra (``pip install -e '.[ml]'``). The forest is large because many real windows lie
near its decision boundary: measured on the CWRU spec's dataset, the CWRU accuracy of a
300-tree forest went 0.741-0.816 over ``random_state`` 0-9 (sd 0.03), of a 3000-tree forest
0.759-0.781 (sd 0.009), so a small forest's figure says more about its seed than the dataset.

The classifier is told what a user would tell it: the window's samples, the sample rate, the
stated shaft speed and the bearing's geometry (from the folder's ``manifest.csv``), nothing of
the label. No real record is read before the model is trained.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from ..analysis.decision import FAULT_CALLS
from ..analysis.diagnostics import analyze
from ..analysis.lines import line_names
from ..dataset.shard import speed_channel
from ..io.labelled import LabelledRecord, read_folder
from ..physics.bearing import Bearing
from ..physics.model import CONDITIONS

ANALYSIS_FS_HZ = 12000.0
"""The rate every window is analysed at, Hz (see the module)."""
SCORED = ("outer", "inner", "ball", "cage")
"""The comb families whose evidence is a feature."""
FEATURES: tuple[str, ...] = (("kurtosis", "crest_factor", "entropy", "centroid_hz")
                             + tuple(f"log10_{n}_ratio" for n in line_names())
                             + tuple(f"score_{f}" for f in SCORED)
                             + tuple(f"called_{f}" for f in FAULT_CALLS))
"""The features of a window, in column order."""
RATIO_FLOOR = 1e-3
SCORE_CAP = 30.0
TREES = 2000
RANDOM_STATE = 0
LABELS = CONDITIONS
"""The conditions a classifier calls (rows and columns of the tables)."""
SCORED_LABELS = ("normal", "outer", "inner")
"""The conditions the accuracy counts (ball is reported, with no target)."""


class TransferError(ValueError):
    """A benchmark that cannot run (one line): scikit-learn missing, a spec or folder that does
    not fit."""


def require_sklearn() -> None:
    """Raise a one-line error when scikit-learn is not installed.

    Raises:
        TransferError: naming the extra that installs it.
    """
    try:
        import sklearn  # noqa: F401
    except ImportError:
        raise TransferError("the reference classifier needs scikit-learn: pip install -e "
                           "'.[ml]' (or pip install scikit-learn)") from None


def reference_classifier() -> Any:
    """The reference classifier (see the module): an unfitted scikit-learn Pipeline."""
    require_sklearn()
    from sklearn.ensemble import RandomForestClassifier
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler

    return Pipeline([("scale", StandardScaler()),
                     ("forest", RandomForestClassifier(n_estimators=TREES, n_jobs=1,
                                                       random_state=RANDOM_STATE))])


def check_rate(fs_hz: float) -> None:
    """Refuse a sample rate the windows cannot be resampled from.

    Raises:
        TransferError: for a rate below :data:`ANALYSIS_FS_HZ` or not a whole number of Hz.
    """
    if fs_hz < ANALYSIS_FS_HZ or fs_hz != round(fs_hz):
        raise TransferError(f"sample rate {fs_hz:g} Hz: the classifier needs a whole number of "
                            f"Hz, at least {ANALYSIS_FS_HZ:g}")


def at_analysis_rate(x: np.ndarray, fs_hz: float) -> np.ndarray:
    """``x`` resampled from ``fs_hz`` to :data:`ANALYSIS_FS_HZ` (itself at that rate; see
    :func:`check_rate`)."""
    check_rate(fs_hz)
    ratio = Fraction(int(ANALYSIS_FS_HZ), int(fs_hz))
    if ratio == 1:
        return np.asarray(x, dtype=float)
    from scipy.signal import resample_poly

    return resample_poly(np.asarray(x, dtype=float), ratio.numerator, ratio.denominator)


def window_features(x: np.ndarray, bearing: Bearing, rpm: float,
                    shaft_hz: np.ndarray | None = None) -> np.ndarray:
    """The :data:`FEATURES` of one window at :data:`ANALYSIS_FS_HZ` (any unit; ``shaft_hz``:
    the speed of every sample, rev/s, for a window whose speed varies)."""
    a = analyze(np.asarray(x, dtype=float), ANALYSIS_FS_HZ, bearing, rpm, shaft_hz=shaft_hz)
    f = a.features
    ratios = [math.log10(max(f[f"{n}_ratio"], RATIO_FLOOR)) for n in line_names()]
    row = [f["kurtosis"], f["crest_factor"], f["entropy"], f["centroid_hz"], *ratios,
           *(min(a.decision.scores.get(s, 0.0), SCORE_CAP) for s in SCORED),
           *(float(a.decision.fault == c) for c in FAULT_CALLS)]
    return np.nan_to_num(np.asarray(row, dtype=float), nan=0.0, posinf=1e6, neginf=-1e6)


def windows(x: np.ndarray, fs_hz: float, duration_s: float) -> np.ndarray:
    """The back-to-back windows of ``duration_s`` of a record at :data:`ANALYSIS_FS_HZ`,
    (k, n)."""
    y = at_analysis_rate(x, fs_hz)
    n = int(round(duration_s * ANALYSIS_FS_HZ))
    k = y.size // n
    return y[:k * n].reshape(k, n)


@dataclass
class Training:
    """What the classifier saw: the features and labels of every simulated record."""

    features: np.ndarray
    labels: np.ndarray
    rigs: dict[str, int] = field(default_factory=dict)


def training_set(dataset: Any, bearing: Bearing) -> Training:
    """Features and labels of every record of ``dataset`` (a :func:`bearing_ros.dataset.open`),
    its ``y`` axis, in record order (a run-up or coast-down with its speed as a speed
    channel)."""
    manifest = dataset.manifest
    rpm = manifest.column("rpm").to_numpy()
    ratio = dataset.rpm_end_ratios()
    fs_hz = float(manifest.column("fs_hz").to_numpy()[0])
    duration = float(manifest.column("duration_s").to_numpy()[0])
    condition = manifest.column("condition").to_numpy(zero_copy_only=False).astype(str)
    rows = np.empty((len(rpm), len(FEATURES)))
    for name in dataset.shards():
        ids, signals = dataset.shard_signals(name)
        for r, s in zip(ids, signals):
            rows[r] = window_features(windows(s[1], fs_hz, duration)[0], bearing, float(rpm[r]),
                                      speed_channel(rpm[r], ratio[r], duration, ANALYSIS_FS_HZ))
    rigs: dict[str, int] = {}
    if "rig" in manifest.column_names:
        for name in manifest.column("rig").to_numpy(zero_copy_only=False).astype(str):
            rigs[name] = rigs.get(name, 0) + 1
    return Training(rows, condition, rigs)


def simulated_calls(training: Training) -> dict[str, dict[str, int]]:
    """``calls[condition][call]``: how the monitor's own fault call (the ``called_*``
    features) judged the simulated records of each condition (``none``: no fault called), a
    check of the dataset's realism that needs no real record (a healthy bearing should not be
    called a fault)."""
    cols = [FEATURES.index(f"called_{c}") for c in FAULT_CALLS]
    out: dict[str, dict[str, int]] = {}
    for label, row in zip(training.labels, training.features[:, cols]):
        called = next((c for c, v in zip(FAULT_CALLS, row) if v == 1.0), "none")
        counts = out.setdefault(str(label), {c: 0 for c in ("none", *FAULT_CALLS)})
        counts[called] += 1
    return out


def tested_records(folder: Path, exclude: Iterable[str] = ()) -> list[LabelledRecord]:
    """The records of a real folder the benchmark tests: every row of its ``manifest.csv``
    (:func:`~bearing_ros.io.labelled.read_folder`) whose role is ``target`` (the faulted
    bearing's own channel; ``exclude`` left out), except fan-end faults (CWRU's: another
    bearing, 6203).

    Raises:
        TransferError: for a folder without a readable ``manifest.csv``, one missing a column or
            with a row that cannot be read, or a record whose rate :func:`check_rate` refuses.
    """
    try:
        recs, problems = read_folder(folder, exclude)
    except ValueError as exc:
        raise TransferError(str(exc)) from None
    if problems:
        raise TransferError(f"{problems[0]}" + (f" (and {len(problems) - 1} more rows)"
                                                 if len(problems) > 1 else ""))
    recs = [r for r in recs if r.role == "target" and r.faulted != "fan end"]
    for r in recs:
        try:
            check_rate(r.fs_hz)
        except TransferError as exc:
            raise TransferError(f"{folder}: record {r.record}: {exc}") from None
    return recs


@dataclass
class FolderResult:
    """One real folder's calls: ``by_record[record]``, the record's condition and its windows'
    calls (counts by call), of ``records`` tested."""

    folder: str
    records: int
    by_record: dict[str, dict[str, Any]] = field(default_factory=dict)

    @property
    def table(self) -> dict[str, dict[str, int]]:
        """``table[true][called]``: window counts over :data:`LABELS`."""
        table = {t: {c: 0 for c in LABELS} for t in LABELS}
        for record in self.by_record.values():
            for called, n in record["calls"].items():
                table[record["condition"]][called] += n
        return table

    @property
    def windows(self) -> int:
        return sum(sum(record["calls"].values()) for record in self.by_record.values())

    @property
    def scored(self) -> int:
        table = self.table
        return sum(sum(table[t].values()) for t in SCORED_LABELS)

    @property
    def right(self) -> int:
        table = self.table
        return sum(table[t][t] for t in SCORED_LABELS)

    @property
    def accuracy(self) -> float:
        """Share of the windows of :data:`SCORED_LABELS` called right (nan: none)."""
        return self.right / self.scored if self.scored else float("nan")


def call_folder(model: Any, folder: Path, duration_s: float, exclude: Iterable[str] = ()
                ) -> FolderResult:
    """Call every window of the folder's tested records with ``model``."""
    recs = tested_records(folder, exclude)
    rows, owners = [], []
    for r in recs:
        if r.condition not in LABELS:
            continue
        for w in windows(r.samples(), r.fs_hz, duration_s):
            rows.append(window_features(w, r.bearing, r.rpm))
            owners.append(r)
    by_record: dict[str, dict[str, Any]] = {}
    for r, called in zip(owners, model.predict(np.array(rows)) if rows else ()):
        record = by_record.setdefault(r.record, {"condition": r.condition,
                                                 "calls": {c: 0 for c in LABELS}})
        record["calls"][str(called)] += 1
    return FolderResult(folder.name, len(recs), by_record)


def table_lines(result: FolderResult) -> list[str]:
    """The confusion table and the accuracy as text lines."""
    width = 8
    head = "true / called"
    lines = [f"{head:<14}" + "".join(f"{c:>{width}}" for c in LABELS)]
    table = result.table
    for t in LABELS:
        lines.append(f"{t:<14}" + "".join(f"{table[t][c]:>{width}}" for c in LABELS))
    lines.append(f"accuracy ({', '.join(SCORED_LABELS)}): {result.accuracy:.4f} "
                 f"({result.right} of {result.scored} windows; ball reported, no target)")
    missed = [f"{name} ({c['condition']}: " + ", ".join(f"{n} {call}" for call, n in
                                                      c["calls"].items() if n) + ")"
              for name, c in result.by_record.items() if c["condition"] in SCORED_LABELS
              and c["calls"][c["condition"]] < sum(c["calls"].values()) / 2]
    if missed:
        lines.append(f"records called wrong in most windows: {'; '.join(missed)}")
    return lines


def fit(training: Training) -> Any:
    """The reference classifier fitted on ``training``."""
    model = reference_classifier()
    model.fit(training.features, training.labels)
    return model


def run_folders(model: Any, folders: Iterable[Path], duration_s: float,
                exclude: Iterable[str] = ()) -> list[FolderResult]:
    return [call_folder(model, Path(f), duration_s, exclude) for f in folders]


def as_json(results: Sequence[FolderResult]) -> dict[str, Any]:
    return {r.folder: {"records": r.records, "windows": r.windows, "table": r.table,
                       "by_record": r.by_record, "right": r.right, "scored": r.scored,
                       "accuracy": None if math.isnan(r.accuracy) else r.accuracy}
            for r in results}
