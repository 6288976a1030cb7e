"""Real PX4 SITL (the built-in SIH simulator) for the tests: find, start, watch, stop.

PX4 is never part of the repository. ``PX4_SIH`` names its ``run-sih`` start script
(``run-sih quadx|airplane WORKDIR [px4 args]``, from ``../shared/px4/`` or a user's own
build with the same layout: ``bin/px4``, ``bin/px4-*`` client commands, ``etc/``); a test
that needs it is skipped, with the variable named, when it is not set (``.ci/run`` sets
it when ``../shared/px4/run-sih`` exists beside the clone).

Each instance runs in its own fresh scratch directory (PX4 keeps parameters, logs and the
``dataman`` mission storage there) on a free instance number ``-i N`` (1..9: above 9 PX4
sends every instance's offboard link to port 14549). Instance N, from PX4's
``px4-rc.mavlink``:

================  ===========  ================================================
link              PX4 binds    PX4 sends to
================  ===========  ================================================
offboard/onboard  14580 + N    14540 + N (the companion: ``udpin:127.0.0.1:14540+N``)
ground station    18570 + N    14550 until a partner talks to it (the observer)
payload, gimbal   14280/13030  14030/13280 + N
SIH display       19450 + N    19410 + N
================  ===========  ================================================

PX4 answers whoever talked to a link *first* and keeps that partner for good (seen on
this build: a second client on another port gets nothing), so one instance serves one
companion address; its MAVLink system id is N + 1 (``MAV_SYS_ID``), the companion's
``--sysid``. An instance number is leased with a lock file under the temporary directory
(shared with :mod:`tests.real_autopilot` siblings and other checkouts on the machine) and
only when all its ports are free right now and PX4's own ``/tmp/px4_lock-N`` is not held.

The start script's ``bin/px4-*`` client commands must be executable links to ``px4``;
when they are not (a copy that flattened the symlinks into 3-byte text files, as in
``../shared/px4/``; PX4's start-up then fails with ``px4-param: Permission denied``) the
instance gets a private ``bin/`` of links beside a link to the script, and the script is
run from there (it finds ``bin/`` and ``etc/`` next to itself).

:class:`Px4Observer` is the independent witness on the ground-station link: pymavlink's
generated codec over a plain UDP socket (nothing of ``companion.link``), system id 250,
that asks for GLOBAL_POSITION_INT at 10 Hz and switches the 50 Hz attitude streams off on
*its* link only, and records PX4's own position reports, heartbeats, STATUSTEXT and
MISSION_CURRENT.
"""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import math
import os
import queue
import random
import signal
import socket
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import IO, Any

import pytest

from tests.real_autopilot.observer import TrackSample

__all__ = [
    "PX4_HOME",
    "PX4_SIH_VAR",
    "Px4Home",
    "Px4Lease",
    "Px4Model",
    "Px4Observer",
    "Px4Sitl",
    "lease_px4_instance",
    "px4_run_sih",
    "start_px4",
]

PX4_SIH_VAR = "PX4_SIH"
#: Instance numbers tried, in a random order (0 is a user's own SITL).
INSTANCE_RANGE = range(1, 10)
#: Wall-clock seconds for the first HEARTBEAT on the observer's link after the start.
HEARTBEAT_TIMEOUT_S = 30.0
_PR_SET_PDEATHSIG = 1
_MAV_SEVERITY_WARNING = 4


class Px4Model(Enum):
    """The SIH airframe ``run-sih`` starts."""

    QUADX = "quadx"
    AIRPLANE = "airplane"


@dataclass(frozen=True, slots=True)
class Px4Home:
    """``PX4_HOME_LAT/LON/ALT`` (altitude AMSL, metres)."""

    lat_deg: float
    lon_deg: float
    alt_m: float


#: PX4's default SITL home; ``configs/worlds/real_px4_*.yaml`` have their origin here.
PX4_HOME = Px4Home(47.397742, 8.545594, 488.0)


def px4_run_sih() -> Path:
    """The ``run-sih`` script from ``PX4_SIH``; skips the test (naming the variable) when it
    is unset or not an executable file."""
    value = os.environ.get(PX4_SIH_VAR)
    if not value:
        pytest.skip(f"{PX4_SIH_VAR} is not set (point it at PX4's run-sih start script, "
                    f"e.g. ../shared/px4/run-sih; see docs/real_autopilots.md)")
    path = Path(value)
    if not path.is_file():
        pytest.skip(f"{PX4_SIH_VAR}={value} is not a file")
    if not os.access(path, os.X_OK):
        pytest.skip(f"{PX4_SIH_VAR}={value} is not executable")
    if not (path.parent / "bin" / "px4").is_file() or not (path.parent / "etc").is_dir():
        pytest.skip(f"{PX4_SIH_VAR}={value}: no bin/px4 and etc/ beside it")
    return path


# -- instances -----------------------------------------------------------------------------
def _udp_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("0.0.0.0", port))
        except OSError:
            return False
    return True


def instance_udp_ports(instance: int) -> list[int]:
    """UDP ports PX4 instance ``instance`` binds, and the companion's (14540 + N)."""
    return [14580 + instance, 18570 + instance, 14280 + instance, 13030 + instance,
            19450 + instance, 14540 + instance]


def _px4_lock_free(instance: int) -> bool:
    """PX4's own per-instance lock (``px4 -i N`` holds ``/tmp/px4_lock-N`` while it runs)."""
    path = Path(f"/tmp/px4_lock-{instance}")
    if not path.exists():
        return True
    try:
        with path.open("rb") as handle:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            fcntl.flock(handle, fcntl.LOCK_UN)
    except OSError:
        return False
    return True


@dataclass(slots=True)
class Px4Lease:
    """An instance number held for this process (a lock file); release when done."""

    instance: int
    lock_file: IO[bytes] | None

    def release(self) -> None:
        """Drop the lock (idempotent)."""
        if self.lock_file is not None:
            with contextlib.suppress(OSError):
                fcntl.flock(self.lock_file, fcntl.LOCK_UN)
            self.lock_file.close()
            self.lock_file = None

    @property
    def sysid(self) -> int:
        """PX4's MAV_SYS_ID for this instance."""
        return self.instance + 1

    @property
    def companion_port(self) -> int:
        """Where PX4's offboard link sends (the companion listens here)."""
        return 14540 + self.instance

    @property
    def gcs_port(self) -> int:
        """PX4's ground-station link (the observer sends here first)."""
        return 18570 + self.instance


def lease_px4_instance() -> Px4Lease:
    """A free PX4 instance: its lock file taken and all its ports free right now."""
    lock_dir = Path(tempfile.gettempdir()) / "appatt-sitl-instances"
    lock_dir.mkdir(exist_ok=True)
    candidates = list(INSTANCE_RANGE)
    random.shuffle(candidates)
    for instance in candidates:
        handle = (lock_dir / f"px4-{instance}.lock").open("wb")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        if all(_udp_free(p) for p in instance_udp_ports(instance)) and _px4_lock_free(instance):
            return Px4Lease(instance, handle)
        fcntl.flock(handle, fcntl.LOCK_UN)
        handle.close()
    raise RuntimeError(f"no free PX4 SITL instance in {INSTANCE_RANGE.start}.."
                       f"{INSTANCE_RANGE.stop - 1}")


# -- the start script ----------------------------------------------------------------------
def _clients_broken(bin_dir: Path) -> bool:
    """True when a ``px4-*`` client command is a plain non-executable file."""
    for entry in bin_dir.iterdir():
        if entry.name.startswith("px4-") and not entry.name.endswith(".sh") \
                and not os.access(entry, os.X_OK):
            return True
    return False


def _runnable_script(run_sih: Path, scratch: Path) -> Path:
    """``run_sih`` itself, or a link to it beside a private ``bin/`` of proper links."""
    real_bin = run_sih.resolve().parent / "bin"
    if not _clients_broken(real_bin):
        return run_sih
    shadow = scratch / "px4-tree"
    (shadow / "bin").mkdir(parents=True, exist_ok=True)
    for entry in real_bin.iterdir():
        link = shadow / "bin" / entry.name
        if entry.name == "px4" or entry.name.endswith(".sh"):
            link.symlink_to(entry.resolve())
        else:
            link.symlink_to("px4")
    (shadow / "etc").symlink_to(run_sih.resolve().parent / "etc")
    script = shadow / run_sih.name
    script.symlink_to(run_sih.resolve())
    return script


def _die_with_parent() -> None:
    """In the child before exec: SIGTERM when the test process dies (PR_SET_PDEATHSIG), so a
    killed pytest leaves no PX4 behind (``run-sih`` execs ``px4``: same process)."""
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


# -- processes -----------------------------------------------------------------------------
@dataclass(slots=True)
class Px4Sitl:
    """One running PX4 SITL (see :func:`start_px4`); :meth:`stop` ends its process group."""

    model: Px4Model
    lease: Px4Lease
    workdir: Path
    speed_factor: float
    home: Px4Home
    process: subprocess.Popen[bytes]
    console_path: Path
    started_s: float = field(default_factory=time.monotonic)

    @property
    def instance(self) -> int:
        """The ``-i`` number."""
        return self.lease.instance

    @property
    def sysid(self) -> int:
        """Its MAVLink system id (the companion's ``--sysid``)."""
        return self.lease.sysid

    @property
    def url(self) -> str:
        """The companion's URL: where PX4's offboard link sends."""
        return f"udpin:127.0.0.1:{self.lease.companion_port}"

    @property
    def gcs_port(self) -> int:
        """PX4's ground-station link, for :class:`Px4Observer`."""
        return self.lease.gcs_port

    def output(self) -> str:
        """What PX4 printed so far (its console)."""
        try:
            return self.console_path.read_text(errors="replace")
        except OSError:
            return ""

    def alive(self) -> bool:
        """True while the process runs."""
        return self.process.poll() is None

    def stop(self) -> None:
        """SIGTERM to the whole process group, SIGKILL after 5 s; releases the instance.
        Safe to call twice."""
        proc = self.process
        for sig in (signal.SIGTERM, signal.SIGKILL):
            if proc.poll() is not None:
                break
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, sig)
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(5.0)
        # the group may hold start-up shells that outlived px4
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(proc.pid, signal.SIGKILL)
        self.lease.release()


def start_px4(model: Px4Model, scratch: Path, *, speed_factor: float = 1.0,
              home: Px4Home = PX4_HOME,
              params: Mapping[str, float | int] | None = None) -> Px4Sitl:
    """Start PX4 SIH ``model`` in a fresh working directory under ``scratch`` on a free
    instance; returns at once (use :class:`Px4Observer` to wait for its heartbeat). The
    caller must :meth:`~Px4Sitl.stop` it (the ``px4`` fixture does). ``params`` become
    ``PX4_PARAM_<NAME>`` variables (set at start, after the airframe's defaults); the
    logger is off unless ``SDLOG_BACKEND`` is given."""
    run_sih = px4_run_sih()
    scratch.mkdir(parents=True, exist_ok=True)
    workdir = scratch / "px4-work"
    if workdir.exists():
        raise RuntimeError(f"{workdir} exists: each PX4 instance needs a fresh directory")
    script = _runnable_script(run_sih, scratch)
    lease = lease_px4_instance()
    env = {k: v for k, v in os.environ.items() if not k.startswith("PX4_")}
    env.update(PX4_HOME_LAT=f"{home.lat_deg:.7f}", PX4_HOME_LON=f"{home.lon_deg:.7f}",
               PX4_HOME_ALT=f"{home.alt_m:g}", PX4_SIM_SPEED_FACTOR=f"{speed_factor:g}")
    if "PX4_PARAM_SIH_F_T_MAX" in os.environ:  # a user's own override of run-sih's default
        env["PX4_PARAM_SIH_F_T_MAX"] = os.environ["PX4_PARAM_SIH_F_T_MAX"]
    all_params: dict[str, float | int] = {"SDLOG_BACKEND": 0, **(params or {})}
    for name, value in all_params.items():
        env[f"PX4_PARAM_{name}"] = f"{value:g}" if isinstance(value, float) else str(value)
    console = scratch / "px4-console.txt"
    with console.open("wb") as out:
        proc = subprocess.Popen([str(script), model.value, str(workdir), "-i",
                                 str(lease.instance)], cwd=scratch, env=env, stdout=out,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True, preexec_fn=_die_with_parent)
    return Px4Sitl(model, lease, workdir, speed_factor, home, proc, console)


# -- the observer --------------------------------------------------------------------------
#: Streams of PX4's ground-station link (px4-rc.mavlink, 50 Hz) the observer does not need.
_QUIET_STREAMS = (30, 31, 32, 36, 65, 83, 85)  # ATTITUDE(_QUATERNION), LOCAL_POSITION_NED,
# SERVO_OUTPUT_RAW, RC_CHANNELS, ATTITUDE_TARGET, POSITION_TARGET_LOCAL_NED


class Px4Observer:
    """An independent MAVLink link to PX4's ground-station port that records its reports.

    Runs a reader thread; :meth:`close` stops it. The first datagram it sends makes it
    PX4's partner on that link, so it must be created before anything else talks to the
    ground-station port.
    """

    def __init__(self, sitl: Px4Sitl, *, rate_hz: float = 10.0) -> None:
        os.environ.setdefault("MAVLINK20", "1")
        from pymavlink.dialects.v20 import common as mav2

        self._mod = mav2
        self.sitl = sitl
        self.rate_hz = rate_hz
        self.samples: list[TrackSample] = []
        self.heartbeats: list[tuple[float, int, int, int]] = []  # wall, base, custom, state
        self.texts: list[tuple[float, int, str]] = []
        self.mission_current: list[tuple[float, int, int]] = []  # wall, seq, mission_state
        self.landed_states: list[tuple[float, int]] = []
        self.messages_seen: dict[str, int] = {}
        self._protocol: queue.Queue[Any] = queue.Queue()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("127.0.0.1", 0))
        self._sock.settimeout(0.2)
        self._target = ("127.0.0.1", sitl.gcs_port)
        self._mav = mav2.MAVLink(None, srcSystem=250, srcComponent=190)
        self._mav.robust_parsing = True
        self._last_request = 0.0
        self._thread = threading.Thread(target=self._run, name=f"px4-observer-{sitl.instance}",
                                        daemon=True)
        self._thread.start()

    def _send(self, msg: Any) -> None:
        with contextlib.suppress(OSError):
            self._sock.sendto(msg.pack(self._mav), self._target)

    def _request(self) -> None:
        mav = self._mod
        self._send(mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID,
                                                 0, 0, 0, 3))
        sysid = self.sitl.sysid
        wanted = [(mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 1e6 / self.rate_hz),
                  (mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 5e5)]
        wanted += [(msg_id, -1.0) for msg_id in _QUIET_STREAMS]
        for msg_id, us in wanted:
            self._send(mav.MAVLink_command_long_message(
                sysid, 1, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, us, 0, 0, 0, 0, 0))

    def _run(self) -> None:
        mav = self._mod
        while not self._stop.is_set():
            now = time.monotonic()
            if now - self._last_request > 1.0:
                # cheap, and a lost one is simply sent again
                self._last_request = now
                self._request()
            try:
                data = self._sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                return
            try:
                msgs = self._mav.parse_buffer(data) or []
            except mav.MAVError:
                continue
            for msg in msgs:
                self._on_message(msg, time.monotonic())

    def _on_message(self, msg: Any, wall_s: float) -> None:
        kind = msg.get_type()
        if msg.get_srcSystem() != self.sitl.sysid:
            return
        with self._lock:
            self.messages_seen[kind] = self.messages_seen.get(kind, 0) + 1
            if kind == "GLOBAL_POSITION_INT":
                if msg.lat == 0 and msg.lon == 0:
                    return
                self.samples.append(TrackSample(msg.time_boot_ms / 1000.0, msg.lat / 1e7,
                                                   msg.lon / 1e7, msg.relative_alt / 1000.0,
                                                   wall_s))
            elif kind == "HEARTBEAT" and msg.get_srcComponent() == 1:
                self.heartbeats.append((wall_s, msg.base_mode, msg.custom_mode,
                                        msg.system_status))
            elif kind == "STATUSTEXT":
                self.texts.append((wall_s, msg.severity, msg.text))
            elif kind == "MISSION_CURRENT":
                if not self.mission_current or self.mission_current[-1][1:] != (
                        msg.seq, msg.mission_state):
                    self.mission_current.append((wall_s, msg.seq, msg.mission_state))
            elif kind in ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ACK") and \
                    msg.target_system == 250:
                self._protocol.put(msg)
            elif kind == "EXTENDED_SYS_STATE" and (
                    not self.landed_states or self.landed_states[-1][1] != msg.landed_state):
                self.landed_states.append((wall_s, msg.landed_state))

    # ---- the mission, read with pymavlink's codec (not the companion's client)
    def _expect(self, kind: str, timeout_s: float, seq: int | None = None) -> Any:
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            try:
                msg = self._protocol.get(timeout=left)
            except queue.Empty:
                return None
            if msg.get_type() == kind and (seq is None or msg.seq == seq):
                return msg

    def download(self, mission_type: int = 0, *, timeout_s: float = 1.0,
                 retries: int = 5) -> list[Any]:
        """The vehicle's list of ``mission_type`` (MISSION_ITEM_INT messages, in order)."""
        mav, sysid = self._mod, self.sitl.sysid
        while not self._protocol.empty():
            self._protocol.get_nowait()
        count = None
        for _ in range(retries):
            self._send(mav.MAVLink_mission_request_list_message(sysid, 1, mission_type))
            count = self._expect("MISSION_COUNT", timeout_s)
            if count is not None:
                break
        if count is None:
            raise RuntimeError(f"no MISSION_COUNT from PX4 for mission_type {mission_type}")
        items = []
        for seq in range(count.count):
            for _ in range(retries):
                self._send(mav.MAVLink_mission_request_int_message(sysid, 1, seq, mission_type))
                item = self._expect("MISSION_ITEM_INT", timeout_s, seq)
                if item is not None:
                    items.append(item)
                    break
            else:
                raise RuntimeError(f"no MISSION_ITEM_INT {seq} from PX4 (type {mission_type})")
        self._send(mav.MAVLink_mission_ack_message(sysid, 1, 0, mission_type))
        return items

    # ---- results
    def track(self) -> list[TrackSample]:
        """The positions recorded so far (never 0/0)."""
        with self._lock:
            return list(self.samples)

    def text_log(self) -> list[str]:
        """STATUSTEXT lines so far."""
        with self._lock:
            return [t for _w, _s, t in self.texts]

    def warnings(self) -> list[str]:
        """STATUSTEXT lines of severity WARNING or worse."""
        with self._lock:
            return [t for _w, s, t in self.texts if s <= _MAV_SEVERITY_WARNING]

    def latest_heartbeat(self) -> tuple[float, int, int, int] | None:
        """(wall s, base_mode, custom_mode, system_status) of the last HEARTBEAT."""
        with self._lock:
            return self.heartbeats[-1] if self.heartbeats else None

    def wait_for(self, predicate: Callable[[Px4Observer], bool], timeout_s: float,
                 poll_s: float = 0.1) -> bool:
        """Poll ``predicate(self)`` until true or the wall-clock timeout; returns it."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate(self):
                return True
            if not self.sitl.alive():
                return bool(predicate(self))
            time.sleep(poll_s)
        return bool(predicate(self))

    def wait_heartbeat(self, timeout_s: float = HEARTBEAT_TIMEOUT_S) -> None:
        """Raise (with PX4's console tail) unless a heartbeat arrives within the timeout."""
        if not self.wait_for(lambda o: o.latest_heartbeat() is not None, timeout_s):
            tail = "\n".join(self.sitl.output().splitlines()[-30:])
            state = "running" if self.sitl.alive() else f"exited {self.sitl.process.returncode}"
            raise RuntimeError(f"no HEARTBEAT from PX4 instance {self.sitl.instance} on UDP "
                               f"{self.sitl.gcs_port} within {timeout_s:.0f} s ({state}):\n"
                               f"{tail}")

    def wait_home(self, timeout_s: float) -> bool:
        """True once PX4 reports a position (its estimator has a global origin)."""
        return self.wait_for(lambda o: bool(o.samples), timeout_s)

    def close(self) -> None:
        """Stop the reader and close the socket."""
        self._stop.set()
        self._thread.join(2.0)
        with contextlib.suppress(OSError):
            self._sock.close()


def time_scale(track: list[TrackSample]) -> float:
    """PX4's vehicle seconds per wall second over the track (nan when too short)."""
    if len(track) < 2 or track[-1].wall_s - track[0].wall_s <= 0.0:
        return math.nan
    return (track[-1].time_boot_s - track[0].time_boot_s) / (track[-1].wall_s - track[0].wall_s)


@contextlib.contextmanager
def observing(sitl: Px4Sitl, **kw: Any) -> Iterator[Px4Observer]:
    """A :class:`Px4Observer` on the SITL's ground-station link, closed afterwards."""
    obs = Px4Observer(sitl, **kw)
    try:
        yield obs
    finally:
        obs.close()
