"""Issue 20's tables (research r20, section 4) on every real record of the shared data (CWRU,
HIT-SM), whole records as ``bearing-ros analyze --no-model`` judges them, at the stated speed and
with it 3 % too high and too low. Slow (about 90 s of CPU: 118 records x 3 speeds); skipped by
name when the data is absent; the records are read where they are."""

from __future__ import annotations

from collections import Counter

import pytest

from bearing_ros.analysis.diagnostics import analyze

from bearing_ros.io.real_records import records

pytestmark = pytest.mark.slow

SPEEDS = {"stated": 1.0, "+3%": 1.03, "-3%": 0.97}
FAULTS = ("outer", "inner", "ball")

TARGET = {  # (rig, condition): (n, none, outer, inner, ball, unknown) at every speed
    ("cwru", "normal"): (1, 1, 0, 0, 0, 0),
    ("cwru", "outer"): (22, 3, 19, 0, 0, 0),   # misses 197, 201, 298 (weak: a BPFI comb wins)
    ("cwru", "inner"): (12, 1, 0, 11, 0, 0),   # misses 3001 (another bearing's geometry)
    ("cwru", "ball"): (13, 10, 0, 0, 3, 0),    # 185, 189, 3005 ball; no race call
    ("hit_sq", "outer"): (5, 0, 5, 0, 0, 0),
    ("hit_sq", "inner"): (5, 0, 0, 5, 0, 0),
    ("hit_sb", "outer"): (5, 0, 5, 0, 0, 0),
    ("hit_sb", "inner"): (5, 0, 0, 5, 0, 0),
}
"""The research's final tables, which the port reproduces call for call but one (below)."""

HEALTHY_HIT = {"hit_sq": 3, "hit_sb": 3}
"""HIT-SM healthy records per rig: no fault call; three are ``unknown`` at the stated speed (the
input check: SB_Normal_600 and 900 carry SB_Normal_1200's lines, SQ_Normal_900's shaft comb has
only even harmonics), SB_Normal_900 at -3 % is ``none`` (the research had ``unknown``)."""

CROSS = {"outer": (21, 5, 15, 0, 1, 0), "inner": (10, 6, 0, 4, 0, 0),
         "ball": (11, 10, 0, 0, 1, 0)}
"""CWRU's other-bearing channel judged with the faulted bearing's geometry (own rows)."""


@pytest.fixture(scope="module")
def calls(data_dir) -> dict:
    recs = [r for r in records(data_dir) if r.role != "excluded"]
    if not recs:
        pytest.skip(f"no real records (cwru/, hit_sm/) under {data_dir}")
    out = {}
    for r in recs:
        x = r.samples()
        out[r] = {s: analyze(x, r.fs_hz, r.bearing, r.rpm * f).decision for s, f in
                  SPEEDS.items()}
    return out


def table(calls: dict, rig: str, role: str, condition: str, speed: str) -> tuple[int, ...]:
    got = Counter(d[speed].fault for r, d in calls.items()
                  if r.rig == rig and r.role == role and r.condition == condition)
    return (sum(got.values()),) + tuple(got[c] for c in ("none",) + FAULTS + ("unknown",))


@pytest.mark.parametrize("speed", SPEEDS)
def test_target_tables(calls, speed: str) -> None:
    for (rig, condition), expected in TARGET.items():
        assert table(calls, rig, "target", condition, speed) == expected, (rig, condition)


def test_healthy_records_get_no_fault_call(calls) -> None:
    healthy = [(r, d) for r, d in calls.items() if r.condition == "normal"]
    assert len(healthy) == 1 + sum(HEALTHY_HIT.values())
    for r, d in healthy:
        assert all(d[s].fault not in FAULTS for s in SPEEDS), (r.key, d["stated"].summary)


def test_three_percent_off_keeps_the_call_and_never_gives_another_fault(calls) -> None:
    targets = [(r, d) for r, d in calls.items() if r.role == "target"]
    assert len(targets) == 74
    for s in ("+3%", "-3%"):
        same = sum(d[s].fault == d["stated"].fault for _, d in targets)
        assert same >= 73, s  # >= 95 %: 71
        for r, d in targets:
            if d[s].fault in FAULTS:
                assert d[s].fault == d["stated"].fault, (r.key, s)
    changed = [(r.key, s) for r, d in targets for s in ("+3%", "-3%")
               if d[s].fault != d["stated"].fault]
    assert changed == [("hit_sb:SB_Normal_900:ve", "-3%")]


def test_the_other_bearings_channel(calls) -> None:
    for condition, expected in CROSS.items():
        assert table(calls, "cwru", "cross", condition, "stated") == expected, condition
