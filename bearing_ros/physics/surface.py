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

**Ball spacing.** The balls of a real cage do not sit exactly 2 pi / N_b apart: each has the play
of its pocket. Ball i reads the profiles at its nominal angle plus ``d_i``
(:func:`ball_offsets`; RMS ``spacing_deg``, fixed over the run). This matters because the set
of nominal places repeats every 2 pi / N_b of cage rotation: with exact spacing the force of a
race's whole profile is periodic at the ball-pass frequency, and so is the envelope of its
broadband roughness response, a healthy bearing then showing ball-pass lines as strong as a
fault's. With offsets a wave q per turn adds up over the balls with the phases ``q d_i``: for
``q * rms >> 1`` (roughness: a 0.4 deg RMS is 2 rad at q = 300) incoherently, its power spread
over the cage's harmonics, while the long waves (waviness, q * rms << 1) keep their ball-pass
lines. The offsets are applied to the profile lookups only: in the contact geometry (cos and
sin of the ball's angle) a fraction of a degree changes the force's projections by under 1 %,
and in a spall's timing it would move each impact by about 1 % of the ball-pass period, a
jitter the cage slip already stands for, so the kernel's spall logic keeps the exact pitch.
"""

from __future__ import annotations

import math

import numpy as np

from .rig import Surface

POINTS_PER_WAVE = 8
"""Table points per period of the shortest wave (linear interpolation keeps its amplitude to
sinc^2(1/8) = 0.95 of the series' and adds harmonics 25 dB below)."""
OUTER, INNER = 0, 1
SPACING_STREAM = 2
"""The seed stream of the ball offsets (0 and 1 are the outer and inner race's profiles)."""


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


def ball_offsets(surface: Surface, n_balls: int) -> np.ndarray:
    """Each ball's offset (n_balls,) from its nominal place ``2 pi i / n_balls`` in the cage,
    rad: normal draws from ``SeedSequence((seed, 2))`` with their mean removed (a common offset
    is the cage's phase), scaled to the RMS ``spacing_deg``; zeros at 0."""
    if surface.spacing_deg <= 0 or n_balls < 2:
        return np.zeros(n_balls)
    rng = np.random.default_rng(np.random.SeedSequence((surface.seed, SPACING_STREAM)))
    d = rng.standard_normal(n_balls)
    d -= d.mean()
    return d * (math.radians(surface.spacing_deg) / math.sqrt(float(np.mean(d * d))))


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
