"""Mission protocol, commands and streams of a real stub process, seen from a pymavlink GCS.

Both flavours; the expected differences follow INTEROP.md §1.10, §6 and §7.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from tests.sitl_stub.conftest import (
    REPO,
    Stub,
    StubFactory,
    home_placeholder,
    takeoff,
    wait_until,
    waypoint,
)
from tests.sitl_stub.mavclient import Item, MavClient

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(60)]

FLAVOURS = ["px4", "ardupilot"]
ACCEPTED, ERROR, UNSUPPORTED_FRAME, UNSUPPORTED, INVALID = 0, 1, 2, 3, 5
INVALID_PARAM1, INVALID_PARAM5_X, INVALID_SEQUENCE, DENIED, CANCELLED = 6, 10, 13, 14, 15
MAV_RESULT_ACCEPTED, MAV_RESULT_DENIED, MAV_RESULT_UNSUPPORTED, MAV_RESULT_FAILED = 0, 2, 3, 4


def refused(flavour: str) -> int:
    return MAV_RESULT_FAILED if flavour == "ardupilot" else MAV_RESULT_DENIED


def busy(flavour: str) -> int:
    return DENIED if flavour == "ardupilot" else ERROR


def mission(flavour: str, points: list[tuple[float, float]], *, frame: int = 3) -> list[Item]:
    """Takeoff plus waypoints; the ArduPilot flavour gets a home placeholder at seq 0."""
    items = [home_placeholder()] if flavour == "ardupilot" else []
    items.append(takeoff(len(items)))
    for x, y in points:
        items.append(waypoint(len(items), x, y, frame=frame))
    return items


#: What real PX4 keeps of param1..4 per command (mavlink_mission.cpp, checked on PX4 SIH):
#: "=" as sent, "0" dropped, "y" a yaw wrapped to [0, 360).
_PX4_KEEPS = {16: "==0y", 17: "00=y", 21: "0=0y", 22: "000y"}


def _px4_param(keep: str, value: float) -> float:
    if keep == "0":
        return 0.0
    if keep == "y" and not math.isnan(value):
        return value % 360.0
    return value


def expected_readback(flavour: str, items: list[Item]) -> list[Item]:
    if flavour == "px4":
        out = []
        for it in items:
            keeps = _PX4_KEEPS.get(it.command, "====") if it.frame != 2 else "===="
            p = [_px4_param(k, v) for k, v in zip(keeps, (it.param1, it.param2, it.param3,
                                                            it.param4), strict=True)]
            out.append(replace(it, frame={0: 5, 3: 6}.get(it.frame, it.frame), param1=p[0],
                               param2=p[1], param3=p[2], param4=p[3]))
        return out
    out = []
    for it in items[1:]:
        frame = {5: 0, 6: 3, 11: 10}.get(it.frame, it.frame)
        out.append(
            Item(
                it.seq,
                frame,
                it.command,
                0,
                it.autocontinue,
                it.param1,
                it.param2,
                it.param3,
                it.param4,
                it.x,
                it.y,
                round(it.z * 100) / 100,
                it.mission_type,
            )
        )
    return out


def assert_mission(client: MavClient, flavour: str, items: list[Item]) -> None:
    got = client.download()
    assert len(got) == len(items)
    if flavour == "ardupilot":
        got = got[1:]  # seq 0 is home
    want = expected_readback(flavour, items)
    for g, w in zip(got, want, strict=True):
        assert g.same_as(w), f"read back {g}, expected {w}"


def custom_mode(client: MavClient) -> int:
    return int(client.expect("HEARTBEAT", 3.0).custom_mode)


# -- heartbeat and streams ------------------------------------------------------------------------
def test_px4_heartbeat_and_default_streams(stub_factory: StubFactory) -> None:
    s = stub_factory("px4", speedup=20.0)
    hb = s.gcs.wait_heartbeat()
    assert (hb.type, hb.autopilot) == (1, 12)
    assert hb.base_mode & 1 and not hb.base_mode & 128  # custom mode enabled, disarmed
    assert hb.custom_mode == (4 << 16) | (3 << 24)  # AUTO.LOITER (Hold)
    seen = s.gcs.collect_vehicle_s(10.0)
    kinds = {m.get_type() for m in seen}
    for kind in (
        "SYS_STATUS",
        "GPS_RAW_INT",
        "GLOBAL_POSITION_INT",
        "ATTITUDE",
        "VFR_HUD",
        "HOME_POSITION",
        "EXTENDED_SYS_STATE",
        "MISSION_CURRENT",
    ):
        assert kind in kinds, f"{kind} not streamed by default"
    n_pos = sum(m.get_type() == "GLOBAL_POSITION_INT" for m in seen)
    n_hb = sum(m.get_type() == "HEARTBEAT" for m in seen)
    assert 49 <= n_pos <= 51, n_pos  # 5 Hz simulated x 10 s
    assert 9 <= n_hb <= 11, n_hb  # 1 Hz simulated
    # SET_MESSAGE_INTERVAL: GLOBAL_POSITION_INT at 1 Hz, then off
    assert s.gcs.set_message_interval(33, 1.0) == MAV_RESULT_ACCEPTED
    n_pos = sum(m.get_type() == "GLOBAL_POSITION_INT" for m in s.gcs.collect_vehicle_s(10.0))
    assert 9 <= n_pos <= 11, n_pos
    assert s.gcs.command(511, 33, -1) == MAV_RESULT_ACCEPTED
    assert not any(m.get_type() == "GLOBAL_POSITION_INT" for m in s.gcs.collect(0.3))
    assert s.gcs.command(511, 9999, 1e5) == MAV_RESULT_DENIED  # nothing to stream


def test_ardupilot_streams_only_once_requested(stub_factory: StubFactory) -> None:
    s = stub_factory("ardupilot", speedup=20.0)
    hb = s.gcs.wait_heartbeat()
    assert (hb.type, hb.autopilot, hb.custom_mode) == (1, 3, 0)  # ArduPlane MANUAL
    kinds = {m.get_type() for m in s.gcs.collect(0.3)}
    assert kinds <= {"HEARTBEAT", "STATUSTEXT", "MISSION_CURRENT", "TIMESYNC"}, kinds
    assert s.gcs.set_message_interval(33, 2.0) == MAV_RESULT_ACCEPTED
    seen = s.gcs.collect_vehicle_s(10.0)
    assert 19 <= sum(m.get_type() == "GLOBAL_POSITION_INT" for m in seen) <= 21
    assert "ATTITUDE" not in {m.get_type() for m in seen}
    # REQUEST_DATA_STREAM (ALL, 4 Hz) switches on everything else
    s.gcs.send(mavlink.MAVLink_request_data_stream_message(1, 1, 0, 4, 1))
    kinds = {m.get_type() for m in s.gcs.collect_vehicle_s(10.0)}
    assert {"ATTITUDE", "SYS_STATUS", "GPS_RAW_INT", "VFR_HUD", "EKF_STATUS_REPORT"} <= kinds


def test_request_message(shared_stub: Stub) -> None:
    s = shared_stub
    flavour = s.flavour
    assert s.gcs.command(512, 148) == MAV_RESULT_ACCEPTED
    ver = s.gcs.expect("AUTOPILOT_VERSION", 2.0)
    assert ver.capabilities & 0x4 and ver.capabilities & 0x2000  # MISSION_INT, MAVLINK2
    assert s.gcs.command(512, 242) == MAV_RESULT_ACCEPTED
    home = s.gcs.expect("HOME_POSITION", 2.0)
    lat, lon = home.latitude / 1e7, home.longitude / 1e7
    assert abs(lat - 47.3977) < 1e-6 and abs(lon - 8.5456) < 1e-6  # the world's start (0, 0)
    assert s.gcs.command(512, 9999) == MAV_RESULT_UNSUPPORTED
    assert s.gcs.command(510, 33) == MAV_RESULT_ACCEPTED
    interval = s.gcs.expect("MESSAGE_INTERVAL", 2.0)
    assert interval.interval_us == (200000 if flavour == "px4" else -1)


# -- upload / download ----------------------------------------------------------------------------
def test_upload_download_round_trip(shared_stub: Stub) -> None:
    s = shared_stub
    flavour = s.flavour
    items = mission(flavour, [(1000, 0), (1000, 1000), (0, 1000)], frame=6)
    s.gcs.flush()
    assert s.gcs.upload(items) == ACCEPTED
    requests = {m.get_type() for m in s.gcs.collect(0.1) if "REQUEST" in m.get_type()}
    assert not requests  # nothing re-requested after the ACK
    assert_mission(s.gcs, flavour, items)
    got = s.gcs.download()
    if flavour == "ardupilot":
        # seq 0 reads back as home (the start), frames 6 as 3
        assert (got[0].frame, got[0].command) == (0, 16)
        assert abs(got[0].x / 1e7 - 47.3977) < 1e-6 and got[0].z == pytest.approx(488.0)
        assert {g.frame for g in got[1:]} == {3}
        assert all(g.current == 0 for g in got)
    else:
        # real PX4 reads frames 3/0 back as their _INT twins 6/5
        assert [g.frame for g in got] == [{0: 5, 3: 6}.get(it.frame, it.frame) for it in items]
        assert [g.current for g in got] == [1, 0, 0, 0]  # PX4 marks the current item
    report = s.report()
    assert report["mission"]["count"] == len(items)
    assert report["mission"]["first_seq"] == (1 if flavour == "ardupilot" else 0)


def test_request_message_type_during_upload(shared_stub: Stub) -> None:
    s = shared_stub
    flavour = s.flavour
    items = mission(flavour, [(500, 500)])
    s.gcs.flush()
    s.gcs.send(mavlink.MAVLink_mission_count_message(1, 1, len(items), 0))
    req = s.gcs.expect(["MISSION_REQUEST", "MISSION_REQUEST_INT"], 2.0)
    assert req.get_type() == (
        "MISSION_REQUEST" if flavour == "ardupilot" else "MISSION_REQUEST_INT"
    )
    assert (req.target_system, req.target_component, req.seq) == (245, 190, 0)
    for it in items[:-1]:
        s.gcs.send(it.message((1, 1)))
        s.gcs.expect(["MISSION_REQUEST", "MISSION_REQUEST_INT"], 2.0)
    s.gcs.send(items[-1].message((1, 1)))
    assert s.gcs.expect("MISSION_ACK", 2.0).type == ACCEPTED


def test_aborted_upload_keeps_the_old_mission(shared_stub: Stub) -> None:
    s = shared_stub
    flavour = s.flavour
    old = mission(flavour, [(1000, 0), (1000, 1000)])
    assert s.gcs.upload(old) == ACCEPTED
    new = mission(flavour, [(-500, 0), (-500, -500), (0, -500), (200, 200)])
    s.gcs.flush()
    s.gcs.send(mavlink.MAVLink_mission_count_message(1, 1, len(new), 0))
    kinds = ["MISSION_REQUEST", "MISSION_REQUEST_INT"]
    for seq in range(2):
        req = s.gcs.expect(kinds, 2.0, cond=lambda m, q=seq: m.seq == q)
        s.gcs.send(new[int(req.seq)].message((1, 1)))
    # stop answering: the stub re-requests seq 2, then gives up with OPERATION_CANCELLED
    ack = s.gcs.expect("MISSION_ACK", 3.0)
    assert ack.type == CANCELLED
    rerequests = [m for m in s.gcs.inbox if m.get_type() in kinds and m.seq == 2]
    # PX4: every 0.25 s for 5 s, ArduPilot every 1 s for 8 s (simulated)
    assert len(rerequests) >= (10 if flavour == "px4" else 5), len(rerequests)
    s.gcs.expect("STATUSTEXT", 2.0, cond=lambda m: "timeout" in m.text)
    assert_mission(s.gcs, flavour, old)


def test_duplicate_and_out_of_order_items(shared_stub: Stub) -> None:
    s = shared_stub
    flavour = s.flavour
    items = mission(flavour, [(1000, 0), (1000, 1000), (0, 1000)])
    kinds = ["MISSION_REQUEST", "MISSION_REQUEST_INT"]
    s.gcs.flush()
    s.gcs.send(mavlink.MAVLink_mission_count_message(1, 1, len(items), 0))
    s.gcs.expect(kinds, 2.0, cond=lambda m: m.seq == 0)
    s.gcs.send(items[0].message((1, 1)))
    s.gcs.expect(kinds, 2.0, cond=lambda m: m.seq == 1)
    s.gcs.send(items[0].message((1, 1)))  # duplicate: ignored, seq 1 asked again
    s.gcs.expect(kinds, 2.0, cond=lambda m: m.seq == 1)
    s.gcs.send(items[2].message((1, 1)))  # out of order
    if flavour == "ardupilot":
        assert s.gcs.expect("MISSION_ACK", 2.0).type == INVALID_SEQUENCE
    s.gcs.expect(kinds, 2.0, cond=lambda m: m.seq == 1)
    for it in items[1:]:
        s.gcs.send(it.message((1, 1)))
    ack = s.gcs.expect("MISSION_ACK", 2.0, cond=lambda m: m.type != INVALID_SEQUENCE)
    assert ack.type == ACCEPTED
    # the uploader missed our ACK and repeats the last item: the ACK is repeated
    s.gcs.send(items[-1].message((1, 1)))
    assert s.gcs.expect("MISSION_ACK", 2.0).type == ACCEPTED
    assert_mission(s.gcs, flavour, items)


def test_download_with_repeated_and_out_of_order_requests(shared_stub: Stub) -> None:
    s = shared_stub
    flavour = s.flavour
    items = mission(flavour, [(1000, 0), (1000, 1000), (0, 1000)])
    assert s.gcs.upload(items) == ACCEPTED
    s.gcs.flush()
    s.gcs.send(mavlink.MAVLink_mission_request_list_message(1, 1, 0))
    assert s.gcs.expect("MISSION_COUNT", 2.0).count == len(items)
    for seq in (3, 1, 3, 0, 2, 2):
        s.gcs.send(mavlink.MAVLink_mission_request_int_message(1, 1, seq, 0))
        got = Item.from_message(s.gcs.expect("MISSION_ITEM_INT", 2.0))
        assert got.seq == seq
        if seq > 0 or flavour == "px4":
            assert got.command == items[seq].command and got.x == items[seq].x
    s.gcs.send(mavlink.MAVLink_mission_request_int_message(1, 1, 99, 0))
    # a late repeat of the upload's ACCEPTED (a slow stub re-acknowledges) is not the answer
    ack = s.gcs.expect("MISSION_ACK", 2.0, cond=lambda m: int(m.type) != ACCEPTED)
    assert ack.type == INVALID_SEQUENCE
    # the deprecated float request is answered with a float MISSION_ITEM
    s.gcs.send(mavlink.MAVLink_mission_request_message(1, 1, 2, 0))
    item = s.gcs.expect("MISSION_ITEM", 2.0)
    assert item.seq == 2 and abs(item.x - items[2].x / 1e7) < 1e-5  # float32 degrees


def test_second_uploader_is_refused_and_cannot_spoil_the_upload(shared_stub: Stub) -> None:
    s = shared_stub
    flavour = s.flavour
    a, b = s.clients
    old = mission(flavour, [(200, 200)])
    assert a.upload(old) == ACCEPTED
    new = mission(flavour, [(1000, 0), (1000, 1000)])
    kinds = ["MISSION_REQUEST", "MISSION_REQUEST_INT"]
    a.flush()
    b.flush()
    a.send(mavlink.MAVLink_mission_count_message(1, 1, len(new), 0))
    a.expect(kinds, 2.0, cond=lambda m: m.seq == 0)
    b.send(mavlink.MAVLink_mission_count_message(1, 1, 7, 0))
    assert b.expect("MISSION_ACK", 2.0).type == busy(flavour)
    b.send(waypoint(0, 5, 5).message((1, 1)))  # an item from the wrong partner
    assert b.expect("MISSION_ACK", 2.0).type == busy(flavour)
    b.send(mavlink.MAVLink_mission_request_list_message(1, 1, 0))  # download during upload
    assert b.expect("MISSION_ACK", 2.0).type == busy(flavour)
    for it in new[:-1]:
        a.send(it.message((1, 1)))
        a.expect(kinds, 2.0, cond=lambda m, q=it.seq + 1: m.seq == q)
    a.send(new[-1].message((1, 1)))
    assert a.expect("MISSION_ACK", 2.0).type == ACCEPTED
    assert not [m for m in b.collect(0.2) if m.get_type() in kinds]  # never asked b for items
    assert_mission(b, flavour, new)


def test_the_uploaders_second_count_mid_transfer(shared_stub: Stub) -> None:
    """The same uploader sends MISSION_COUNT again after item 0 is in: real PX4 answers
    MISSION_ACK ERROR ("WPM: REJ. CMD: Busy") and goes on with the transfer it has; ArduPilot
    starts the upload again (both handle_mission_count)."""
    s = shared_stub
    flavour = s.flavour
    items = mission(flavour, [(1000, 0), (1000, 1000)])
    kinds = ["MISSION_REQUEST", "MISSION_REQUEST_INT"]
    s.gcs.flush()
    s.gcs.send(mavlink.MAVLink_mission_count_message(1, 1, len(items), 0))
    s.gcs.expect(kinds, 2.0, cond=lambda m: m.seq == 0)
    s.gcs.send(mavlink.MAVLink_mission_count_message(1, 1, len(items), 0))  # before item 0
    s.gcs.expect(kinds, 2.0, cond=lambda m: m.seq == 0)
    s.gcs.send(items[0].message((1, 1)))
    s.gcs.expect(kinds, 2.0, cond=lambda m: m.seq == 1)
    s.gcs.flush()
    s.gcs.send(mavlink.MAVLink_mission_count_message(1, 1, len(items), 0))  # after it
    if flavour == "px4":
        assert s.gcs.expect("MISSION_ACK", 2.0).type == ERROR
        s.gcs.expect("STATUSTEXT", 2.0, cond=lambda m: "Busy" in m.text)
        first = 1  # the transfer goes on from item 1
    else:
        s.gcs.expect(kinds, 2.0, cond=lambda m: m.seq == 0)
        first = 0  # started again
    for it in items[first:-1]:
        s.gcs.send(it.message((1, 1)))
        s.gcs.expect(kinds, 2.0, cond=lambda m, q=it.seq + 1: m.seq == q)
    s.gcs.send(items[-1].message((1, 1)))
    assert s.gcs.expect("MISSION_ACK", 2.0, cond=lambda m: m.type != ERROR).type == ACCEPTED
    assert_mission(s.gcs, flavour, items)


def test_item_validation(shared_stub: Stub) -> None:
    s = shared_stub
    flavour = s.flavour
    good = mission(flavour, [(1000, 0)])
    assert s.gcs.upload(good) == ACCEPTED
    n = len(good)
    last = n - 1
    cases = [
        (Item(last, 1, 16, 0, 1, 0, 0, 0, 0, 10, 10, 50.0), UNSUPPORTED_FRAME, UNSUPPORTED_FRAME),
        (waypoint(last, 10, 10, frame=10), UNSUPPORTED_FRAME, ACCEPTED),  # terrain frame
        (waypoint(last, 10, 10, command=31999), UNSUPPORTED, ACCEPTED),  # unknown command
        (
            Item(last, 3, 16, 0, 1, 0, 0, 0, 0, 950_000_000, 0, 50.0),
            INVALID_PARAM5_X,
            INVALID_PARAM5_X,
        ),
    ]
    for bad, px4_result, ap_result in cases:
        items = [*good[:last], bad]
        want = px4_result if flavour == "px4" else ap_result
        assert s.gcs.upload(items) == want, bad
        if want == ACCEPTED:
            continue
        if flavour == "ardupilot":
            # the error ACK did not end the upload: a download is refused meanwhile, and the
            # same partner restarts with a new MISSION_COUNT
            s.gcs.send(mavlink.MAVLink_mission_request_list_message(1, 1, 0))
            assert s.gcs.expect("MISSION_ACK", 2.0).type == DENIED
            assert s.gcs.upload(good) == ACCEPTED
        assert_mission(s.gcs, flavour, good)  # the old mission stays
    # ArduPilot: an error ACK does not end the upload, the item may be corrected
    if flavour == "ardupilot":
        s.gcs.flush()
        s.gcs.send(mavlink.MAVLink_mission_count_message(1, 1, n, 0))
        for it in good[:last]:
            s.gcs.expect("MISSION_REQUEST", 2.0, cond=lambda m, q=it.seq: m.seq == q)
            s.gcs.send(it.message((1, 1)))
        s.gcs.expect("MISSION_REQUEST", 2.0, cond=lambda m: m.seq == last)
        s.gcs.send(cases[0][0].message((1, 1)))
        assert s.gcs.expect("MISSION_ACK", 2.0).type == UNSUPPORTED_FRAME
        s.gcs.send(good[last].message((1, 1)))
        assert s.gcs.expect("MISSION_ACK", 2.0).type == ACCEPTED
    # count beyond the capacity
    s.gcs.send(mavlink.MAVLink_mission_count_message(1, 1, 5000, 0))
    assert s.gcs.expect("MISSION_ACK", 2.0).type == 4  # NO_SPACE


def test_fence_and_rally(shared_stub: Stub) -> None:
    s = shared_stub
    flavour = s.flavour
    items = mission(flavour, [(1000, 0)])
    assert s.gcs.upload(items) == ACCEPTED
    square = [(500, 2500), (900, 2500), (900, 2900), (500, 2900)]
    fence = [
        waypoint(i, x, y, 0.0, frame=0, command=5002, mission_type=1, params=(4, 0, 0, 0))
        for i, (x, y) in enumerate(square)
    ]
    fence.append(
        waypoint(4, 3200, 800, 0.0, frame=0, command=5004, mission_type=1, params=(350.0, 0, 0, 0))
    )
    assert s.gcs.upload(fence, mission_type=1) == ACCEPTED
    got = s.gcs.download(mission_type=1)
    assert [(g.command, g.x, g.y, g.param1) for g in got] == [
        (f.command, f.x, f.y, f.param1) for f in fence
    ]
    assert all(g.mission_type == 1 for g in got)
    bad_vertex = [
        *fence[:3],
        waypoint(3, 1, 1, 0.0, frame=0, command=5002, mission_type=1, params=(2, 0, 0, 0)),
    ]
    assert s.gcs.upload(bad_vertex, mission_type=1) == INVALID_PARAM1
    not_fence = [waypoint(0, 1, 1, mission_type=1)]
    assert s.gcs.upload(not_fence, mission_type=1) == UNSUPPORTED
    short_polygon = fence[:3]  # param1 says 4 vertices, 3 sent: refused when complete
    assert s.gcs.upload(short_polygon, mission_type=1) == INVALID
    assert len(s.gcs.download(mission_type=1)) == len(fence)  # still the good fence
    rally = [waypoint(0, 100, 100, 50.0, command=5100, mission_type=2)]
    assert s.gcs.upload(rally, mission_type=2) == ACCEPTED
    assert len(s.gcs.download(mission_type=2)) == 1
    assert_mission(s.gcs, flavour, items)  # the mission is independent of fence and rally
    assert s.gcs.clear(255) == ACCEPTED  # MAV_MISSION_TYPE_ALL
    assert s.gcs.download(mission_type=1) == []
    assert s.gcs.download(mission_type=2) == []


def test_clear_and_zero_count_upload(shared_stub: Stub) -> None:
    s = shared_stub
    flavour = s.flavour
    assert s.gcs.upload(mission(flavour, [(1000, 0)])) == ACCEPTED
    assert s.gcs.clear(0) == ACCEPTED
    assert len(s.gcs.download()) == (1 if flavour == "ardupilot" else 0)  # ArduPilot: home
    assert s.gcs.upload(mission(flavour, [(1000, 0)])) == ACCEPTED
    assert s.gcs.upload([]) == ACCEPTED  # count 0 is a clear
    assert len(s.gcs.download()) == (1 if flavour == "ardupilot" else 0)


def test_set_current(shared_stub: Stub) -> None:
    s = shared_stub
    flavour = s.flavour
    items = mission(flavour, [(1000, 0), (1000, 1000), (0, 1000)])
    assert s.gcs.upload(items) == ACCEPTED
    mode_before = custom_mode(s.gcs)
    s.gcs.flush()
    s.gcs.send(mavlink.MAVLink_mission_set_current_message(1, 1, 2))
    cur = s.gcs.expect("MISSION_CURRENT", 2.0, cond=lambda m: m.seq == 2)
    assert cur.total == (len(items) - 1 if flavour == "ardupilot" else len(items))
    if flavour == "px4":
        # real PX4 (shared revision) answers the command UNSUPPORTED and keeps its item
        assert s.gcs.command(224, 3) == MAV_RESULT_UNSUPPORTED
        s.gcs.send(mavlink.MAVLink_mission_set_current_message(1, 1, 3))
    else:
        assert s.gcs.command(224, 3) == MAV_RESULT_ACCEPTED
    s.gcs.expect("MISSION_CURRENT", 2.0, cond=lambda m: m.seq == 3)
    if flavour != "px4":
        assert s.gcs.command(224, 17) == refused(flavour)
    s.gcs.send(mavlink.MAVLink_mission_set_current_message(1, 1, 17))
    # (a "Flight plan received" of the upload above may still be on its way on a busy machine)
    s.gcs.expect("STATUSTEXT", 2.0, cond=lambda m: "invalid" in m.text)
    assert custom_mode(s.gcs) == mode_before  # set-current never switches to mission mode
    assert s.report()["mission"]["state"] == "NOT_STARTED"


def test_every_command_is_answered(shared_stub: Stub) -> None:
    s = shared_stub
    flavour = s.flavour
    unknown = [31000, 246, 183, 203, 42006, 2500, 519]
    for cmd in unknown:
        assert s.gcs.command(cmd, 1) == MAV_RESULT_UNSUPPORTED, cmd
        assert s.gcs.command_int(cmd, 0) == MAV_RESULT_UNSUPPORTED, cmd
    # known commands get a definite answer in every state (here: disarmed, on the ground)
    nan = math.nan
    known = {
        176: (1, 4, 4) if flavour == "px4" else (1, 11),  # RTL
        178: (1, 15, -1),
        179: (1,),
        192: (-1, 1, 0, nan, nan, nan, nan),  # reposition on the ground: refused
        193: (0,),
        300: (0, 0),
        20: (),
        22: (0, 0, 0, nan, nan, nan, 30),  # takeoff while disarmed: refused
        400: (0,),  # disarm while disarmed
    }
    for cmd, params in known.items():
        result = s.gcs.command(cmd, *params)
        assert result in (MAV_RESULT_ACCEPTED, MAV_RESULT_DENIED, MAV_RESULT_FAILED), (cmd, result)
    # DO_SET_MISSION_CURRENT: real PX4 answers UNSUPPORTED (MISSION_SET_CURRENT works)
    assert s.gcs.command(224, 0) in (
        (MAV_RESULT_UNSUPPORTED,) if flavour == "px4" else (MAV_RESULT_ACCEPTED,
                                                            MAV_RESULT_FAILED))
    assert s.gcs.command(22, 0, 0, 0, nan, nan, nan, 30) == refused(flavour)
    assert s.gcs.command(300) == refused(flavour)  # no mission
    assert s.report()["internal_errors"] == 0


def test_float_mission_item_upload(shared_stub: Stub) -> None:
    """The deprecated MISSION_ITEM (float lat/lon in degrees) is accepted and stored as 1e7."""
    s = shared_stub
    items = mission(s.flavour, [(1000, 500)])
    s.gcs.flush()
    s.gcs.send(mavlink.MAVLink_mission_count_message(1, 1, len(items), 0))
    for it in items:
        # (a re-request of the item just sent, from a stub whose timer ran first, is skipped)
        req = s.gcs.expect(
            ["MISSION_REQUEST", "MISSION_REQUEST_INT"], 2.0, cond=lambda m, k=it.seq: m.seq >= k
        )
        assert req.seq == it.seq
        s.gcs.send(
            mavlink.MAVLink_mission_item_message(
                1,
                1,
                it.seq,
                it.frame,
                it.command,
                it.current,
                it.autocontinue,
                it.param1,
                it.param2,
                it.param3,
                it.param4,
                it.x / 1e7,
                it.y / 1e7,
                it.z,
                0,
            )
        )
    assert s.gcs.expect("MISSION_ACK", 2.0).type == ACCEPTED
    got = s.gcs.download()[-1]
    assert abs(got.x - items[-1].x) <= 20 and abs(got.y - items[-1].y) <= 20  # float32 degrees


def test_partial_lists(shared_stub: Stub) -> None:
    s = shared_stub
    s.gcs.send(mavlink.MAVLink_mission_write_partial_list_message(1, 1, 1, 2, 0))
    ack = s.gcs.recv("MISSION_ACK", 0.3)
    if s.flavour == "ardupilot":
        assert ack is not None and ack.type == UNSUPPORTED  # not simulated, but answered
    else:
        assert ack is None  # PX4 has no partial lists and ignores them


# -- start-up ------------------------------------------------------------------------------------
@pytest.mark.parametrize("flavour", FLAVOURS)
def test_warm_up(stub_factory: StubFactory, flavour: str) -> None:
    s = stub_factory(flavour, speedup=5.0, warmup_s=6.0, boot_s=2.5)
    gcs = s.gcs
    assert gcs.set_message_interval(33, 10.0) == MAV_RESULT_ACCEPTED
    assert gcs.set_message_interval(24, 10.0) == MAV_RESULT_ACCEPTED
    pos = gcs.expect("GLOBAL_POSITION_INT", 2.0)
    assert (pos.lat, pos.lon) == (0, 0)
    assert gcs.expect("GPS_RAW_INT", 2.0).fix_type < 2
    gcs.flush()
    assert gcs.command(400, 1) == refused(flavour)
    text = gcs.expect("STATUSTEXT", 2.0).text
    assert ("PreArm" in text) if flavour == "ardupilot" else ("Preflight Fail" in text)
    if flavour == "ardupilot":
        # during boot a mode change is acknowledged, shows up, and is reverted
        assert gcs.command(176, 1, 12) == MAV_RESULT_ACCEPTED  # LOITER
        gcs.expect("HEARTBEAT", 2.0, cond=lambda m: m.custom_mode == 12)
        gcs.expect("HEARTBEAT", 3.0, cond=lambda m: m.custom_mode == 0)  # back to MANUAL
        gcs.expect("STATUSTEXT", 1.0, cond=lambda m: "ArduPilot Ready" in m.text)
    gcs.expect("GLOBAL_POSITION_INT", 4.0, cond=lambda m: m.lat != 0)
    gcs.expect("GPS_RAW_INT", 2.0, cond=lambda m: m.fix_type >= 3)
    assert gcs.command(400, 1) == MAV_RESULT_ACCEPTED
    gcs.expect("HEARTBEAT", 2.0, cond=lambda m: m.base_mode & 128)


def test_px4_mode_change_and_arm_with_no_warm_up(stub_factory: StubFactory) -> None:
    s = stub_factory("px4", warmup_s=0.0)
    assert s.gcs.command(176, 1, 4, 4) == MAV_RESULT_DENIED  # MISSION without a mission
    assert s.gcs.command(176, 1, 1) == MAV_RESULT_ACCEPTED  # MANUAL
    s.gcs.expect("HEARTBEAT", 2.0, cond=lambda m: m.custom_mode == 1 << 16)
    s.gcs.send(mavlink.MAVLink_set_mode_message(1, 1, (4 << 16) | (3 << 24)))  # SET_MODE: Hold
    s.gcs.expect("HEARTBEAT", 2.0, cond=lambda m: m.custom_mode == (4 << 16) | (3 << 24))
    assert s.gcs.command(176, 1, 99) == MAV_RESULT_DENIED  # no such mode
    assert s.gcs.command(400, 1) == MAV_RESULT_ACCEPTED
    assert s.gcs.command(400, 0) == MAV_RESULT_ACCEPTED  # on the ground: disarm is fine


# -- in flight ----------------------------------------------------------------------------------
def _local(msg: mavlink.MAVLink_global_position_int_message) -> tuple[float, float]:
    import pymap3d

    e, n, _ = pymap3d.geodetic2enu(msg.lat / 1e7, msg.lon / 1e7, 488.0, 47.3977, 8.5456, 488.0)
    return float(e), float(n)


def _distance_trend(client: MavClient, target: tuple[float, float], vehicle_s: float) -> float:
    """Change of the distance to ``target`` over ``vehicle_s`` seconds of the vehicle's
    clock (< 0: closing)."""
    first = client.expect("GLOBAL_POSITION_INT", 2.0)
    seen = [
        m for m in client.collect_vehicle_s(vehicle_s) if m.get_type() == "GLOBAL_POSITION_INT"
    ]
    d0 = math.dist(_local(first), target)
    d1 = math.dist(_local(seen[-1]), target)
    return d1 - d0


def test_ardupilot_in_flight_reupload_keeps_the_cached_item(stub_factory: StubFactory) -> None:
    s = stub_factory("ardupilot", speedup=150.0)
    gcs = s.gcs
    assert gcs.set_message_interval(33, 5.0) == MAV_RESULT_ACCEPTED
    assert gcs.set_message_interval(42, 2.0) == MAV_RESULT_ACCEPTED
    old = mission("ardupilot", [(6000, 0), (6000, 3000)])
    assert gcs.upload(old) == ACCEPTED
    assert gcs.command(400, 1) == MAV_RESULT_ACCEPTED
    assert gcs.command(176, 1, 10) == MAV_RESULT_ACCEPTED  # AUTO
    gcs.expect("MISSION_ITEM_REACHED", 5.0, cond=lambda m: m.seq == 1)  # takeoff done
    gcs.expect("MISSION_CURRENT", 2.0, cond=lambda m: m.seq == 2)
    assert gcs.clear(0) == ERROR  # refused while flying the mission
    new = mission("ardupilot", [(1000, 3000), (-1000, 3000)])
    assert gcs.upload(new) == ACCEPTED
    # still flying to the cached old item 2 (east), MISSION_CURRENT unchanged
    assert _distance_trend(gcs, (6000, 0), 45.0) < -150  # 0.3 s wall at x150
    assert gcs.expect("MISSION_CURRENT", 2.0).seq == 2
    assert gcs.command(224, 2) == MAV_RESULT_ACCEPTED  # the fix: set current after the upload
    wait_until(
        lambda: _distance_trend(gcs, (1000, 3000), 15.0) < 0, 30.0, "turning to the new item 2"
    )
    reached = gcs.expect("MISSION_ITEM_REACHED", 15.0, cond=lambda m: m.seq == 2)
    assert reached.seq == 2
    report = s.report()
    assert report["mission"]["generation"] == 2
    item2 = [r for r in report["items_reached"] if r["seq"] == 2]
    assert item2 and item2[0]["mission_generation"] == 2  # reached in the new mission
    assert report["final_state"]["mode"] == "MISSION"
    assert report["clearance"]["min_clearance_m"] is not None


def test_ardupilot_hybrid_when_current_is_not_set(stub_factory: StubFactory) -> None:
    """Left alone, the cached old item is completed, then the new mission's next item flown."""
    s = stub_factory("ardupilot", speedup=200.0)
    gcs = s.gcs
    old = mission("ardupilot", [(2500, 0), (2500, 3000)])
    assert gcs.upload(old) == ACCEPTED
    assert gcs.command(400, 1) == MAV_RESULT_ACCEPTED
    assert gcs.command(176, 1, 10) == MAV_RESULT_ACCEPTED
    gcs.expect("MISSION_ITEM_REACHED", 5.0, cond=lambda m: m.seq == 1)
    new = mission("ardupilot", [(0, 3000), (4000, 1500)])
    assert gcs.upload(new) == ACCEPTED
    gcs.expect("MISSION_ITEM_REACHED", 10.0, cond=lambda m: m.seq == 2)
    gcs.expect("MISSION_ITEM_REACHED", 15.0, cond=lambda m: m.seq == 3)
    s.stop()
    report = s.report()
    track = s.track_path.read_text().splitlines()[1:]
    pts = [(float(r.split(",")[1]), float(r.split(",")[2])) for r in track]
    assert min(math.dist(p, (2500, 0)) for p in pts) < 60  # the old item 2 was flown to
    assert min(math.dist(p, (0, 3000)) for p in pts) > 500  # the new item 2 never
    assert min(math.dist(p, (4000, 1500)) for p in pts) < 60  # then the new item 3
    assert report["mission"]["last_item_reached"]


@pytest.mark.parametrize("padded", [False, True])
def test_ardupilot_hybrid_past_the_end_of_a_shorter_mission(stub_factory: StubFactory,
                                                            padded: bool) -> None:
    """A new mission shorter than the seq the plane flies to, and no set-current: once the
    cached item is reached there is no next item — ArduPlane's mission is complete and it
    goes to RTL. With copies of the new mission's final orbit up to that seq (what the
    companion uploads, companion.mission_items.tail_fillers) it orbits there instead."""
    s = stub_factory("ardupilot", speedup=200.0)
    gcs = s.gcs
    old = mission("ardupilot", [(1000, 0), (2000, 0), (3000, 0), (4000, 0)])
    assert gcs.upload(old) == ACCEPTED
    assert gcs.command(400, 1) == MAV_RESULT_ACCEPTED
    assert gcs.command(176, 1, 10) == MAV_RESULT_ACCEPTED
    gcs.expect("MISSION_ITEM_REACHED", 10.0, cond=lambda m: m.seq == 3)  # on to seq 4
    orbit = waypoint(3, 2000, 1500, command=17, params=(0, 0, 250.0, math.nan))
    new = [*mission("ardupilot", [(2000, 1000)]), orbit]  # home, takeoff, wp, orbit: 4
    if padded:
        new += [replace(orbit, seq=k) for k in range(4, 6)]  # past seq 4
    assert gcs.upload(new) == ACCEPTED
    gcs.flush()
    if not padded:
        gcs.expect("STATUSTEXT", 10.0,
                   cond=lambda m: m.text == "Mission complete, changing mode to RTL")
        return
    gcs.expect("MISSION_ITEM_REACHED", 10.0, cond=lambda m: m.seq == 4)
    gcs.expect("MISSION_CURRENT", 2.0, cond=lambda m: m.seq == 5)
    assert gcs.set_message_interval(33, 2.0) == MAV_RESULT_ACCEPTED  # the vehicle's clock
    inbox = gcs.collect_vehicle_s(400.0, 40.0)  # onto the circle and round it
    assert not any(m.get_type() == "STATUSTEXT" and "RTL" in m.text for m in inbox)
    s.stop()
    track = s.track_path.read_text().splitlines()[1:]
    pts = [(float(r.split(",")[1]), float(r.split(",")[2])) for r in track[-40:]]
    assert max(abs(math.dist(p, (2000, 1500)) - 250.0) for p in pts) < 10.0
    assert s.report()["final_state"]["mode"] == "MISSION"


def test_px4_in_flight_reupload_is_taken_up_at_once(stub_factory: StubFactory) -> None:
    s = stub_factory("px4", speedup=100.0)
    gcs = s.gcs
    old = mission("px4", [(6000, 0), (6000, 3000)])
    assert gcs.upload(old) == ACCEPTED
    assert gcs.command(400, 1) == MAV_RESULT_ACCEPTED
    assert gcs.command(176, 1, 4, 4) == MAV_RESULT_ACCEPTED  # AUTO.MISSION
    gcs.expect("MISSION_ITEM_REACHED", 5.0, cond=lambda m: m.seq == 0)
    gcs.expect("MISSION_CURRENT", 2.0, cond=lambda m: m.seq == 1)
    new = mission("px4", [(0, 6000), (-3000, 6000)])
    new[2] = waypoint(2, -3000, 6000, current=1)  # PX4 flies the item flagged current
    assert gcs.upload(new) == ACCEPTED
    gcs.expect("MISSION_CURRENT", 2.0, cond=lambda m: m.seq == 2)
    wait_until(
        lambda: _distance_trend(gcs, (-3000, 6000), 20.0) < 0, 30.0, "heading to new item 2"
    )
    assert gcs.clear(0) == ACCEPTED  # PX4 allows it; the vehicle holds
    gcs.expect("HEARTBEAT", 2.0, cond=lambda m: m.custom_mode == (4 << 16) | (3 << 24))
    assert s.report()["internal_errors"] == 0


def test_ardupilot_copter_readback_and_takeoff_rule(stub_factory: StubFactory) -> None:
    vehicle = REPO / "configs" / "vehicles" / "multirotor.yaml"
    s = stub_factory("ardupilot", vehicle=vehicle, speedup=40.0)
    gcs = s.gcs
    hb = gcs.wait_heartbeat()
    assert (hb.type, hb.custom_mode) == (2, 0)  # QUADROTOR, STABILIZE
    items = [
        home_placeholder(),
        waypoint(1, 100, 0, 20, frame=6, params=(0, 7.0, 0, 0)),
        waypoint(2, 100, 100, 20, frame=6),
    ]
    assert gcs.upload(items) == ACCEPTED
    got = gcs.download()
    assert [g.frame for g in got[1:]] == [3, 3]
    assert got[1].param2 == 0.0  # Copter drops NAV_WAYPOINT param2
    assert gcs.command(400, 1) == MAV_RESULT_ACCEPTED
    gcs.flush()
    assert gcs.command(176, 1, 3) == MAV_RESULT_FAILED  # AUTO without NAV_TAKEOFF, on the ground
    gcs.expect("STATUSTEXT", 2.0, cond=lambda m: "Missing Takeoff Cmd" in m.text)
    # GUIDED + NAV_TAKEOFF (relative altitude) works
    assert gcs.command(176, 1, 4) == MAV_RESULT_ACCEPTED
    assert gcs.command(22, 0, 0, 0, math.nan, 0, 0, 15) == MAV_RESULT_ACCEPTED
    assert gcs.set_message_interval(33, 5.0) == MAV_RESULT_ACCEPTED
    gcs.expect("GLOBAL_POSITION_INT", 5.0, cond=lambda m: m.relative_alt > 14000)
    assert gcs.command(400, 0) == MAV_RESULT_FAILED  # no disarm in flight
    assert gcs.command(21) == MAV_RESULT_ACCEPTED  # LAND
    gcs.expect("HEARTBEAT", 2.0, cond=lambda m: m.custom_mode == 9)
    gcs.expect("HEARTBEAT", 10.0, cond=lambda m: not m.base_mode & 128)  # auto-disarm on landing


def test_px4_loiter_unlim_then_rtl_item(stub_factory: StubFactory) -> None:
    s = stub_factory("px4", speedup=200.0)
    gcs = s.gcs
    items = [
        takeoff(0),
        waypoint(1, 1500, 0, 588.0, frame=0),  # AMSL: 100 m above the 488 m ground
        waypoint(2, 1500, 1500, 100.0, command=17, params=(0, 0, -300.0, math.nan)),  # CCW
        Item(3, 2, 20, 0, 1, 0, 0, 0, 0, 0, 0, 0.0),  # NAV_RETURN_TO_LAUNCH
    ]
    assert gcs.upload(items) == ACCEPTED
    assert gcs.command(400, 1) == MAV_RESULT_ACCEPTED
    assert gcs.command(300) == MAV_RESULT_ACCEPTED  # MAV_CMD_MISSION_START
    gcs.expect("MISSION_ITEM_REACHED", 10.0, cond=lambda m: m.seq == 1)
    gcs.flush()
    alt = gcs.expect("GLOBAL_POSITION_INT", 2.0).alt / 1000.0
    assert alt == pytest.approx(588.0, abs=3.0)
    gcs.expect("MISSION_CURRENT", 2.0, cond=lambda m: m.seq == 2)
    gcs.collect_vehicle_s(200.0, 20.0)  # onto the circle
    pts = [
        _local(m)
        for m in gcs.collect_vehicle_s(200.0, 20.0)
        if m.get_type() == "GLOBAL_POSITION_INT"
    ]
    radii = [math.dist(p, (1500, 1500)) for p in pts]
    assert max(abs(r - 300.0) for r in radii) < 5.0, (min(radii), max(radii))
    ang = [math.atan2(p[1] - 1500, p[0] - 1500) for p in pts]
    turns = sum((b - a + math.pi) % (2 * math.pi) - math.pi for a, b in itertools.pairwise(ang))
    assert turns > 2.0  # counter-clockwise (param3 < 0)
    assert not any(m.get_type() == "MISSION_ITEM_REACHED" for m in gcs.inbox)  # never "reached"
    # real PX4 answers DO_SET_MISSION_CURRENT UNSUPPORTED (see test_set_current); the
    # companion then sends MISSION_SET_CURRENT, and so does this test
    assert gcs.command(224, 3) == MAV_RESULT_UNSUPPORTED
    gcs.send(mavlink.MAVLink_mission_set_current_message(1, 1, 3))
    gcs.expect("MISSION_ITEM_REACHED", 2.0, cond=lambda m: m.seq == 3)
    gcs.expect("HEARTBEAT", 2.0, cond=lambda m: m.custom_mode == (4 << 16) | (5 << 24))  # RTL
    gcs.collect_vehicle_s(200.0, 20.0)  # 2.1 km home at 20 m/s; the inbox is empty after
    pos = _local(gcs.expect("GLOBAL_POSITION_INT", 2.0))
    assert math.dist(pos, (0, 0)) < 300.0  # back home, loitering
    report = s.report()
    assert [r["seq"] for r in report["items_reached"]] == [0, 1, 3]
    assert report["mission"]["last_item_reached"] and report["mission"]["state"] == "COMPLETE"
    assert report["final_state"]["mode"] == "RTL"


def test_ardupilot_plane_switches_to_rtl_at_mission_end(stub_factory: StubFactory) -> None:
    s = stub_factory("ardupilot", speedup=200.0)
    gcs = s.gcs
    assert gcs.upload(mission("ardupilot", [(1500, 0)])) == ACCEPTED
    assert gcs.command(400, 1) == MAV_RESULT_ACCEPTED
    assert gcs.command(176, 1, 10) == MAV_RESULT_ACCEPTED
    gcs.expect("MISSION_ITEM_REACHED", 10.0, cond=lambda m: m.seq == 2)
    gcs.expect("STATUSTEXT", 2.0, cond=lambda m: m.text == "Mission complete, changing mode to RTL")
    gcs.expect("HEARTBEAT", 2.0, cond=lambda m: m.custom_mode == 11)
    report = s.report()
    assert report["mission"]["last_item_reached"] and report["mission"]["last_position_reached"]


def test_a_truncated_datagram_does_not_swallow_the_next_one(shared_stub: Stub) -> None:
    """Over UDP a datagram holds whole frames: a frame cut short in one datagram must not be
    completed with the next datagram's bytes (the companion had this bug; found by fuzzing)."""
    s = shared_stub
    gcs = s.gcs
    assert gcs.peer is not None
    s.gcs.flush()
    answered = 0
    for _ in range(20):
        req = mavlink.MAVLink_command_long_message(1, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0)
        frame = req.pack(gcs.codec)
        gcs.sock.sendto(frame[:7], gcs.peer)  # a cut-off frame ...
        gcs.sock.sendto(frame, gcs.peer)  # ... then a whole one
        if gcs.recv("COMMAND_ACK", 1.0, lambda m: m.command == 512) is not None:
            answered += 1
    assert answered == 20, f"only {answered} of 20 requests answered"


def test_ardupilot_copter_restarts_a_changed_current_waypoint(stub_factory: StubFactory) -> None:
    """Real ArduCopter (ModeAuto::run's mission change detector, seen on the real SITL in
    tests/real_autopilot): a new mission whose item at the current index differs restarts
    that waypoint from the new mission at once; ArduPlane keeps its cached item."""
    vehicle = REPO / "configs" / "vehicles" / "multirotor.yaml"
    s = stub_factory("ardupilot", vehicle=vehicle, speedup=40.0)
    gcs = s.gcs
    assert gcs.set_message_interval(33, 5.0) == MAV_RESULT_ACCEPTED
    assert gcs.set_message_interval(42, 2.0) == MAV_RESULT_ACCEPTED
    assert gcs.upload(mission("ardupilot", [(800, 0), (800, 800)])) == ACCEPTED
    assert gcs.command(400, 1) == MAV_RESULT_ACCEPTED
    assert gcs.command(300) == MAV_RESULT_ACCEPTED  # MISSION_START
    gcs.expect("MISSION_CURRENT", 10.0, cond=lambda m: m.seq == 2)
    gcs.flush()
    assert gcs.upload(mission("ardupilot", [(-800, 0), (-800, 800)])) == ACCEPTED
    gcs.expect("STATUSTEXT", 2.0, cond=lambda m: "Auto mission changed, restarted" in m.text)
    # no set-current sent: heading for the new item 2 (west), away from the old one (east)
    wait_until(lambda: _distance_trend(gcs, (-800, 0), 0.2) < 0, 5.0, "turning to new item 2")
    assert _distance_trend(gcs, (800, 0), 0.3) > 0
