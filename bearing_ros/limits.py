"""The ranges of the numbers a person types: one table read by the command-line options
(:mod:`bearing_ros.commands.common`), the node parameters (:mod:`bearing_ros.nodes.common`) and
the model's own checks (:class:`bearing_ros.physics.model.Operating`) and the stream metadata's
(:meth:`bearing_ros.io.stream.StreamMeta.checked`), so that a value is accepted or refused in the
same way, with the same one-line reason, wherever it is given. A refusal that echoes a value
shows it through :func:`shown`: the first :data:`SHOWN_CHARS` characters and the length.

Pure Python; it imports nothing of the package, so every layer may read it.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import Any, Mapping


@dataclass(frozen=True)
class Limit:
    """The values one quantity may take.

    Attributes:
        description: what it is, without the unit (help texts, parameter descriptors).
        low, high: the bounds, both included unless ``low_open``.
        unit: the unit a person types it in ('' for a plain number).
        low_open: whether ``low`` itself is refused.
        integer: whether only whole numbers are taken.
        note: why the range is what it is, appended to a refusal.
    """

    description: str
    low: float
    high: float
    unit: str = ""
    low_open: bool = False
    integer: bool = False
    note: str = ""

    @property
    def label(self) -> str:
        """``description, unit``: the text of a help line or a parameter descriptor."""
        return f"{self.description}, {self.unit}" if self.unit else self.description

    def interval(self) -> str:
        """``[0, 20000] rev/min``, ``(0, 1e+05] N``."""
        text = f"{'(' if self.low_open else '['}{_number(self.low)}, {_number(self.high)}]"
        return f"{text} {self.unit}" if self.unit else text

    def contains(self, value: float) -> bool:
        try:
            value = float(value)
        except OverflowError:  # an integer beyond any float
            return False
        above = value > self.low if self.low_open else value >= self.low
        return math.isfinite(value) and above and value <= self.high

    def refusal(self, value: Any, echo: bool = True) -> str | None:
        """Why ``value`` is refused (``must lie in [0, 500] um, got 900``), or None; without
        ``echo`` the value is not shown (a value read from a user's file)."""
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            return "must be a number" + (f", got {shown(value)}" if echo else "")
        if self.integer and not isinstance(value, numbers.Integral):
            return (f"must be a whole number in {self.interval()}"
                    + (f", got {shown(value)}" if echo else ""))
        if not self.contains(value):
            return (f"must lie in {self.interval()}" + (f", got {_number(value)}" if echo else "")
                    + (f" ({self.note})" if self.note else ""))
        return None

    def reason(self, name: str, value: Any, echo: bool = True) -> str | None:
        """Why ``value`` is refused for ``name`` (one line), or None when it is taken."""
        refusal = self.refusal(value, echo)
        return None if refusal is None else f"{name} {refusal}"

    def check(self, name: str, value: Any, echo: bool = True) -> Any:
        """``value`` itself when it is taken.

        Raises:
            ValueError: with :meth:`reason`.
        """
        reason = self.reason(name, value, echo)
        if reason:
            raise ValueError(reason)
        return value


SHOWN_CHARS = 80
"""How much of a value a refusal echoes (:func:`shown`)."""
PATH_SHOWN_CHARS = 4096
"""How much of a file's name a message shows (:func:`shown_path`): Linux's ``PATH_MAX``, so a
name the system can open is shown whole."""


def shown(value: Any, quote: bool = True, chars: int = SHOWN_CHARS) -> str:
    """A value as a refusal echoes it: its ``repr`` (a text without quotes when not
    ``quote``), or for a longer one its first ``chars`` characters and its length
    (``'xxxx...'... (10000000 characters)``), so that a 10 MB value makes no 10 MB log line."""
    if isinstance(value, str):
        head = value[:chars]
        text = repr(head) if quote else head
        return text if len(value) <= chars else f"{text}... ({len(value)} characters)"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        text = repr(value)
    elif isinstance(value, numbers.Integral):  # a 5000-digit integer has no repr
        text = str(int(value)) if int(value).bit_length() <= 256 else _number(value)
    else:
        text = repr(float(value))
    if len(text) <= chars:
        return text
    return f"{text[:chars]}... ({len(text)} characters)"


def shown_path(path: Any) -> str:
    """A file's name as a message shows it: whole, unquoted, up to :data:`PATH_SHOWN_CHARS`
    (a longer text is no name of a file, and is cut as :func:`shown` cuts)."""
    return shown(str(path), False, PATH_SHOWN_CHARS)


def _number(value: float) -> str:
    """``20000``, ``2147483647``, ``0.2``, ``1e+06`` (whole numbers in full up to 1e10; an
    integer beyond any float by its digit count)."""
    try:
        number = float(value)
    except OverflowError:
        return f"an integer of {int(value).bit_length()} bits"
    if math.isfinite(number) and number.is_integer() and abs(number) < 1e10:
        return str(int(number))
    return f"{number:g}"


LIMITS: Mapping[str, Limit] = MappingProxyType({
    # the operating point (physics.model.Operating)
    "rpm": Limit("shaft speed (0: a stopped machine)", 0.0, 20000.0, "rev/min"),
    "load_n": Limit("radial load on the shaft", 0.0, 1e5, "N", low_open=True,
                    note="a bearing needs some load"),
    "clearance_um": Limit("diametral radial internal clearance c", 0.0, 500.0, "um"),
    "defect_width_mm": Limit("spall width in the rolling direction", 0.0, 5.0, "mm"),
    "defect_depth_mm": Limit("spall depth (caps the ball-in-spall drop)", 0.0, 1.0, "mm"),
    "defect_angle_deg": Limit("a race spall's position from the load-zone centre (outer race; "
                              "inner race: at t = 0), in the rolling direction: 0 in the load "
                              "zone (CWRU's 6:00), 90 beside it (3:00), 180 opposite (12:00)",
                              -180.0, 180.0, "deg"),
    # the rig (physics.model.Structure and the sensor's gain: a structure file)
    "shaft_mass_kg": Limit("shaft mass m_s", 0.0, 1e4, "kg", low_open=True),
    "housing_mass_kg": Limit("housing mass m_h", 0.0, 1e4, "kg", low_open=True),
    "sensor_mass_kg": Limit("sensor mass m_r", 0.0, 100.0, "kg", low_open=True),
    "housing_stiffness_n_per_m": Limit("housing stiffness K_h", 0.0, 1e13, "N/m", low_open=True),
    "sensor_stiffness_n_per_m": Limit("sensor mounting stiffness K_r", 0.0, 1e13, "N/m",
                                      low_open=True),
    "housing_damping_ns_per_m": Limit("housing damping C_h", 0.0, 1e8, "N s/m"),
    "sensor_damping_ns_per_m": Limit("sensor mounting damping C_r", 0.0, 1e8, "N s/m"),
    "contact_damping_ratio": Limit("contact damping ratio zeta of the balls", 0.0, 1.0),
    "youngs_pa": Limit("Young's modulus of balls and rings", 1e9, 1e13, "Pa"),
    "poisson": Limit("Poisson's ratio of balls and rings", 0.0, 0.5, low_open=True),
    "sensor_gain": Limit("the sensor's sensitivity over its nominal one (the output is gain x "
                         "acceleration + noise)", 0.0, 100.0, low_open=True),
    # a rig file's sections (physics.rig: the rig's own sources and measurement chain)
    "surface.waviness_um": Limit("RMS race waviness (waves 2 to waves_split - 1)", 0.0, 10.0,
                                 "um"),
    "surface.roughness_um": Limit("RMS race roughness (waves waves_split to waves_max)", 0.0,
                                  5.0, "um"),
    "surface.waves_split": Limit("first roughness wave per turn", 2, 4096, integer=True),
    "surface.waves_max": Limit("last roughness wave per turn", 2, 4096, integer=True),
    "surface.seed": Limit("seed of the race profiles", 0, 2**31 - 1, integer=True),
    "surface.spacing_deg": Limit("RMS offset of a ball from its nominal place in the cage (its "
                                 "pocket's play), where it reads the race profiles", 0.0, 5.0,
                                 "deg"),
    "shaft_forces.unbalance_kg_m": Limit("shaft unbalance m e (force m e w^2 at 1x)", 0.0, 1.0,
                                         "kg m"),
    "shaft_forces.misalignment_n": Limit("misalignment force at 2x", 0.0, 1e5, "N"),
    "shaft_forces.misalignment_phase_deg": Limit("phase of the 2x force", -360.0, 360.0, "deg"),
    "machine.force_n_per_rthz": Limit("broadband machine force, amplitude spectral density", 0.0,
                                      1e3, "N/sqrt(Hz)"),
    "modes.f_hz": Limit("structural mode frequency", 0.0, 1e5, "Hz", low_open=True),
    "modes.zeta": Limit("structural mode damping ratio", 0.0, 1.0, low_open=True),
    "modes.participation_m_s2_per_n": Limit("structural mode participation (accelerance at high "
                                            "frequency)", -1e4, 1e4, "(m/s^2)/N"),
    "tones.f_hz": Limit("tone frequency", 0.0, 1e5, "Hz", low_open=True),
    "tones.amp_m_s2": Limit("tone amplitude", 0.0, 1e5, "m/s^2"),
    "tones.width_hz": Limit("tone line width (0: a pure tone)", 0.0, 1e3, "Hz"),
    "daq.noise_m_s2_per_rthz": Limit("sensor noise before the anti-alias filter, amplitude "
                                     "spectral density", 0.0, 100.0, "m/s^2/sqrt(Hz)"),
    "daq.clip_m_s2": Limit("DAQ range, outputs beyond +/- it clipped (0: none)", 0.0, 1e7,
                           "m/s^2"),
    "daq.lsb_m_s2": Limit("DAQ quantisation step (0: none)", 0.0, 1e4, "m/s^2"),
    # a dataset's randomisation of a rig file's sources and chain (dataset.rigs): factors
    "mode_freq_scale": Limit("factor on every mode frequency of the rig file", 0.25, 4.0),
    "mode_zeta_scale": Limit("factor on every mode damping ratio of the rig file", 0.1, 10.0),
    "mode_gain_scale": Limit("factor on every mode participation of the rig file", 0.0, 100.0,
                             low_open=True),
    "surface_scale": Limit("factor on the rig file's race waviness and roughness", 0.0, 100.0),
    "tone_scale": Limit("factor on every tone amplitude of the rig file", 0.0, 100.0),
    "daq_noise_scale": Limit("factor on the rig file's DAQ noise density", 0.0, 100.0),
    "spacing_scale": Limit("factor on the rig file's ball spacing error (surface.spacing_deg)",
                           0.0, 100.0),
    # a dataset record's speed (dataset.spec): linear from rpm to rpm times this over the record
    "rpm_end_ratio": Limit("speed at a record's end over its speed at the start (1: steady, 2: "
                           "a run-up to twice the speed, 0.5: a coast-down to half)", 0.25, 4.0),
    # the simulated stream (simulate, the simulator node)
    "fs_hz": Limit("output sample rate", 1000.0, 204800.0, "Hz",
                   note="below 1 kHz the output cannot hold the fault lines and a band to "
                        "demodulate; above, the integration costs more for nothing (a rate "
                        "below 2.2 times a resonance filters it out, as a real DAQ does)"),
    "noise_rms": Limit("white sensor noise, RMS", 0.0, 1e4, "m/s^2"),
    "cage_slip": Limit("random cage slip per ball pass, fraction of the ball-pass speed", 0.0,
                       0.2),
    "chunk_s": Limit("duration of one published chunk", 0.001, 1.0, "s"),
    "seed": Limit("seed of noise and slip; -1: fresh entropy", -1, 2**31 - 1, integer=True),
    "duration_s": Limit("simulated time written", 0.0, 3600.0, "s", low_open=True),
    "settle_s": Limit("simulated time discarded first", 0.0, 60.0, "s"),
    "defect_growth_mm_per_h": Limit("spall growth in the rolling direction per hour of running "
                                    "(0: none; the width stops at the largest the model takes)",
                                    0.0, 1000.0, "mm/h"),
    "rpm_ramp_s": Limit("time a newly set speed takes to reach (linear ramp; 0: at once)", 0.0,
                        3600.0, "s"),
    # a record to analyse (analyze, the monitor without stream metadata)
    "record_fs_hz": Limit("sample rate of the record", 1000.0, 1e6, "Hz",
                          note="the fault lines and their resonance band need at least 1 kHz"),
    # the monitor's window (monitor node, analyze on a log)
    "window_s": Limit("analysis window", 0.1, 60.0, "s"),
    "hop_s": Limit("time between updates (the window must be a whole number of hops)", 0.01,
                   60.0, "s"),
    "max_chunk_s": Limit("longest chunk analysed (of data; a longer one is refused, counted)",
                         0.01, 600.0, "s"),
    "hysteresis_updates": Limit("windows in a row that move a health level whose interval does "
                                "not decide it (1: no hysteresis)", 1, 1000, integer=True),
    # the recorder and the player
    "chunk_size_kib": Limit("close an MCAP chunk at this size (0: one message per chunk)", 0,
                            1 << 20, "KiB", integer=True),
    "chunk_duration_s": Limit("close an MCAP chunk when its first message is this old: a "
                              "SIGKILL loses at most this much", 0.01, 60.0, "s"),
    "max_bag_size_mb": Limit("start a new file of the bag at this size (0: never)", 0,
                             10_000_000, "MB (10^6 bytes)", integer=True),
    "max_bag_duration_s": Limit("start a new file of the bag after this much recording time "
                                "(0: never)", 0.0, 1e7, "s"),
    "discovery_period_s": Limit("how often to look for publishers of topics not yet recorded",
                                0.05, 10.0, "s"),
    "rate": Limit("playback speed factor (2 = twice as fast)", 0.01, 100.0),
    "start_offset_s": Limit("skip this much of the log's start", 0.0, 1e7, "s"),
    "delay_s": Limit("wait this long before the first message (subscribers match)", 0.0, 3600.0,
                     "s"),
})
"""Every range, by the name of the node parameter (and, with ``-`` for ``_``, of the option)."""

ANALYSED_RPM = replace(LIMITS["rpm"], description="shaft speed", low_open=True,
                       note="the analysis needs a turning shaft; 0 is a stopped machine")
"""The shaft speed of a record to analyse (``analyze``, ``sweep``): a stopped machine has no
fault frequencies."""

STREAM_META_LIMITS: Mapping[str, Limit] = MappingProxyType({
    "fs_hz": LIMITS["record_fs_hz"],
    "first_sample": Limit("stream index of the first sample the metadata holds for", 0,
                          2**63 - 1, integer=True),
    "chunk_s": replace(LIMITS["max_chunk_s"], description="nominal chunk duration (0: not "
                       "stated)", low=0.0),
    "noise_rms": LIMITS["noise_rms"],
    "seed": LIMITS["seed"],
    "defect_growth_mm_per_h": LIMITS["defect_growth_mm_per_h"],
})
"""The ranges of the numeric fields of stream metadata (:class:`bearing_ros.io.stream.
StreamMeta`; those of its operating point are :class:`~bearing_ros.physics.model.Operating`'s,
its speed profile's :class:`~bearing_ros.physics.speed.SpeedProfile`'s): the sample rate is a
record's (a real sensor's may be low), a chunk at most the longest the monitor analyses."""
