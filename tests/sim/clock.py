"""A virtual clock and a discrete-event queue for simulated-time flights.

Nothing here reads the wall clock: time is whatever the queue says it is. Events scheduled
for the same instant run in the order they were scheduled (a sequence number breaks ties),
so a run is a pure function of its inputs and its seed.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field

__all__ = ["EventQueue", "VirtualClock"]


class VirtualClock:
    """Simulated vehicle time in seconds; only :class:`EventQueue` moves it forward.

    >>> c = VirtualClock()
    >>> c.now_s()
    0.0
    >>> c.advance_to(2.5); c.now_s()
    2.5
    """

    def __init__(self, start_s: float = 0.0) -> None:
        self._now_s = float(start_s)

    def now_s(self) -> float:
        """The current simulated time (s)."""
        return self._now_s

    def __call__(self) -> float:
        """Same as :meth:`now_s`, so the clock can be injected as a ``Callable[[], float]``."""
        return self._now_s

    def advance_to(self, t_s: float) -> None:
        """Move time forward to ``t_s`` (never backwards)."""
        if not math.isfinite(t_s) or t_s < self._now_s:
            raise ValueError(f"t_s must be finite and >= {self._now_s}, got {t_s!r}")
        self._now_s = float(t_s)


@dataclass(order=True)
class _Entry:
    t_s: float
    seq: int
    action: Callable[[], None] = field(compare=False)


class EventQueue:
    """Actions to run at simulated times, in time order (FIFO among equal times).

    >>> q = EventQueue(VirtualClock())
    >>> out: list[str] = []
    >>> q.at(2.0, lambda: out.append("b")); q.at(1.0, lambda: out.append("a"))
    >>> q.at(1.0, lambda: out.append("a2")); q.run_until(5.0); out, q.clock.now_s()
    (['a', 'a2', 'b'], 5.0)
    """

    def __init__(self, clock: VirtualClock) -> None:
        self.clock = clock
        self._heap: list[_Entry] = []
        self._seq = itertools.count()

    def __len__(self) -> int:
        return len(self._heap)

    def at(self, t_s: float, action: Callable[[], None]) -> None:
        """Run ``action`` at ``t_s`` (now if ``t_s`` is in the past)."""
        heapq.heappush(self._heap, _Entry(max(t_s, self.clock.now_s()), next(self._seq), action))

    def after(self, delay_s: float, action: Callable[[], None]) -> None:
        """Run ``action`` ``delay_s`` seconds from now."""
        self.at(self.clock.now_s() + max(0.0, delay_s), action)

    def next_time_s(self) -> float:
        """Time of the earliest pending action (inf when none)."""
        return self._heap[0].t_s if self._heap else math.inf

    def run_until(self, t_s: float) -> None:
        """Run every action due up to and including ``t_s``, then set the clock to ``t_s``."""
        while self._heap and self._heap[0].t_s <= t_s:
            entry = heapq.heappop(self._heap)
            self.clock.advance_to(entry.t_s)
            entry.action()
        self.clock.advance_to(max(t_s, self.clock.now_s()))
