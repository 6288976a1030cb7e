"""The vehicle's clock against ours: how many vehicle seconds pass per wall second.

A SITL runs its clock ``--speedup`` times faster than wall time (and slower when its
machine is busy); a real autopilot runs at 1. The vehicle's protocol timers — re-requests,
transfer timeouts — run on its clock, so a companion that waits in wall time waits
``scale`` times longer, in vehicle time, than the protocol means: at x20 a 1.5 s wait is
30 s of flight, and the vehicle has given the transfer up long before.

:class:`VehicleClock` estimates the scale from the vehicle's boot time in its messages
(``GLOBAL_POSITION_INT.time_boot_ms``) against their arrival on our monotonic clock, over a
sliding window of wall time (so a burst of late datagrams does not swing it).
"""

from __future__ import annotations

from collections import deque

__all__ = ["VehicleClock"]

#: A boot time this much smaller than the last one is a reboot: the estimate starts anew.
_REBOOT_BACKSTEP_S = 1.0


class VehicleClock:
    """Sliding-window estimate of vehicle seconds per wall second.

    >>> clock = VehicleClock(window_s=2.0, min_span_s=0.5)
    >>> for i in range(11):
    ...     clock.add(boot_s=100.0 + 2.0 * i, wall_s=10.0 + 0.1 * i)
    >>> round(clock.scale() or 0.0, 3)
    20.0
    >>> clock.add(boot_s=1.0, wall_s=11.1)  # the vehicle rebooted
    >>> clock.scale() is None
    True
    """

    def __init__(self, *, window_s: float = 2.0, min_span_s: float = 0.5) -> None:
        if not 0.0 < min_span_s <= window_s:
            raise ValueError(f"need 0 < min_span_s <= window_s, got {min_span_s}, {window_s}")
        self.window_s = window_s
        self.min_span_s = min_span_s
        self._samples: deque[tuple[float, float]] = deque()

    def add(self, *, boot_s: float, wall_s: float) -> None:
        """One message: the vehicle's boot time in it and our clock when it arrived."""
        samples = self._samples
        if samples and boot_s < samples[-1][1] - _REBOOT_BACKSTEP_S:
            samples.clear()
        samples.append((wall_s, boot_s))
        while samples and samples[0][0] < wall_s - self.window_s:
            samples.popleft()

    def scale(self) -> float | None:
        """Vehicle seconds per wall second over the window; None until it spans
        ``min_span_s`` of wall time."""
        if len(self._samples) < 2:
            return None
        (w0, b0), (w1, b1) = self._samples[0], self._samples[-1]
        if w1 - w0 < self.min_span_s:
            return None
        return max(0.0, (b1 - b0) / (w1 - w0))
