"""One simulated-time flight: the pure in-flight controller against the simulated vehicle.

This module takes the place of the asyncio shell (``companion/replan.py``'s ``Flight``): it
turns what the vehicle does into the controller's events (:mod:`companion.flight_events`)
and carries out the commands the controller returns, through the seeded channel of
:mod:`tests.sim.channel`, under the virtual clock of :mod:`tests.sim.clock`. No sockets,
no threads, no wall clock: a flight is a function of its :class:`Scenario`.

Time. The simulation runs in vehicle time ``t``. The controller's clock (``time_s`` of
every event: the shell's wall clock) is ``t / speedup``, and every vehicle state carries
``boot_s = t`` at the instant it was sampled, so the controller measures the time scale as
it does against a SITL stub. The companion's own timeouts (a set-current attempt, the
upload's retries) are wall seconds and so last ``speedup`` times longer in vehicle time.

What is simulated where:

* vehicle: :class:`tests.sim.vehicle_model.SimVehicle` (the stub's autopilot), stepped at
  ``dt_s``; it starts in the air when the controller's ``Launch`` arrives;
* telemetry: a :class:`companion.flight_events.VehicleState` sampled every
  ``telemetry_period_s`` of vehicle time, delayed / lost / reordered by the channel;
  MISSION_ITEM_REACHED and ArduPlane's "Mission complete" likewise;
* traffic: ``Scenario.traffic`` (:mod:`tests.sim.traffic`, on the flight clock: vehicle
  seconds since the launch): every ``TRAFFIC_PERIOD_S`` of vehicle time each aircraft
  transmitting then is heard as a :class:`companion.flight_events.TrafficHeard` through the
  channel's telemetry delay and loss (a stream of its own), its true position then with
  ``TRAFFIC_NOISE_M`` of seeded Gaussian noise per axis, its true velocity with
  ``TRAFFIC_VELOCITY_NOISE_MPS`` per axis (so its course too: about a degree at 40 m/s),
  its true altitude, ``age_s`` 0; the outcome has each aircraft's true closest approach
  to the true track;
* sensor: onboard, wired to the companion (not through the autopilot's link): every
  ``sense_period_s`` the world's unknown obstacles whose real outline is within ``R`` of
  the vehicle's *true* position are reported at once (:class:`companion.sensor.
  SimulatedSensor`), or with ``Scenario.range_sensing`` a range sensor's sweep at that
  position goes through the companion's fits (:class:`_RangeSensorModel`);
* operations: one at a time, as the shell runs them: ``UploadMission`` by the channel's
  upload timeline (applied to the vehicle when its last item arrives), ``SetCurrent`` /
  ``HoldAt`` / ``Resume`` as COMMAND_LONG attempts with their ACK, confirmed by the
  telemetry that reaches the companion.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Any, Protocol

import numpy as np

from companion import flight_events as fe
from companion.frames import LocalFrame, frame_for_world
from companion.messages import Flavour as CompanionFlavour
from companion.mission_items import HomeLocation
from companion.modes import FlightMode as CompanionMode
from companion.modes import flight_mode
from companion.sensor import SensedObstacle, SimulatedSensor
from mission.range_map import RangeMapConfig, RangeObstacleMap, RangeScan
from mission.vehicle import VehicleProfile, VehicleType
from mission.world import World
from sitl_stub.autopilot import Reached, Text
from sitl_stub.flavour import Flavour
from sitl_stub.mission_store import MissionType
from sitl_stub.modes import encode_custom_mode
from tests.range_rays import ray_ranges
from tests.sim.channel import (
    LinkFaults,
    LinkRandom,
    UploadOutcome,
    command_timeline,
    telemetry_delay_s,
    upload_timeline,
)
from tests.sim.clock import EventQueue, VirtualClock
from tests.sim.missions import companion_flavour
from tests.sim.traffic import Aircraft, Approach, closest_approach
from tests.sim.truth import Clearance, track_clearance
from tests.sim.vehicle_model import SimVehicle, VehicleSample
from tests.sim.worlds import FIXED_WING, MULTIROTOR, WorldKind, draw_world, optimum_m

__all__ = ["Airframe", "ControllerLike", "FlightInputs", "FlightOutcome", "Scenario",
           "fly_scenario", "fly_world"]

_CMD_NAV_WAYPOINT = 16
_CMD_DO_REPOSITION = 192
_CMD_DO_SET_MISSION_CURRENT = 224
_MAV_RESULT_UNSUPPORTED = 3
_CMD_MISSION_START = 300
_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
_REPOSITION_CHANGE_MODE = 1.0
#: companion.replan.Flight._hold: DO_REPOSITION resent every 0.5 s, 8 attempts, and the
#: hold mode awaited for 4.5 s (wall seconds of the companion)
HOLD_RETRY_S = 0.5
HOLD_ATTEMPTS = 8
HOLD_WAIT_S = 4.5
#: companion.replan._MODE_WAIT_S: the mission mode awaited after MISSION_START
MODE_WAIT_S = 3.0
#: how long ``MissionClient.set_current`` waits for MISSION_CURRENT after the ACK, at least
_CONFIRM_WAIT_S = 2.5
#: how often each aircraft transmitting is heard (vehicle s), and the noise on its position
#: (m, per axis, one standard deviation)
TRAFFIC_PERIOD_S = 0.5
TRAFFIC_NOISE_M = 3.0
#: ... and on its velocity (m/s, per axis, one standard deviation: ADS-B's velocity
#: accuracy category NACv 2 is 95 % within 3 m/s, airliners' GNSS velocity within 1)
TRAFFIC_VELOCITY_NOISE_MPS = 0.5
_TRAFFIC_SIGMAS = np.array([TRAFFIC_NOISE_M, TRAFFIC_NOISE_M, TRAFFIC_VELOCITY_NOISE_MPS,
                            TRAFFIC_VELOCITY_NOISE_MPS])


class Airframe(Enum):
    """Which vehicle profile a scenario flies."""

    FIXED_WING = "fixed_wing"
    MULTIROTOR = "multirotor"

    @property
    def profile(self) -> VehicleProfile:
        """The profile (configs/vehicles/fixed_wing_short_sensor.yaml or multirotor.yaml)."""
        return FIXED_WING if self is Airframe.FIXED_WING else MULTIROTOR


@dataclass(frozen=True, slots=True)
class Scenario:
    """Everything one flight depends on."""

    seed: int
    kind: WorldKind
    airframe: Airframe
    flavour: Flavour
    #: link faults; latencies in vehicle seconds, retry timeouts in the companion's (wall)
    #: seconds (scaled by ``speedup`` here); the transfer timeout is the flavour's own
    faults: LinkFaults = field(default_factory=LinkFaults)
    speedup: float = 1.0
    #: override of the profile's sensor range R (metres)
    sensor_range_m: float | None = None
    #: obstacles from a range sensor's sweeps (:class:`_RangeSensorModel`), the world's
    #: unknown obstacles kept from the controller; else the simulated sensor's oracle rule
    range_sensing: bool = False
    #: ADS-B traffic, on the flight clock (vehicle seconds since the launch)
    traffic: tuple[Aircraft, ...] = ()

    def vehicle(self) -> VehicleProfile:
        """The flown profile (with the sensor range override)."""
        p = self.airframe.profile
        if self.sensor_range_m is None:
            return p
        return replace(p, sensor_range_m=self.sensor_range_m)

    def world(self) -> World:
        """The scenario's world."""
        return draw_world(self.seed, self.kind, self.airframe.profile)


@dataclass(frozen=True, slots=True)
class FlightInputs:
    """What the controller is built from (the shell's set-up)."""

    world: World
    vehicle: VehicleProfile
    flavour: CompanionFlavour
    frame: LocalFrame
    home: HomeLocation
    start_m: tuple[float, float]


class ControllerLike(Protocol):
    """The pure controller (``companion.flight_controller.FlightController``)."""

    @property
    def state(self) -> fe.FlightState: ...

    def start(self, *, time_s: float) -> list[fe.Command]: ...

    def handle(self, event: fe.Event) -> list[fe.Command]: ...


ControllerFactory = Callable[[FlightInputs], ControllerLike]


@dataclass(frozen=True)
class FlightOutcome:
    """What one flight did, judged against the ground truth."""

    scenario: Scenario
    reached_goal: bool
    #: the controller's Finish reason (None: it never finished within the time limit)
    finish: fe.FinishReason | None
    finish_message: str
    clearance: Clearance
    flown_m: float
    optimum_m: float
    vehicle_time_s: float
    cpu_s: float
    holds: int
    uploads: int
    upload_failures: int
    upload_unknown: int
    set_current_attempts: int
    #: vehicle seconds spent RESOLVING per conflict (until FLYING or HOLDING)
    resolve_s: tuple[float, ...]
    #: vehicle seconds spent HOLDING per hold
    hold_s: tuple[float, ...]
    states: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    track_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)), repr=False)
    #: each aircraft's true closest approach to the true track (``Scenario.traffic``'s order)
    traffic: tuple[Approach, ...] = ()
    #: holds the companion stepped aside to for traffic (its report's ``traffic_holds``)
    traffic_holds: int = 0
    #: per hold asked for traffic: (vehicle s when the companion asked for it, vehicle s when
    #: it was accepted, nan: it was not), on the flight clock
    traffic_hold_times_s: tuple[tuple[float, float], ...] = ()
    #: vehicle time of the launch (harness clock; the flight clock's zero)
    launch_s: float = math.nan

    @property
    def min_traffic_m(self) -> float:
        """The smallest true horizontal separation from any aircraft (inf without any)."""
        return min((a.min_m for a in self.traffic), default=math.inf)

    @property
    def entered(self) -> bool:
        """The track went inside a real obstacle outline."""
        return self.clearance.intrusion_m > 0.0

    @property
    def detour_ratio(self) -> float:
        """Flown length to the goal over the full-knowledge optimum (nan when not reached)."""
        if not self.reached_goal or not math.isfinite(self.optimum_m) or self.optimum_m <= 0:
            return math.nan
        return self.flown_m / self.optimum_m


def _stub_mode_to_companion(v: SimVehicle, s: VehicleSample) -> CompanionMode:
    fw = v.profile.is_fixed_wing
    custom = encode_custom_mode(v.flavour, fw, s.mode)
    return flight_mode(companion_flavour(v.flavour), 1 if fw else 2, custom)


class _Shell:
    """The harness's stand-in for the asyncio shell."""

    def __init__(self, sc: Scenario, ctrl: ControllerLike, world: World, vehicle: VehicleProfile,
                 *, dt_s: float, telemetry_period_s: float, sense_period_s: float) -> None:
        self.sc = sc
        self.ctrl = ctrl
        self.world = world
        self.vehicle_profile = vehicle
        self.clock = VirtualClock()
        self.q = EventQueue(self.clock)
        self.rng = LinkRandom(sc.seed * 7919 + 17)
        #: commands on their way to the vehicle: their own stream, so that the burst bound
        #: says how many command attempts in a row can be lost
        self.cmd_rng = LinkRandom(sc.seed * 7919 + 29)
        #: position reports likewise (the bound is on reports lost in a row)
        self.tel_rng = LinkRandom(sc.seed * 7919 + 41)
        s = sc.speedup
        f = sc.faults
        self.v = SimVehicle(world, vehicle, sc.flavour, dt_s=dt_s)
        traits = self.v.traits
        # in vehicle time: the companion's timeouts (wall) scaled by the speed-up; an item
        # exchange is retried by whichever side re-requests first (the vehicle re-requests
        # in its own time); the vehicle's transfer timeout is its own (vehicle time)
        self.faults = LinkFaults(
            loss=f.loss, base_latency_s=f.base_latency_s, jitter_s=f.jitter_s,
            ack_loss=f.ack_loss, reject=f.reject,
            item_retry_s=min(f.item_retry_s * s, traits.item_retry_s),
            ack_timeout_s=f.ack_timeout_s * s, max_retries=f.max_retries,
            transfer_timeout_s=traits.transfer_timeout_s, max_burst=f.max_burst)
        self.sensor: _Sensor | _RangeSensorModel = (
            _RangeSensorModel(world, vehicle.sensor_range_m, seed=sc.seed) if sc.range_sensing
            else _Sensor(world, vehicle.sensor_range_m))
        self.telemetry_period_s = telemetry_period_s
        self.sense_period_s = sense_period_s
        self.finished: fe.Finish | None = None
        self.launched = False
        self.pending_op: int | None = None
        self.latest_delivered: VehicleSample | None = None
        self.latest_delivered_t = -math.inf
        self.watch: tuple[int, int, float] | None = None  # (op_id, seq, deadline) set-current
        self.watch_acked = False  # its COMMAND_ACK has arrived
        self.mode_watchers: list[Callable[[CompanionMode, VehicleSample], None]] = []
        self.holds = 0
        self.hold_cancels: list[Callable[[], None]] = []
        self.uploads = 0
        self.upload_failures = 0
        self.upload_unknown = 0
        self.set_current_attempts = 0
        self.warnings: list[str] = []
        self.states: list[str] = []
        self._state_since = 0.0
        self._state = fe.FlightState.STARTING
        self.resolve_s: list[float] = []
        self.hold_s: list[float] = []
        #: traffic: its own link stream and noise, so that a flight without traffic is the
        #: same flight as before
        self.traffic_rng = LinkRandom(sc.seed * 7919 + 67)
        self.traffic_noise = np.random.default_rng(sc.seed * 7919 + 71)
        self.launch_s: float | None = None
        self.traffic_holds_s: list[list[float]] = []

    # -- time --------------------------------------------------------------------------------
    def wall(self, t_vehicle_s: float | None = None) -> float:
        t = self.clock.now_s() if t_vehicle_s is None else t_vehicle_s
        return t / self.sc.speedup

    # -- controller I/O ----------------------------------------------------------------------
    def deliver(self, event: fe.Event) -> None:
        if self.finished is not None:
            return
        self.execute(self.ctrl.handle(event))
        self._note_state()

    def _note_state(self) -> None:
        st = self.ctrl.state
        if st is self._state:
            return
        now = self.clock.now_s()
        if self._state is fe.FlightState.RESOLVING:
            self.resolve_s.append(now - self._state_since)
        elif self._state is fe.FlightState.HOLDING:
            self.hold_s.append(now - self._state_since)
        self.states.append(f"{now:.1f}:{st.value}")
        self._state, self._state_since = st, now

    def execute(self, commands: Sequence[fe.Command]) -> None:
        for c in commands:
            if self.finished is not None:
                return
            if isinstance(c, fe.Notify):
                if c.warning:
                    self.warnings.append(f"{self.clock.now_s():.1f}: {c.text}")
            elif isinstance(c, fe.Finish):
                self.finished = c
            elif isinstance(c, fe.UploadMission):
                self._upload(c)
            elif isinstance(c, fe.SetCurrent):
                self._set_current(c)
            elif isinstance(c, fe.Launch):
                self._launch(c)
            elif isinstance(c, fe.HoldAt):
                self._hold(c)
            elif isinstance(c, fe.Resume):
                self._resume(c)
            elif isinstance(c, fe.VerifyMission):
                self._verify(c)

    # -- operations --------------------------------------------------------------------------
    def _upload(self, c: fe.UploadMission) -> None:
        t0 = self.clock.now_s()
        self.uploads += 1
        tl = upload_timeline(self.rng, self.faults, t0, len(c.items))
        items = c.items
        if tl.applied_at_s is not None:
            self.q.at(tl.applied_at_s, lambda: self.v.apply_upload(items))
        outcome = {UploadOutcome.ACCEPTED: fe.UploadOutcome.ACCEPTED,
                   UploadOutcome.FAILED: fe.UploadOutcome.OLD_KEPT,
                   UploadOutcome.UNKNOWN: fe.UploadOutcome.UNKNOWN}[tl.outcome]
        if tl.outcome is UploadOutcome.FAILED:
            self.upload_failures += 1
        elif tl.outcome is UploadOutcome.UNKNOWN:
            self.upload_unknown += 1
        elapsed = self.wall(tl.result_at_s - t0)
        self.q.at(tl.result_at_s, lambda: self.deliver(fe.UploadDone(
            time_s=self.wall(), op_id=c.op_id, outcome=outcome, elapsed_s=elapsed,
            message=tl.outcome.value)))

    def _set_current(self, c: fe.SetCurrent) -> None:
        """As ``companion.replan.Flight._set_current`` (``MissionClient.set_current``, one
        attempt): DO_SET_MISSION_CURRENT with its COMMAND_ACK within ``c.timeout_s``; on
        PX4's UNSUPPORTED the MISSION_SET_CURRENT message instead; then MISSION_CURRENT
        showing ``seq`` within max(timeout, 2.5 s) of the ACK. A lost command never shows."""
        self.set_current_attempts += 1
        t0 = self.clock.now_s()
        s = self.sc.speedup
        tl = command_timeline(self.cmd_rng, self.faults, t0, ack_rng=self.rng)
        result: list[int] = []
        if tl.executed_at_s is not None:
            self.q.at(tl.executed_at_s, lambda: result.append(
                self.v.command(_CMD_DO_SET_MISSION_CURRENT, float(c.seq))))
        ack_deadline = t0 + c.timeout_s * s
        self.watch = (c.op_id, c.seq, ack_deadline)
        # as the companion's client: MISSION_CURRENT confirms only after the COMMAND_ACK
        self.watch_acked = False
        self._t_watch0 = t0

        def expire() -> None:
            if self.watch is not None and self.watch[0] == c.op_id:
                self.watch = None
                self.deliver(fe.SetCurrentDone(
                    time_s=self.wall(), op_id=c.op_id, seq=c.seq, confirmed=False,
                    elapsed_s=self.wall(self.clock.now_s() - t0), message="not confirmed"))

        def on_ack() -> None:
            if self.watch is None or self.watch[0] != c.op_id or not result:
                return
            if result[0] not in (0, _MAV_RESULT_UNSUPPORTED):
                self.watch = None
                self.deliver(fe.SetCurrentDone(
                    time_s=self.wall(), op_id=c.op_id, seq=c.seq, confirmed=False,
                    elapsed_s=self.wall(self.clock.now_s() - t0), refused=True,
                    message=f"MAV_RESULT {result[0]}"))
                return
            self.watch_acked = True
            if result[0] == _MAV_RESULT_UNSUPPORTED:
                self._send_set_current_message(c.seq)
            confirm_by = self.clock.now_s() + max(c.timeout_s, _CONFIRM_WAIT_S) * s
            self.watch = (c.op_id, c.seq, confirm_by)
            self.q.at(confirm_by, expire)

        if tl.acked_at_s is not None and tl.acked_at_s < ack_deadline:
            self.q.at(tl.acked_at_s, on_ack)
        else:
            self.q.at(ack_deadline, expire)

    def _send_set_current_message(self, seq: int) -> None:
        """Real PX4 answers DO_SET_MISSION_CURRENT with UNSUPPORTED: the companion's client
        sends MISSION_SET_CURRENT instead (``companion.upload.MissionClient.set_current``),
        which arrives one leg later, or is lost."""
        leg = telemetry_delay_s(self.cmd_rng, self.faults)
        if leg is not None:
            def arrive() -> None:
                self.v.set_current(seq)
            self.q.after(leg, arrive)

    def _launch(self, c: fe.Launch) -> None:
        # arming, take-off and MISSION_START: the vehicle is put in the air on its mission
        self.v.launch()
        self.launched = True
        self.launch_s = self.clock.now_s()
        self.q.after(2.0 * self.faults.max_latency_s, lambda: self.deliver(
            fe.LaunchDone(time_s=self.wall(), op_id=c.op_id, ok=True)))

    def _attempts(self, t0: float, run: Callable[[], int], *, attempts: int,
                  period_s: float, on_ack: Callable[[int], None]) -> Callable[[], None]:
        """COMMAND_LONG sent at ``t0`` and resent every ``period_s`` (vehicle s) until an
        ACK arrives, at most ``attempts`` times, as :func:`companion.commands.command_long`
        does; ``on_ack(result)`` at the first ACK. Returns a function that stops the
        resending."""
        state = {"stopped": False}

        def send(k: int) -> None:
            if state["stopped"]:
                return
            tl = command_timeline(self.cmd_rng, self.faults, self.clock.now_s(),
                                  ack_rng=self.rng)
            result: list[int] = []
            if tl.executed_at_s is not None:
                self.q.at(tl.executed_at_s, lambda: result.append(run()))
            if tl.acked_at_s is not None:
                def ack() -> None:
                    if not state["stopped"] and result:
                        state["stopped"] = True
                        on_ack(result[0])
                self.q.at(tl.acked_at_s, ack)
            if k + 1 < attempts:
                self.q.after(period_s, lambda: send(k + 1))

        self.q.at(t0, lambda: send(0))

        def stop() -> None:
            state["stopped"] = True
        return stop

    def _watch_mode(self, want: Callable[[CompanionMode], bool], deadline_s: float,
                    done: Callable[[bool], None]) -> None:
        """``done(True)`` when a delivered state shows a mode ``want`` accepts, else
        ``done(False)`` at ``deadline_s`` (vehicle time). Only states the vehicle sent after
        the command went out count, as in the shell (``companion.replan.Flight._wait_mode``):
        a late, reordered one from before says nothing about it."""
        self._watch(lambda mode, _sample: want(mode), deadline_s, done)

    def _watch(self, want: Callable[[CompanionMode, VehicleSample], bool], deadline_s: float,
               done: Callable[[bool], None]) -> None:
        """:meth:`_watch_mode` for any test of the delivered mode and sample."""
        fired = {"v": False}
        sent_s = self.clock.now_s()

        def check(mode: CompanionMode, sample: VehicleSample) -> None:
            if not fired["v"] and sample.t_s > sent_s and want(mode, sample):
                fired["v"] = True
                self.mode_watchers.remove(check)
                done(True)

        def expire() -> None:
            if not fired["v"]:
                fired["v"] = True
                self.mode_watchers.remove(check)
                done(False)
        self.mode_watchers.append(check)
        self.q.at(deadline_s, expire)

    def _hold(self, c: fe.HoldAt) -> None:
        """As ``companion.replan.Flight._hold``: DO_REPOSITION resent every 0.5 s (8
        attempts); accepted once the hold mode shows (within 4.5 s)."""
        t0 = self.clock.now_s()
        lat, lon = self.v.frame.to_geodetic(*c.center_m)
        s = self.sc.speedup
        asked = [t0, math.nan]
        if c.reason.startswith("traffic"):
            self.traffic_holds_s.append(asked)

        def run() -> int:
            return self.v.command(_CMD_DO_REPOSITION, -1.0, _REPOSITION_CHANGE_MODE,
                                  c.radius_m, 0.0 if c.clockwise else 1.0, lat_deg=lat,
                                  lon_deg=lon, alt_m=c.rel_alt_m,
                                  frame=_FRAME_GLOBAL_RELATIVE_ALT_INT)

        stop = self._attempts(t0, run, attempts=HOLD_ATTEMPTS, period_s=HOLD_RETRY_S * s,
                              on_ack=lambda result: None)
        cancelled = {"v": False}

        def cancel() -> None:  # a resume: the shell cancels the hold's task
            cancelled["v"] = True
            stop()
        self.hold_cancels.append(cancel)

        def done(ok: bool) -> None:
            stop()
            if cancel in self.hold_cancels:
                self.hold_cancels.remove(cancel)
            if cancelled["v"]:
                return
            if ok:
                self.holds += 1
                asked[1] = self.clock.now_s()
            self.deliver(fe.HoldDone(time_s=self.wall(), op_id=c.op_id, accepted=ok,
                                     elapsed_s=self.wall(self.clock.now_s() - t0)))
        self._watch_mode(lambda m: m.hold, t0 + HOLD_WAIT_S * s, done)

    def _resume(self, c: fe.Resume) -> None:
        """As ``companion.replan.Flight._resume``: unless ``c.set_current`` is False,
        ``MissionClient.set_current`` (DO_SET_MISSION_CURRENT resent every 0.5 s until its
        ACK, for ``c.timeout_s`` in all, at least 3 times; on PX4's UNSUPPORTED the
        MISSION_SET_CURRENT message; then MISSION_CURRENT showing ``seq`` within 2.5 s; a
        refusal ends the resume), then MISSION_START (likewise, at least 4 times; a late or
        lost ACK is not an error: the mode decides), accepted once the mission mode shows
        (within 3 s) — as soon as it shows, ACK or not, the resends stopping there."""
        for cancel in self.hold_cancels:  # the shell cancels the holds before a resume
            cancel()
        self.hold_cancels.clear()
        t0 = self.clock.now_s()
        s = self.sc.speedup
        per_s = fe.RESUME_RESEND_S * s
        set_attempts = fe.resume_attempts(c.timeout_s, at_least=3)
        start_attempts = fe.resume_attempts(c.timeout_s, at_least=4)
        step = {"over": False, "acked": False}  # the set-current step ended / was ACKed

        def finish(accepted: bool, message: str = "") -> None:
            seen = self.latest_delivered
            confirmed = seen is not None and seen.current_seq == c.seq
            self.deliver(fe.ResumeDone(
                time_s=self.wall(), op_id=c.op_id, seq=c.seq, accepted=accepted,
                confirmed=accepted and confirmed,
                elapsed_s=self.wall(self.clock.now_s() - t0), message=message))

        def start_mission() -> None:
            if step["over"]:
                return
            step["over"] = True
            stop_set()
            started_s = self.clock.now_s()
            ended = {"v": False}
            stop_start: Callable[[], None] = lambda: None  # noqa: E731

            def end(accepted: bool, message: str = "") -> None:
                # the first of: the mission mode seen (the resends stop, ACK or not), a
                # refusal, the deadline
                if ended["v"]:
                    return
                ended["v"] = True
                stop_start()
                finish(accepted, message)

            def on_start_ack(result: int) -> None:
                if result != 0:
                    end(False, f"MISSION_START refused: MAV_RESULT {result}")
            stop_start = self._attempts(started_s, lambda: self.v.command(_CMD_MISSION_START),
                                        attempts=start_attempts, period_s=per_s,
                                        on_ack=on_start_ack)
            self._watch_mode(lambda m: m.mission,
                             started_s + start_attempts * per_s + MODE_WAIT_S * s, end)

        stop_set: Callable[[], None] = lambda: None  # noqa: E731
        if not c.set_current:
            self.q.at(t0, start_mission)
            return

        def on_set_ack(result: int) -> None:
            step["acked"] = True
            if result not in (0, _MAV_RESULT_UNSUPPORTED):
                step["over"] = True
                finish(False, f"vehicle refused DO_SET_MISSION_CURRENT({c.seq}): "
                              f"MAV_RESULT {result}")
                return
            if result == _MAV_RESULT_UNSUPPORTED:
                self._send_set_current_message(c.seq)
            self._watch(lambda _m, sample: sample.current_seq == c.seq,
                        self.clock.now_s() + max(fe.RESUME_RESEND_S, _CONFIRM_WAIT_S) * s,
                        lambda _shown: start_mission())

        def no_ack() -> None:
            if not step["acked"]:
                start_mission()
        stop_set = self._attempts(t0, lambda: self.v.command(_CMD_DO_SET_MISSION_CURRENT,
                                                             float(c.seq)),
                                  attempts=set_attempts, period_s=per_s, on_ack=on_set_ack)
        self.q.at(t0 + set_attempts * per_s, no_ack)

    def _verify(self, c: fe.VerifyMission) -> None:
        """The download: what the vehicle holds a round trip later, compared item by item
        (command and position, ArduPilot's home slot left out)."""
        skip = 1 if self.v.traits.home_at_seq0 else 0

        def done() -> None:
            stored = self.v.store.plan(MissionType.MISSION)
            want = [(it.command, it.x, it.y) for it in c.items[skip:]]
            got = [(it.command, it.x, it.y) for it in stored[skip:]]
            mism = () if want == got else (
                f"{len(got)} items on the vehicle, {len(want)} sent",)
            self.deliver(fe.VerifyDone(time_s=self.wall(), op_id=c.op_id, mismatches=mism))
        self.q.after(2.0 * self.faults.max_latency_s + 0.1, done)

    # -- vehicle -> companion ----------------------------------------------------------------
    def telemetry(self) -> None:
        s = self.v.sample()
        delay = telemetry_delay_s(self.tel_rng, self.faults)
        if delay is None or not self.launched:
            return
        mode = _stub_mode_to_companion(self.v, s)
        ev = fe.VehicleState(time_s=0.0, boot_s=s.t_s, position_m=(s.x_m, s.y_m),
                             rel_alt_m=s.alt_m - self.v.ap.ground_alt_m,
                             velocity_mps=(s.ve_m_s, s.vn_m_s),
                             heading_deg=(90.0 - math.degrees(s.heading_rad)) % 360.0,
                             seq=s.current_seq, mode=mode)

        def arrive() -> None:
            self.latest_delivered = s
            for check in list(self.mode_watchers):
                check(mode, s)
            w = self.watch
            if w is not None and self.watch_acked and s.current_seq == w[1] \
                    and s.t_s >= self._t_watch0:
                self.watch = None
                self.deliver(fe.SetCurrentDone(
                    time_s=self.wall(), op_id=w[0], seq=w[1], confirmed=True,
                    elapsed_s=self.wall(self.clock.now_s() - self._t_watch0)))
            self.deliver(fe.VehicleState(time_s=self.wall(), boot_s=ev.boot_s,
                                         position_m=ev.position_m, rel_alt_m=ev.rel_alt_m,
                                         velocity_mps=ev.velocity_mps,
                                         heading_deg=ev.heading_deg, seq=ev.seq,
                                         mode=ev.mode))
        self.q.after(delay, arrive)

    def traffic(self) -> None:
        """Every aircraft transmitting now is heard a telemetry delay later (or lost)."""
        assert self.launch_s is not None
        now = self.clock.now_s()
        t = now - self.launch_s
        for a in self.sc.traffic:
            if not a.transmits(t):
                continue
            x, y = a.position_at(t)
            nx, ny, nvx, nvy = self.traffic_noise.normal(0.0, _TRAFFIC_SIGMAS)
            delay = telemetry_delay_s(self.traffic_rng, self.faults)
            if delay is None:
                continue
            vx, vy = a.velocity_at(t)
            heard = (a.icao, (x + float(nx), y + float(ny)), (vx + float(nvx), vy + float(nvy)),
                     a.rel_alt_m, a.callsign, now)
            self.q.after(delay, self._traffic_heard(*heard))

    def _traffic_heard(self, icao: int, position_m: tuple[float, float],
                       velocity_mps: tuple[float, float], rel_alt_m: float,
                       callsign: str, sent_s: float) -> Callable[[], None]:
        # stamped with its send time, as the shell stamps it (the position just before it)
        return lambda: self.deliver(fe.TrafficHeard(
            time_s=self.wall(), icao=icao, position_m=position_m, velocity_mps=velocity_mps,
            rel_alt_m=rel_alt_m, age_s=0.0, callsign=callsign, sent_boot_s=sent_s))

    def notices(self) -> None:
        for n in self.v.ap.drain():
            seq: int | None
            if isinstance(n, Reached):
                seq = n.seq
            elif isinstance(n, Text) and n.text.startswith("Mission complete"):
                seq = None
            else:
                continue
            delay = telemetry_delay_s(self.rng, self.faults)
            if delay is not None:
                self.q.after(delay, self._end_reported(seq))

    def _end_reported(self, seq: int | None) -> Callable[[], None]:
        return lambda: self.deliver(fe.MissionEndReported(time_s=self.wall(), seq=seq))

    def sense(self) -> None:
        found = self.sensor.sense(self.v.position_m)
        if found:
            self.deliver(fe.ObstaclesSensed(time_s=self.wall(), obstacles=found))


class _Sensor:
    """:class:`companion.sensor.SimulatedSensor`, asked only when an obstacle not yet
    reported could be in range (its bounding disc within ``R``): same answers, a fraction
    of the CPU."""

    def __init__(self, world: World, range_m: float) -> None:
        self._inner = SimulatedSensor(world, range_m)
        obs = world.unknown_obstacles
        self._labels = [o.label for o in obs]
        self._cx = np.array([o.ellipse.cx_m for o in obs], dtype=float)
        self._cy = np.array([o.ellipse.cy_m for o in obs], dtype=float)
        self._a = np.array([max(o.ellipse.a_m, o.ellipse.b_m) for o in obs], dtype=float)
        self._left = np.ones(len(obs), dtype=bool)
        self._range_m = range_m

    def sense(self, position_m: tuple[float, float]) -> tuple[SensedObstacle, ...]:
        if not self._left.any():
            return ()
        lower = np.hypot(self._cx - position_m[0], self._cy - position_m[1]) - self._a
        if not (self._left & (lower <= self._range_m)).any():
            return ()
        found = self._inner.sense(position_m)
        for o in found:
            self._left[self._labels.index(o.label)] = False
        return found


class _RangeSensorModel:
    """A 360-degree range sensor of 72 sectors (north-aligned, reaching 4/3 R) swept at the
    vehicle's true position against every real outline (ellipses, :mod:`tests.range_rays`),
    with 1 m of seeded range noise; its returns go through the companion's own
    :class:`mission.range_map.RangeObstacleMap`, as ``companion fly --sensor range`` does."""

    SECTOR = math.radians(5.0)

    def __init__(self, world: World, range_m: float, *, seed: int) -> None:
        self._truth = [o.ellipse for o in world.obstacles + world.unknown_obstacles]
        self._reach_m = range_m * 4.0 / 3.0
        self._bearings = np.radians(90.0 - 5.0 * np.arange(72))
        self._rng = np.random.default_rng(seed * 7919 + 53)
        self.map = RangeObstacleMap(RangeMapConfig(r_safe_m=world.r_safe_m),
                                    known=[o.ellipse for o in world.obstacles])

    def sense(self, position_m: tuple[float, float]) -> tuple[SensedObstacle, ...]:
        r = ray_ranges(self._truth, position_m, self._bearings, self._reach_m)
        r = r + self._rng.normal(0.0, 1.0, len(r))
        return self.map.add(RangeScan(position_m, self._bearings, r, self.SECTOR))


def _goal_reached(world: World, vehicle: VehicleProfile, track: np.ndarray) -> tuple[bool, int]:
    """Did the true track reach the goal (within the acceptance radius, or the finish
    orbit's radius + acceptance for a fixed wing)? Returns (reached, index of arrival)."""
    gx, gy = world.goal_m
    reach = vehicle.acceptance_radius_m
    if vehicle.type is VehicleType.FIXED_WING:
        reach += vehicle.loiter_radius_m
    d = np.hypot(track[:, 1] - gx, track[:, 2] - gy)
    hit = np.nonzero(d <= reach)[0]
    return (True, int(hit[0])) if len(hit) else (False, len(track) - 1)


def fly_world(sc: Scenario, world: World, factory: ControllerFactory, *,
              dt_s: float = 0.1, telemetry_period_s: float = 0.2,
              sense_period_s: float = 0.2, post_s: float = 60.0,
              max_time_s: float | None = None) -> FlightOutcome:
    """Fly ``world`` under scenario ``sc`` with a controller from ``factory``."""
    cpu0 = time.process_time()
    vehicle = sc.vehicle()
    frame = frame_for_world(world)
    # a range sensor's controller is not told the unknown obstacles, not even their labels
    known = replace(world, unknown_obstacles=()) if sc.range_sensing else world
    inputs = FlightInputs(world=known, vehicle=vehicle, flavour=companion_flavour(sc.flavour),
                          frame=frame, home=HomeLocation(frame.lat0_deg, frame.lon0_deg,
                                                         frame.alt0_m),
                          start_m=world.start_m)
    ctrl = factory(inputs)
    sh = _Shell(sc, ctrl, world, vehicle, dt_s=dt_s, telemetry_period_s=telemetry_period_s,
                sense_period_s=sense_period_s)
    opt = optimum_m(world)
    straight = math.dist(world.start_m, world.goal_m)
    limit = max_time_s if max_time_s is not None else (
        2.0 * (opt if math.isfinite(opt) else 1.5 * straight) / vehicle.cruise_speed_mps + 180.0)
    # what is in range of the start is known before the first plan
    at_start = sh.sensor.sense(world.start_m)
    hook = getattr(ctrl, "sense_at_start", None)
    if at_start and hook is not None:
        hook(at_start)
    elif at_start:
        sh.deliver(fe.ObstaclesSensed(time_s=sh.wall(), obstacles=at_start))
    sh.execute(ctrl.start(time_s=sh.wall()))
    sh._note_state()
    v = sh.v
    next_tel = next_sense = next_tick = next_traffic = 0.0
    end_at: float | None = None
    while True:
        t = v.t_s
        if sh.finished is not None and end_at is None:
            end_at = t + post_s
        if (end_at is not None and t >= end_at) or t >= limit:
            break
        sh.q.run_until(t)
        if t >= next_tick:
            next_tick = t + 0.2 * sc.speedup
            sh.deliver(fe.Tick(time_s=sh.wall()))
        if sh.launched:
            if t >= next_tel:
                next_tel = t + telemetry_period_s
                sh.telemetry()
            if t >= next_sense:
                next_sense = t + sense_period_s
                sh.sense()
            if sc.traffic and t >= next_traffic:
                next_traffic = t + TRAFFIC_PERIOD_S
                sh.traffic()
        # before the launch the vehicle sits on the ground, disarmed: time passes all the same
        v.step()
        sh.notices()
    sh._note_state()
    track = v.track_m()
    reached, k = _goal_reached(world, vehicle, track) if len(track) else (False, 0)
    xy = track[:, 1:3]
    flown = float(np.hypot(*np.diff(xy[: k + 1], axis=0).T).sum()) if len(xy) > 1 else 0.0
    if reached:  # on to the goal point itself from where its acceptance circle was met
        flown += math.dist((float(xy[k, 0]), float(xy[k, 1])), world.goal_m)
    fin = sh.finished
    launch = math.nan if sh.launch_s is None else sh.launch_s
    approaches: tuple[Approach, ...] = ()
    if sc.traffic and len(track) and sh.launch_s is not None:
        flight = track - np.array([sh.launch_s, 0.0, 0.0])
        approaches = tuple(closest_approach(a, flight, own_rel_alt_m=vehicle.altitude_m)
                           for a in sc.traffic)
    report = getattr(ctrl, "report", None)
    return FlightOutcome(
        scenario=sc, reached_goal=reached, finish=None if fin is None else fin.reason,
        finish_message="" if fin is None else fin.message,
        clearance=track_clearance(world, xy), flown_m=flown, optimum_m=opt,
        vehicle_time_s=v.t_s, cpu_s=time.process_time() - cpu0, holds=sh.holds,
        uploads=sh.uploads, upload_failures=sh.upload_failures,
        upload_unknown=sh.upload_unknown, set_current_attempts=sh.set_current_attempts,
        resolve_s=tuple(sh.resolve_s), hold_s=tuple(sh.hold_s), states=tuple(sh.states),
        warnings=tuple(sh.warnings), track_m=track, traffic=approaches,
        traffic_holds=int(getattr(report, "traffic_holds", 0)),
        traffic_hold_times_s=tuple((a - launch, b - launch) for a, b in sh.traffic_holds_s),
        launch_s=launch)


def fly_scenario(sc: Scenario, factory: ControllerFactory, **kw: Any) -> FlightOutcome:
    """Draw the scenario's world and fly it."""
    return fly_world(sc, sc.world(), factory, **kw)

