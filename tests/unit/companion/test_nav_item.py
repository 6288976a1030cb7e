"""ArduPilot's cached nav item: which mission it comes from (companion.nav_item)."""

from __future__ import annotations

from companion.messages import MavCmd, MissionItem
from companion.nav_item import NavItemTracker

Items = tuple[MissionItem, ...]


def _mission(*kinds: tuple[str, int]) -> Items:
    """Home at seq 0, then ("wp" | "loiter", x) items."""
    out = [MissionItem(seq=0, frame=0, command=MavCmd.NAV_WAYPOINT)]
    for k, (kind, x) in enumerate(kinds, start=1):
        cmd = MavCmd.NAV_WAYPOINT if kind == "wp" else MavCmd.NAV_LOITER_UNLIM
        out.append(MissionItem(seq=k, frame=3, command=cmd, x=x, y=0, param3=250.0))
    return tuple(out)


A = _mission(("wp", 1), ("wp", 2), ("wp", 3), ("loiter", 4))
B = _mission(("wp", 10), ("wp", 20), ("loiter", 30))
C = _mission(("wp", 100), ("wp", 200), ("wp", 300), ("wp", 400), ("loiter", 500))


def test_uploads_in_a_row_the_loiter_of_the_middle_mission_is_found() -> None:
    """Flight 3341: the vehicle flew A's item 2 when B landed, reached it and went on to
    B's end loiter (item 3); then C landed, whose item 3 is a waypoint. The vehicle still
    flies B's loiter: the tracker names B (comparing with A, the mission C's predecessor's
    predecessor, as the controller did, found nothing)."""
    nav = NavItemTracker()
    nav.seen(2, A)
    nav.accepted(A)  # B accepted; the vehicle keeps A's item 2
    nav.seen(2, B)
    nav.seen(3, B)  # on to B's item 3: B landed before it got there (or A's: A[3] is a wp)
    nav.accepted(B)  # C accepted
    nav.seen(3, C)
    assert nav.cached_loiter(3, C) is B
    assert nav.flown(3, C) is B


def test_the_first_change_after_an_upload_may_still_be_the_old_missions_item() -> None:
    """The vehicle reached its cached item 3 of A and went on to A's loiter at 4 before B
    landed; the report comes after B's acceptance. Either A's loiter or B's item 4 may be
    flown: A's loiter is named (the controller's stay round its centre decides)."""
    b = _mission(("wp", 1), ("wp", 2), ("wp", 3), ("wp", 5), ("loiter", 6))
    nav = NavItemTracker()
    nav.seen(3, A)
    nav.accepted(A)
    nav.seen(4, b)
    assert nav.cached_loiter(4, b) is A
    nav.seen(5, b)  # a second change: it flies b's items now
    assert nav.cached_loiter(5, b) is None
    assert nav.flown(5, b) is b


def test_a_reload_ends_the_cached_item() -> None:
    nav = NavItemTracker()
    nav.seen(3, B)
    nav.accepted(B)
    nav.seen(3, C)
    assert nav.cached_loiter(3, C) is B
    nav.reloaded(3, C)  # made current: loaded from C
    assert nav.cached_loiter(3, C) is None
    assert nav.flown(3, C) is C


def test_the_same_loiter_in_the_held_mission_is_not_an_earlier_one() -> None:
    same = _mission(("wp", 7), ("wp", 8), ("loiter", 30))
    nav = NavItemTracker()
    nav.seen(3, B)
    nav.accepted(B)
    assert nav.cached_loiter(3, same) is None
    assert nav.cached_loiter(2, same) is None  # another seq than the one shown last


def test_a_waypoint_cached_is_no_loiter_to_reload() -> None:
    nav = NavItemTracker()
    nav.seen(2, A)
    nav.accepted(A)
    assert nav.cached_loiter(2, B) is None  # A[2] is a waypoint: it completes on its own
    assert nav.flown(2, B) is A
