"""Fast compiled integrator of the 6-DOF bearing model: a gap-free stream of sensor acceleration.

The model's equations are those of :mod:`bearing_ros.physics.model` (read them there); this module
only solves them, faster than real time, and is checked against
:mod:`bearing_ros.physics.reference`.

Method (numba kernels in :mod:`bearing_ros.physics.kernels`, ``cache=True``, the whole time loop
compiled; this module is the Python shell: the stream, its filter, noise and slip draws):

* **Time stepping.** Butcher's explicit 7-stage Runge-Kutta method of order 6 with a fixed step
  ``h = 1 / (M fs)``, one step per sample of a fine grid, ``M = oversample_for(fs)`` (3 at
  25.6 kHz; larger below 25.6 kHz so the fine rate never drops under ``MIN_FINE_RATE_HZ``). The
  system is not stiff (highest mode about 8.9 kHz, ``omega h ~ 0.7`` at 76.8 kHz), so an explicit
  method is right. Measured against the reference over 0.1 s at the defaults: RK6 at 3x gives
  0.09-0.12 % waveform error, RK6 at 4x 0.02 %, classical RK4 needs 8x for 0.07 % (and 1-2 % at
  4x), so RK6 at 3x is the cheapest way under the 0.2 % target.
* **Kinematic breakpoints.** The cage angle relative to the spall, reduced to one ball pitch
  around the nearest ball, is a kernel state; steps are split exactly where a ball enters or
  leaves the spall (the defect depth steps the contact deflection there) and where the nearest
  ball changes (the pass boundary, where a new slip value starts). Without the split every defect
  edge would make the method first order. A ball spall's phase is its spin angle (period pi: it
  meets a race every half turn); a geometric spall's drop follows the phase at every RK stage,
  with breakpoints also at its centre and floor edges, where the drop's slope jumps.
* **Contact events.** The contact-damping term ``C delta'`` switches on and off where a ball's
  deflection crosses zero, a jump of the right-hand side at a state-dependent time. Measured on
  0.1 s at 1500 rpm / 1600 N / 20 um: stepping over it leaves a first-order error of 1-4 % (RK4 at
  8x, 3.7 % normal, 1 % outer/inner: each switch excites ringing); locating it brings the error
  down to the method's own (0.07 % for RK4 at 8x). So the damping flag of every ball is frozen
  during a step; after the step the sign of every ``delta_i`` is checked, and where one disagrees
  with its flag the crossing time is found on the cubic Hermite interpolant of ``delta_i`` (values
  and full time derivatives at both ends), the step is redone up to that time, the flag toggled
  and the rest of the step taken (about 180 switches/s normal, 480/s inner race). The Hertz term
  ``K max(delta, 0)^1.5`` is C^1 and is evaluated as it stands. The equations are unchanged: the
  only approximation is the located crossing time.
* **Right-hand side.** Written once, as scalar functions inlined into both kernels
  (``inline="always"``): a ball's contact line, deflection and force, the sensor's spring force
  and acceleration (the output), the accelerations of shaft, housing and sensor. The scalar
  kernel calls them for one case and sums the balls; the lock-step kernel calls them per case
  inside its loops over the cases, which LLVM vectorises (their branches become masked selects).
  One ``cos/sin`` pair of the cage angle per step, turned to each stage and ball by precomputed
  rotations; ``delta^1.5`` as ``d sqrt(d)`` only for balls in contact; no allocation, no array
  views (numba reference-counts those: an atomic operation each), scalars passed to the inlined
  helpers.
* **Output.** Sensor acceleration ``(X_r'', Y_r'')`` on the fine grid, decimated by M
  (:mod:`~bearing_ros.physics.decimation`: a linear-phase Kaiser FIR centred on each output time,
  so output sample k is the filtered acceleration at exactly ``t_k = k / fs``); before t = 0 the
  fine signal is held at its first value. The filter history is carried across chunks, so any
  chunking gives the one-shot output.
* **Realism (off by default, seeded).** White Gaussian sensor noise of a given RMS, added to the
  output samples; random cage slip: for every ball pass (one ball pitch of cage rotation relative
  to the spall) the relative speed is scaled by ``1 + eps``, eps uniform in
  ``[-cage_slip, cage_slip]``, drawn in advance in the order of the passes (never inside the
  right-hand side). Noise and slip draw from two independent streams spawned from ``seed``.
* **Batch** (:func:`bearing_ros.physics.batch.simulate_batch`). Cases with the same speed,
  step and ball count and no slip run in lock-step blocks of ``LOCKSTEP_LANES``
  (:func:`~bearing_ros.physics.kernels.lockstep`; the last block padded): the state is laid out
  (component, case) so the inner loops run over cases in SIMD, branch-free, with the ball angles
  shared and balls that no case of the block can touch skipped; a case whose step holds a
  breakpoint or a contact switch is redone alone by the scalar kernel for that step (about 0.5 %
  of case-steps). Cases with slip (their own ball angles) run one by one. Blocks and cases are
  spread over the cores by one thread pool for the process, a thread per core it may use (the
  kernels release the GIL). The batch drives each case's :class:`StreamingSimulator` through its
  public kernel interface (``kernel``, ``fine_needed``, ``finish``). Case k equals the single
  stream with seed ``case_seed(seed, k)`` to rounding (the shared cage angle is re-synchronised
  every ``_RESYNC_STEPS`` steps instead of at the case's own breakpoints).

Live changes (:meth:`StreamingSimulator.set_operating`) keep the mechanical state, the cage and
shaft angles and the filter history; the new conditions apply from the integrator's current time,
which runs the filter's half length (76 fine steps, about 1 ms) ahead of the next output sample
(the centred filter looks that far ahead), so the change shows from the next chunk on.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..defaults import FS_HZ
from ..limits import LIMITS
from .decimation import decimate, decimation_filter, lowpass_taps, oversample_for
from .kernels import MAX_BALLS, KernelState, integrate, rig_arrays
from .model import Model, Operating
from .rig import Realism
from .speed import SpeedProfile

MAX_CAGE_SLIP = LIMITS["cage_slip"].high
"""Largest accepted cage-slip amplitude (fraction of the ball-pass speed)."""
GROWTH_UPDATE_S = 0.01
"""A growing spall's width in force is updated every this much stream time, s (on the fine
grid, whatever the chunking)."""


# --- the Python shell around the kernels --------------------------------------------------------

def _check_positive(name: str, value: float) -> float:
    if not (isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value)
            and value > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return float(value)


def _check_non_negative(name: str, value: float) -> float:
    if not (isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value)
            and value >= 0):
        raise ValueError(f"{name} must be a non-negative finite number, got {value!r}")
    return float(value)


def sample_count(name: str, seconds: float, fs_hz: float) -> int:
    """Samples in ``seconds`` at ``fs_hz``, rounded.

    Raises:
        ValueError: naming ``name``, for a negative or non-finite ``seconds``.
    """
    return int(round(_check_non_negative(name, seconds) * fs_hz))


class StreamingSimulator:
    """Gap-free stream of sensor acceleration from one model.

    Starts from the static equilibrium at t = 0 (cage angle 0, inner-race spall at the bottom).
    ``next(n)`` returns the next n samples of ``(X_r'', Y_r'')`` in m/s^2 at ``fs_hz``;
    ``set_operating`` changes clearance, load, speed, condition or defect between chunks without
    restarting (state, angles and filter history carry over).

    Args:
        model: the model (its bearing and structure stay fixed for the stream's life).
        fs_hz: output sample rate, Hz.
        noise_rms: RMS of white Gaussian sensor noise added to the output, m/s^2 (0 = off).
        seed: seeds the noise and the cage slip (two independent streams); None = fresh entropy.
        cage_slip: amplitude of the random cage slip per ball pass, as a fraction of the
            ball-pass speed (0 = off; 0.01-0.02 is typical; at most ``MAX_CAGE_SLIP``).
        defect_growth_mm_per_h: the spall's width grows by this much per hour of running, mm/h
            (0 = off), from the model's width at the start or at the last
            :meth:`set_operating`, updated every ``GROWTH_UPDATE_S``, up to the largest width
            the model takes (:attr:`max_width_mm`); :attr:`model` holds the width in force.
        rpm_profile: the shaft speed over time (None: the model's speed throughout); it
            overrides the model's speed, which only says where the profile is constant at it
            (there the constant-speed path runs). Each fine step takes the profile's mean speed
            over the step, so the angles at step ends are its exact integral.
        realism: the rig's own sources and chain (:class:`~bearing_ros.physics.rig.Realism`;
            None or all off: the paper's model, the plain kernel, bit for bit). A surface or
            modes run the kernel's rig variant (:mod:`~bearing_ros.physics.kernels.surface`),
            the rest the output chain (:class:`~bearing_ros.physics.chain.OutputChain`) on the
            decimated stream; its ``cage_slip`` holds when ``cage_slip`` is 0.
        sensor_gain: the gain the caller puts on the output (the DAQ's numbers are divided by
            it, see :mod:`~bearing_ros.physics.rig`).
        force_output: output the bearing force on the housing (N, static load removed, through
            the decimation filter) instead of the sensor acceleration, the chain not run (the
            source spectrum of :mod:`~bearing_ros.analysis.rigfit`).
    """

    def __init__(self, model: Model, fs_hz: float = FS_HZ, *, noise_rms: float = 0.0,
                 seed: int | None = None, cage_slip: float = 0.0,
                 defect_growth_mm_per_h: float = 0.0,
                 rpm_profile: SpeedProfile | None = None, realism: Realism | None = None,
                 sensor_gain: float = 1.0, force_output: bool = False) -> None:
        if not isinstance(model, Model):
            raise ValueError("model must be a bearing_ros.physics.model.Model, "
                             f"got {type(model).__name__}")
        if model.n_balls > MAX_BALLS:
            raise ValueError(f"at most {MAX_BALLS} balls are supported, got {model.n_balls}")
        self._fs = _check_positive("fs_hz", fs_hz)
        self._noise_rms = _check_non_negative("noise_rms", noise_rms)
        if realism is not None and not isinstance(realism, Realism):
            raise ValueError("realism must be a bearing_ros.physics.rig.Realism, "
                             f"got {type(realism).__name__}")
        self._realism = realism or Realism()
        self._cage_slip = _check_non_negative("cage_slip", cage_slip) or self._realism.cage_slip
        if self._cage_slip > MAX_CAGE_SLIP:
            raise ValueError(f"cage_slip must lie in [0, {MAX_CAGE_SLIP}], got {cage_slip!r}")
        if seed is not None and not (isinstance(seed, (int, np.integer)) and seed >= 0):
            raise ValueError(f"seed must be a non-negative integer or None, got {seed!r}")
        noise_seq, slip_seq = np.random.SeedSequence(seed).spawn(2)
        self._noise_rng = np.random.default_rng(noise_seq)
        self._slip_rng = np.random.default_rng(slip_seq)
        self._oversample = oversample_for(self._fs)
        self._taps = decimation_filter(self._oversample)
        self._delay = (self._taps.size - 1) // 2
        self._slips = np.zeros(1)
        first_slip = self._draw_slips(1)[0] if self._cage_slip > 0 else 0.0
        self._kernel = KernelState.at_equilibrium(model, self._step_s(), first_slip,
                                                  self._kernel_rig(model, force_output))
        self._rows = 2 if self._kernel.rig is None else 4  # the kernel's output rows
        self._chain = None
        if self._realism.chain_on and not force_output:
            from .chain import OutputChain

            self._chain = OutputChain(self._realism, self._fs,
                                      _check_positive("sensor_gain", sensor_gain), seed,
                                      lowpass_taps(1))
        uses_force = force_output or (self._chain is not None and self._chain.uses_force)
        self._take = slice(2, 4) if uses_force else slice(0, 2)  # the bearing force, the sensor
        self._model = model
        if rpm_profile is not None and not isinstance(rpm_profile, SpeedProfile):
            raise ValueError("rpm_profile must be a bearing_ros.physics.speed.SpeedProfile, "
                             f"got {type(rpm_profile).__name__}")
        self._profile = rpm_profile or SpeedProfile.constant(model.operating.rpm)
        self._varied = False  # whether the kernel's speeds are those of a varying step
        self._growth = float(LIMITS["defect_growth_mm_per_h"].check(
            "defect_growth_mm_per_h", defect_growth_mm_per_h))
        self._growth_from = (model.operating.defect_width_mm, 0.0)  # (width mm, time s)
        self._fine = np.empty((2, 0))  # the fine samples later outputs still need
        self._produced = -1  # index of the last fine sample integrated
        self._emitted = 0

    def _kernel_rig(self, model: Model, force_output: bool) -> tuple | None:
        """The kernel's rig arrays for :attr:`realism` (None: the plain kernel)."""
        if not (self._realism.kernel_rig or force_output):
            return None
        table = offsets = None
        if self._realism.surface.on:
            from .surface import ball_offsets, kernel_table, race_profiles

            table = kernel_table(race_profiles(self._realism.surface))
            offsets = ball_offsets(self._realism.surface, model.n_balls)
        return rig_arrays(table, model.n_balls, offsets)

    # read-only views
    @property
    def realism(self) -> Realism:
        """The rig's sources and chain simulated (all off: the paper's model)."""
        return self._realism

    @property
    def model(self) -> Model:
        """The current model."""
        return self._model

    @property
    def fs_hz(self) -> float:
        """Output sample rate, Hz."""
        return self._fs

    @property
    def samples_emitted(self) -> int:
        """Samples returned so far."""
        return self._emitted

    @property
    def t(self) -> float:
        """Simulated time of the next output sample, s."""
        return self._emitted / self._fs

    @property
    def oversample(self) -> int:
        """Integration steps per output sample."""
        return self._oversample

    @property
    def state(self) -> np.ndarray:
        """Copy of the mechanical state (12,) at the integrator's time (SI, see model.py)."""
        return self._kernel.y.copy()

    @property
    def integrator_time(self) -> float:
        """Time the mechanical state belongs to, s (ahead of :attr:`t` by the FIR look-ahead)."""
        return (self._produced + 1) / (self._fs * self._oversample)

    @property
    def contact_events(self) -> int:
        """Contact-damping switches located so far."""
        return self._kernel.contact_events

    @property
    def rpm_profile(self) -> SpeedProfile:
        """The shaft speed over time (knots in stream time), rev/min."""
        return self._profile

    def speed_rpm(self, first: int, n: int) -> np.ndarray:
        """Instantaneous shaft speed at output samples ``first`` .. ``first + n - 1``, rev/min."""
        return self._profile.rpm_at((first + np.arange(n)) / self._fs)

    @property
    def cage_slip(self) -> float:
        """Amplitude of the random cage slip per ball pass (fraction of the ball-pass speed)."""
        return self._cage_slip

    @property
    def kernel(self) -> KernelState:
        """The compiled kernels' state of this stream (live: a kernel call advances it).

        For schedulers that integrate many streams at once
        (:mod:`bearing_ros.physics.batch`): integrate :meth:`fine_needed` steps of it, then
        hand the fine samples to :meth:`finish`.
        """
        return self._kernel

    def _step_s(self) -> float:
        return 1.0 / (self._fs * self._oversample)

    def _draw_slips(self, n: int) -> np.ndarray:
        return self._slip_rng.uniform(-self._cage_slip, self._cage_slip, n)

    def set_operating(self, operating: Operating, rpm_ramp_s: float = 0.0) -> None:
        """Change the operating conditions from the next :meth:`next` on; the state carries over.

        A new speed (``operating.rpm`` unlike the current model's) is reached over
        ``rpm_ramp_s`` (s, linearly from the speed at the integrator's time; 0: at once); the
        speed profile is cut there. Other changes leave the profile alone.

        Raises:
            ValueError: for anything but an :class:`Operating` (which validates its ranges) or
                a ramp outside ``LIMITS['rpm_ramp_s']``.
        """
        if not isinstance(operating, Operating):
            raise ValueError(f"operating must be a bearing_ros.physics.model.Operating, "
                             f"got {type(operating).__name__}")
        LIMITS["rpm_ramp_s"].check("rpm_ramp_s", rpm_ramp_s)
        model = Model(self._model.bearing, self._model.structure, operating)
        now = self.integrator_time
        self._growth_from = (operating.defect_width_mm, now)
        if operating.rpm != self._model.operating.rpm:
            self._profile = self._profile.ramp(now, operating.rpm, rpm_ramp_s)
        self._kernel.install(model, self._step_s())
        self._varied = False
        self._model = model

    @property
    def defect_growth_mm_per_h(self) -> float:
        """Growth of the spall's width per hour of running, mm/h (0: none)."""
        return self._growth

    def set_defect_growth(self, mm_per_h: float) -> None:
        """Grow the spall at ``mm_per_h`` from the width in force now (see the class)."""
        self._growth = float(LIMITS["defect_growth_mm_per_h"].check("defect_growth_mm_per_h",
                                                                   mm_per_h))
        self._growth_from = (self._model.operating.defect_width_mm, self.integrator_time)

    @property
    def max_width_mm(self) -> float:
        """The largest spall width a growing spall reaches, mm: the width limit, or just below
        the ball diameter where that is smaller (the ball-in-spall depth needs W < d_b)."""
        return min(LIMITS["defect_width_mm"].high, 0.999 * self._model.bearing.ball_diameter * 1e3)

    def _grow(self, t: float) -> None:
        """Put the width of time ``t`` (s) in force."""
        width0, since = self._growth_from
        width = max(width0, min(self.max_width_mm, width0 + self._growth * (t - since) / 3600.0))
        if width != self._model.operating.defect_width_mm:
            self._model = Model(self._model.bearing, self._model.structure,
                                replace(self._model.operating, defect_width_mm=width))
            self._kernel.install(self._model, self._step_s())

    def fine_needed(self, n: int) -> int:
        """Fine steps still to integrate before ``n`` more output samples can be filtered."""
        last = (self._emitted + n - 1) * self._oversample + self._delay
        return max(0, last - self._produced)

    def _slip_buffer(self, fine: int, speeds: np.ndarray | None) -> np.ndarray:
        """Unused slip draws, topped up to cover ``fine`` more steps (kept in draw order) at the
        model's speed or the fastest of ``speeds`` (rad/s)."""
        if self._cage_slip == 0:
            return self._slips
        self._slips = self._slips[self._kernel.take_used_slips():]
        fastest = None if speeds is None else float(np.max(speeds))
        passes = self._kernel.passes(fine, fastest) * (1 + MAX_CAGE_SLIP)
        short = int(passes) + 2 - self._slips.size
        if short > 0:
            self._slips = np.concatenate([self._slips, self._draw_slips(short)])
        return self._slips

    def finish(self, fine: np.ndarray, n: int) -> np.ndarray:
        """The next n output samples (2, n), m/s^2, from the :meth:`fine_needed` fine samples
        ``fine`` (2, m; 4 with the kernel's rig variant) the kernel has just integrated from
        :attr:`kernel`: filtered, through the rig's chain, with noise.

        Drops the fine samples no later output needs.
        """
        fine = fine[self._take]
        if self._produced < 0:  # before t = 0 the fine signal is held at its first value
            self._fine = np.repeat(fine[:, :1], self._delay, axis=1)
        self._fine = np.concatenate([self._fine, fine], axis=1)
        self._produced += fine.shape[1]
        out = decimate(self._fine, self._taps, self._oversample, n)
        self._fine = self._fine[:, n * self._oversample:]
        if self._chain is not None:
            out = self._chain.run(out, self._emitted, self._profile)
        self._emitted += n
        if self._noise_rms > 0:
            out += self._noise_rms * self._noise_rng.standard_normal((n, 2)).T
        return out

    def next(self, n: int) -> np.ndarray:
        """The next n samples, (2, n) float64: X_r'', Y_r'' in m/s^2.

        Raises:
            ValueError: for a negative or non-integer n.
        """
        if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 0:
            raise ValueError(f"n must be a non-negative integer, got {n!r}")
        if n == 0:
            return np.zeros((2, 0))
        steps = self.fine_needed(n)
        speeds = self.fine_speeds(steps)
        slips = self._slip_buffer(steps, speeds)
        if self._growth == 0:
            fine = np.empty((self._rows, steps))
            integrate(self._kernel, slips, self._cage_slip > 0, fine, speeds)
            return self.finish(fine, n)
        # a growing spall: the width is updated at fixed fine steps, whatever the chunking
        every = int(round(GROWTH_UPDATE_S * self._fs * self._oversample))
        first = self._produced + 1
        cuts = [first] + list(range((first // every + 1) * every, first + steps, every))
        parts = []
        for a, b in zip(cuts, cuts[1:] + [first + steps]):
            if a % every == 0:
                self._grow(a * self._step_s())
            part = np.empty((self._rows, b - a))
            integrate(self._kernel, slips, self._cage_slip > 0, part,
                      None if speeds is None else speeds[a - first:b - first])
            parts.append(part)
        self._varied = speeds is not None
        return self.finish(np.concatenate(parts, axis=1) if parts else
                           np.empty((self._rows, 0)), n)

    def fine_speeds(self, steps: int) -> np.ndarray | None:
        """The mean shaft speed (rad/s) of each of the next ``steps`` fine steps, or None where
        the speed stays the model's throughout (the constant-speed kernel path); readies the
        kernel for that path after varying steps."""
        h = self._step_s()
        t0 = (self._produced + 1) * h
        if self._profile.constant_over(t0, t0 + steps * h) == self._model.operating.rpm:
            if self._varied:
                self._kernel.set_speed(self._model.omega_shaft)
                self._varied = False
            return None
        self._varied = True
        return self._profile.mean_speeds(t0, h, steps)


def simulate(model: Model, duration_s: float, fs_hz: float = FS_HZ, *, settle_s: float = 0.0,
             noise_rms: float = 0.0, seed: int | None = None, cage_slip: float = 0.0,
             defect_growth_mm_per_h: float = 0.0,
             rpm_profile: SpeedProfile | None = None, realism: Realism | None = None,
             sensor_gain: float = 1.0) -> np.ndarray:
    """Sensor acceleration (2, n), m/s^2, n = round(duration_s * fs_hz), after settle_s discarded.

    See :class:`StreamingSimulator` for the arguments (the profile's times count from the
    start, settling included).
    """
    sim = StreamingSimulator(model, fs_hz, noise_rms=noise_rms, seed=seed, cage_slip=cage_slip,
                             defect_growth_mm_per_h=defect_growth_mm_per_h,
                             rpm_profile=rpm_profile, realism=realism, sensor_gain=sensor_gain)
    n = sample_count("duration_s", duration_s, sim.fs_hz)
    sim.next(sample_count("settle_s", settle_s, sim.fs_hz))
    return sim.next(n)
