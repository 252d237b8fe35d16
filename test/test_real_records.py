"""Issue 20's tables (research r20, section 4) on every real record of the shared data (CWRU,
HIT-SM) as ``bearing-ros bench-real --holdout --json`` gives them: whole records judged by their
fault lines, at the stated speed and with it 3 % too high and too low, record 174 left out (its
README: doubtful), and the constants chosen on one rig applied to the other. Slow (about 60 s
on 2 cores); skipped by name when the data is absent; the records are read where they are."""

from __future__ import annotations

import json
import subprocess
import sys
from collections import Counter

import pytest

pytestmark = pytest.mark.slow

SPEEDS = ("stated", "+3%", "-3%")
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


def rig(key: str) -> str:
    """cwru, hit_sq (SpectraQuest) or hit_sb (the self-built rig) of a record's key."""
    folder, record = key.split(":")[:2]
    return folder if folder == "cwru" else "hit_sq" if record.startswith("SQ") else "hit_sb"


@pytest.fixture(scope="module")
def bench(data_dir) -> dict:
    folders = [data_dir / f for f in ("cwru", "hit_sm")
               if (data_dir / f / "manifest.csv").is_file()]
    if len(folders) < 2:
        pytest.skip(f"no real records (cwru/, hit_sm/) under {data_dir}")
    done = subprocess.run([sys.executable, "-m", "bearing_ros.cli", "bench-real",
                           *map(str, folders), "--rpm-off", "3", "--rpm-off", "-3",
                           "--exclude", "cwru:174", "--channel-policy", "all", "--holdout",
                           "--json"],
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def table(bench: dict, rig_name: str, role: str, condition: str, speed: str) -> tuple[int, ...]:
    got = Counter(r["calls"][speed]["fault"] for r in bench["records"]
                  if rig(r["key"]) == rig_name and r["role"] == role
                  and r["condition"] == condition)
    return (sum(got.values()),) + tuple(got[c] for c in ("none",) + FAULTS + ("unknown",))


def test_every_record_judged(bench) -> None:
    assert bench["problems"] == []
    assert bench["excluded"] == ["cwru:174:DE", "cwru:174:FE"]
    assert len(bench["records"]) == 92 + 26


@pytest.mark.parametrize("speed", SPEEDS)
def test_target_tables(bench, speed: str) -> None:
    for (rig_name, condition), expected in TARGET.items():
        assert table(bench, rig_name, "target", condition, speed) == expected, (rig_name,
                                                                                 condition)


def test_the_folder_tables_sum_the_records(bench) -> None:
    rows = {(t["folder"], t["role"], t["condition"]): t for t in bench["tables"]}
    outer = rows[("cwru", "target", "outer")]
    assert (outer["n"], outer["right"], outer["calls"]["outer"]) == (22, 19, 19)
    assert outer["kept"] == {"+3%": 22, "-3%": 22}
    assert rows[("hit_sm", "target", "normal")]["false_alarms"] == 0


def test_healthy_records_get_no_fault_call(bench) -> None:
    healthy = [r for r in bench["records"] if r["condition"] == "normal"]
    assert len(healthy) == 1 + sum(HEALTHY_HIT.values())
    for r in healthy:
        assert all(r["calls"][s]["fault"] not in FAULTS for s in SPEEDS), r["key"]


def test_three_percent_off_keeps_the_call_and_never_gives_another_fault(bench) -> None:
    targets = [r for r in bench["records"] if r["role"] == "target"]
    assert len(targets) == 74
    for s in ("+3%", "-3%"):
        same = sum(r["calls"][s]["fault"] == r["calls"]["stated"]["fault"] for r in targets)
        assert same >= 73, s  # >= 95 %: 71
        for r in targets:
            if r["calls"][s]["fault"] in FAULTS:
                assert r["calls"][s]["fault"] == r["calls"]["stated"]["fault"], (r["key"], s)
    changed = [(r["key"], s) for r in targets for s in ("+3%", "-3%")
               if r["calls"][s]["fault"] != r["calls"]["stated"]["fault"]]
    assert changed == [("hit_sm:SB_Normal_900:vertical", "-3%")]


def test_the_other_bearings_channel(bench) -> None:
    for condition, expected in CROSS.items():
        assert table(bench, "cwru", "cross", condition, "stated") == expected, condition


def test_leave_one_rig_out_keeps_the_defaults(bench) -> None:
    """The constants chosen on CWRU alone and on HIT-SM alone are the defaults (docs/monitor.md:
    no setting of the grid calls more of either rig's records right)."""
    rows = {h["held_out"]: h for h in bench["holdout"]}
    assert set(rows) == {"cwru", "hit_sm"}
    for h in rows.values():
        assert h["chosen"] == {"bands": 3, "impact_depth": 0.5, "depth_ratio": 1.5}
        assert h["train_right_chosen"] == h["train_right_default"]
    assert (rows["cwru"]["train_right_chosen"], rows["cwru"]["train_n"]) == (23, 26)
    assert (rows["hit_sm"]["train_right_chosen"], rows["hit_sm"]["train_n"]) == (34, 48)
