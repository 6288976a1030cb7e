"""The stub's PX4 flavour held to real PX4 SIH on the same MAVLink exchanges (issue 17.3).

Each exchange is run by the same pymavlink client (system id = the vehicle's, component
191, as the companion) against the real PX4 quadrotor and against ``python -m sitl_stub
--flavour px4`` with the multirotor profile, and the answers are compared. Where they
agree the test asserts both; where they differ on purpose the difference is asserted as
it is and written down in ``sitl_stub/README.md`` ("Held to real PX4").
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from tests.integration.conftest import free_udp_port
from tests.real_autopilot.conftest import StartPx4
from tests.real_autopilot.px4 import PX4_HOME, Px4Model

pytestmark = [pytest.mark.real_autopilot, pytest.mark.sitl, pytest.mark.timeout(180)]

REPO = Path(__file__).resolve().parents[2]
_HOLD = (4 << 16) | (3 << 24)
_MISSION = (4 << 16) | (4 << 24)


@dataclass
class Answers:
    """What one vehicle answered."""

    heartbeat: Any = None
    results: dict[str, int | None] = field(default_factory=dict)
    current_after: dict[str, int | None] = field(default_factory=dict)
    readback_current: list[int] = field(default_factory=list)
    texts: list[str] = field(default_factory=list)
    modes: list[int] = field(default_factory=list)
    reached: list[int] = field(default_factory=list)
    landed: list[int] = field(default_factory=list)
    end_heartbeat: Any = None


class Client:
    """pymavlink over UDP, listening where the vehicle sends (as ``udpin:``)."""

    def __init__(self, port: int, sysid: int) -> None:
        from pymavlink import mavutil

        self.sysid = sysid
        self.m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=sysid,
                                            source_component=191)
        self.seen: list[Any] = []

    def pump(self, seconds: float, until: Any = None) -> Any:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            if time.monotonic() % 1.0 < 0.05:
                self.m.mav.heartbeat_send(18, 8, 0, 0, 0)
            msg = self.m.recv_match(blocking=True, timeout=0.05)
            if msg is None or msg.get_srcSystem() != self.sysid:
                continue
            self.seen.append(msg)
            if until is not None and until(msg):
                return msg
        return None

    def command(self, cmd: int, *params: float) -> int | None:
        p = [*params, *([0.0] * (7 - len(params)))]
        for attempt in range(3):
            self.m.mav.command_long_send(self.sysid, 1, cmd, attempt, *p)
            ack = self.pump(1.5, lambda x: x.get_type() == "COMMAND_ACK" and x.command == cmd)
            if ack is not None:
                return int(ack.result)
        return None

    def upload(self, items: list[tuple[int, int, float, float]]) -> int | None:
        """(command, frame, dx_e7, z) items; returns the MISSION_ACK type."""
        lat, lon = round(PX4_HOME.lat_deg * 1e7), round(PX4_HOME.lon_deg * 1e7)
        self.m.mav.mission_count_send(self.sysid, 1, len(items), 0)
        while True:
            msg = self.pump(3.0, lambda x: x.get_type() in ("MISSION_REQUEST_INT",
                                                            "MISSION_ACK"))
            if msg is None:
                return None
            if msg.get_type() == "MISSION_ACK":
                return int(msg.type)
            cmd, frame, dx, z = items[msg.seq]
            self.m.mav.mission_item_int_send(self.sysid, 1, msg.seq, frame, cmd, 0, 1, 0, 2.0,
                                             0, math.nan, lat + int(dx), lon + int(dx), z, 0)

    def download_current(self) -> list[int]:
        self.m.mav.mission_request_list_send(self.sysid, 1, 0)
        count = self.pump(3.0, lambda x: x.get_type() == "MISSION_COUNT")
        assert count is not None
        flags = []
        for seq in range(count.count):
            self.m.mav.mission_request_int_send(self.sysid, 1, seq, 0)
            it = self.pump(3.0, lambda x, s=seq: x.get_type() == "MISSION_ITEM_INT"
                           and x.seq == s)
            assert it is not None
            flags.append(int(it.current))
        self.m.mav.mission_ack_send(self.sysid, 1, 0, 0)
        return flags

    def mission_current(self) -> int | None:
        msg = self.pump(3.0, lambda x: x.get_type() == "MISSION_CURRENT")
        return None if msg is None else int(msg.seq)

    def close(self) -> None:
        self.m.close()


def _exchange(client: Client, speed: float) -> Answers:
    """The same exchanges, in the same order, for either vehicle."""
    a = Answers()
    a.heartbeat = client.pump(20.0, lambda x: x.get_type() == "HEARTBEAT"
                              and x.get_srcComponent() == 1)
    assert a.heartbeat is not None, "no heartbeat"
    client.pump(3.0)  # boot and GPS (PX4 is ready within 2 s of vehicle time)
    a.results["SET_MESSAGE_INTERVAL(MISSION_CURRENT)"] = client.command(511, 42, 5e5)
    a.results["SET_MESSAGE_INTERVAL(GLOBAL_POSITION_INT)"] = client.command(511, 33, 1e5)
    step = 100  # 1e-7 deg: ~11 m north and ~7.5 m east per step
    rel = 3
    items = [(22, rel, 0, 10.0), (16, rel, 3 * step, 10.0), (16, rel, 6 * step, 10.0),
             (21, rel, 6 * step, 0.0)]
    a.results["mission upload"] = client.upload(items)
    # PX4 flags the current item in a read-back from its navigator's mission state, which
    # follows the upload's ACK asynchronously: on a busy machine an immediate read-back
    # showed no item current ([0, 0, 0, 0]). Read back once MISSION_CURRENT shows the new
    # mission taken on (its total), as a ground station would see it.
    taken = client.pump(3.0, lambda x: x.get_type() == "MISSION_CURRENT"
                        and x.total == len(items))
    assert taken is not None, "no MISSION_CURRENT with the new mission's total"
    a.readback_current = client.download_current()
    a.results["DO_SET_MISSION_CURRENT(2) on the ground"] = client.command(224, 2)
    a.current_after["after DO_SET_MISSION_CURRENT(2)"] = client.mission_current()
    client.m.mav.mission_set_current_send(client.sysid, 1, 1)
    client.pump(0.5)
    a.current_after["after MISSION_SET_CURRENT(1)"] = client.mission_current()
    client.m.mav.mission_set_current_send(client.sysid, 1, 0)
    client.pump(0.5)
    a.results["arm"] = client.command(400, 1)
    a.results["MISSION_START"] = client.command(300, 0, 0)
    end = client.pump(240.0 / speed, lambda x: x.get_type() == "HEARTBEAT"
                      and x.get_srcComponent() == 1 and not x.base_mode & 0x80
                      and any(m.get_type() == "EXTENDED_SYS_STATE" and m.landed_state == 2
                              for m in client.seen))
    a.end_heartbeat = end
    client.pump(1.0)
    for msg in client.seen:
        kind = msg.get_type()
        if kind == "STATUSTEXT":
            a.texts.append(msg.text.strip())
        elif kind == "HEARTBEAT" and msg.get_srcComponent() == 1 and (
                not a.modes or a.modes[-1] != msg.custom_mode):
            a.modes.append(int(msg.custom_mode))
        elif kind == "MISSION_ITEM_REACHED":
            a.reached.append(int(msg.seq))
        elif kind == "EXTENDED_SYS_STATE" and (not a.landed or a.landed[-1] != msg.landed_state):
            a.landed.append(int(msg.landed_state))
    return a


@contextlib.contextmanager
def _stub(port: int, speed: float, tmp: Path) -> Iterator[subprocess.Popen[bytes]]:
    world = tmp / "world.yaml"
    world.write_text(
        "name: px4_home\nunits: m\nbounds: [-500, -500, 500, 500]\nr_safe: 5\n"
        f"origin: {{lat_deg: {PX4_HOME.lat_deg}, lon_deg: {PX4_HOME.lon_deg}, "
        f"alt_m: {PX4_HOME.alt_m}}}\nstart: [0, 0]\ngoal: [100, 100]\nobstacles: []\n")
    proc = subprocess.Popen(
        [sys.executable, "-m", "sitl_stub", "--world", str(world), "--vehicle",
         str(REPO / "configs" / "vehicles" / "multirotor.yaml"), "--flavour", "px4",
         "--connect", f"udpout:127.0.0.1:{port}", "--speedup", f"{speed:g}",
         "--log-level", "WARNING"], cwd=REPO, stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL, env={**os.environ, "PYTHONPATH": str(REPO)})
    try:
        yield proc
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(10.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def test_the_stub_answers_like_real_px4(px4: StartPx4, tmp_path: Path) -> None:
    speed = 5.0
    sitl = px4(Px4Model.QUADX, speed_factor=speed)
    real_client = Client(sitl.lease.companion_port, sitl.sysid)
    try:
        real = _exchange(real_client, speed)
    finally:
        real_client.close()
    port = free_udp_port()
    stub_client = Client(port, 1)
    try:
        with _stub(port, speed, tmp_path):
            stub = _exchange(stub_client, speed)
    finally:
        stub_client.close()
    print(f"\nreal PX4: {real}\nstub px4: {stub}")
    # the same
    for a in (real, stub):
        assert (a.heartbeat.type, a.heartbeat.autopilot) == (2, 12)
        assert a.heartbeat.custom_mode == _HOLD  # Hold at boot
        assert a.results["mission upload"] == 0 and a.results["arm"] == 0
        assert a.results["MISSION_START"] == 0
        assert a.results["SET_MESSAGE_INTERVAL(GLOBAL_POSITION_INT)"] == 0
        assert a.readback_current[0] == 1 and sum(a.readback_current) == 1
        assert a.current_after["after MISSION_SET_CURRENT(1)"] == 1
        assert _MISSION in a.modes
        assert a.landed[-1] == 1 and 2 in a.landed  # took off, landed
        assert a.end_heartbeat is not None and not a.end_heartbeat.base_mode & 0x80  # disarmed
        assert a.end_heartbeat.custom_mode == _MISSION  # still "Mission" after the landing
        assert 3 in a.reached  # the NAV_LAND item
        # PX4 refuses to change MISSION_CURRENT's rate (FAILED) and sends it anyway
        assert a.results["SET_MESSAGE_INTERVAL(MISSION_CURRENT)"] == 4
        # MAV_CMD_DO_SET_MISSION_CURRENT is UNSUPPORTED at this PX4 revision (the item
        # stays), MISSION_SET_CURRENT works
        assert a.results["DO_SET_MISSION_CURRENT(2) on the ground"] == 3
        assert a.current_after["after DO_SET_MISSION_CURRENT(2)"] == 0
    # known differences (sitl_stub/README.md, "Held to real PX4")
    assert not real.texts and stub.texts  # PX4: no STATUSTEXT on its onboard link
    assert len(real.reached) > len(set(real.reached))  # PX4 repeats MISSION_ITEM_REACHED
    assert sorted(set(stub.reached)) == stub.reached
