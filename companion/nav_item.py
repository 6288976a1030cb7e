"""Which mission ArduPilot's current nav item comes from: a pure model of its cached item.

ArduPilot loads its nav item from storage when the item starts (INTEROP §7): a mission
uploaded in flight does not change the item being flown until an item is made current or
the mission mode is entered again, and when the cached item completes the vehicle goes on
with the *stored* mission's next item. MISSION_CURRENT shows only a seq. So the mission an
item came from is the one stored when that seq was taken up:

* MISSION_CURRENT changes: the item came from the mission held then — or, for the first
  change after an accepted upload, maybe from the one it replaced (the vehicle reached its
  cached item before the upload landed; the report does not tell which);
* an item is made current, or the mission is resumed: from the mission held then.

A cached NAV_LOITER_UNLIM never completes: a vehicle on an earlier mission's end loiter
stays there while the companion believes it flies the held mission's item of that seq.
Seen in simulated flight 3341: after uploads in a row a plane reached its cached waypoint,
went on to the next mission's end loiter, a third upload landed, and it loitered 1.4 km
from the goal to the end of the flight while the companion judged the third mission's
item 3, 2 km the other way.
"""

from __future__ import annotations

from dataclasses import dataclass

from companion.messages import MavCmd, MissionItem

__all__ = ["NavItemTracker", "NavSource"]

Items = tuple[MissionItem, ...]


@dataclass(frozen=True, slots=True)
class NavSource:
    """The missions nav item ``seq`` may have been loaded from (``earlier``: empty unless
    the report may predate an upload's landing)."""

    seq: int
    items: Items
    earlier: Items = ()


class NavItemTracker:
    """Events in (module notes), the earlier mission's loiter out (:meth:`cached_loiter`)."""

    def __init__(self) -> None:
        self.source: NavSource | None = None
        self._replaced: Items = ()  # until MISSION_CURRENT next changes

    def seen(self, seq: int, held: Items) -> None:
        """A report shows ``seq`` while ``held`` is the mission the vehicle holds."""
        if self.source is None or self.source.seq != seq:
            self.source = NavSource(seq, held, self._replaced)
            self._replaced = ()

    def accepted(self, replaced: Items) -> None:
        """An upload replacing ``replaced`` was accepted."""
        self._replaced = replaced

    def reloaded(self, seq: int, held: Items) -> None:
        """Item ``seq`` of ``held`` was loaded (made current, the mission resumed)."""
        self.source = NavSource(seq, held)
        self._replaced = ()

    def cached_loiter(self, seq: int | None, held: Items) -> Items | None:
        """The earlier mission whose NAV_LOITER_UNLIM at ``seq`` (the seq the vehicle shows)
        its nav item may be, when ``held`` has another item there; None otherwise."""
        src = self.source
        if src is None or seq is None or seq != src.seq:
            return None
        for items in (src.items, src.earlier):
            if items is held or not 0 < seq < len(items):
                continue
            it = items[seq]
            if it.command != MavCmd.NAV_LOITER_UNLIM:
                continue
            if seq < len(held) and (held[seq].command, held[seq].x, held[seq].y) == (
                    it.command, it.x, it.y):
                continue  # the same loiter in the held mission: nothing else is flown
            return items
        return None

    def flown(self, seq: int | None, held: Items) -> Items:
        """The mission whose item ``seq`` the vehicle flies now: an earlier mission's cached
        loiter, else the mission held when its MISSION_CURRENT last changed, else ``held``."""
        cached = self.cached_loiter(seq, held)
        if cached is not None:
            return cached
        src = self.source
        if src is not None and seq == src.seq and src.items:
            return src.items
        return held
