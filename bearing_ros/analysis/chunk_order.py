"""Sample accounting of a monitored stream: where each chunk goes, and what never came.

Pure Python, no ROS. :class:`ChunkOrder` places the chunks that
:class:`~bearing_ros.analysis.stream_monitor.StreamMonitor` hands it by their first sample and
returns, in order, those to analyse (:class:`Placed`); sequence numbers only name chunks (a jump
in them loses nothing) and count the chunks of a hole.

- **In order** (the next expected sample): analysed.
- **Past a hole**: held back for one chunk, so that a swapped pair is put back in order; a hole
  that stays is counted: its samples in ``dropped_samples`` (those of a malformed chunk too: its
  layout cannot say them; not those of a well-formed chunk refused in it, say as oversized: they
  came), its chunks in ``dropped_chunks`` (the sequence numbers skipped across it, less those of
  chunks that came but were refused or malformed: they are counted there).
- **Going back** (before the next expected sample): a chunk that fills a hole is late
  (``reordered_chunks``; its samples and its chunk are taken off the dropped). Any other is held
  back for one chunk: if the next chunk continues it, the source runs again from there (a new
  run: a source restarted without new metadata whose first chunks were lost, a log looped from
  an offset); otherwise it was a duplicate (``duplicate_chunks``: a chunk received again, however
  long ago it was first judged).
- **A new run** starts at once with a chunk at sample 0 with sequence 0, or with any chunk going
  back in time while metadata of another run waits.

So the counters add up: every vibration message the source sent from the first chunk received
to the last is counted once in ``chunks`` (well-formed, received: duplicates, late and refused
ones included), ``malformed_chunks``, ``nonfinite_chunks`` or ``dropped_chunks``. (Messages
after the last one received are not known to be lost; a malformed message whose sequence number
cannot be read is counted as malformed and, in the hole it leaves, as dropped.)
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Callable

from ..io.stream import Chunk

Count = Callable[[str | None, str, str], None]
"""``count(counter, kind, line)``: one trouble counted, its first of a kind a notice."""


@dataclass(frozen=True)
class Placed:
    """A chunk to analyse, in stream order.

    Attributes:
        chunk, stamp_ns: the chunk and the stamp it was handed in with.
        hole: samples that never came just before it (counted already).
        new_stream: whether it starts a new run of the source.
    """

    chunk: Chunk
    stamp_ns: int
    hole: int = 0
    new_stream: bool = False


class ChunkOrder:
    """Where each chunk goes (the rules: see the module docstring).

    Args:
        counters: the monitor's counters (``dropped_samples``, ``dropped_chunks``,
            ``reordered_chunks``, ``duplicate_chunks`` are counted here).
        count: counts one trouble, noting the first of each kind.
        other_run_waits: whether metadata of another run of the source waits.

    Attributes:
        next: stream index of the next new sample (None before the first chunk of a run).
    """

    def __init__(self, counters: dict[str, int], count: Count,
                 other_run_waits: Callable[[], bool]) -> None:
        self._counters = counters
        self._count = count
        self._other_run_waits = other_run_waits
        self.next: int | None = None
        self._last_sequence: int | None = None  # of the chunk that ends at `next`
        self._held: tuple[Chunk, int] | None = None  # past a hole, for one chunk
        self._back: tuple[Chunk, int] | None = None  # went back, for one chunk
        self._holes: deque[list[int]] = deque(maxlen=64)  # [start, end) never received (yet)
        self._unplaced: deque[int] = deque(maxlen=256)  # sequences received, refused/malformed
        self._refused: deque[tuple[int, int]] = deque(maxlen=64)  # [start, end) refused past a hole

    def place(self, c: Chunk, stamp_ns: int) -> list[Placed]:
        """One chunk in; the chunks to analyse now, in order."""
        out: list[Placed] = []
        self._place(c, stamp_ns, out)
        return out

    def flush(self) -> list[Placed]:
        """The end of the input: a chunk held back behind a hole goes on (one that went back
        was a duplicate)."""
        out: list[Placed] = []
        self._flush(out)
        return out

    def refused(self, c: Chunk) -> list[Placed]:
        """A chunk that came but is not analysed: its sequence number is not a dropped chunk,
        and when it is the next one the stream runs on past it (a held chunk it reaches goes
        on); the chunks to analyse now."""
        self._unplaced.append(c.sequence)
        out: list[Placed] = []
        if self.next is not None and c.first_sample > self.next:  # its samples came: no hole
            self._refused.append((c.first_sample, c.first_sample + c.n))
        if self.next is not None and c.first_sample == self.next:
            self.next, self._last_sequence = c.first_sample + c.n, c.sequence
            if self._held is not None and self._held[0].first_sample <= self.next:
                held, self._held = self._held, None
                self._place(*held, out)
        return out

    def rejected(self, sequence: int | None) -> None:
        """A message that did not parse as a chunk, of that sequence number (None: unread)."""
        if sequence is not None:
            self._unplaced.append(sequence)

    # --- the rules ------------------------------------------------------------------------------

    def _place(self, c: Chunk, stamp_ns: int, out: list[Placed]) -> None:
        expected = self.next
        if expected is None or (c.first_sample < expected and (
                (c.sequence == 0 and c.first_sample == 0) or self._other_run_waits())):
            self._flush(out)
            self._new_run()
            self._take(c, stamp_ns, out, new_stream=True)
            return
        if c.first_sample < expected:
            self._went_back(c, stamp_ns, out)
            return
        if self._back is not None:  # the stream goes on: the chunk that went back was old
            self._duplicate(self._back[0])
            self._back = None
        if c.first_sample == expected:
            self._take(c, stamp_ns, out)
            if self._held is not None:  # c came after the held one, its successor
                later, later_stamp = self._held
                self._count("reordered_chunks", "reordered",
                            f"chunk seq={c.sequence} arrived after seq={later.sequence}; put "
                            "back in order")
                if later.first_sample <= self.next:
                    self._held = None
                    self._place(later, later_stamp, out)
        elif self._held is None:
            self._held = (c, stamp_ns)
        elif self._held[0].first_sample == c.first_sample:
            self._duplicate(c)
        else:  # a second chunk past the hole: the hole is real
            first, second = sorted([self._held, (c, stamp_ns)], key=lambda h: h[0].first_sample)
            self._held = None
            self._take(*first, out, hole=first[0].first_sample - expected)
            self._place(*second, out)

    def _went_back(self, c: Chunk, stamp_ns: int, out: list[Placed]) -> None:
        """A chunk before the next expected sample: late, a run started again, or a
        duplicate."""
        if self._fills_a_hole(c):
            return
        back, self._back = self._back, None
        if back is not None and c.first_sample == back[0].first_sample + back[0].n:
            self._flush(out)  # the source runs again from the chunk that went back
            self._new_run()
            self._take(*back, out, new_stream=True)
            self._take(c, stamp_ns, out)
            return
        if back is not None:
            self._duplicate(back[0])
        self._back = (c, stamp_ns)

    def _fills_a_hole(self, c: Chunk) -> bool:
        start, end = c.first_sample, c.first_sample + c.n
        recovered = 0
        for hole in list(self._holes):
            a, b = hole
            overlap = min(end, b) - max(start, a)
            if overlap > 0:
                recovered += overlap
                self._holes.remove(hole)
                self._holes.extend(h for h in ([a, start], [end, b]) if h[1] > h[0])
        if not recovered:
            return False
        self._counters["dropped_samples"] -= recovered
        if self._counters["dropped_chunks"] > 0:
            self._counters["dropped_chunks"] -= 1
        self._count("reordered_chunks", "reordered",
                    f"chunk seq={c.sequence} came after its successors (too late for the "
                    "window); its samples are not counted as dropped")
        return True

    def _duplicate(self, c: Chunk) -> None:
        self._count("duplicate_chunks", "duplicate",
                    f"chunk seq={c.sequence} (first sample {c.first_sample}) received again; "
                    "skipped")

    def _flush(self, out: list[Placed]) -> None:
        back, self._back = self._back, None
        if back is not None:
            self._duplicate(back[0])
        held, self._held = self._held, None
        if held is not None:
            self._take(*held, out, hole=held[0].first_sample - self.next)

    def _new_run(self) -> None:
        self.next = self._last_sequence = None
        self._holes.clear()
        self._refused.clear()

    def _take(self, c: Chunk, stamp_ns: int, out: list[Placed], hole: int = 0,
              new_stream: bool = False) -> None:
        missing = hole - self._came_refused(c.first_sample - hole, c.first_sample)
        if missing:
            chunks = self._skipped(c.sequence)
            self._counters["dropped_samples"] += missing
            self._counters["dropped_chunks"] += chunks
            self._holes.append([c.first_sample - hole, c.first_sample])
            self._count(None, "dropped",
                        f"{missing} samples missing before chunk seq={c.sequence} (first sample "
                        f"{c.first_sample}); counted in dropped_samples ({chunks} chunks in "
                        "dropped_chunks)")
        elif hole:  # only refused chunks in it: none dropped
            self._skipped(c.sequence)
        self.next, self._last_sequence = c.first_sample + c.n, c.sequence
        out.append(Placed(c, stamp_ns, hole, new_stream))

    def _came_refused(self, start: int, end: int) -> int:
        """The samples of ``[start, end)`` that came in chunks refused past a hole (taken off
        the refused spans)."""
        came = 0
        for span in list(self._refused):
            overlap = min(end, span[1]) - max(start, span[0])
            if overlap > 0:
                came += overlap
                self._refused.remove(span)
        return came

    def _skipped(self, sequence: int) -> int:
        """The chunks of a hole before the chunk ``sequence``: the sequence numbers skipped
        since the last one placed, less those received but refused or malformed."""
        last = self._last_sequence
        if last is None or sequence <= last + 1:
            return 0
        inside = [s for s in self._unplaced if last < s < sequence]
        for s in inside:
            self._unplaced.remove(s)
        return sequence - last - 1 - len(inside)
