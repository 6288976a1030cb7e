"""Shared pieces of the reliability tests and benchmarks: a stub process behind a relay.

Topology (all UDP on 127.0.0.1, free ports picked at run time)::

    sitl_stub --connect udpout:RELAY --> Relay --> companion udpin:LOSSY
              --connect udpout:CLEAN ----------> test's own clean link udpin:CLEAN

The clean link lets a test look at the vehicle (download its mission, read its report)
without going through the faults. Every process is stopped by :meth:`StubRig.stop`.
"""

from __future__ import annotations

import contextlib
import json
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from companion.config import load_world
from companion.frames import frame_for_world
from companion.link import Link, LinkConfig
from companion.messages import MissionItem
from companion.mission_items import HomeLocation, build_mission, for_vehicle
from companion.upload import MissionClient, TransferTiming
from mission.vehicle import DEFAULT_VEHICLE
from tests.faults.relay import Faults, Phase, Relay
from tests.integration.conftest import REPO, free_udp_port

__all__ = ["REPO", "WORLD", "StubRig", "old_mission_items", "start_rig"]

WORLD = REPO / "configs" / "worlds" / "default.yaml"

#: A route through the default world's free space that is *not* what the planner picks, so
#: the "previous mission" is told apart from a new upload by its content.
OLD_ROUTE = np.array([[400.0, 600.0], [1500.0, 500.0], [3000.0, 200.0], [5600.0, 3400.0]])


@dataclass
class StubRig:
    """A running stub, its relay and where each side listens."""

    flavour: str
    proc: subprocess.Popen[bytes]
    relay: Relay
    lossy_port: int
    clean_port: int
    report_path: Path
    extra: list[subprocess.Popen[bytes]] = field(default_factory=list)

    @property
    def lossy_url(self) -> str:
        """Where a companion behind the relay listens."""
        return f"udpin:127.0.0.1:{self.lossy_port}"

    @property
    def clean_url(self) -> str:
        """The direct link to the stub."""
        return f"udpin:127.0.0.1:{self.clean_port}"

    def report(self, wait_s: float = 3.0) -> dict[str, Any]:
        """The stub's latest report (written every 0.2 s)."""
        deadline = time.monotonic() + wait_s
        while True:
            try:
                data: dict[str, Any] = json.loads(self.report_path.read_text())
                return data
            except (FileNotFoundError, json.JSONDecodeError):
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.05)

    def fresh_report(self) -> dict[str, Any]:
        """A report written after this call (the stub writes one every 0.2 s)."""
        first = self.report()
        deadline = time.monotonic() + 3.0
        while True:
            time.sleep(0.05)
            now = self.report()
            if now["wall_time_s"] >= first["wall_time_s"] + 0.2 or time.monotonic() > deadline:
                return now

    def final_report(self) -> dict[str, Any]:
        """Stop the stub (SIGTERM: it writes its final report) and read that report."""
        self.stop()
        return self.report()

    def stop(self) -> None:
        """Stop the stub, the extra processes and the relay (idempotent)."""
        for proc in [*self.extra, self.proc]:
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
                try:
                    proc.wait(5)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait(5)
            if proc.stderr is not None:
                proc.stderr.close()
        self.relay.stop()


NO_FAULTS = Faults()


def start_rig(tmp: Path, flavour: str, *, a2b: Faults = NO_FAULTS, b2a: Faults = NO_FAULTS,
              schedule: Sequence[Phase] = (), seed: int = 0, speedup: float = 1.0,
              world: Path = WORLD, vehicle: Path | None = None,
              stub_args: Sequence[str] = ()) -> StubRig:
    """Start a relay and a stub wired as in the module docstring."""
    for _attempt in range(5):
        lossy, clean = free_udp_port(), free_udp_port()
        relay = Relay(forward=("127.0.0.1", lossy), a2b=a2b, b2a=b2a, a2b_schedule=schedule,
                      b2a_schedule=schedule, seed=seed).start()
        # the ports were free when chosen, then released: the relay's own sockets (bound to
        # port 0 just after) may have been given one of them (a loaded run: "Address
        # already in use" when the companion bound the lossy port)
        if lossy != clean and not {lossy, clean} & {relay.listen_address[1],
                                                     relay.own_address[1]}:
            break
        relay.stop()
    else:
        raise RuntimeError("no free pair of UDP ports for the relay in 5 attempts")
    report = tmp / f"stub-{flavour}-{lossy}.json"
    argv = [sys.executable, "-m", "sitl_stub", "--world", str(world),
            "--connect", f"udpout:127.0.0.1:{relay.listen_address[1]}",
            "--connect", f"udpout:127.0.0.1:{clean}", "--flavour", flavour,
            "--speedup", str(speedup), "--report", str(report), "--report-period-s", "0.2",
            "--log-level", "WARNING", *stub_args]
    if vehicle is not None:
        argv += ["--vehicle", str(vehicle)]
    try:
        proc = subprocess.Popen(argv, cwd=str(REPO), stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE)
    except OSError:
        relay.stop()
        raise
    return StubRig(flavour, proc, relay, lossy, clean, report)


def old_mission_items(flavour: str) -> list[MissionItem]:
    """The "previous mission" a test puts on the vehicle first (vehicle numbering)."""
    frame = frame_for_world(load_world(WORLD))
    plan = build_mission(OLD_ROUTE, frame, DEFAULT_VEHICLE)
    lat, lon = frame.to_latlon(400.0, 600.0)
    from companion.messages import Flavour

    fl = Flavour.ARDUPILOT if flavour == "ardupilot" else Flavour.PX4
    return list(for_vehicle(plan, fl, HomeLocation(lat, lon, 488.0)))


@contextlib.asynccontextmanager
async def clean_client(rig: StubRig, *, component_id: int = 190):  # type: ignore[no-untyped-def]
    """A direct link to the stub as a ground station (component 190), with a client."""
    async with await Link.open(LinkConfig(url=rig.clean_url, component_id=component_id,
                                          tlog_path=None)) as link:
        await link.wait_vehicle(10.0)
        yield MissionClient(link, timing=TransferTiming())


def positions(items: Sequence[MissionItem]) -> list[tuple[int, int, int, float]]:
    """What identifies a mission: (command, lat e7, lon e7, alt) per item."""
    return [(i.command, i.x, i.y, round(i.z, 2)) for i in items]


FLY_VEHICLE = REPO / "configs" / "vehicles" / "fixed_wing_short_sensor.yaml"


async def run_fly(rig: StubRig, tmp: Path, world: Path, *, timeout_s: float = 60.0,
                  extra: Sequence[str] = ()) -> tuple[int, str, dict[str, Any]]:
    """``python -m companion fly WORLD`` behind the relay; (rc, output, its --track JSON)."""
    import asyncio
    import os

    track = tmp / f"fly-{rig.flavour}.json"
    proc = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "companion", "fly", str(world), "--connect", rig.lossy_url,
        "--vehicle", str(FLY_VEHICLE), "--track", str(track), "--tlog",
        str(tmp / f"fly-{rig.flavour}.tlog"), "--timeout", str(timeout_s), *extra,
        cwd=str(REPO), stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.STDOUT,
        env={**os.environ})
    try:
        out, _ = await asyncio.wait_for(proc.communicate(), timeout_s + 20.0)
    finally:
        if proc.returncode is None:
            proc.kill()
            await proc.wait()
    assert proc.returncode is not None
    data: dict[str, Any] = json.loads(track.read_text()) if track.exists() else {}
    return proc.returncode, out.decode(), data
