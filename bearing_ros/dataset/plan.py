"""From a spec to records and shards: every record's quantities and seed, and which records run
together.

A record depends on the spec and its ``record_id`` alone, never on which other records share its
shard or which worker runs it:

* Its seed is drawn from ``SeedSequence(spec.seed, spawn_key=(record_id,))``, which also gives one
  uniform variate per quantity of :data:`~bearing_ros.dataset.spec.QUANTITIES` (fixed ones too,
  so randomising one more quantity leaves the others' draws as they were), then one for the
  rig file (a spec with several: each equally likely), one for the spall profile (a spec
  drawing among several: each equally likely) and last those of
  :data:`~bearing_ros.dataset.spec.LATER_QUANTITIES` (the speed's, the spall position's, then
  the balls' spacing factor, added later: the words before are those of a plan without them).
  A record of a rig file takes its structure (:mod:`~bearing_ros.dataset.rigs`).
* Random specs cycle through the conditions (record r has ``conditions[r % len]``: the labels are
  balanced); grid specs run through every combination of the grid's axes in
  :data:`~bearing_ros.dataset.spec.QUANTITIES` order (the last axis fastest), ``repeats``
  records each, the quantities off the grid drawn per record as above.

Shards are planned from the records alone (so they too depend on nothing else): records whose
speed is equal and steady and that have no cage slip are cut into blocks of
:data:`~bearing_ros.physics.kernels.LOCKSTEP_LANES` that the batch integrator runs in lock-step;
a remainder of fewer than :data:`LOCKSTEP_MIN` records, and every record with cage slip, a
run-up or coast-down (``rpm_end_ratio`` other than 1), or of a rig file with sources or a chain
(which the batch integrator has no variant for), runs alone (a lock-step block costs nearly as
much part empty as full). Blocks never straddle a shard.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from ..physics.kernels import LOCKSTEP_LANES
from ..physics.model import Operating
from .rigs import realism_on
from .spec import LATER_QUANTITIES, QUANTITIES, STRUCTURE_QUANTITIES, Spec, choose

LOCKSTEP_MIN = 7
"""Fewest records of one speed worth a lock-step block. Measured in CPU time on this machine
(0.5 s records, 25.6 kHz, three runs agreeing to 3 %): a block of 16 cases costs 0.104 core-s,
of 8 0.088, of 4 0.080, one case alone through :func:`~bearing_ros.physics.integrator.simulate`
0.013: a block costs about 0.075 + 0.0018 k, k lone cases 0.013 k, even at k = 7."""
SEED_BITS = 63
"""Record seeds are non-negative int64 (``seed`` column of the manifest)."""
FIRST_WORDS = len(QUANTITIES) - len(LATER_QUANTITIES)
"""Quantities whose variates come before the rig file's and the spall profile's."""
RIG_WORD, PROFILE_WORD = FIRST_WORDS, FIRST_WORDS + 1
"""Indices of the rig file's and the spall profile's variates among a record's variates."""
VARIATE = tuple(k if k < FIRST_WORDS else k + 2 for k in range(len(QUANTITIES)))
"""Index of each quantity's variate (in :data:`QUANTITIES` order) among a record's variates."""


@dataclass(frozen=True)
class Unit:
    """Rows ``start:stop`` of a shard, run in one lock-step block or (``lockstep`` False) one by
    one."""

    lockstep: bool
    start: int
    stop: int


@dataclass
class Plan:
    """Every record (arrays indexed by record id) and the shards.

    Attributes:
        spec: the spec.
        condition: label of each record (str array).
        values: quantity -> float64 array of each record's value.
        seed: each record's seed (int64, :data:`SEED_BITS` bits).
        rig: each record's rig file, an index into ``spec.rigs`` (0 when the spec has none).
        profile: each record's spall profile (str array; the model's default when the spec
            names none).
        shards: record ids of each shard, in row order.
        units: per shard, its lock-step blocks and single records.
    """

    spec: Spec
    condition: np.ndarray
    values: dict[str, np.ndarray]
    seed: np.ndarray
    rig: np.ndarray
    profile: np.ndarray
    shards: list[np.ndarray]
    units: list[list[Unit]]

    def __len__(self) -> int:
        return int(self.seed.size)

    def shard_name(self, index: int) -> str:
        """Path of shard ``index`` relative to the dataset directory."""
        return f"shards/shard-{index:05d}.parquet"


def record_words(seed: int, record_id: int) -> np.ndarray:
    """The record's random words: [0] its seed, then its variates (:data:`VARIATE`,
    :data:`RIG_WORD`, :data:`PROFILE_WORD`) (uint64; a longer state extends a shorter one, so
    the words before those added later are those of a plan without them)."""
    ss = np.random.SeedSequence(seed, spawn_key=(record_id,))
    return ss.generate_state(3 + len(QUANTITIES), np.uint64)


def draw_records(spec: Spec) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray,
                                      np.ndarray, np.ndarray]:
    """Conditions, quantity values, seeds, rig files and spall profiles of every record of
    ``spec`` (see the module)."""
    n = spec.n_records
    condition = np.empty(n, dtype=object)
    values = {q: np.empty(n) for q in QUANTITIES}
    seeds = np.empty(n, dtype=np.int64)
    rigs = np.zeros(n, dtype=np.int64)
    profiles = np.full(n, Operating.defect_profile, dtype=object)
    axes = list(spec.grid)
    combos = itertools.product(*spec.grid.values()) if spec.grid else None
    combo: tuple = ()
    for r in range(n):
        words = record_words(spec.seed, r)
        seeds[r] = int(words[0] >> np.uint64(64 - SEED_BITS))
        u = (words[1:] >> np.uint64(11)).astype(np.float64) * 2.0 ** -53
        if combos is not None and r % spec.repeats == 0:
            combo = next(combos)
        point = dict(zip(axes, combo))
        condition[r] = point.pop("condition") if spec.grid else \
            spec.conditions[r % len(spec.conditions)]
        for k, q in enumerate(QUANTITIES):
            values[q][r] = point[q] if q in point else spec.draws[q].pick(float(u[VARIATE[k]]))
        if spec.profiles:
            profiles[r] = spec.profiles[choose(u[PROFILE_WORD], len(spec.profiles))]
        if spec.rigs:
            rigs[r] = choose(u[RIG_WORD], len(spec.rigs))
            structure = spec.rigs[rigs[r]].rig.structure
            for q in STRUCTURE_QUANTITIES:
                values[q][r] = float(getattr(structure, q))
    return condition.astype(str), values, seeds, rigs, profiles.astype(str)


def plan(spec: Spec) -> Plan:
    """The records of ``spec`` and their shards (see the module docstring)."""
    condition, values, seeds, rigs, profiles = draw_records(spec)
    block = min(LOCKSTEP_LANES, spec.shard_records)
    groups: dict[float, list[int]] = {}
    singles: list[int] = []
    for r in range(len(seeds)):
        if values["cage_slip"][r] > 0 or values["rpm_end_ratio"][r] != 1.0 or \
                (spec.rigs and realism_on(spec.rigs[rigs[r]].rig)):
            singles.append(r)
        else:
            groups.setdefault(float(values["rpm"][r]), []).append(r)
    pieces: list[tuple[bool, list[int]]] = []
    for rpm in sorted(groups):
        members = groups[rpm]
        for lo in range(0, len(members), block):
            chunk = members[lo:lo + block]
            if len(chunk) >= min(LOCKSTEP_MIN, block):
                pieces.append((True, chunk))
            else:
                singles.extend(chunk)
    pieces += [(False, [r]) for r in sorted(singles)]
    shards: list[list[int]] = [[]]
    units: list[list[Unit]] = [[]]
    for lockstep, chunk in pieces:
        if len(shards[-1]) + len(chunk) > spec.shard_records:
            shards.append([])
            units.append([])
        rows = shards[-1]
        if not lockstep and units[-1] and not units[-1][-1].lockstep:
            last = units[-1][-1]
            units[-1][-1] = Unit(False, last.start, last.stop + 1)
        else:
            units[-1].append(Unit(lockstep, len(rows), len(rows) + len(chunk)))
        rows.extend(chunk)
    return Plan(spec, condition, values, seeds, rigs, profiles,
                [np.asarray(s, dtype=np.int64) for s in shards], units)
