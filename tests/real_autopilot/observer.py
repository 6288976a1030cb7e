"""The independent witness of a real-autopilot test: its own MAVLink link, its own codec.

:class:`Observer` opens a TCP link to one of the autopilot's serial ports (SERIAL1 for
ArduPilot SITL), with pymavlink's generated codec over a plain socket (system id 250,
nothing shared with ``companion.link``, so a bug there cannot hide in the judgement). It
asks for GLOBAL_POSITION_INT at 10 Hz, MISSION_CURRENT and ADSB_VEHICLE *on its own link*
(ArduPilot's SET_MESSAGE_INTERVAL is per link) and records the autopilot's positions, its
modes, STATUSTEXT, the current item and the ADS-B traffic its receiver forwards.
"""

from __future__ import annotations

import contextlib
import os
import socket
import threading
import time
from dataclasses import dataclass
from typing import Any

__all__ = ["Observer", "TrackSample"]

#: |lat|, |lon| below 0.01 deg (1e-7 units): a position without an EKF origin.
_NO_ORIGIN_E7 = 100_000


@dataclass(frozen=True, slots=True)
class TrackSample:
    """One GLOBAL_POSITION_INT the autopilot sent: its boot time, degrees, metres."""

    time_boot_s: float
    lat_deg: float
    lon_deg: float
    rel_alt_m: float
    wall_s: float


@dataclass(frozen=True, slots=True)
class TrafficSample:
    """One ADSB_VEHICLE the autopilot forwarded: ICAO address, degrees, metres AMSL, its
    ``tslc``, when it arrived (wall s) and the boot time of the position just before it on
    the link (``after_boot_s``: when it was sent, within a position period, however late
    a loaded machine parses the link)."""

    icao: int
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    tslc_s: float
    flags: int
    wall_s: float
    after_boot_s: float


class Observer:
    """An independent MAVLink link (TCP) that records what the autopilot reports.

    Runs a reader thread; :meth:`close` stops it. Not the companion's code: pymavlink's
    generated codec over a plain socket, so a bug in ``companion.link`` cannot hide in the
    judgement.
    """

    def __init__(self, port: int, *, host: str = "127.0.0.1", rate_hz: float = 10.0,
                 connect_timeout_s: float = 10.0) -> None:
        os.environ.setdefault("MAVLINK20", "1")
        from pymavlink.dialects.v20 import ardupilotmega as mav2

        self._mod = mav2
        self.port = port
        self.rate_hz = rate_hz
        self.samples: list[TrackSample] = []
        self.modes: list[tuple[float, int, int]] = []  # (wall s, custom_mode, base_mode)
        self.texts: list[tuple[float, str]] = []
        self.mission_current: list[tuple[float, int]] = []
        self.traffic: list[TrafficSample] = []
        self._last_boot_s = 0.0
        self.mav_type: int | None = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        deadline = time.monotonic() + connect_timeout_s
        while True:
            try:
                self._sock = socket.create_connection((host, port), timeout=1.0)
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.1)
        self._sock.settimeout(0.2)
        self._mav = mav2.MAVLink(None, srcSystem=250, srcComponent=190)
        self._mav.robust_parsing = True
        self._last_request = 0.0
        self._thread = threading.Thread(target=self._run, name=f"observer-{port}", daemon=True)
        self._thread.start()

    # ---- reading
    def _send(self, msg: Any) -> None:
        with contextlib.suppress(OSError):
            self._sock.sendall(msg.pack(self._mav))

    def _request(self) -> None:
        mav = self._mod
        interval_us = 1e6 / self.rate_hz
        for msg_id, us in ((mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, interval_us),
                           (mav.MAVLINK_MSG_ID_MISSION_CURRENT, 5e5),
                           (mav.MAVLINK_MSG_ID_ADSB_VEHICLE, 1e5)):
            self._send(mav.MAVLink_command_long_message(
                1, 0, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, us, 0, 0, 0, 0, 0))
        self._send(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID,
                                                 0, 0, 0, 3))

    def _run(self) -> None:
        mav = self._mod
        while not self._stop.is_set():
            now = time.monotonic()
            if now - self._last_request > 1.0:
                # re-asked every second: cheap, and it survives the autopilot's reboot
                self._last_request = now
                self._request()
            try:
                data = self._sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                return
            if not data:
                return
            try:
                msgs = self._mav.parse_buffer(data) or []
            except mav.MAVError:
                continue
            for msg in msgs:
                self._on_message(msg, time.monotonic())

    def _on_message(self, msg: Any, wall_s: float) -> None:
        kind = msg.get_type()
        with self._lock:
            if kind == "GLOBAL_POSITION_INT":
                self._last_boot_s = msg.time_boot_ms / 1000.0
                if abs(msg.lat) < _NO_ORIGIN_E7 and abs(msg.lon) < _NO_ORIGIN_E7:
                    # before its EKF has an origin ArduPlane reports positions *near* 0/0
                    # (7.7e-5, 2.7e-4 deg seen), not exactly 0/0
                    return
                self.samples.append(TrackSample(msg.time_boot_ms / 1000.0, msg.lat / 1e7,
                                                msg.lon / 1e7, msg.relative_alt / 1000.0,
                                                wall_s))
            elif kind == "HEARTBEAT" and msg.get_srcComponent() == 1:
                self.mav_type = msg.type
                if not self.modes or self.modes[-1][1] != msg.custom_mode:
                    self.modes.append((wall_s, msg.custom_mode, msg.base_mode))
            elif kind == "ADSB_VEHICLE":
                self.traffic.append(TrafficSample(msg.ICAO_address, msg.lat / 1e7,
                                                  msg.lon / 1e7, msg.altitude / 1000.0,
                                                  float(msg.tslc), msg.flags, wall_s,
                                                  self._last_boot_s))
            elif kind == "STATUSTEXT":
                self.texts.append((wall_s, msg.text))
            elif kind == "MISSION_CURRENT" and (not self.mission_current
                                                or self.mission_current[-1][1] != msg.seq):
                self.mission_current.append((wall_s, msg.seq))

    # ---- results
    def track(self) -> list[TrackSample]:
        """The positions recorded so far (never those near 0/0 before the EKF origin)."""
        with self._lock:
            return list(self.samples)

    def traffic_log(self) -> list[TrafficSample]:
        """The ADSB_VEHICLE reports recorded so far."""
        with self._lock:
            return list(self.traffic)

    def text_log(self) -> list[str]:
        """STATUSTEXT lines so far."""
        with self._lock:
            return [t for _w, t in self.texts]

    def mode_log(self) -> list[int]:
        """The custom modes in the order they were seen."""
        with self._lock:
            return [c for _w, c, _b in self.modes]

    def wait_for(self, predicate: Any, timeout_s: float, poll_s: float = 0.1) -> bool:
        """Poll ``predicate(self)`` until true or the wall-clock timeout; returns it."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate(self):
                return True
            time.sleep(poll_s)
        return bool(predicate(self))

    def close(self) -> None:
        """Stop the reader and close the socket."""
        self._stop.set()
        self._thread.join(2.0)
        with contextlib.suppress(OSError):
            self._sock.close()
