"""An independent MAVLink implementation (MAVSDK 4, native binding) flies the stub.

MAVSDK connects over UDP on 127.0.0.1, uploads a mission with ``mission_raw``, downloads and
compares it, arms, starts the mission and watches telemetry reach the last waypoint under
speed-up; then the stub's own track is checked against the legs.
"""

from __future__ import annotations

import csv
import math
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pymap3d
import pytest

from tests.sitl_stub.conftest import REPO, write_world

mavsdk = pytest.importorskip("mavsdk")
from mavsdk import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.plugins.action import Action  # noqa: E402
from mavsdk.plugins.mission_raw import MissionItem, MissionRaw  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode, Telemetry  # noqa: E402

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(60)]

ORIGIN = (47.3977, 8.5456, 488.0)
R_MIN_M = 200.0


def latlon_e7(x_m: float, y_m: float) -> tuple[int, int]:
    lat, lon, _ = pymap3d.enu2geodetic(x_m, y_m, 0.0, *ORIGIN)
    return round(float(lat) * 1e7), round(float(lon) * 1e7)


def local(lat_deg: float, lon_deg: float) -> tuple[float, float]:
    e, n, _ = pymap3d.geodetic2enu(lat_deg, lon_deg, ORIGIN[2], *ORIGIN)
    return float(e), float(n)


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


_INT_TWIN = {5: 0, 6: 3}  # PX4 reads frames 0/3 back as their _INT twins 5/6 (same frame)


def same(a: MissionItem, b: MissionItem) -> bool:
    if _INT_TWIN.get(a.frame, a.frame) != _INT_TWIN.get(b.frame, b.frame):
        return False
    for name in ("seq", "command", "autocontinue", "x", "y", "mission_type"):
        if getattr(a, name) != getattr(b, name):
            return False
    for name in ("param1", "param2", "param3", "param4", "z"):
        u, v = float(getattr(a, name)), float(getattr(b, name))
        if not (math.isnan(u) and math.isnan(v)) and abs(u - v) > 1e-4:
            return False
    return True


class PositionLog:
    """Every telemetry position MAVSDK delivers (from its callback thread), in local metres."""

    def __init__(self, telemetry: Telemetry) -> None:
        self._lock = threading.Lock()
        self._points: list[tuple[float, float, float]] = []
        telemetry.subscribe_position(self._on_position)

    def _on_position(self, pos: Any, _user_data: Any) -> None:
        x, y = local(pos.latitude_deg, pos.longitude_deg)
        with self._lock:
            self._points.append((x, y, pos.relative_altitude_m))

    def min_distance(self, p: tuple[float, float]) -> float:
        with self._lock:
            pts = list(self._points)
        return min((math.dist(q[:2], p) for q in pts), default=math.inf)

    def max_rel_alt(self) -> float:
        with self._lock:
            return max((q[2] for q in self._points), default=-math.inf)


class Session:
    """A stub process plus a MAVSDK ground station connected to it."""

    def __init__(self, tmp: Path, flavour: str, vehicle: str, speedup: float) -> None:
        self.port = free_udp_port()
        self.report_path = tmp / "report.json"
        self.track_path = tmp / "track.csv"
        self.log_path = tmp / "stub.log"
        self.mav = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        self.mav.add_any_connection(f"udpin://127.0.0.1:{self.port}")
        world = write_world(tmp / "world.yaml")
        argv = [
            sys.executable,
            "-m",
            "sitl_stub",
            "--world",
            str(world),
            "--vehicle",
            str(REPO / "configs" / "vehicles" / f"{vehicle}.yaml"),
            "--flavour",
            flavour,
            "--connect",
            f"udpout:127.0.0.1:{self.port}",
            "--speedup",
            str(speedup),
            "--warmup-s",
            "0",
            "--report",
            str(self.report_path),
            "--track",
            str(self.track_path),
            "--report-period-s",
            "0",
        ]
        with self.log_path.open("wb") as log:
            self.proc = subprocess.Popen(argv, cwd=str(REPO), stdout=subprocess.DEVNULL, stderr=log)
        system = self.mav.first_autopilot(10.0)
        assert system is not None, "MAVSDK saw no autopilot"
        self.system = system
        self.mission = MissionRaw(system)
        self.telemetry = Telemetry(system)
        self.action = Action(system)
        self.positions = PositionLog(self.telemetry)

    def stop(self) -> dict[str, Any]:
        import json

        if self.proc.poll() is None:
            self.proc.terminate()
        assert self.proc.wait(15) == 0
        data: dict[str, Any] = json.loads(self.report_path.read_text())
        return data

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(5)
        self.mav.destroy()

    def track(self) -> list[dict[str, str]]:
        with self.track_path.open() as fh:
            return list(csv.DictReader(fh))


@pytest.fixture
def session_factory(tmp_path: Path) -> Iterator[Any]:
    sessions: list[Session] = []

    def make(flavour: str, vehicle: str, speedup: float) -> Session:
        s = Session(tmp_path, flavour, vehicle, speedup)
        sessions.append(s)
        return s

    yield make
    for s in sessions:
        s.close()


def wait_for(pred: Any, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if pred():
            return
        time.sleep(0.02)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def test_mavsdk_flies_a_px4_fixed_wing_mission(session_factory: Any) -> None:
    s: Session = session_factory("px4", "fixed_wing", 100.0)
    wps = [(2000.0, 500.0), (2500.0, 2500.0), (4000.0, 3000.0)]  # the last is the world's goal
    nan = float("nan")
    items = [MissionItem(0, 3, 22, 1, 1, 0.0, 0.0, 0.0, nan, 0, 0, 100.0, 0)]
    for i, (x, y) in enumerate(wps, start=1):
        lat, lon = latlon_e7(x, y)
        items.append(MissionItem(i, 3, 16, 0, 1, 0.0, 0.0, 0.0, nan, lat, lon, 100.0, 0))
    t0 = time.monotonic()
    s.mission.upload_mission(items)
    upload_s = time.monotonic() - t0
    got = s.mission.download_mission()
    assert len(got) == len(items)
    assert all(same(a, b) for a, b in zip(items, got, strict=True)), [str(g) for g in got]
    s.action.arm()
    s.mission.start_mission()
    wait_for(lambda: s.telemetry.flight_mode() == FlightMode.MISSION, 5.0, "MISSION flight mode")
    last = wps[-1]
    wait_for(lambda: s.positions.min_distance(last) < 50.0, 30.0, "telemetry at the last waypoint")
    wait_for(lambda: s.mission.is_mission_finished(), 5.0, "mission finished")
    progress = s.mission.mission_progress()
    assert (progress.current, progress.total) == (len(items), len(items))
    assert s.telemetry.armed() and s.telemetry.in_air()
    report = s.stop()
    print(
        f"\nMAVSDK upload of {len(items)} items: {upload_s * 1000:.1f} ms; "
        f"sim {report['sim_time_s']:.0f} s in {report['wall_time_s']:.1f} s wall"
    )
    assert report["internal_errors"] == 0
    assert [r["seq"] for r in report["items_reached"]] == [0, 1, 2, 3]
    assert report["mission"]["last_item_reached"] and report["goal"]["reached"]
    assert not report["clearance"]["entered_obstacle"]
    check_track_follows_legs(s.track(), wps, acceptance_m=50.0)


def check_track_follows_legs(
    rows: list[dict[str, str]], wps: list[tuple[float, float]], *, acceptance_m: float
) -> None:
    """Every waypoint passed within the acceptance radius; on each waypoint-to-waypoint leg,
    from 3 R_min after the corner to R_min before the next, within 5 m of the leg."""
    xy = np.array([(float(r["x_m"]), float(r["y_m"])) for r in rows])
    seq = np.array([int(r["current_seq"]) for r in rows])
    for x, y in wps:
        assert np.hypot(xy[:, 0] - x, xy[:, 1] - y).min() < acceptance_m
    worst = 0.0
    for k in range(2, len(wps) + 1):  # item k flies from waypoint k-1 to waypoint k
        (ax, ay), (bx, by) = wps[k - 2], wps[k - 1]
        length = math.hypot(bx - ax, by - ay)
        ux, uy = (bx - ax) / length, (by - ay) / length
        pts = xy[seq == k]
        along = (pts[:, 0] - ax) * ux + (pts[:, 1] - ay) * uy
        cross = np.abs((pts[:, 1] - ay) * ux - (pts[:, 0] - ax) * uy)
        mid = (along > 3 * R_MIN_M) & (along < length - R_MIN_M)
        assert mid.sum() > 100, "too few track points on the leg"
        worst = max(worst, float(cross[mid].max()))
        # around the corner, the overshoot is bounded by the turn geometry
        print(f"leg {k}: max cross-track incl. the corner {cross.max():.1f} m")
        assert cross.max() < 2.5 * R_MIN_M
    print(f"max cross-track on the legs (away from corners): {worst:.2f} m")
    assert worst < 5.0, worst


def test_mavsdk_flies_an_ardupilot_copter_mission_and_lands(session_factory: Any) -> None:
    s: Session = session_factory("ardupilot", "multirotor", 100.0)
    wps = [(300.0, 0.0), (300.0, 300.0), (0.0, 300.0)]
    nan = float("nan")
    # seq 0 is home on ArduPilot (MAVSDK insists that exactly one item has current = 1)
    items = [
        MissionItem(0, 0, 16, 1, 1, 0.0, 0.0, 0.0, 0.0, 0, 0, 0.0, 0),
        MissionItem(1, 3, 22, 0, 1, 0.0, 0.0, 0.0, nan, 0, 0, 30.0, 0),
    ]
    for x, y in wps:
        lat, lon = latlon_e7(x, y)
        items.append(MissionItem(len(items), 3, 16, 0, 1, 0.0, 0.0, 0.0, nan, lat, lon, 30.0, 0))
    items.append(MissionItem(len(items), 3, 21, 0, 1, 0.0, 0.0, 0.0, nan, 0, 0, 0.0, 0))
    s.mission.upload_mission(items)
    got = s.mission.download_mission()
    assert len(got) == len(items)
    home = got[0]
    assert (home.command, home.frame) == (16, 0)  # seq 0 read back as home
    assert math.dist(local(home.x / 1e7, home.y / 1e7), (0.0, 0.0)) < 0.1
    assert all(same(a, b) for a, b in zip(items[1:], got[1:], strict=True))
    s.telemetry.set_rate_position(10.0)  # ArduPilot streams only what is requested
    s.telemetry.set_rate_in_air(2.0)
    s.action.arm()
    s.mission.start_mission()
    wait_for(lambda: s.telemetry.flight_mode() == FlightMode.MISSION, 5.0, "AUTO flight mode")
    wait_for(lambda: s.positions.max_rel_alt() > 25.0, 10.0, "the climb")
    for p in wps:
        wait_for(lambda p=p: s.positions.min_distance(p) < 5.0, 20.0, f"waypoint {p}")
    wait_for(lambda: not s.telemetry.armed(), 20.0, "landing and auto-disarm")
    report = s.stop()
    assert report["internal_errors"] == 0
    assert [r["seq"] for r in report["items_reached"]] == [1, 2, 3, 4, 5]
    assert report["mission"]["last_item_reached"]
    assert report["final_state"]["on_ground"] and not report["final_state"]["armed"]
    rows = s.track()
    xy = np.array([(float(r["x_m"]), float(r["y_m"])) for r in rows])
    for x, y in wps:
        assert np.hypot(xy[:, 0] - x, xy[:, 1] - y).min() < 1.0  # stops at each waypoint
