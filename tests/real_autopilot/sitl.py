"""Real ArduPilot SITL for the tests: find it, start it, watch it, stop it, judge its track.

The executables are never part of the repository: they are found through environment
variables and a test that needs one is skipped, with the variable named, when it is not set
(``.ci/run`` sets them to ``../shared/ardupilot/`` beside the clone when that exists):

=====================  ===============================================================
``ARDUPLANE_SITL``      the ``arduplane`` SITL executable (``build/sitl/bin/arduplane``)
``ARDUPLANE_DEFAULTS``  its defaults file (``Tools/autotest/models/plane.parm``)
``ARDUCOPTER_SITL``     the ``arducopter`` SITL executable
``ARDUCOPTER_DEFAULTS`` its defaults file (``Tools/autotest/default_params/copter.parm``)
=====================  ===============================================================

Each instance runs in its own scratch directory (it writes ``eeprom.bin``, ``logs/`` and
``terrain/`` into its working directory) with ``-w`` (parameters wiped, defaults loaded).
Its instance number ``-I N`` (every port + 10·N) is chosen at run time: a lock file per
instance under the temporary directory (so parallel test runs of other checkouts on the
same machine never pick the same one) and every port of the instance free right now.

Ports of instance N: SERIAL0 TCP 5760+10N (the simulation waits for a client there before
it starts; or ``serial0="udpclient:HOST:PORT"``, which sends there and does not wait),
SERIAL1 TCP 5762+10N and SERIAL2 TCP 5763+10N (independent MAVLink links, which listen
only once the simulation has started, i.e. once SERIAL0 has its client), UDP 5501+10N
(simulated RC input).

:class:`Observer` is the independent witness: its own MAVLink link on SERIAL1 (pymavlink's
codec over a plain TCP socket, system id 250, nothing shared with the companion) that asks
for GLOBAL_POSITION_INT at 10 Hz *on that link* and records the autopilot's own position
reports, its modes, STATUSTEXT and MISSION_CURRENT. :func:`judge_track` measures a track
against a world's real obstacle outlines (known and unknown).
"""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import itertools
import math
import os
import random
import signal
import socket
import subprocess
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import IO, Any

import numpy as np
import pytest

from companion.frames import LocalFrame
from mission.world import World

__all__ = [
    "HOME",
    "ArduPilotKind",
    "ArduPilotSitl",
    "InstanceLease",
    "Observer",
    "SitlHome",
    "TrackJudgement",
    "TrackSample",
    "ardupilot_paths",
    "judge_track",
    "lease_instance",
    "start_ardupilot",
]

#: Instance numbers tried (in a random order): 0 is what a user's own SITL uses.
INSTANCE_RANGE = range(1, 120)
#: Seconds of wall time to wait for SERIAL0 to listen after the process started.
LISTEN_TIMEOUT_S = 20.0
_PR_SET_PDEATHSIG = 1
#: |lat|, |lon| below 0.01 deg (1e-7 units): a position without an EKF origin.
_NO_ORIGIN_E7 = 100_000


class ArduPilotKind(Enum):
    """Which ArduPilot vehicle: the executable's variable, its defaults' and the model."""

    PLANE = ("ARDUPLANE_SITL", "ARDUPLANE_DEFAULTS", "plane")
    COPTER = ("ARDUCOPTER_SITL", "ARDUCOPTER_DEFAULTS", "quad")

    @property
    def binary_var(self) -> str:
        """The environment variable naming the executable."""
        return self.value[0]

    @property
    def defaults_var(self) -> str:
        """The environment variable naming the defaults (.parm) file."""
        return self.value[1]

    @property
    def model(self) -> str:
        """The ``--model`` the executable is started with."""
        return self.value[2]


@dataclass(frozen=True, slots=True)
class SitlHome:
    """``--home LAT,LON,ALT_M,HEADING_DEG`` (altitude AMSL)."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    heading_deg: float

    def arg(self) -> str:
        """The ``--home`` argument."""
        return f"{self.lat_deg},{self.lon_deg},{self.alt_m:g},{self.heading_deg:g}"


#: ArduPilot's own SITL home (CMAC, Canberra); the ``configs/worlds/real_*.yaml`` worlds
#: have their origin here. Heading 90: the plane takes off towards the east (+x).
HOME = SitlHome(-35.363262, 149.165237, 584.0, 90.0)


def ardupilot_paths(kind: ArduPilotKind) -> tuple[Path, Path]:
    """The executable and defaults file of ``kind``; skips the test when a variable is
    unset or names no file (the reason names the variable)."""
    out: list[Path] = []
    for var in (kind.binary_var, kind.defaults_var):
        value = os.environ.get(var)
        if not value:
            pytest.skip(f"{var} is not set (point it at the real ArduPilot SITL "
                        f"{'executable' if var == kind.binary_var else 'defaults file'}; "
                        f"see docs/real_autopilots.md)")
        path = Path(value)
        if not path.is_file():
            pytest.skip(f"{var}={value} is not a file")
        out.append(path)
    if not os.access(out[0], os.X_OK):
        pytest.skip(f"{kind.binary_var}={out[0]} is not executable")
    return out[0], out[1]


# -- instances -----------------------------------------------------------------------------
def _tcp_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("0.0.0.0", port))
        except OSError:
            return False
    return True


def _udp_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("0.0.0.0", port))
        except OSError:
            return False
    return True


def instance_ports(instance: int) -> tuple[list[int], list[int]]:
    """(TCP ports, UDP ports) ArduPilot SITL instance ``instance`` binds."""
    shift = 10 * instance
    return [5760 + shift, 5762 + shift, 5763 + shift], [5501 + shift]


@dataclass(slots=True)
class InstanceLease:
    """An instance number held for this process (a lock file); release when done."""

    instance: int
    lock_file: IO[bytes] | None

    def release(self) -> None:
        """Drop the lock."""
        if self.lock_file is not None:
            with contextlib.suppress(OSError):
                fcntl.flock(self.lock_file, fcntl.LOCK_UN)
            self.lock_file.close()
            self.lock_file = None

    @property
    def serial0_port(self) -> int:
        """TCP port of SERIAL0 (the companion's link)."""
        return 5760 + 10 * self.instance

    @property
    def serial1_port(self) -> int:
        """TCP port of SERIAL1 (the observer's link)."""
        return 5762 + 10 * self.instance

    @property
    def serial2_port(self) -> int:
        """TCP port of SERIAL2 (a third link)."""
        return 5763 + 10 * self.instance


def lease_instance(extra_udp_ports: int = 0) -> InstanceLease:
    """A free instance number: its lock file taken and all its ports free right now.

    ``extra_udp_ports`` is unused by ArduPilot and left for other autopilots' shifts.
    """
    del extra_udp_ports
    lock_dir = Path(tempfile.gettempdir()) / "appatt-sitl-instances"
    lock_dir.mkdir(exist_ok=True)
    candidates = list(INSTANCE_RANGE)
    random.shuffle(candidates)
    for instance in candidates:
        handle = (lock_dir / f"ardupilot-{instance}.lock").open("wb")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        tcp, udp = instance_ports(instance)
        if all(_tcp_free(p) for p in tcp) and all(_udp_free(p) for p in udp):
            return InstanceLease(instance, handle)
        fcntl.flock(handle, fcntl.LOCK_UN)
        handle.close()
    raise RuntimeError(f"no free ArduPilot SITL instance in {INSTANCE_RANGE}")


# -- processes -----------------------------------------------------------------------------
@dataclass(slots=True)
class ArduPilotSitl:
    """One running ArduPilot SITL process (see :func:`start_ardupilot`)."""

    kind: ArduPilotKind
    lease: InstanceLease
    workdir: Path
    speedup: float
    process: subprocess.Popen[bytes]
    output_path: Path
    started_s: float = field(default_factory=time.monotonic)

    @property
    def instance(self) -> int:
        """The ``-I`` number."""
        return self.lease.instance

    @property
    def url(self) -> str:
        """The companion's URL (SERIAL0 over TCP)."""
        return f"tcp:127.0.0.1:{self.lease.serial0_port}"

    @property
    def observer_port(self) -> int:
        """SERIAL1, for :class:`Observer`."""
        return self.lease.serial1_port

    def output(self) -> str:
        """What the process printed so far (its console)."""
        try:
            return self.output_path.read_text(errors="replace")
        except OSError:
            return ""

    def alive(self) -> bool:
        """True while the process runs."""
        return self.process.poll() is None

    def stop(self) -> None:
        """SIGTERM, then SIGKILL after 5 s; releases the instance. Safe to call twice."""
        proc = self.process
        if proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(5.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5.0)
        self.lease.release()


def _die_with_parent() -> None:
    """In the child before exec: SIGTERM it when the test process dies (PR_SET_PDEATHSIG),
    so a killed pytest leaves no SITL behind."""
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


def _wait_listening(port: int, proc: subprocess.Popen[bytes], timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"SITL exited with {proc.returncode} before listening")
        # a bind that fails means somebody (the SITL) listens there now
        if not _tcp_free(port):
            return
        time.sleep(0.05)
    raise RuntimeError(f"SITL did not listen on TCP {port} within {timeout_s:.0f} s")


def start_ardupilot(kind: ArduPilotKind, workdir: Path, *, speedup: float,
                    home: SitlHome = HOME, serial0: str | None = None,
                    extra_args: Sequence[str] = ()) -> ArduPilotSitl:
    """Start ``kind`` in ``workdir`` (created) on a free instance; returns when SERIAL0
    (or, with ``serial0`` given, SERIAL1) listens. The caller must :meth:`~ArduPilotSitl.stop`
    it (the :func:`ardupilot` fixture does)."""
    binary, defaults = ardupilot_paths(kind)
    workdir.mkdir(parents=True, exist_ok=True)
    lease = lease_instance()
    argv = [str(binary), "--model", kind.model, "--speedup", f"{speedup:g}", "--defaults",
            str(defaults), f"-I{lease.instance}", "--home", home.arg(), "-w"]
    if serial0 is not None:
        argv += ["--serial0", serial0]
    argv += list(extra_args)
    output_path = workdir / "sitl-console.txt"
    with output_path.open("wb") as out:
        proc = subprocess.Popen(argv, cwd=workdir, stdout=out, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, preexec_fn=_die_with_parent)
    sitl = ArduPilotSitl(kind, lease, workdir, speedup, proc, output_path)
    try:
        _wait_listening(lease.serial1_port if serial0 else lease.serial0_port, proc,
                        LISTEN_TIMEOUT_S)
    except BaseException:
        sitl.stop()
        raise
    return sitl


# -- the observer --------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class TrackSample:
    """One GLOBAL_POSITION_INT the autopilot sent: its boot time, degrees, metres."""

    time_boot_s: float
    lat_deg: float
    lon_deg: float
    rel_alt_m: float
    wall_s: float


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
                           (mav.MAVLINK_MSG_ID_MISSION_CURRENT, 5e5)):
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


# -- judging a track -------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class TrackJudgement:
    """A flown track against a world: real outlines (not inflated), known and unknown."""

    samples: int
    duration_sim_s: float
    distance_m: float
    closest_goal_m: float
    #: label -> smallest distance of the track to the real outline (negative: inside)
    clearance_m: dict[str, float]
    #: label -> smallest distance to the inflated outline (a + r_safe, b + r_safe)
    inflated_clearance_m: dict[str, float]

    @property
    def min_clearance_m(self) -> float:
        """Smallest clearance to any real obstacle (inf without obstacles)."""
        return min(self.clearance_m.values(), default=math.inf)

    @property
    def min_inflated_clearance_m(self) -> float:
        """Smallest clearance to any inflated obstacle."""
        return min(self.inflated_clearance_m.values(), default=math.inf)

    @property
    def entered(self) -> list[str]:
        """Labels of the real obstacles the track entered."""
        return [k for k, v in self.clearance_m.items() if v < 0.0]

    def summary(self) -> str:
        """One line for the test output and docs."""
        return (f"{self.samples} positions over {self.duration_sim_s:.0f} s vehicle time, "
                f"{self.distance_m:.0f} m flown, closest to the goal {self.closest_goal_m:.1f}"
                f" m, min clearance real {self.min_clearance_m:.1f} m, inflated "
                f"{self.min_inflated_clearance_m:.1f} m")


def _signed_distance(points: np.ndarray, ellipse: Any) -> float:
    """Smallest distance from ``points`` (dense polyline) to the ellipse outline, negative
    when a point is inside (the outline sampled at 1000 points: error < 5e-6 of a)."""
    outline = ellipse.boundary(1000)
    d = np.sqrt(((points[:, None, :] - outline[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
    inside = np.array([ellipse.contains(float(x), float(y)) for x, y in points])
    return float(np.where(inside, -d, d).min())


def _densify(points: np.ndarray, step_m: float = 2.0) -> np.ndarray:
    out = [points[:1]]
    for p, q in itertools.pairwise(points):
        n = max(1, math.ceil(float(np.hypot(*(q - p))) / step_m))
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.append(p + t * (q - p))
    return np.vstack(out)


def judge_track(track: Sequence[TrackSample], world: World, *,
                min_alt_m: float = 0.0) -> TrackJudgement:
    """Clearance of the track (positions above ``min_alt_m`` relative altitude, the
    straight lines between them included) to every real obstacle of ``world``."""
    if world.origin is None:
        raise ValueError(f"world {world.name!r} has no origin: cannot place a geodetic track")
    frame = LocalFrame.from_origin(world.origin)
    flying = [s for s in track if s.rel_alt_m >= min_alt_m]
    if not flying:
        return TrackJudgement(0, 0.0, 0.0, math.inf, {}, {})
    local = frame.to_local_array(np.array([[s.lat_deg, s.lon_deg] for s in flying]))
    dense = _densify(local) if len(local) > 1 else local
    clearance: dict[str, float] = {}
    inflated: dict[str, float] = {}
    for obstacle in (*world.obstacles, *world.unknown_obstacles):
        clearance[obstacle.label] = _signed_distance(dense, obstacle.ellipse)
        inflated[obstacle.label] = _signed_distance(
            dense, obstacle.ellipse.inflated(world.r_safe_m))
    gx, gy = world.goal_m
    closest = float(np.hypot(dense[:, 0] - gx, dense[:, 1] - gy).min())
    distance = float(np.hypot(*np.diff(local, axis=0).T).sum()) if len(local) > 1 else 0.0
    return TrackJudgement(len(flying), flying[-1].time_boot_s - flying[0].time_boot_s,
                          distance, closest, clearance, inflated)


@contextlib.contextmanager
def observing(sitl: ArduPilotSitl, **kw: Any) -> Iterator[Observer]:
    """An :class:`Observer` on the SITL's SERIAL1, closed afterwards."""
    obs = Observer(sitl.observer_port, **kw)
    try:
        yield obs
    finally:
        obs.close()
