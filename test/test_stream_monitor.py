"""The stream-monitoring core without ROS: metadata rule, sample accounting, the window's life
cycle, hysteresis and staleness.

Most tests judge by the fault lines alone (``use_model=False``: no calibration, fast); the
metadata tests check that every stated fact reaches the operating point the curves are made for.
"""

from __future__ import annotations

import functools
import json
import math

import numpy as np
import pytest

from bearing_ros.analysis.estimator import HealthReport
from bearing_ros.analysis.health import HealthFilter
from bearing_ros.analysis.status import COUNTERS, Events, status_name
from bearing_ros.analysis.stream_facts import MonitorSettings, StreamFacts
from bearing_ros.analysis.stream_monitor import StreamMonitor
from bearing_ros.io.stream import Chunk, MalformedChunk, StreamMeta, layout_dims, parse_chunk
from bearing_ros.physics.bearing import bearing_from_mapping, get_bearing
from bearing_ros.physics.integrator import StreamingSimulator, simulate
from bearing_ros.physics.model import Operating, make_model

from monitor_support import FS, coarse_calibrator, simulated

N = 2560  # 0.1 s chunks, as the simulator sends them
B6206 = get_bearing("6206")
FACTS = StreamFacts(FS, B6206, 1500.0, 1600.0, 0.5)


@functools.lru_cache(maxsize=None)
def outer_chunks(count: int = 40) -> tuple[Chunk, ...]:
    """``count`` chunks of 0.1 s of an outer-race stream (both rows the Y axis)."""
    y = simulated("outer", 20.0, duration_s=count * N / FS)
    return tuple(Chunk(k * N, k, np.vstack([y[k * N:(k + 1) * N]] * 2)) for k in range(count))


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def core(**settings) -> tuple[StreamMonitor, Clock]:
    clock = Clock()
    return StreamMonitor(MonitorSettings(use_model=False, **settings), fallback=FACTS,
                         clock=clock), clock


def feed(monitor: StreamMonitor, chunks, clock: Clock | None = None) -> Events:
    out = Events()
    for c in chunks:
        if clock is not None:
            clock.t += c.n / FS
        monitor.arrived()
        out += monitor.chunk(c)
    return out


def judged(updates) -> list[tuple]:
    """What an update says, without the counters."""
    return [(u.start_sample, u.end_sample, u.level, u.report.fault,
             u.report.fault_confidence) for u in updates]


def meta(first_sample: int = 0, stream_id: str = "run1", **operating) -> StreamMeta:
    op = Operating(**{"condition": "outer", **operating})
    return StreamMeta.create(FS, B6206, op, first_sample=first_sample, stream_id=stream_id,
                             noise_rms=0.5, chunk_s=0.1)


def test_in_order_stream_gives_an_update_per_hop() -> None:
    monitor, _ = core()
    updates = feed(monitor, outer_chunks()).updates
    assert [u.end_sample for u in updates] == [25600 + k * 6400 for k in range(13)]
    assert all(u.report.fault == "outer" for u in updates)
    assert monitor.counters["dropped_samples"] == monitor.counters["reordered_chunks"] == 0
    assert status_name("/pair3/monitor") == "/pair3/monitor: bearing health"


def test_a_swapped_pair_is_put_back_in_order() -> None:
    chunks = list(outer_chunks())
    chunks[12], chunks[13] = chunks[13], chunks[12]
    monitor, _ = core()
    events = feed(monitor, chunks)
    reference, _ = core()
    assert judged(events.updates) == judged(feed(reference, outer_chunks()).updates)
    assert monitor.counters["reordered_chunks"] == 1
    assert monitor.counters["dropped_samples"] == 0
    assert events.notices == ["chunk seq=12 arrived after seq=13; put back in order; further "
                               "ones are only counted"]


def test_a_sequence_jump_with_no_sample_lost_counts_nothing() -> None:
    chunks = [Chunk(c.first_sample, c.sequence + (100 if c.sequence >= 10 else 0), c.samples)
              for c in outer_chunks()]
    monitor, _ = core()
    events = feed(monitor, chunks)
    reference, _ = core()
    assert judged(events.updates) == judged(feed(reference, outer_chunks()).updates)
    assert monitor.counters["dropped_samples"] == 0 and not events.notices


def test_a_hole_counts_its_samples_and_no_window_spans_it() -> None:
    chunks = list(outer_chunks())
    lost = chunks.pop(20)  # samples 51200..53760 never come
    monitor, _ = core()
    events = feed(monitor, chunks)
    updates = events.updates
    assert monitor.counters["dropped_samples"] == N
    assert all(u.end_sample <= lost.first_sample or u.start_sample >= lost.first_sample + N
               for u in updates)
    # a full window after it, on the grid of hops (6400 samples)
    assert any(u.start_sample == 9 * 6400 for u in updates)
    assert "2560 samples missing before chunk seq=21 (first sample 53760)" in events.notices[0]
    # it turns up at last: it was late, not lost
    feed(monitor, [lost])
    assert monitor.counters["dropped_samples"] == 0
    assert monitor.counters["reordered_chunks"] == 1


def test_duplicates_are_counted_and_skipped() -> None:
    chunks = list(outer_chunks(20))
    chunks.insert(15, chunks[8])
    chunks.insert(16, chunks[16])  # the next chunk twice in a row
    monitor, _ = core()
    events = feed(monitor, chunks)
    reference, _ = core()
    assert judged(events.updates) == judged(feed(reference, outer_chunks(20)).updates)
    assert monitor.counters["duplicate_chunks"] == 2
    assert monitor.counters["dropped_samples"] == 0
    assert len([n for n in events.notices if "received again" in n]) == 1  # once per kind


def test_bad_messages_are_counted_by_kind_once_each_with_their_seq() -> None:
    monitor, _ = core()
    good = outer_chunks(2)[0].samples
    bad = [(layout_dims(0, 7, 0), 0, np.zeros(0)),                       # empty
           (layout_dims(0, 8, 2), 0, np.array([1.0, np.nan, 0.0, 0.0])),  # non-finite
           (layout_dims(0, 9, 2), 0, np.array([1.0, 1e200, 0.0, 0.0])),   # out of range
           (layout_dims(0, 10, 2), 0, np.array([1.0, 1e200, 0.0, 0.0])),
           ([("axis", 2, 4)], 0, np.zeros(4))]                            # layout
    notices = []
    for dims, offset, data in bad:
        with pytest.raises(MalformedChunk) as err:
            parse_chunk(dims, offset, data)
        notices += monitor.reject(err.value).notices
    notices += monitor.meta("{not json").notices
    notices += monitor.meta(json.dumps({**json.loads(meta().to_json()),
                                        "bearing": {"name": "x"}})).notices
    notices += monitor.meta(json.dumps({**json.loads(meta().to_json()),
                                        "noise_rms": -1.0})).notices
    assert {k: v for k, v in monitor.counters.items() if v} == {
        "malformed_chunks": 4, "nonfinite_chunks": 1, "malformed_meta": 3}
    assert len(notices) == 5  # empty, nonfinite, range, layout, metadata
    assert "seq=7" in notices[0] and "seq=8" in notices[1]
    assert "seq=9" in notices[2] and "1e+200 m/s^2" in notices[2]
    assert "seq=unknown" in notices[3]
    # none of it disturbed the stream
    assert len(feed(monitor, outer_chunks()).updates) == 13
    assert good.shape == (2, N)


def test_metadata_holds_from_its_first_sample_and_every_fact_reaches_the_curves() -> None:
    geometry = {k: v for k, v in B6206.as_dict_mm().items() if k != "name"}
    custom = bearing_from_mapping("custom", {**geometry, "balls": 10})
    monitor, _ = core()
    monitor.meta(meta())
    change = StreamMeta.create(FS, custom, Operating(condition="outer", rpm=1500.0,
                                                     load_n=2000.0, defect_width_mm=0.6,
                                                     defect_depth_mm=0.05),
                               first_sample=20 * N, stream_id="run1", noise_rms=0.25)
    monitor.meta(change)  # announced before it holds
    updates = feed(monitor, outer_chunks()).updates
    before = [u for u in updates if u.end_sample <= 20 * N]
    after = [u for u in updates if u.end_sample > 20 * N]
    assert before and after
    assert all(u.facts == StreamFacts.from_meta(meta()) for u in before)
    assert all(u.facts.bearing.as_dict_mm() == pytest.approx(custom.as_dict_mm())
               and u.facts.bearing.balls == 10 and u.facts.defect_depth_mm == 0.05
               for u in after)
    assert all(u.start_sample >= 20 * N for u in after)  # the window restarted at the change
    point = monitor._monitor.point
    assert (point.bearing.balls, point.load_n, point.noise_rms) == (10, 2000.0, 0.25)
    assert (point.defect_width_mm, point.defect_depth_mm) == (0.6, 0.05)


def test_a_source_restart_and_a_new_run_restart_the_window() -> None:
    chunks = outer_chunks()
    monitor, _ = core()
    monitor.meta(meta())
    restart = StreamMeta.create(FS, B6206, Operating(condition="outer"), first_sample=15 * N,
                                stream_id="run1", noise_rms=0.5, continuous=False)
    monitor.meta(restart)
    updates = feed(monitor, chunks[:25]).updates
    assert all(u.end_sample <= 15 * N or u.start_sample >= 15 * N for u in updates)
    # the source starts again (new run, clock back at 0); a change it announced for later dies
    monitor.meta(meta(first_sample=30 * N, rpm=1800.0))
    monitor.meta(meta(stream_id="run2"))
    again = feed(monitor, chunks[:13]).updates
    assert [u.end_sample for u in again] == [25600, 32000]
    assert monitor.counters["stream_starts"] == 2 and monitor.counters["duplicate_chunks"] == 0
    assert all(u.facts.rpm == 1500.0 for u in again + feed(monitor, chunks[13:]).updates)


def test_receivers_that_joined_at_different_chunks_judge_the_same_windows() -> None:
    early, _ = core()
    late, _ = core()
    first = {u.end_sample: u for u in feed(early, outer_chunks()).updates}
    second = feed(late, outer_chunks()[3:]).updates

    def window(u) -> dict:
        """What the window says (not the receiver's history: counters, the filtered level)."""
        return {k: v for k, v in u.values().items() if k not in (*COUNTERS, "health")}

    assert second and all(window(first[u.end_sample]) == window(u) for u in second)


def test_a_new_run_whose_first_chunks_were_lost_is_still_a_new_run() -> None:
    chunks = outer_chunks()
    monitor, _ = core()
    feed(monitor, chunks)
    # the source restarted; its first 11 chunks never came
    again = feed(monitor, chunks[11:]).updates
    assert monitor.counters["stream_starts"] == 2 and monitor.counters["duplicate_chunks"] == 0
    assert again[0].start_sample == 5 * 6400  # the first hop boundary after sample 28160


def test_an_oversized_chunk_is_refused_in_one_line_and_the_stream_goes_on() -> None:
    chunks = outer_chunks()
    monitor, _ = core(max_chunk_s=0.5)
    feed(monitor, chunks[:10])
    big = Chunk(10 * N, 10, np.hstack([c.samples for c in chunks[10:20]]))  # 1 s
    refused = monitor.chunk(big)
    assert refused.updates == []
    assert monitor.counters["oversized_chunks"] == 1
    assert refused.notices[-1].startswith("refused chunk seq=10: 25600 samples per axis (1 s at "
                                          "25600 Hz), "
                                          "more than max_chunk_s = 0.5 s")
    later = [Chunk(c.first_sample, c.sequence - 9, c.samples) for c in chunks[20:]]
    updates = feed(monitor, later).updates
    assert monitor.counters["dropped_samples"] == 0
    assert updates[0].start_sample == 20 * N  # a full window after the refused one


def test_status_goes_stale_with_its_reason_and_comes_back() -> None:
    chunks = outer_chunks()
    monitor, clock = core()
    assert monitor.status().key == ("STALE", "waiting")
    feed(monitor, chunks[:5], clock)
    assert monitor.status().message == ("filling the window after the start of the analysis: "
                                        "0.50 of 1 s")
    feed(monitor, chunks[5:15], clock)
    ok = monitor.status()
    assert ok.level == "OK" and ok.values["fault"] == "outer"  # held: see the hysteresis test
    # silence: STALE within two hops of the last chunk
    clock.t += 0.3
    assert monitor.status().level == "OK"
    clock.t += 0.2
    stale = monitor.status()
    assert stale.key == ("STALE", "silent") and stale.message == "no vibration data for 0.5 s"
    assert set(COUNTERS) <= set(stale.values)
    # data again: a full window, then updates
    feed(monitor, chunks[15:30], clock)
    assert monitor.status().level != "STALE"
    # the machine stops: rpm 0 in the metadata
    monitor.meta(meta(first_sample=30 * N, rpm=0.0))
    feed(monitor, chunks[30:], clock)
    assert monitor.status().key == ("STALE", "stopped")
    assert monitor.status().message == "machine stopped (rpm 0 in the stream metadata)"


def test_a_dead_sensor_is_stale_within_two_hops_and_never_judged() -> None:
    chunks = list(outer_chunks())
    dead = [Chunk(c.first_sample, c.sequence, np.zeros((2, N))) for c in chunks[15:25]]
    monitor, clock = core()
    updates = feed(monitor, chunks[:15], clock).updates
    assert monitor.status().level == "OK"
    feed(monitor, dead[:5], clock)
    clock.t += 0.01
    status = monitor.status()
    assert status.key == ("STALE", "constant")  # two hops after the last update
    assert status.message == "the signal is constant from sample 38400 on (dead sensor?)"
    updates += feed(monitor, dead[5:] + chunks[25:], clock).updates
    # no window holds a dead sample; the first after it starts on the hop grid
    assert all(u.end_sample <= 15 * N or u.start_sample >= 25 * N for u in updates)
    assert [u.start_sample for u in updates if u.start_sample >= 25 * N][0] == 10 * 6400


def report(fault: str = "none", confidence: float = 0.95, clearance: float = 12.0,
           low: float = 8.0, high: float = 16.0) -> HealthReport:
    from bearing_ros.analysis.health_rules import health_level

    level, reasons = health_level(fault, confidence, clearance, B6206)
    return HealthReport(fault, confidence, clearance, low, high, "CN", level, {}, np.zeros(1),
                        np.zeros(1), reasons=tuple(reasons))


def test_hysteresis_of_the_clearance_level() -> None:
    """6206 (bore 30 mm): CN up to 20 um, C5 up to 53 um."""
    f = HealthFilter(5)
    # estimates on both sides of the CN limit, the interval straddling it: the point never
    # raises the level (issue 22: health follows the interval), however many in a row
    for c in (20.5, 19.5, 20.5, 20.5, 20.0, 20.5, 20.5, 20.5, 20.5, 20.5):
        assert f(report(clearance=c, low=15.0, high=26.0), B6206)[0] == "OK"
    level, note = f(report(clearance=25.0, low=21.0, high=30.0), B6206)  # wholly above CN
    assert level == "WARN" and note == ""
    # back: windows whose interval reaches below the limit lower it only five in a row ...
    for c in (19.0, 19.0, 19.0, 19.0):
        level, note = f(report(clearance=c, low=15.0, high=24.0), B6206)
        assert level == "WARN" and note.startswith("WARN held: the window says OK")
    assert f(report(clearance=19.0, low=15.0, high=24.0), B6206)[0] == "OK"
    # ... an interval wholly below it at once
    assert f(report(clearance=25.0, low=21.0, high=30.0), B6206)[0] == "WARN"
    assert f(report(clearance=12.0, low=9.0, high=15.0), B6206)[0] == "OK"
    # the whole interval beyond C5 (53 um): ERROR at once; inside it but above: WARN at once
    assert f(report(clearance=70.0, low=60.0, high=80.0), B6206)[0] == "ERROR"
    g = HealthFilter(5)
    assert g(report(clearance=56.0, low=30.0, high=80.0), B6206)[0] == "WARN"
    # no estimate (NaN): the clearance level holds
    assert g(report(clearance=math.nan, low=math.nan, high=math.nan), B6206)[0] == "WARN"


def test_hysteresis_of_the_fault_level() -> None:
    f = HealthFilter(3)
    levels = [f(report(fault=fault, confidence=conf), B6206)[0] for fault, conf in (
        ("outer", 0.9), ("none", 0.9), ("outer", 0.9), ("outer", 0.7), ("outer", 0.9),
        ("outer", 0.95), ("outer", 0.9), ("none", 0.9), ("none", 0.9), ("none", 0.9))]
    # one window is no alarm; three in a row that all say at least WARN give WARN, three that
    # say ERROR give ERROR; three that say OK clear it
    assert levels == ["OK", "OK", "OK", "OK", "WARN", "WARN", "ERROR", "ERROR", "ERROR", "OK"]
    assert [HealthFilter(1)(report(fault="outer"), B6206)[0]] == ["ERROR"]  # no hysteresis


def test_settings_are_checked() -> None:
    with pytest.raises(ValueError, match="max_chunk_s"):
        MonitorSettings(max_chunk_s=0.0)
    with pytest.raises(ValueError, match="hysteresis_updates"):
        MonitorSettings(hysteresis_updates=0)


def test_the_estimate_follows_the_stream_with_the_model() -> None:
    """With the model: an outer-race stream at 20 um, the fault and clearance as stated."""
    monitor = StreamMonitor(MonitorSettings(hysteresis_updates=3), coarse_calibrator(),
                            fallback=FACTS)
    monitor.meta(meta())
    updates = feed(monitor, outer_chunks()).updates
    assert [u.level for u in updates][-3:] == ["ERROR"] * 3
    # the interval is marginalised over what the rig may be off in: honest, not tight (at 1 m/s^2
    # of noise a fault's interval spans about 115 um: research issue 22)
    assert all(u.report.fault == "outer" and math.isfinite(u.report.clearance_um)
               and u.report.clearance_um_low <= 20.0 <= u.report.clearance_um_high
               for u in updates)


def test_the_simulator_streams_no_start_up_transient() -> None:
    """The issue's false alarm: a noise-free healthy 6206 judged from its first sample (static
    equilibrium, the transient inside the window) looks like an outer-race fault; the simulator
    node settles first, and its first window is judged healthy."""
    from bearing_ros.analysis.estimator import assess_record
    from bearing_ros.nodes import simulator

    values = {p.name: p.default for p in simulator.PARAMETERS}
    settings = simulator.Settings.from_values(values)  # normal, 20 um, no noise
    model = make_model(settings.bearing, settings.operating)
    x_raw = StreamingSimulator(model, FS).next(int(FS))[1]
    x_node = settings.simulator().next(int(FS))[1]
    np.testing.assert_array_equal(x_node, simulate(model, 1.0, FS, settle_s=simulator.SETTLE_S)[1])

    def fault(x: np.ndarray) -> str:
        return assess_record(x, FS, B6206, 1500.0, 1600.0,
                             calibrator=coarse_calibrator())[1].fault

    # (the raw transient, x_raw, was called "outer" until the healthy fit was marginalised over
    # the rig's nuisances, issue 11; it now passes as healthy too, so only the node's is judged)
    assert not np.array_equal(x_raw, x_node)
    assert fault(x_node) == "none"


def test_a_speed_channel_beside_the_chunks_gets_a_coast_down_judged_over_shaft_angle() -> None:
    from bearing_ros.bench.signals import fault_signal, ramp

    speed = ramp(1800.0, 900.0, 4.0, FS)  # rpm 1500 in the facts: the nominal speed
    y = fault_signal("inner", B6206, speed, FS, seed=3)
    chunks = [Chunk(k * N, k, np.vstack([y[k * N:(k + 1) * N]] * 2)) for k in range(40)]
    plain, _ = core()
    without = [u.report.fault for u in feed(plain, chunks).updates]
    monitor, _ = core()
    updates = []
    for k, c in enumerate(chunks):
        if k != 20:  # one speed chunk lost: the windows holding its samples are not tracked
            monitor.speed(c.first_sample, 60.0 * speed[c.first_sample:c.first_sample + N])
        updates += monitor.chunk(c).updates
    assert len(updates) == len(without) == 13
    tracked = [any("over shaft angle" in r for r in u.report.reasons) for u in updates]
    lost = [u.start_sample <= 20 * N < u.end_sample for u in updates]
    assert tracked == [not x for x in lost]
    assert all(u.report.fault == "inner" for u, t in zip(updates, tracked) if t)
    assert without.count("inner") < 13 - sum(lost)  # at one nominal speed the lines smear
    monitor.speed(0, np.array([np.nan]))
    assert monitor.counters["malformed_speed_chunks"] == 1


def test_a_speed_that_comes_just_after_its_chunk_is_still_used() -> None:
    from bearing_ros.bench.signals import fault_signal, ramp

    speed = ramp(900.0, 1800.0, 2.0, FS)
    y = fault_signal("outer", B6206, speed, FS, seed=5)
    chunks = [Chunk(k * N, k, np.vstack([y[k * N:(k + 1) * N]] * 2)) for k in range(20)]
    monitor, _ = core()
    updates = []
    for k, c in enumerate(chunks):  # the speed first for the first chunk, after it from then on
        rpm = 60.0 * speed[c.first_sample:c.first_sample + N]
        if k == 0:
            updates += monitor.speed(c.first_sample, rpm).updates
        updates += monitor.chunk(c).updates
        if k > 0:
            updates += monitor.speed(c.first_sample, rpm).updates
    updates += monitor.flush().updates
    assert len(updates) == 5
    assert all(any("over shaft angle" in r for r in u.report.reasons) for u in updates)
    assert {u.report.fault for u in updates} == {"outer"}
