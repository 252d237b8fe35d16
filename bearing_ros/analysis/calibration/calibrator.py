"""The :class:`Calibrator`: curves and surfaces on demand, kept in a store.

A curve is simulated (:func:`~.simulate.make_curve`) the first time its key
(:func:`~.key.calibration_key`) is asked for and kept in the calibrator's
:mod:`~.store` (memory, or disk shared between processes) as soon as it is made, so a
calibration stopped halfway keeps the curves it finished; a :class:`~.surface.Surface` is
made of the store's curves of a fault's spall widths. While a surface's curves are simulated,
:attr:`Calibrator.progress` says how far it is (:class:`CalibrationProgress`), for a status.
"""

from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, replace

from ...limits import LIMITS
from .curve import Curve
from .key import calibration_key
from .settings import MIN_WIDTH_MM, CalibrationSettings, OperatingPoint
from .simulate import make_curve
from .store import CurveStore, MemoryStore
from .surface import Surface

RECENT_KEYS = 256
"""Most (operating point, condition) -> key entries a :class:`Calibrator` remembers (hashing the
key costs more than a monitor update may spend)."""


@dataclass(frozen=True)
class CalibrationProgress:
    """How far the calibration of one surface (a condition at an operating point) is.

    Attributes:
        condition: the condition whose curves are made (normal, outer, inner).
        point: the operating point.
        curves_done: curves of the surface ready (found in the store or made).
        curves_needed: curves the surface needs.
        runs_done, runs: runs of the curve under way done, and its runs in all (one nominal,
            one per nuisance step; 0 of 0 between curves).
        run_fraction: the fraction of the run under way simulated, 0-1.
        started_s: when this calibration began, ``time.monotonic()`` s.
    """

    condition: str
    point: OperatingPoint
    curves_done: int
    curves_needed: int
    runs_done: int = 0
    runs: int = 0
    run_fraction: float = 0.0
    started_s: float = 0.0

    @property
    def fraction(self) -> float:
        """The surface's fraction done, 0-1 (each curve counted as one; within the curve under
        way, its runs as equal parts)."""
        within = (self.runs_done + self.run_fraction) / self.runs if self.runs else 0.0
        return min(1.0, (self.curves_done + within) / self.curves_needed)

    def what(self) -> str:
        """``outer curves for 6206 at 1500 rpm, 1600 N`` (what is being calibrated)."""
        p = self.point
        return f"{self.condition} curves for {p.bearing.name} at {p.rpm:g} rpm, {p.load_n:g} N"

    def describe(self, now_s: float | None = None) -> str:
        """One line: what, which curve and run, the fraction, the seconds so far."""
        now_s = time.monotonic() if now_s is None else now_s
        run = (f", run {self.runs_done + 1} of {self.runs}" if self.runs else "")
        return (f"calibrating {self.what()}: curve {min(self.curves_done + 1, self.curves_needed)}"
                f" of {self.curves_needed}{run} ({self.fraction:.0%}, "
                f"{now_s - self.started_s:.0f} s so far; curves are cached as they are made)")

    def values(self) -> dict[str, str]:
        """Key/value text for a status."""
        return {"calibrating": self.what(), "calibration_curves_done": str(self.curves_done),
                "calibration_curves_needed": str(self.curves_needed),
                "calibration_runs_done": str(self.runs_done), "calibration_runs": str(self.runs),
                "calibration_progress": f"{self.fraction:.4f}"}


class Calibrator:
    """Curves on demand, kept in a store; thread-safe.

    Args:
        settings: how curves are made.
        store: where curves are kept (:class:`~.store.MemoryStore` by default; a
            :class:`~.store.DiskStore` shares them between processes and runs).
    """

    def __init__(self, settings: CalibrationSettings = CalibrationSettings(),
                 store: CurveStore | None = None) -> None:
        self.settings = settings
        self.store = MemoryStore() if store is None else store
        self._keys: OrderedDict[tuple[OperatingPoint, str, bool], str] = OrderedDict()
        self._surfaces: OrderedDict[tuple[OperatingPoint, str], Surface] = OrderedDict()
        self._lock = threading.Lock()
        self.simulations = 0
        """Curves simulated by this calibrator (not found in its store)."""
        self.progress: CalibrationProgress | None = None
        """How far the surface being calibrated is; None when no curve is being made (a single
        reference: safe to read from another thread)."""

    def key(self, point: OperatingPoint, condition: str, bare: bool = False) -> str:
        """:func:`calibration_key` of a curve (``bare``: without nuisance columns), remembered for
        the last :data:`RECENT_KEYS`."""
        item = (point, condition, bare)
        key = self._keys.get(item)
        if key is None:
            key = calibration_key(point, condition, self._settings(bare))
            self._keys[item] = key
            if len(self._keys) > RECENT_KEYS:
                self._keys.popitem(last=False)
        else:
            self._keys.move_to_end(item)
        return key

    def _settings(self, bare: bool) -> CalibrationSettings:
        return replace(self.settings, nuisances=()) if bare else self.settings

    def cached(self, point: OperatingPoint, condition: str, bare: bool = False) -> Curve | None:
        """The curve if the store has it, without simulating."""
        with self._lock:
            return self.store.get(self.key(point, condition, bare))

    def curve(self, point: OperatingPoint, condition: str, bare: bool = False,
              task: CalibrationProgress | None = None) -> Curve:
        """The curve, simulated on the first request for this point and condition (``bare``:
        without the nuisances' stepped runs) and stored at once.

        The store's lock for the key is held while simulating, so processes sharing a disk store
        simulate a curve once: the others wait and read it. ``task``: the surface's progress,
        which :attr:`progress` follows run by run while this curve is made.
        """
        with self._lock:
            key = self.key(point, condition, bare)
            curve = self.store.get(key)
            if curve is not None:
                return curve
            with self.store.lock(key):
                curve = self.store.get(key)  # made by another process meanwhile?
                if curve is None:
                    def follow(done: int, runs: int, fraction: float) -> None:
                        if task is not None:
                            self.progress = replace(task, runs_done=done, runs=runs,
                                                    run_fraction=fraction)

                    curve = make_curve(point, condition, self._settings(bare), follow)
                    self.simulations += 1
                    self.store.put(key, curve)
            return curve

    def widths_mm(self, point: OperatingPoint, condition: str) -> list[float]:
        """The spall widths of ``condition``'s surface, mm (none for a healthy bearing)."""
        if condition == "normal":
            return []
        stated = point.defect_width_mm
        return sorted(w for w in (round(stated + d, 9) for d in self.settings.width_offsets_mm)
                      if w >= MIN_WIDTH_MM and LIMITS["defect_width_mm"].contains(w))

    def surface(self, point: OperatingPoint, condition: str) -> Surface:
        """The :class:`Surface` of a point and condition: the stated width's curve with its
        nuisance columns and the other widths' bare curves, each from the store (simulated on
        first need); the last :data:`RECENT_KEYS` surfaces are kept."""
        item = (point, condition)
        surface = self._surfaces.get(item)
        if surface is not None:
            return surface
        widths = self.widths_mm(point, condition)
        wanted = [(point, False)] + [(replace(point, defect_width_mm=w), True) for w in widths
                                     if w != point.defect_width_mm]
        missing = [self.cached(p, condition, bare) is None for p, bare in wanted]
        task = CalibrationProgress(condition, point, missing.count(False), len(wanted),
                                   started_s=time.monotonic()) if any(missing) else None
        made: dict[float, Curve] = {}
        try:
            for (p, bare), to_make in zip(wanted, missing):
                self.progress = task
                made[p.defect_width_mm] = self.curve(p, condition, bare, task)
                if task is not None and to_make:
                    task = replace(task, curves_done=task.curves_done + 1)
        finally:
            self.progress = None
        stated = made[point.defect_width_mm]
        curves = [made[w] for w in widths]
        surface = Surface(widths or [math.nan], curves or [stated], stated)
        with self._lock:
            self._surfaces[item] = surface
            if len(self._surfaces) > RECENT_KEYS:
                self._surfaces.popitem(last=False)
        return surface
