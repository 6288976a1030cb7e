"""Whether a vehicle has stayed in one place while it should be flying somewhere else.

Pure: positions in, with the vehicle's clock and a key for what it should be doing (the
mission and the item it reports); out, the centre of the place it has stayed round for the
whole window, or None. A change of key, or a clock that went back, starts the watch again.

The in-flight controller uses it for a vehicle whose reported item is a waypoint it does
not fly to: ArduPilot after in-flight uploads orbits a cached loiter of an older mission
(simulated flight 3341: 650 s round the middle mission's end loiter of three uploads in a
row, 1.4 km from the goal), and real ArduCopter hovered 130 s at a cached loiter after
"Auto mission changed but failed to restart command", MISSION_CURRENT showing the new
mission's item 1 all the while.

>>> w = StayWatch(radius_m=10.0, window_s=5.0)
>>> [w.add(t, (0.0, t), key=1) for t in (0.0, 2.0, 4.0, 6.0)]  # 6 m in 6 s: it stays
[None, None, None, (0.0, 3.0)]
>>> w.add(8.0, (0.0, 8.0), key=2) is None  # another item: the watch starts again
True
>>> w = StayWatch(radius_m=10.0, window_s=5.0)
>>> [w.add(t, (0.0, 5.0 * t), key=1) for t in (0.0, 2.0, 4.0, 6.0)]  # 30 m: it flies on
[None, None, None, None]
"""

from __future__ import annotations

from collections import deque
from collections.abc import Hashable

import numpy as np

from mission.geometry import Point

__all__ = ["StayWatch"]


class StayWatch:
    """Positions of the last ``window_s`` (vehicle time) all within ``radius_m`` of their
    mean: the vehicle stays there. Judged at most once per ``every_s`` of vehicle time (a
    position report is several a second; None in between)."""

    def __init__(self, *, radius_m: float, window_s: float, every_s: float = 1.0) -> None:
        if not radius_m > 0.0 or not window_s > 0.0:
            raise ValueError(f"radius_m and window_s must be > 0, got {radius_m} and {window_s}")
        self.radius_m = radius_m
        self.window_s = window_s
        self.every_s = every_s
        self._key: Hashable = None
        self._samples: deque[tuple[float, float, float]] = deque()
        self._judged_s = -np.inf

    def reset(self) -> None:
        self._key = None
        self._samples.clear()
        self._judged_s = -np.inf

    def add(self, boot_s: float, position_m: Point, *, key: Hashable) -> Point | None:
        """Take a position; the centre the vehicle has stayed round for the window, or None."""
        if key != self._key or (self._samples and boot_s < self._samples[-1][0]):
            self.reset()
            self._key = key
        self._samples.append((boot_s, float(position_m[0]), float(position_m[1])))
        start = boot_s - self.window_s
        while len(self._samples) >= 2 and self._samples[1][0] <= start:
            self._samples.popleft()
        if self._samples[0][0] > start or boot_s - self._judged_s < self.every_s:
            return None  # not watched for the whole window yet, or judged a moment ago
        self._judged_s = boot_s
        xy = np.array(self._samples)[:, 1:]
        centre = xy.mean(axis=0)
        if float(np.hypot(*(xy - centre).T).max()) > self.radius_m:
            return None
        return (float(centre[0]), float(centre[1]))
