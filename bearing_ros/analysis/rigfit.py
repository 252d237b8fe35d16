"""Fit a rig's linear output side (:class:`~bearing_ros.physics.rig.Realism`) to one or more
healthy records of the rig: :func:`fit_rig`, behind ``bearing-ros fit-rig``.

The model of the record's one-sided power spectrum (Welch, :data:`SEGMENT_S` segments)::

    P(f) = |H(f)|^2 S_F(f) + N0,    H(f) = sum_k r_k s^2 / (s^2 + 2 zeta_k w_k s + w_k^2)

with ``H`` taken as the simulator runs it at the working rate (each mode's pre-warped bilinear
biquad, :func:`~bearing_ros.physics.chain.mode_biquad`: at 12 kHz its response off the resonance
differs from the analog one by the transform's frequency warping, and the fit must match what
the rig file will simulate; the rig is therefore best simulated at the rate it was fitted at,
``fitted_on.work_fs_hz``).

``S_F`` is the spectrum of the healthy bearing's force on the housing (y, the load direction),
simulated at the record's speed, load and clearance with a *prior* race surface
(:data:`PRIOR_SURFACE`); ``H`` the rig's modes (s = 2 pi i f); ``N0`` the sensor's noise floor.
Lines of the record that the bearing's force does not have (narrow peaks of ``P / S_F``
standing :data:`TONE_DB` above its running median) are taken out first and kept as tones. The
fit is a bounded least squares on ``10 log10 P`` over the band, every third bin, record and
source both through the same running median of :data:`FIT_MEDIAN_BINS` bins (which removes the
shaft and ball-pass lines from both alike), in the log of the frequencies, the damping ratios and
the noise floor; the parameters' uncertainty is ``(J^T J)^-1 s^2`` of that fit, given as the
standard deviation of their log (of ``|r|`` for a participation).

**Several records** (:class:`Healthy`, e.g. one per speed) share the modes and the noise floor,
each with its own source spectrum at its own speed: their residuals are fitted together, so a
resonance (fixed in frequency) is told from the bearing's lines and bands (which move with the
speed) better than one record can. Each record's own narrow lines are left out of its residual;
the rig keeps as tones only the lines found in every record at the same frequency (within
:data:`TONE_MATCH_BINS` bins; amplitude their RMS over the records): a line that moves with the
speed is the machine's, not a tone.

What a healthy record cannot fix (measured in the research for issue 21, and written into the
rig file's ``not_identified``): the race surface's amplitude and the participations apart (only
their product: a fault's impact level is not predicted), the sensor's gain (1: the record's own
unit), a broadband machine force (not separable from the bearing's own background: left off),
the 1x/2x forces (their lines pass the low modes, whose participations are fixed only relative
to each other), the cage slip (no impacts), the DAQ's range (a clipped record is refused). A mode
whose frequency, damping or participation has a standard deviation of its log above
:data:`IDENTIFIED_SD_LOG` is kept (it shapes the spectrum) and listed as not identified.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Any, Sequence

import numpy as np
from scipy import ndimage, optimize, signal

from ..physics.chain import mode_biquad
from ..physics.integrator import StreamingSimulator
from ..physics.model import Model
from ..physics.rig import Daq, Mode, Realism, Rig, Surface, Tone

SEGMENT_S = 0.125
"""Welch segment, s (8 Hz bins)."""
SOURCE_S = 4.0
"""Seconds of the simulated healthy bearing force (after :data:`SOURCE_SETTLE_S`)."""
SOURCE_SETTLE_S = 0.2
PRIOR_SURFACE = Surface(waviness_um=0.1, roughness_um=0.03, waves_split=20, waves_max=1000,
                        seed=1, spacing_deg=0.4)
"""The race surface assumed (a healthy record fixes only its product with the path). The balls'
spacing: 0.4 deg RMS, the 1 % random variation of the ball-pass period that Randall and Antoni
(2011, MSSP 25, 485-520) take for rolling elements in their cage pockets (1 % of the 40 deg
pitch of nine balls), so the roughness's envelope does not repeat at the ball pass."""
TONE_DB = 12.0
TONE_MEDIAN_BINS = 31
TONE_MAX_BINS = 4
"""A tone is at most this many bins above the threshold (a resonance is wider)."""
TONE_SIDE_BINS = 2
TONE_MATCH_BINS = 2
"""Several records: a tone of one is the same line in another within this many bins."""
FIT_MEDIAN_BINS = 9
FLOOR_MARGIN = 3.0
"""Starting modes are sought where the record stands this factor above its floor."""
N_MODES = 9
ZETA_START, ZETA_BOUNDS = 0.05, (0.003, 0.5)
IDENTIFIED_SD_LOG = 1.0
MIN_RECORD_S = 1.0
CLIPPED_FRACTION = 1e-4
"""A record with more than this fraction of its samples within 0.1 % of its peak is clipped."""
BAND_TOP_FRACTION = 0.42
"""The fit's band ends at most at this fraction of the working rate (the anti-alias filter's
pass band, with the resampler's)."""
DEFAULT_TOP_HZ = 5000.0
MAX_NFEV = 200


@dataclass(frozen=True)
class FittedMode:
    """A fitted mode and the standard deviations of the log of its f, zeta and |r|."""

    mode: Mode
    sd_log: tuple[float, float, float]

    @property
    def identified(self) -> bool:
        return max(self.sd_log) <= IDENTIFIED_SD_LOG


@dataclass(frozen=True)
class Healthy:
    """A healthy record of the rig: ``x`` (m/s^2, one axis) at ``fs_hz`` (Hz), and the bearing
    ``model`` at the record's speed, load and clearance."""

    x: np.ndarray
    fs_hz: float
    model: Model


@dataclass(frozen=True)
class RigFit:
    """The result of :func:`fit_rig`.

    Attributes:
        rig: the rig file's content (the prior surface, the modes, tones and sensor noise).
        modes: the modes with their uncertainty.
        noise_sd_log: standard deviation of the log of the noise floor.
        fit_rms_db: RMS of the fit's residual over every record, dB.
        freqs, record_psd, model_psd: the spectra of the fit (Hz; per record, rows in the
            records' order, m^2/s^4/Hz).
        work_fs_hz: the rate the records were fitted at.
    """

    rig: Rig
    modes: tuple[FittedMode, ...]
    noise_sd_log: float
    fit_rms_db: float
    freqs: np.ndarray
    record_psd: np.ndarray
    model_psd: np.ndarray
    work_fs_hz: float


def refusal(x: np.ndarray, fs_hz: float) -> str | None:
    """Why ``x`` (m/s^2) at ``fs_hz`` cannot be fitted, one line, or None."""
    if not math.isfinite(fs_hz) or fs_hz < 1000.0:
        return f"sample rate {fs_hz:g} Hz is below 1 kHz"
    if x.size / fs_hz < MIN_RECORD_S:
        return f"the record holds {x.size / fs_hz:.2f} s, less than {MIN_RECORD_S:g} s"
    if not np.isfinite(x).all():
        return "the record holds values that are not finite"
    peak = float(np.max(np.abs(x)))
    if peak == 0.0:
        return "the record is zero throughout"
    at_peak = float(np.mean(np.abs(x) >= 0.999 * peak))
    if at_peak > CLIPPED_FRACTION:
        return f"the record looks clipped: {at_peak:.2%} of its samples at its peak"
    return None


def welch_psd(x: np.ndarray, fs_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided PSD of ``x`` (Hann, :data:`SEGMENT_S` segments, half overlap)."""
    n = int(round(SEGMENT_S * fs_hz))
    return signal.welch(x - x.mean(), fs_hz, window="hann", nperseg=n, noverlap=n // 2)


def working_rate(fs_hz: float, top_hz: float) -> float:
    """The record's rate divided by the largest whole number that keeps ``top_hz`` within
    :data:`BAND_TOP_FRACTION` of it."""
    return fs_hz / max(1, int(fs_hz * BAND_TOP_FRACTION // top_hz))


def resample(x: np.ndarray, fs_hz: float, to_hz: float) -> np.ndarray:
    """``x`` at ``fs_hz`` resampled to ``to_hz`` (polyphase, Kaiser-windowed FIR, the rate ratio
    as a fraction of denominator at most 1000); ``x`` itself when the rates are equal."""
    if to_hz == fs_hz:
        return x
    ratio = Fraction(to_hz / fs_hz).limit_denominator(1000)
    return signal.resample_poly(x, ratio.numerator, ratio.denominator, window=("kaiser", 8.0))


def source_spectrum(model: Model, fs_hz: float, surface: Surface = PRIOR_SURFACE,
                    seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """PSD (N^2/Hz) of the y bearing force of ``model`` with ``surface`` at ``fs_hz``."""
    sim = StreamingSimulator(model, fs_hz, seed=seed, realism=Realism(surface=surface),
                             force_output=True)
    sim.next(int(round(SOURCE_SETTLE_S * fs_hz)))
    return welch_psd(sim.next(int(round(SOURCE_S * fs_hz)))[1], fs_hz)


def find_tones(f: np.ndarray, p: np.ndarray, s_force: np.ndarray, band: tuple[float, float]
               ) -> list[tuple[float, float, int, int]]:
    """Lines of ``p`` within ``band`` that the source ``s_force`` does not have: runs of at most
    :data:`TONE_MAX_BINS` bins where ``p / s_force`` stands :data:`TONE_DB` above its running
    median; each (frequency, amplitude in p's unit ** 0.5, first bin, end bin)."""
    ratio = p / np.maximum(s_force, 1e-300)
    background = np.maximum(  # the source's lines, and the floor where the source dips
        ndimage.median_filter(ratio, size=TONE_MEDIAN_BINS, mode="nearest") * s_force,
        ndimage.median_filter(p, size=TONE_MEDIAN_BINS, mode="nearest"))
    over = (10 * np.log10(np.maximum(p, 1e-300) / np.maximum(background, 1e-300)) > TONE_DB) \
        & (f >= band[0]) & (f <= band[1])
    tones, df, i = [], f[1] - f[0], 0
    while i < f.size:
        if over[i]:
            j = i
            while j + 1 < f.size and over[j + 1]:
                j += 1
            lo, hi = max(0, i - TONE_SIDE_BINS), min(f.size, j + TONE_SIDE_BINS + 1)
            if j - i < TONE_MAX_BINS:
                power = float(np.sum(p[lo:hi] - background[lo:hi]) * df)
                centre = float(np.sum(f[lo:hi] * p[lo:hi]) / np.sum(p[lo:hi]))
                tones.append((centre, math.sqrt(2 * max(power, 0.0)), lo, hi))
            i = j
        i += 1
    return tones


def accelerance(f: np.ndarray, modes: tuple[Mode, ...] | list[Mode], fs_hz: float
                ) -> np.ndarray:
    """``H(f)`` of the modes as the output chain runs them at ``fs_hz``, (m/s^2)/N (a mode at
    or above the Nyquist rate contributes nothing, as in the chain)."""
    z1 = np.exp(-2j * np.pi * f / fs_hz)
    h = np.zeros(f.size, complex)
    for m in modes:
        coef = mode_biquad(m, fs_hz)
        if coef is not None:
            b0, a1, a2 = coef
            h += b0 * (1 - z1) ** 2 / (1 + a1 * z1 + a2 * z1 * z1)
    return h


def value_step(x: np.ndarray) -> float:
    """The spacing of the record's values (its quantisation step), or 0 when its values are not
    on a grid (fewer than half of them distinct: a grid)."""
    values = np.unique(x)
    if values.size > x.size // 2 or values.size < 3:
        return 0.0
    return float(np.min(np.diff(values)))


def fit_rig(records: Sequence[Healthy], *, band: tuple[float, float] | None = None,
            n_modes: int = N_MODES, fitted_on: dict[str, Any] | None = None) -> RigFit:
    """Fit modes, sensor noise and tones to the healthy ``records`` of one rig (the module
    docstring; one record, or several sharing the modes).

    ``band``: the fit's band, Hz (default 100 Hz to the lower of 5 kHz and 0.42 of the lowest
    rate). Every record is resampled to the :func:`working_rate` of the first one. ``fitted_on``:
    what to write as the rig's provenance besides the band and the rates.

    Raises:
        ValueError: one line, for no record, a record :func:`refusal` refuses (naming its
            place in the list when there are several) or a bad band.
    """
    if not records:
        raise ValueError("no healthy record to fit")
    for i, r in enumerate(records):
        why = refusal(r.x, r.fs_hz)
        if why is not None:
            raise ValueError(why if len(records) == 1 else f"record {i + 1} of the list: {why}")
    fs_low = min(r.fs_hz for r in records)
    low, high = band if band is not None else (100.0, min(DEFAULT_TOP_HZ,
                                                          BAND_TOP_FRACTION * fs_low))
    if not 0 < low < high <= BAND_TOP_FRACTION * fs_low:
        raise ValueError(f"band must satisfy 0 < low < high <= {BAND_TOP_FRACTION:g} x the "
                         f"rate ({BAND_TOP_FRACTION * fs_low:g} Hz)")
    if not 1 <= n_modes <= 32:
        raise ValueError("the number of modes must lie in [1, 32]")
    work = working_rate(records[0].fs_hz, high)
    spectra, found = [], []
    for r in records:
        f, p = welch_psd(resample(r.x, r.fs_hz, work), work)
        _, s_force = source_spectrum(r.model, work)
        spectra.append((p, s_force))
        found.append(find_tones(f, p, s_force, (low, high)))
    tones = found[0] if len(records) == 1 else common_tones(found, f[1] - f[0])
    fitted = _fit_path(f, spectra, (low, high), n_modes, found, work)
    modes, noise, sd_noise, rms_db, model_psd = fitted
    steps = {value_step(r.x) if r.fs_hz == work else 0.0 for r in records}
    lsb = steps.pop() if len(steps) == 1 else 0.0
    tones_kept = sorted(tones, key=lambda t: -t[1])[:64]
    realism = Realism(surface=PRIOR_SURFACE, modes=tuple(m.mode for m in modes),
                      tones=tuple(Tone(round(t[0], 3), t[1]) for t in sorted(tones_kept)),
                      daq=Daq(noise_m_s2_per_rthz=math.sqrt(noise), lsb_m_s2=lsb))
    rates = sorted({r.fs_hz for r in records})
    provenance = {**(fitted_on or {}), "fs_hz": rates[0] if len(rates) == 1 else rates,
                  "work_fs_hz": work, "band_hz": [low, high], "fit_rms_db": round(rms_db, 3),
                  "fitted": "modes (f, zeta, participation times the prior surface), sensor "
                            "noise floor, tones" + (", quantisation step" if lsb else "")}
    rig = Rig(realism=realism, fitted_on=json.dumps(provenance, sort_keys=True),
              not_identified=not_identified(modes, sd_noise, len(tones), len(tones_kept)))
    return RigFit(rig, modes, sd_noise, rms_db, f, np.array([p for p, _ in spectra]),
                  model_psd, work)


def common_tones(found: Sequence[list[tuple[float, float, int, int]]], df_hz: float
                 ) -> list[tuple[float, float, int, int]]:
    """The tones of the first record found in every other one within :data:`TONE_MATCH_BINS`
    bins of ``df_hz`` (Hz): each at the records' mean frequency with their RMS amplitude, and
    the first record's bins."""
    out = []
    for f0, a0, lo, hi in found[0]:
        matches = [(f0, a0)]
        for others in found[1:]:
            near = [(f, a) for f, a, _, _ in others if abs(f - f0) <= TONE_MATCH_BINS * df_hz]
            if not near:
                break
            matches.append(min(near, key=lambda t: abs(t[0] - f0)))
        else:
            out.append((float(np.mean([m[0] for m in matches])),
                        math.sqrt(float(np.mean([m[1] ** 2 for m in matches]))), lo, hi))
    return out


def not_identified(modes: tuple[FittedMode, ...], sd_noise: float, found: int,
                   kept: int) -> tuple[str, ...]:
    """The rig file's ``not_identified`` lines."""
    s = PRIOR_SURFACE
    lines = [f"surface: the prior (waviness {s.waviness_um:g} um, roughness {s.roughness_um:g} "
             f"um, ball spacing {s.spacing_deg:g} deg RMS); a healthy record fixes only its "
             "product with the participations, so a fault's impact level is not predicted",
             "sensor_gain: 1, the record's unit (degenerate with the participations)",
             "machine: off (a broadband machine force is not separable from the bearing's own "
             "background in a healthy record)",
             "shaft_forces: off (the 1x/2x lines pass the low modes, whose participations are "
             "fixed only relative to each other)",
             "jitter: off (a healthy record has no impacts to time)",
             "daq.clip_m_s2: 0 (a clipped record is refused, so its range is not seen)"]
    for m in modes:
        if not m.identified:
            lines.append(f"mode at {m.mode.f_hz:.0f} Hz: kept for the spectrum's shape, not "
                         "identified (sd of log f, zeta, |r|: "
                         + ", ".join(f"{v:.2g}" for v in m.sd_log) + ")")
    if sd_noise > IDENTIFIED_SD_LOG:
        lines.append(f"daq.noise_m_s2_per_rthz: not identified (sd of log {sd_noise:.2g})")
    if kept < found:
        lines.append(f"tones: the {kept} largest of the {found} lines found are kept")
    return tuple(lines)


def _starting_frequencies(f: np.ndarray, band: tuple[float, float], background: np.ndarray,
                          ratio: np.ndarray, n_modes: int) -> tuple[np.ndarray, np.ndarray]:
    """Starting mode frequencies (n_modes,), Hz, from the record PSD ``background`` and its
    ratio to the source PSD (see :func:`_fit_path`), and that ratio smoothed."""
    ratio = ndimage.uniform_filter1d(ratio, 9)
    sel = (f >= band[0]) & (f <= band[1])
    above = sel & (background > FLOOR_MARGIN * np.percentile(background[sel], 10))
    peaks = signal.argrelmax(np.where(above, np.log(np.maximum(ratio, 1e-300)), -np.inf),
                             order=12)[0]
    peaks = peaks[above[peaks]]
    peaks = peaks[np.argsort(-ratio[peaks])][:n_modes]
    return np.sort(np.concatenate([f[peaks], np.geomspace(band[0] * 1.5, band[1] * 0.9,
                                                          n_modes - peaks.size)])), ratio


def _fit_path(f: np.ndarray, spectra: Sequence[tuple[np.ndarray, np.ndarray]],
              band: tuple[float, float], n_modes: int,
              tones: Sequence[list[tuple[float, float, int, int]]], fs_hz: float
              ) -> tuple[tuple[FittedMode, ...], float, float, float, np.ndarray]:
    """The least squares of the module docstring over every record's (record PSD, source PSD)
    of ``spectra``, each without its own ``tones``: (modes, noise floor, sd of its log, RMS
    residual in dB, the model's PSD per record)."""
    sel = (f >= band[0]) & (f <= band[1])
    masks, targets, sources, backgrounds = [], [], [], []
    for (p, s_force), own in zip(spectra, tones):
        mask = sel.copy()
        for _, _, lo, hi in own:
            mask[lo:hi] = False
        mask[np.arange(f.size) % 3 != 0] = False
        background = ndimage.median_filter(p, size=FIT_MEDIAN_BINS, mode="nearest")
        masks.append(mask)
        backgrounds.append(background)
        targets.append(np.log10(np.maximum(background, 1e-300)))
        sources.append(ndimage.median_filter(s_force, size=FIT_MEDIAN_BINS, mode="nearest"))
    background = np.mean(backgrounds, axis=0)
    # starting modes: the largest local maxima of |H|^2 ~ P / S_F in the band where the
    # record stands above its floor (its lowest decile there), spread evenly over the rest of
    # the band when there are fewer; of the records together and, with several, of each alone
    # (the sources differ with the speed, so the mean ratio can blur a weak mode away: the
    # least squares then starts from each and keeps the best)
    starts = [_starting_frequencies(f, band, background, np.mean(
        [b / np.maximum(sb, 1e-300) for b, sb in zip(backgrounds, sources)], axis=0), n_modes)]
    if len(spectra) > 1:
        starts += [_starting_frequencies(f, band, b, b / np.maximum(sb, 1e-300), n_modes)
                   for b, sb in zip(backgrounds, sources)]
    ratio = starts[0][1]
    scale = float(np.median(np.sqrt(np.interp(starts[0][0], f, ratio)) * 2 * ZETA_START))
    sel_bg = background[sel]
    n0 = float(np.median(sel_bg[-max(1, sel_bg.size // 20):])) * 0.1
    k = n_modes
    lo = np.concatenate([np.full(k, math.log(band[0])), np.full(k, math.log(ZETA_BOUNDS[0])),
                         np.full(k, -1e3), [math.log(max(n0, 1e-300)) - 60]])
    hi = np.concatenate([np.full(k, math.log(band[1] * 1.15)),
                         np.full(k, math.log(ZETA_BOUNDS[1])), np.full(k, 1e3),
                         [math.log(max(n0, 1e-300)) + 60]])

    def modes_of(v: np.ndarray) -> list[Mode]:
        return [Mode(float(math.exp(v[i])), float(math.exp(v[k + i])), float(v[2 * k + i] * scale))
                for i in range(k)]

    def psd_of(v: np.ndarray) -> np.ndarray:
        h2 = np.abs(accelerance(f, modes_of(v), fs_hz)) ** 2
        return np.array([h2 * sb + math.exp(v[-1]) for sb in sources])

    def residual(v: np.ndarray) -> np.ndarray:
        psd = psd_of(v)
        return np.concatenate([(np.log10(q[m]) - t[m]) * 10.0
                               for q, m, t in zip(psd, masks, targets)])

    sol = None
    for f0, start_ratio in starts:
        r0 = np.sqrt(np.interp(f0, f, start_ratio)) * 2 * ZETA_START
        x0 = np.concatenate([np.log(f0), np.full(k, math.log(ZETA_START)), r0 / scale,
                             [math.log(max(n0, 1e-300))]])
        tried = optimize.least_squares(residual, np.clip(x0, lo + 1e-6, hi - 1e-6),
                                       bounds=(lo, hi), x_scale="jac", max_nfev=MAX_NFEV)
        if sol is None or tried.cost < sol.cost:
            sol = tried
    r = sol.fun
    s2 = float(r @ r) / max(1, r.size - sol.x.size)
    sd = np.sqrt(np.maximum(np.diag(np.linalg.pinv(sol.jac.T @ sol.jac) * s2), 0.0))
    sd[2 * k:3 * k] /= np.maximum(np.abs(sol.x[2 * k:3 * k]), 1e-300)  # of log |r|
    fitted = [FittedMode(m, (float(sd[i]), float(sd[k + i]), float(sd[2 * k + i])))
              for i, m in enumerate(modes_of(sol.x))]
    fitted.sort(key=lambda m: m.mode.f_hz)
    return (tuple(fitted), math.exp(sol.x[-1]), float(sd[-1]), float(np.sqrt(np.mean(r * r))),
            psd_of(sol.x))
