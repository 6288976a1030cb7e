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

:func:`observing` opens the independent witness on SERIAL1
(:class:`~tests.real_autopilot.observer.Observer`); :func:`~tests.real_autopilot.judge.judge_track`
measures its track against a world's real obstacle outlines (known and unknown). Both are
re-exported here.
"""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import os
import random
import signal
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import IO, Any

import pytest

from tests.real_autopilot.judge import TrackJudgement, judge_track
from tests.real_autopilot.observer import Observer, TrackSample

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
    "observing",
    "start_ardupilot",
]

#: Instance numbers tried (in a random order): 0 is what a user's own SITL uses.
INSTANCE_RANGE = range(1, 120)
#: Seconds of wall time to wait for SERIAL0 to listen after the process started.
LISTEN_TIMEOUT_S = 20.0
_PR_SET_PDEATHSIG = 1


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
                    extra_args: Sequence[str] = (),
                    params: dict[str, float] | None = None) -> ArduPilotSitl:
    """Start ``kind`` in ``workdir`` (created) on a free instance; returns when SERIAL0
    (or, with ``serial0`` given, SERIAL1) listens. The caller must :meth:`~ArduPilotSitl.stop`
    it (the :func:`ardupilot` fixture does). ``params``: parameters set at boot, by a second
    defaults file after the vehicle's own (so that those read only at boot, such as
    ``ADSB_TYPE``, take effect without a reboot)."""
    binary, defaults = ardupilot_paths(kind)
    workdir.mkdir(parents=True, exist_ok=True)
    lease = lease_instance()
    defaults_arg = str(defaults)
    if params:
        extra = workdir / "extra.parm"
        extra.write_text("".join(f"{name} {value:g}\n" for name, value in params.items()))
        defaults_arg += f",{extra}"
    argv = [str(binary), "--model", kind.model, "--speedup", f"{speedup:g}", "--defaults",
            defaults_arg, f"-I{lease.instance}", "--home", home.arg(), "-w"]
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


@contextlib.contextmanager
def observing(sitl: ArduPilotSitl, *, port: int | None = None, **kw: Any) -> Iterator[Observer]:
    """An :class:`Observer` on the SITL's SERIAL1 (or ``port``), closed afterwards."""
    obs = Observer(sitl.observer_port if port is None else port, **kw)
    try:
        yield obs
    finally:
        obs.close()
