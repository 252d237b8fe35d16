"""Race waviness and roughness (:class:`~bearing_ros.physics.rig.Surface`): the random radial
profile of each race, as a table the kernel reads and as a function the reference reads.

A race's profile is ``r(a) = sum_q A_q cos(q a + phi_q)`` over the wave numbers q per turn, with
a flat amplitude ``A_q`` within each band (waviness: q = 2 .. waves_split - 1; roughness:
waves_split .. waves_max; wave 1 would be an eccentricity, a rigid offset) scaled to the band's
RMS, and phases phi_q uniform from ``SeedSequence((seed, race))`` (race 0 outer, 1 inner). The
table samples it at ``POINTS_PER_WAVE`` points per shortest wave (a power of two); both the
kernel (:mod:`bearing_ros.physics.kernels.surface`) and the reference
(:mod:`bearing_ros.physics.reference`) interpolate that table linearly, so they read one
function.
"""

from __future__ import annotations

import math

import numpy as np

from .rig import Surface

POINTS_PER_WAVE = 8
"""Table points per period of the shortest wave (linear interpolation keeps its amplitude to
sinc^2(1/8) = 0.95 of the series' and adds harmonics 25 dB below)."""
OUTER, INNER = 0, 1


def table_points(surface: Surface) -> int:
    """Points of the table over one turn: a power of two, ``POINTS_PER_WAVE`` per shortest
    wave at least."""
    return 1 << max(4, math.ceil(math.log2(POINTS_PER_WAVE * surface.waves_max)))


def _band(nt: int, low: int, high: int, rms_um: float, rng: np.random.Generator) -> np.ndarray:
    """One band's profile on ``nt`` points, m: waves low .. high (inclusive), flat amplitude,
    random phases, RMS ``rms_um`` (zero for an empty band or no amplitude)."""
    phases = rng.uniform(0.0, 2 * np.pi, max(0, high - low + 1))
    if rms_um <= 0 or high < low:
        return np.zeros(nt)
    spectrum = np.zeros(nt // 2 + 1, dtype=complex)
    spectrum[low:high + 1] = np.exp(1j * phases)
    profile = np.fft.irfft(spectrum, nt)
    return profile * (rms_um * 1e-6 / np.sqrt(np.mean(profile * profile)))


def race_profiles(surface: Surface) -> np.ndarray:
    """The profiles (2, nt) of the outer and the inner race at the angles ``2 pi k / nt``, m
    (positive: the race stands proud, the ball is pressed deeper)."""
    nt = table_points(surface)
    out = np.empty((2, nt))
    for race in (OUTER, INNER):
        rng = np.random.default_rng(np.random.SeedSequence((surface.seed, race)))
        out[race] = (_band(nt, 2, surface.waves_split - 1, surface.waviness_um, rng)
                     + _band(nt, surface.waves_split, surface.waves_max, surface.roughness_um,
                             rng))
    return out


def kernel_table(profiles: np.ndarray) -> np.ndarray:
    """The kernel's table (2, nt + 1): the profiles with the first column repeated at the end
    (the wrap)."""
    return np.ascontiguousarray(np.concatenate([profiles, profiles[:, :1]], axis=1))


def profile_at(profiles: np.ndarray, race: int, angle: np.ndarray | float) -> np.ndarray:
    """The profile of ``race`` at ``angle`` (rad, any value), m: the kernel's interpolation."""
    nt = profiles.shape[1]
    grid = 2 * np.pi * np.arange(nt + 1) / nt
    return np.interp(np.mod(angle, 2 * np.pi), grid, np.append(profiles[race],
                                                                profiles[race, 0]))
