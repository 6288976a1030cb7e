"""The link against a hand-made pymavlink vehicle over 127.0.0.1 UDP."""

from __future__ import annotations

import asyncio
import logging
import socket
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from companion import telemetry
from companion.config import load_world
from companion.errors import LinkTimeoutError
from companion.flight_events import Resume, ResumeDone
from companion.frames import LocalFrame
from companion.link import Link, LinkConfig
from companion.messages import Flavour
from companion.replan import Flight, FlyOptions
from companion.sensor import SimulatedSensor
from companion.upload import MissionClient
from mission.vehicle import VehicleProfile

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(30)]


async def test_identity_and_autopilot_detection(fake) -> None:  # type: ignore[no-untyped-def]
    fv = await fake(flavour="ardupilot")
    async with await Link.open(LinkConfig(url=f"udpout:127.0.0.1:{fv.port}",
                                          heartbeat_period_s=0.2)) as link:
        info = await link.wait_vehicle(3.0)
        assert (info.system_id, info.component_id, info.autopilot) == (1, 1, 3)
        assert info.flavour is Flavour.ARDUPILOT
        await asyncio.sleep(0.3)
    beats = [msg for msg in fv.seen if msg.get_type() == "HEARTBEAT"]
    assert beats, "the vehicle got no heartbeat from us"
    hb = beats[0]
    assert (hb.type, hb.autopilot) == (18, 8)  # ONBOARD_CONTROLLER, INVALID
    assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 191)
    assert all(msg.get_msgbuf()[0] == 0xFD for msg in fv.seen)  # MAVLink 2 only


async def test_px4_flavour_and_udpin(fake) -> None:  # type: ignore[no-untyped-def]
    async with await Link.open(LinkConfig(url="udpin:127.0.0.1:0")) as link:
        addr = link.local_address
        assert addr is not None
        fv = await fake(flavour="px4")
        fv.peer = addr  # the vehicle sends first, like PX4 SITL to 14540
        info = await link.wait_vehicle(3.0)
        assert info.flavour is Flavour.PX4


async def test_no_heartbeat_is_a_clear_error_naming_the_url() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as quiet:
        quiet.bind(("127.0.0.1", 0))
        port = quiet.getsockname()[1]
        async with await Link.open(LinkConfig(url=f"udpout:127.0.0.1:{port}")) as link:
            with pytest.raises(LinkTimeoutError) as info:
                await link.wait_vehicle(0.5)
    assert str(info.value) == (f"no autopilot HEARTBEAT from system 1 on udpout:127.0.0.1:{port} "
                               f"within 0.5 s (0 packets received)")


async def test_other_system_ids_are_named_in_the_timeout(fake) -> None:  # type: ignore[no-untyped-def]
    fv = await fake(sysid=7)
    async with await Link.open(LinkConfig(url=f"udpout:127.0.0.1:{fv.port}")) as link:
        with pytest.raises(LinkTimeoutError, match=r"saw autopilot heartbeats only from 7/1 "
                                                    r"\(autopilot 12\) — use --sysid"):
            await link.wait_vehicle(0.6)


async def test_tlog_is_read_back_by_pymavlink(fake, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    fv = await fake(flavour="px4")
    tlog = tmp_path / "run.tlog"
    async with await Link.open(LinkConfig(url=f"udpout:127.0.0.1:{fv.port}",
                                          tlog_path=tlog)) as link:
        await link.wait_vehicle(3.0)
        await telemetry.request_streams(link)
        await MissionClient(link).download()
    # the counters once the link is closed: a heartbeat that arrived between a snapshot
    # taken inside and the close was in the tlog and not in the snapshot (a loaded CI run)
    stats = link.stats()
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(tlog))
    kinds: dict[str, int] = {}
    sources: set[tuple[int, int]] = set()
    stamps: list[float] = []
    while (msg := log.recv_match()) is not None:
        kinds[msg.get_type()] = kinds.get(msg.get_type(), 0) + 1
        sources.add((msg.get_srcSystem(), msg.get_srcComponent()))
        stamps.append(msg._timestamp)
    assert sum(kinds.values()) == stats.packets_sent + stats.packets_received
    assert {"HEARTBEAT", "COMMAND_LONG", "COMMAND_ACK", "MISSION_REQUEST_LIST",
            "MISSION_COUNT", "MISSION_ACK"} <= set(kinds)
    assert sources == {(1, 1), (1, 191)}
    assert stamps == sorted(stamps) and abs(stamps[-1] - time.time()) < 60


async def test_streams_and_readiness(fake) -> None:  # type: ignore[no-untyped-def]
    fv = await fake(flavour="ardupilot", ready=False)
    async with await Link.open(LinkConfig(url=f"udpout:127.0.0.1:{fv.port}")) as link:
        await link.wait_vehicle(3.0)
        results = await telemetry.request_streams(link)
        assert set(results) == {1, 24, 33, 42, 193, 242, 245}
        assert set(results.values()) == {0}
        assert fv.requested_intervals[33] == pytest.approx(1e5)
        assert 30 not in fv.requested_intervals and 74 not in fv.requested_intervals
        with pytest.raises(LinkTimeoutError) as info:
            await telemetry.wait_ready(link, timeout_s=0.5)
        text = str(info.value)
        assert text.startswith(f"vehicle on {link.url} not ready within 0 s: position is 0/0")
        assert "GPS fix_type 1 (need >= 3, a 3D fix)" in text
        assert "pre-arm checks failing" in text and "EKF has no absolute horizontal" in text
        fv.ready = True
        state = await telemetry.wait_ready(link, timeout_s=3.0)
        assert state.position is not None
        assert (state.position.lat_deg, state.position.lon_deg) == (47.3977, 8.5456)
        assert state.prearm_ok and state.ekf_ok and state.fix_type == 3
        pos = await anext(telemetry.positions(link))
        assert pos.alt_amsl_m == 488.0 and pos.heading_deg == 90.0


async def test_a_refused_stream_that_arrives_anyway_is_no_warning(  # type: ignore[no-untyped-def]
        fake, caplog: pytest.LogCaptureFixture) -> None:
    """Real PX4 refuses SET_MESSAGE_INTERVAL for MISSION_CURRENT (MAV_RESULT_FAILED) and
    sends it at its own rate: INFO, not the WARNING a user took for a failure."""
    fv = await fake(flavour="px4", refuse_intervals={42: 4})
    async with await Link.open(LinkConfig(url=f"udpout:127.0.0.1:{fv.port}")) as link:
        await link.wait_vehicle(3.0)
        with caplog.at_level(logging.INFO, logger="companion.telemetry"):
            results = await telemetry.request_streams(link, refused_wait_s=2.0)
    assert results[42] == 4 and results[33] == 0
    lines = [(r.levelno, r.getMessage()) for r in caplog.records]
    assert (logging.INFO, "vehicle refused SET_MESSAGE_INTERVAL(42) for MISSION_CURRENT "
            "(MAV_RESULT_FAILED (4)), but sends MISSION_CURRENT anyway at its own rate") in lines
    assert not [t for lvl, t in lines if lvl >= logging.WARNING], lines


async def test_px4_streams_the_companion_never_reads_are_switched_off(fake) -> None:  # type: ignore[no-untyped-def]
    """PX4's onboard link streams ~500 messages/s from boot; the companion turns off the
    ones it does not read, on its own link (ArduPilot sends nothing unasked)."""
    fv = await fake(flavour="px4")
    async with await Link.open(LinkConfig(url=f"udpout:127.0.0.1:{fv.port}")) as link:
        await link.wait_vehicle(3.0)
        await telemetry.request_streams(link)
    assert {k: v for k, v in fv.requested_intervals.items() if v < 0} == {
        k: -1.0 for k in telemetry.PX4_UNUSED_STREAMS}
    assert fv.requested_intervals[33] == pytest.approx(1e5)
    ap = await fake(flavour="ardupilot")
    async with await Link.open(LinkConfig(url=f"udpout:127.0.0.1:{ap.port}")) as link:
        await link.wait_vehicle(3.0)
        await telemetry.request_streams(link)
    assert not [v for v in ap.requested_intervals.values() if v < 0]


async def test_a_refused_stream_that_never_comes_is_a_warning_naming_the_loss(  # type: ignore[no-untyped-def]
        fake, caplog: pytest.LogCaptureFixture) -> None:
    fv = await fake(flavour="px4", refuse_intervals={42: 4}, omit={42})
    async with await Link.open(LinkConfig(url=f"udpout:127.0.0.1:{fv.port}")) as link:
        await link.wait_vehicle(3.0)
        with caplog.at_level(logging.INFO, logger="companion.telemetry"):
            await telemetry.request_streams(link, refused_wait_s=0.5)
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert warnings == ["vehicle refused SET_MESSAGE_INTERVAL(42) for MISSION_CURRENT "
                        "(MAV_RESULT_FAILED (4)) and sent no MISSION_CURRENT within 0.5 s: "
                        "mission progress is unknown: `fly` cannot follow the mission or "
                        "confirm a replanned route's current item"], warnings


async def test_signed_link_works_and_unsigned_frames_are_rejected_and_counted(fake) -> None:  # type: ignore[no-untyped-def]
    key = bytes(range(32))
    fv = await fake(flavour="px4", signing_key=key)
    async with await Link.open(LinkConfig(url=f"udpout:127.0.0.1:{fv.port}",
                                          signing_key=key)) as link:
        await link.wait_vehicle(3.0)
        await MissionClient(link).download()
        assert link.stats().unsigned_rejected == 0
    assert fv.seen and all(msg.get_signed() for msg in fv.seen)
    plain = await fake(flavour="px4")
    async with await Link.open(LinkConfig(url=f"udpout:127.0.0.1:{plain.port}",
                                          signing_key=key)) as link:
        with pytest.raises(LinkTimeoutError):
            await link.wait_vehicle(0.6)
        assert link.stats().unsigned_rejected >= 2
        assert link.stats().packets_received == 0


async def test_set_current_is_confirmed_by_mission_current(fake) -> None:  # type: ignore[no-untyped-def]
    fv = await fake(flavour="ardupilot")
    async with await Link.open(LinkConfig(url=f"udpout:127.0.0.1:{fv.port}")) as link:
        await link.wait_vehicle(3.0)
        await telemetry.request_streams(link, {42: 10.0})
        await MissionClient(link).set_current(3)
        assert fv.current_seq == 3
        progress = await anext(telemetry.mission_progress(link))
        assert progress.seq == 3


async def test_udpin_answers_the_vehicle_not_a_stray_sender() -> None:
    """A udpin link answers whoever spoke until the vehicle has; after that only the
    vehicle's address — a datagram from elsewhere (a stray GCS, garbage) must not redirect
    the companion's commands away from the vehicle, and a gimbal of the same system must
    not stand in for the autopilot's heartbeat."""
    from pymavlink.dialects.v20 import ardupilotmega as mav

    from companion import messages as m
    from tests.integration.conftest import free_udp_port

    port = free_udp_port()
    vehicle_codec = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    beat = bytes(mav.MAVLink_heartbeat_message(1, 3, 0, 10, 4, 3).pack(vehicle_codec))
    gimbal_codec = mav.MAVLink(None, srcSystem=1, srcComponent=154)
    gimbal_beat = bytes(mav.MAVLink_heartbeat_message(26, 8, 0, 0, 4, 3).pack(gimbal_codec))
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as vehicle, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as stray:
        vehicle.bind(("127.0.0.1", 0))
        stray.bind(("127.0.0.1", 0))
        vehicle.settimeout(2.0)
        stray.settimeout(0.5)
        async with await Link.open(LinkConfig(url=f"udpin:127.0.0.1:{port}",
                                              tlog_path=None)) as link:
            waiting = asyncio.create_task(link.wait_vehicle(5.0))
            for _ in range(30):
                vehicle.sendto(beat, ("127.0.0.1", port))
                await asyncio.sleep(0.02)
                if waiting.done():
                    break
            await waiting
            vehicle.sendto(beat, ("127.0.0.1", port))  # the vehicle speaks after identification
            await asyncio.sleep(0.1)
            stray.sendto(b"\xfd\x09garbage", ("127.0.0.1", port))
            stray.sendto(gimbal_beat, ("127.0.0.1", port))
            await asyncio.sleep(0.1)
            link.send(m.CommandLong(1, 1, 512, 0, 148.0, 0, 0, 0, 0, 0, 0))
            got = await asyncio.to_thread(vehicle.recvfrom, 65536)
            assert got[0], "nothing reached the vehicle"
            with pytest.raises(TimeoutError):
                await asyncio.to_thread(stray.recvfrom, 65536)
            beat_now = link.latest(m.Heartbeat)
            assert beat_now is not None and beat_now.src_component == 1
            assert isinstance(beat_now.message, m.Heartbeat) and beat_now.message.custom_mode == 10


async def _shell(link: Link) -> Flight:
    """The fly shell on ``link``, for its operations alone (no controller running)."""
    await link.wait_vehicle(3.0)
    world = load_world(Path(__file__).resolve().parents[2] / "configs" / "worlds"
                       / "real_plane_popup.yaml")
    vehicle = VehicleProfile()
    return Flight(link, world, vehicle, SimulatedSensor(world, vehicle.sensor_range_m),
                  LocalFrame(-35.36, 149.16), FlyOptions(), None)


async def test_a_mode_shown_by_one_heartbeat_only_is_seen(fake) -> None:  # type: ignore[no-untyped-def]
    """The fly shell's wait for a mode looks at every HEARTBEAT, not the latest one at a
    poll: real ArduCopter beside CPU hogs showed GUIDED (the companion's hold) for 46 ms
    before the next mode, the poll missed it, and the hold was taken as not accepted 45 s
    of flight later."""
    fv = await fake(flavour="ardupilot")
    async with await Link.open(LinkConfig(url=f"udpout:127.0.0.1:{fv.port}")) as link:
        flight = await _shell(link)
        since_s = link.now_s()
        waiting = asyncio.create_task(flight._wait_mode(lambda mode: mode.hold, 1.5,
                                                        since_s=since_s))
        await asyncio.sleep(0.05)
        # ArduPlane GUIDED (15), then AUTO (10) at once: the latest is never the hold
        fv.send(mav.MAVLink_heartbeat_message(1, 3, 217, 15, 4, 3))
        fv.send(mav.MAVLink_heartbeat_message(1, 3, 217, 10, 4, 3))
        assert await waiting
        late = asyncio.create_task(flight._wait_mode(lambda mode: mode.hold, 0.4,
                                                     since_s=link.now_s()))
        assert not await late  # the heartbeats before it say nothing


async def test_a_resume_is_done_when_the_mission_mode_shows_though_its_ack_is_lost(
        fake) -> None:  # type: ignore[no-untyped-def]
    """The fly shell's resume ends when HEARTBEAT shows the mission mode, not when
    MISSION_START's ACK comes (or its resends run out): until the answer the controller
    counts the vehicle as holding and measures no conflict (simulated flights 489 and 2372:
    the ACK 2-7 s of flight after the mode, then a hold from a turn nobody judged)."""
    fv = await fake(flavour="ardupilot", unanswered_commands={300})  # MISSION_START
    async with await Link.open(LinkConfig(url=f"udpout:127.0.0.1:{fv.port}")) as link:
        flight = await _shell(link)
        t0 = time.monotonic()
        resuming = asyncio.create_task(flight._resume(Resume(op_id=7, seq=3,
                                                             set_current=False, timeout_s=3.0)))
        await asyncio.sleep(0.3)
        assert not resuming.done() and fv.commands.get(300, 0) >= 1
        fv.send(mav.MAVLink_heartbeat_message(1, 3, 217, 10, 4, 3))  # ArduPlane AUTO
        await asyncio.wait_for(resuming, 2.0)
        done = flight._events.get_nowait()
        assert isinstance(done, ResumeDone) and done.op_id == 7 and done.accepted, done
        assert time.monotonic() - t0 < 1.5  # six resends (3 s) were not waited out
        sent = fv.commands[300]
        await asyncio.sleep(0.8)
        assert fv.commands[300] == sent  # and no MISSION_START went out after it
