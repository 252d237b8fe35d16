"""The :class:`Calibrator`: the mixture a window at an operating point is judged by, from a
surface or simulated on demand, kept.

A point inside the calibrator's :class:`~.surface.Surface` (one ``bearing-ros calibrate`` built
ahead, when given) is judged at once from the surface's nodes; any other point gets its own bank
per condition (:func:`~.bank.simulate_node`, about 25 CPU s per condition), kept in the
calibrator's :mod:`~.store` under :func:`~.key.calibration_key` as soon as it is made (an
interrupted calibration keeps the conditions it finished). While a bank is simulated,
:attr:`Calibrator.progress` says how far it is (:class:`CalibrationProgress`), for a status. The
mixtures of the last :data:`RECENT_MIXTURES` (point, condition, windows) are kept: a monitor
switching between operating points finds them again.
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, replace

from ...physics.model import Operating
from .bank import Bank, Mixture, simulate_node
from .key import calibration_key
from .rate import RateMatch, rate_match
from .settings import CalibrationSettings, OperatingPoint
from .store import BankStore, MemoryStore
from .surface import Surface

RECENT_MIXTURES = 64
"""Most mixtures a :class:`Calibrator` keeps (about 0.5 MB each at 4 nodes)."""


@dataclass(frozen=True)
class CalibrationProgress:
    """How far the simulation of one bank (a condition at an operating point) is.

    Attributes:
        condition: the condition whose bank is made (normal, outer, inner).
        point: the operating point.
        records: the bank's records (rig draws x clearance nodes).
        fraction: the fraction of them simulated, 0-1.
        started_s: when this bank began, ``time.monotonic()`` s.
    """

    condition: str
    point: OperatingPoint
    records: int
    fraction: float = 0.0
    started_s: float = 0.0

    @property
    def records_done(self) -> int:
        """Records simulated so far."""
        return int(self.fraction * self.records + 1e-9)

    def what(self) -> str:
        """``outer bank for 6206 at 1500 rpm, 1600 N`` (what is being calibrated)."""
        p = self.point
        return f"{self.condition} bank for {p.bearing.name} at {p.rpm:g} rpm, {p.load_n:g} N"

    def describe(self, now_s: float | None = None) -> str:
        """One line: what, the records done, the fraction, the seconds so far."""
        now_s = time.monotonic() if now_s is None else now_s
        return (f"calibrating {self.what()}: {self.records_done} of {self.records} records "
                f"({self.fraction:.0%}, {now_s - self.started_s:.0f} s so far; each condition's "
                "bank is cached when it is made)")

    def values(self) -> dict[str, str]:
        """Key/value text for a status."""
        return {"calibrating": self.what(), "calibration_records_done": str(self.records_done),
                "calibration_records": str(self.records),
                "calibration_progress": f"{self.fraction:.4f}"}


class Calibrator:
    """Mixtures on demand; thread-safe.

    Args:
        settings: how banks are made and judged.
        store: where on-demand banks are kept (:class:`~.store.MemoryStore` by default; a
            :class:`~.store.DiskStore` shares them between processes and runs).
        surface: the surface points inside it are judged from (``bearing-ros calibrate``;
            None, the default: every point simulated on demand).
    """

    def __init__(self, settings: CalibrationSettings = CalibrationSettings(),
                 store: BankStore | None = None, surface: Surface | None = None) -> None:
        self.settings = settings
        self.store = MemoryStore() if store is None else store
        self.surface = surface
        self._mixtures: OrderedDict[tuple, Mixture] = OrderedDict()
        self._lock = threading.RLock()
        self.simulations = 0
        """Banks simulated by this calibrator (not found in its store)."""
        self.progress: CalibrationProgress | None = None
        """How far the bank being simulated is; None when none is (a single reference: safe to
        read from another thread)."""

    def on_demand_point(self, point: OperatingPoint) -> OperatingPoint:
        """The point a bank is simulated at: the stated spall width does not enter where the
        width is a draw coordinate."""
        if any(c.name == "defect_width_mm" for c in self.settings.prior):
            return replace(point, defect_width_mm=Operating.defect_width_mm)
        return point

    def covers(self, point: OperatingPoint) -> bool:
        """Whether ``point`` is judged from the surface (no simulation)."""
        return self.surface is not None and self.surface.covers(point, self.settings)

    def rate_match(self, point: OperatingPoint) -> RateMatch | None:
        """How a stream faster than the surface is judged at its rate (:mod:`~.rate`), or None
        (the point is covered as it is, or cannot be matched)."""
        if self.surface is None or self.covers(point):
            return None
        stated = self.surface.meta.get("point", {})
        match = rate_match(point, float(stated.get("fs_hz", "nan")),
                           float(stated.get("noise_rms", "nan")))
        return match if match is not None and self.covers(match.point) else None

    def ready(self, point: OperatingPoint, conditions: tuple[str, ...]) -> bool:
        """Whether every condition's mixture at ``point`` can be had without simulating."""
        if self.covers(point):
            return all(c in self.surface.conditions for c in conditions)
        return all(self.store.get(self.key(point, c)) is not None for c in conditions)

    def key(self, point: OperatingPoint, condition: str) -> str:
        """:func:`calibration_key` of an on-demand bank."""
        return calibration_key(self.on_demand_point(point), condition, self.settings)

    def bank(self, point: OperatingPoint, condition: str) -> Bank:
        """The bank of ``point`` and ``condition``, simulated on the first request.

        The store's lock for the key is held while simulating, so processes sharing a disk store
        simulate a bank once: the others wait and read it.
        """
        key = self.key(point, condition)
        bank = self.store.get(key)
        if bank is not None:
            return bank
        with self.store.lock(key):
            bank = self.store.get(key)  # made by another process meanwhile?
            if bank is None:
                at = self.on_demand_point(point)
                draws = self.settings.rig_draws(at.structure)
                task = CalibrationProgress(condition, point,
                                           len(draws) * len(self.settings.clearances_um),
                                           started_s=time.monotonic())

                def follow(fraction: float) -> None:
                    self.progress = replace(task, fraction=fraction)

                self.progress = task
                try:
                    windows = simulate_node(at, condition, self.settings, draws, follow)
                finally:
                    self.progress = None
                bank = Bank.from_windows(condition, self.settings.clearances_um, windows)
                self.simulations += 1
                self.store.put(key, bank)
        return bank

    def mixture(self, point: OperatingPoint, condition: str, n_windows: int = 1,
                gain_free: bool = False) -> Mixture:
        """The :class:`~.bank.Mixture` a record of ``n_windows`` windows at ``point`` is judged
        by (``gain_free``: without ``log(rms)``)."""
        item = (point, condition, int(n_windows), gain_free)
        with self._lock:
            mixture = self._mixtures.get(item)
            if mixture is not None:
                self._mixtures.move_to_end(item)
                return mixture
        s = self.settings
        if self.covers(point) and condition in self.surface.conditions:
            mixture = self.surface.mixture(point, condition, s, n_windows, gain_free)
        else:
            draws = s.rig_draws(point.structure)
            mixture = Mixture([(self.bank(point, condition), 1.0, 1.0)], s.fine_um, n_windows,
                              s.kernel, s.guard, s.widths_mm(draws), gain_free)
        with self._lock:
            self._mixtures[item] = mixture
            while len(self._mixtures) > RECENT_MIXTURES:
                self._mixtures.popitem(last=False)
        return mixture


def open_calibrator(cache: str = "", surface: str = "", exact_rig: bool = False) -> Calibrator:
    """The calibrator that ``--calibration-cache`` (``cache``, see :func:`~.store.open_store`),
    ``--surface`` (``surface``, see :func:`~.surface.named_surface`) and ``--exact-rig``
    (:data:`~.settings.EXACT_RIG`) name.

    Raises:
        SurfaceError: for a surface file that cannot be used (one line).
    """
    from .settings import EXACT_RIG
    from .store import open_store
    from .surface import named_surface

    return Calibrator(EXACT_RIG if exact_rig else CalibrationSettings(),
                      store=open_store(cache), surface=named_surface(surface))
