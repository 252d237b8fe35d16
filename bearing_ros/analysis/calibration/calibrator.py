"""The :class:`Calibrator`: curves and surfaces on demand, kept in a store.

A curve is simulated (:func:`~.simulate.make_curve`) the first time its key
(:func:`~.key.calibration_key`) is asked for and kept in the calibrator's
:mod:`~.store` (memory, or disk shared between processes); a :class:`~.surface.Surface` is
made of the store's curves of a fault's spall widths.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from dataclasses import replace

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

    def curve(self, point: OperatingPoint, condition: str, bare: bool = False) -> Curve:
        """The curve, simulated on the first request for this point and condition (``bare``:
        without the nuisances' stepped runs).

        The store's lock for the key is held while simulating, so processes sharing a disk store
        simulate a curve once: the others wait and read it.
        """
        with self._lock:
            key = self.key(point, condition, bare)
            curve = self.store.get(key)
            if curve is not None:
                return curve
            with self.store.lock(key):
                curve = self.store.get(key)  # made by another process meanwhile?
                if curve is None:
                    curve = make_curve(point, condition, self._settings(bare))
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
        stated = self.curve(point, condition)
        widths = self.widths_mm(point, condition)
        curves = [stated if w == point.defect_width_mm else
                  self.curve(replace(point, defect_width_mm=w), condition, bare=True)
                  for w in widths]
        surface = Surface(widths or [math.nan], curves or [stated], stated)
        with self._lock:
            self._surfaces[item] = surface
            if len(self._surfaces) > RECENT_KEYS:
                self._surfaces.popitem(last=False)
        return surface
