"""``companion fly``: plan, upload, arm, take off and fly to the goal, replanning in flight.

``companion fly WORLD.yaml --connect URL [--vehicle V] [--track F] [--plot F.png]``

The world's ``obstacles`` are known from the start; its ``unknown_obstacles`` are revealed by
the simulated sensor (:mod:`companion.sensor`) when their outline comes within the
profile's ``sensor_range_m`` of the position the vehicle reports. With ``--sensor range``
the world's ``unknown_obstacles`` are not read: obstacles come from the vehicle's range
sensor (OBSTACLE_DISTANCE, :mod:`companion.range_sensor`), whose first sweep is checked
before anything is uploaded (readable, and reaching at least ``sensor_range_m``).
The flight loop and its policies (replan flow per autopilot, heading, link loss) are described in
:mod:`companion.replan`. A live progress line shows position, distance to go and replans;
each replan is logged with its trigger, planning time and the time until the vehicle
acknowledged the new mission. ``--track`` writes the reported track, the routes and the
replans as JSON; ``--plot`` draws them over the world.

ADS-B traffic the vehicle forwards (ADSB_VEHICLE) is always listened to: every aircraft
within the profile's ``traffic_band_m`` of our altitude is kept
``traffic_protection_m`` from, over ``traffic_horizon_s`` of prediction, by stepping aside
and holding until it has passed (:mod:`companion.traffic_guard`, docs/traffic.md).

The summary ends with the companion's own verdict: its reported track judged against every
obstacle it knows (the world's known ones and every sensed one), real outline and inflated
(:mod:`mission.track_check`), naming the closest. Exit code 0 when the goal was reached
clear of every obstacle; **8 when the track entered any obstacle** (whatever else happened);
**9 when an aircraft came closer than the protection radius** (its reports against ours,
:mod:`companion.traffic_report`); 130 when interrupted (the companion commands a clear hold
first and says what the vehicle is doing); otherwise the
:class:`companion.exit_codes.ExitCode` of why the flight ended (:func:`_ended`): 7 the goal
not reached (the pilot's or a failsafe's mode change, ``--timeout``), 5 the link gone, 6 the
vehicle refused the mission, arming or the start, 3 no route.
"""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import Any

from companion import messages as m
from companion.config import load_vehicle, load_world
from companion.errors import (
    CompanionError,
    ConfigError,
    FlightNotCompleted,
    OutputError,
    VehicleRefused,
)
from companion.exit_codes import ExitCode
from companion.flight_events import FinishReason
from companion.flight_record import FlightReport
from companion.frames import LocalFrame
from companion.link import Link
from companion.link_args import add_link_arguments, link_config, wait_for_vehicle
from companion.mission_items import Finish
from companion.outputs import check_output
from companion.range_sensor import Pose, RangeSensor, check_sensor_range, scan_from_message
from companion.replan import Flight, FlightEnded, FlyOptions, Strategy
from companion.sensor import Sensor, SimulatedSensor
from companion.traffic_report import separation_lost, traffic_json, traffic_lines
from companion.upload_cmd import DEFAULT_ORIGIN
from mission.detg_tg import FLIGHT_DETOUR_LIMIT
from mission.errors import ConstraintViolation, MissionError, NoPathError
from mission.range_map import DEFAULT_PAD_M, RangeMapConfig
from mission.vehicle import DEFAULT_VEHICLE, VehicleProfile
from mission.world import World

__all__ = ["EXIT_INTERRUPTED", "EXIT_OBSTACLE_ENTERED", "HELP", "NAME", "add_arguments",
           "report_json", "run", "verdict_lines"]

#: exit codes of ``fly`` (kept for callers of this module; see companion.exit_codes)
EXIT_OBSTACLE_ENTERED = int(ExitCode.OBSTACLE_ENTERED)
EXIT_INTERRUPTED = int(ExitCode.INTERRUPTED)

NAME = "fly"
HELP = "fly a world: plan, upload, arm, take off, replan around sensed obstacles (DETG-TG)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options."""
    parser.add_argument("world", type=Path, help="world YAML (unknown_obstacles are sensed)")
    add_link_arguments(parser)
    parser.add_argument("--vehicle", type=Path, metavar="V",
                        help="vehicle profile YAML (default: the fixed-wing profile); "
                             "sensor_range_m is R, leg_limit_m is l")
    parser.add_argument("--track", type=Path, metavar="F",
                        help="write the reported track, routes and replans as JSON")
    parser.add_argument("--plot", type=Path, metavar="F.png",
                        help="save a picture of the flight over the world")
    parser.add_argument("--strategy", choices=[s.value for s in Strategy],
                        default=Strategy.AUTO.value,
                        help="popup: fly the SETG-TG route and replan conflicting sub-paths; "
                             "unknown: Algorithm 2 legs of at most l; auto (default): unknown "
                             "when the world has no known obstacles")
    parser.add_argument("--finish", choices=[f.value for f in Finish if f is not Finish.NONE],
                        help="at the goal: loiter (fixed-wing default) or land (multirotor "
                             "default), or rtl")
    parser.add_argument("--timeout", type=float, metavar="S",
                        help="give up when the goal is not reached within S seconds")
    parser.add_argument("--ready-timeout", type=float, default=60.0, metavar="S",
                        help="seconds to wait for a ready vehicle (default 60)")
    parser.add_argument("--link-loss", type=float, default=3.0, metavar="S",
                        help="seconds without a position before the link counts as lost "
                             "(default 3)")
    parser.add_argument("--give-up", type=float, default=60.0, metavar="S",
                        help="seconds of lost link before the command stops (default 60)")
    parser.add_argument("--detour-limit", type=float, default=FLIGHT_DETOUR_LIMIT, metavar="X",
                        help="replace a replanned SETG-TG sub-path longer than X times the "
                             "complete planner's optimum by the optimum (0: never; default "
                             f"{FLIGHT_DETOUR_LIMIT:g})")
    parser.add_argument("--sensor", choices=["simulated", "range"], default="simulated",
                        help="simulated (default): the world's unknown_obstacles, revealed "
                             "within sensor_range_m; range: the vehicle's OBSTACLE_DISTANCE "
                             "sweeps (the world's unknown_obstacles are not read)")
    parser.add_argument("--range-pad-m", type=float, default=DEFAULT_PAD_M, metavar="M",
                        help="with --sensor range: the radius each return stands for (range "
                             f"noise, room for growth; default {DEFAULT_PAD_M:g})")
    parser.add_argument("--no-verify-replans", action="store_true",
                        help="skip the read-back of each replanned mission")
    parser.add_argument("--quiet", action="store_true", help="no progress line")


class _Progress:
    """The live line on a terminal (carriage return), periodic lines otherwise."""

    def __init__(self, *, tty: bool, period_s: float = 5.0) -> None:
        self.tty = tty
        self.period_s = period_s
        self._last = -math.inf
        self._open = False

    def __call__(self, text: str) -> None:
        import time

        if text.startswith("\r"):
            if self.tty:
                sys.stdout.write(text)
                self._open = True
            else:
                now = time.monotonic()
                if now - self._last < self.period_s:
                    return
                self._last = now
                sys.stdout.write(text[1:] + "\n")
        else:
            body = text.lstrip("\n")
            if self._open:
                sys.stdout.write("\n")
                self._open = False
            sys.stdout.write(body + "\n")
        sys.stdout.flush()


def report_json(world: World, report: FlightReport,
                vehicle: VehicleProfile | None = None) -> dict[str, Any]:
    """The ``--track`` file's content (local metres; times in seconds; ADS-B traffic judged
    by ``vehicle``'s protection radius, the default profile's when None)."""

    def num(x: float) -> float | None:
        return None if not math.isfinite(x) else round(x, 3)

    verdict = report.verdict
    return {
        "world": world.name,
        "flavour": report.flavour,
        "strategy": report.strategy,
        "reached_goal": report.reached_goal,
        "finish_reason": None if report.finish_reason is None else report.finish_reason.value,
        "message": report.message,
        "wall_s": num(report.wall_s),
        "time_scale": num(report.time_scale),
        "flown_m": num(report.flown_m),
        "closest_goal_m": num(report.closest_goal_m),
        "link_losses": report.link_losses,
        "mode_recoveries": report.mode_recoveries,
        "set_current_retries": report.set_current_retries,
        "sensed": report.sensed,
        "sensed_ellipses": [
            {"label": label, "center_m": [num(e.cx_m), num(e.cy_m)], "a_m": num(e.a_m),
             "b_m": num(e.b_m), "theta_deg": num(math.degrees(e.theta_rad))}
            for label, e in report.sensed_real],
        "never_sensed": report.unsensed,
        "entered": list(report.entered),
        "clearance": [] if verdict is None else [
            {"label": o.label, "real_m": num(o.real_m), "inflated_m": num(o.inflated_m),
             "entered": o.entered, "entered_margin": o.entered_margin,
             "depth_m": num(o.depth_m)}
            for o in verdict.obstacles],
        "initial_route_m": [[round(x, 3), round(y, 3)] for x, y in report.initial_route_m],
        "routes_m": [[[round(x, 3), round(y, 3)] for x, y in r] for r in report.routes_m],
        "replans": [
            {"index": r.index, "t_s": num(r.t_s), "vehicle_time_s": num(r.boot_s),
             "reason": r.reason.value, "trigger": list(r.trigger),
             "position_m": [round(r.position_m[0], 3), round(r.position_m[1], 3)],
             "plan_ms": num(r.plan_ms), "ack_ms": num(r.ack_ms),
             "current_ms": num(r.current_ms), "verify_ms": num(r.verify_ms),
             "planner": r.planner, "note": r.note, "items": r.items,
             "first_seq": r.first_seq, "ok": r.ok, "message": r.message,
             "attempt": r.attempt}
            for r in report.replans
        ],
        "holds": [
            {"t_s": num(h.t_s), "vehicle_time_s": num(h.boot_s),
             "position_m": [round(h.position_m[0], 3), round(h.position_m[1], 3)],
             "center_m": [round(h.center_m[0], 3), round(h.center_m[1], 3)],
             "radius_m": num(h.radius_m), "reason": h.reason, "conflict_m": num(h.conflict_m),
             "budget_m": num(h.budget_m), "accepted": h.accepted, "ack_ms": num(h.ack_ms)}
            for h in report.holds
        ],
        "track": [[num(p.t_s), num(p.boot_s), round(p.x_m, 2), round(p.y_m, 2),
                   round(p.rel_alt_m, 2), p.seq] for p in report.track],
        "track_columns": ["t_s", "vehicle_time_s", "x_m", "y_m", "rel_alt_m", "seq"],
        "traffic": traffic_json(report, vehicle or DEFAULT_VEHICLE),
    }


def verdict_lines(report: FlightReport) -> list[str]:
    """The companion's own verdict on its reported track (every obstacle it knows)."""
    verdict = report.verdict
    if verdict is None or verdict.closest is None:
        return ["verdict: no obstacle known to judge the track against"]
    if not report.track:
        if report.finish_reason is FinishReason.LAUNCH_FAILED:
            return ["verdict: the vehicle never launched: nothing to judge"]
        return ["verdict: no position reported after the launch: nothing to judge"]
    c, ci = verdict.closest, verdict.closest_inflated
    assert ci is not None
    lines = [f"verdict (companion, reported track vs {len(verdict.obstacles)} known and sensed "
             f"obstacles): minimum clearance {c.real_m:.1f} m to the real outline of "
             f"{c.label}, {ci.inflated_m:.1f} m to the inflated outline of {ci.label}"]
    if verdict.entered:
        deep = {o.label: o.depth_m for o in verdict.obstacles}
        lines.append("verdict: OBSTACLE ENTERED: the track entered " + ", ".join(
            f"{label} ({deep[label]:.1f} m deep at the reported positions)"
            for label in verdict.entered))
    elif verdict.entered_margin:
        lines.append(f"verdict: the track entered the safety margin (r_safe) of "
                     f"{', '.join(verdict.entered_margin)}, not the obstacle")
    else:
        lines.append("verdict: no obstacle or safety margin entered")
    return lines


def _summary(report: FlightReport) -> list[str]:
    ok = [r for r in report.replans if r.ok]
    conflicts = [r for r in ok if r.reason.value in ("conflict", "hold", "transition")]
    lines = [
        f"flight: {'goal reached' if report.reached_goal else 'goal NOT reached'}, "
        f"{report.flown_m / 1000:.2f} km flown in {report.wall_s:.1f} s wall "
        f"(vehicle time x{report.time_scale:.1f}), {len(conflicts)} pop-up replans, "
        f"{len(ok) - len(conflicts)} leg extensions, {len(report.replans) - len(ok)} failed "
        f"attempts (each retried), {len(report.holds)} holds, {report.link_losses} link "
        f"losses; closest approach to the goal "
        + (f"{report.closest_goal_m:.0f} m" if math.isfinite(report.closest_goal_m) else "-"),
        f"sensed: {len(report.sensed)} obstacles; never sensed: {len(report.unsensed)}",
    ]
    if ok:
        plan = sorted(r.plan_ms for r in ok)
        ack = sorted(r.ack_ms for r in ok)
        cur = sorted(r.current_ms for r in ok if math.isfinite(r.current_ms))
        lines.append(f"replan latency: plan median {plan[len(plan) // 2]:.1f} ms max "
                     f"{plan[-1]:.1f} ms; MISSION_ACK median {ack[len(ack) // 2]:.0f} ms max "
                     f"{ack[-1]:.0f} ms"
                     + (f"; current item confirmed median {cur[len(cur) // 2]:.0f} ms max "
                        f"{cur[-1]:.0f} ms" if cur else ""))
    return lines + verdict_lines(report)


def _ended(error: CompanionError) -> CompanionError | MissionError:
    """The error a flight ended with, as the type whose exit code says why (cli.main maps
    types to codes): a flight that ended by its reason becomes FlightNotCompleted (7),
    VehicleRefused (6), NoPathError (3) or ConstraintViolation (4: no route within the
    range, as for ``plan``); a lost link stays a LinkError (5)."""
    if not isinstance(error, FlightEnded):
        return error
    reason = error.reason
    if reason in (FinishReason.PILOT_TOOK_OVER, FinishReason.TIMEOUT):
        return FlightNotCompleted(str(error))
    if reason in (FinishReason.UPLOAD_FAILED, FinishReason.LAUNCH_FAILED):
        return VehicleRefused(str(error))
    if reason is FinishReason.NO_ROUTE:
        return NoPathError(str(error))  # exit 3, as for ``plan``
    if reason is FinishReason.OVER_RANGE:
        return ConstraintViolation(str(error))  # exit 4, as for ``plan``
    return error


async def _fly(args: argparse.Namespace) -> int:
    for option, path in (("--track", args.track), ("--plot", args.plot)):
        if path is not None:
            check_output(path, option)
    world = load_world(args.world)
    vehicle = load_vehicle(args.vehicle)
    frame = LocalFrame.from_origin(world.origin or DEFAULT_ORIGIN)
    sensor: Sensor
    if args.sensor == "range":
        if not (math.isfinite(args.range_pad_m) and args.range_pad_m > 0):
            raise ConfigError(f"--range-pad-m: expected a number of metres > 0, "
                              f"got {args.range_pad_m}")
        world = dataclasses.replace(world, unknown_obstacles=())
        sensor = RangeSensor(frame, range_m=vehicle.sensor_range_m, config=RangeMapConfig(
            r_safe_m=world.r_safe_m, pad_m=args.range_pad_m),
            known=[o.ellipse for o in world.obstacles])
    else:
        sensor = SimulatedSensor(world, vehicle.sensor_range_m)
    options = FlyOptions(strategy=Strategy(args.strategy),
                         finish=Finish(args.finish) if args.finish else None,
                         ready_timeout_s=args.ready_timeout, link_loss_s=args.link_loss,
                         give_up_s=args.give_up, timeout_s=args.timeout,
                         verify_replans=not args.no_verify_replans,
                         detour_limit=args.detour_limit if args.detour_limit > 0 else None)
    progress = None if args.quiet else _Progress(tty=sys.stdout.isatty())
    config = link_config(args, NAME)
    report: FlightReport | None = None
    error: CompanionError | None = None
    try:
        async with await Link.open(config) as link:
            info = await wait_for_vehicle(link, args)
            if isinstance(sensor, RangeSensor):
                await _check_range_sensor(link, vehicle.sensor_range_m, args.ready_timeout)
            sys.stdout.write(f"vehicle {info.system_id}/{info.component_id}: "
                             f"{info.flavour.value} on {link.url}; world {world.name}, "
                             f"{len(world.obstacles)} known and {len(world.unknown_obstacles)} "
                             f"unknown obstacles\n")
            sys.stdout.flush()
            flight = Flight(link, world, vehicle, sensor, frame, options, progress)
            try:
                report = await flight.run()
            except CompanionError as exc:
                error = exc
            finally:
                report = flight.report
    finally:
        if report is not None:
            for line in _summary(report) + traffic_lines(report, vehicle):
                sys.stdout.write(line + "\n")
            if args.track is not None:
                try:
                    args.track.write_text(json.dumps(report_json(world, report, vehicle),
                                                     indent=1))
                except OSError as exc:
                    raise OutputError(f"--track {args.track}: cannot write "
                                      f"({exc.strerror or exc})") from exc
                sys.stdout.write(f"track: {args.track}\n")
            if args.plot is not None:
                from companion.fly_plot import plot_flight

                drawn = plot_flight(world, report, args.plot, vehicle=vehicle)
                sys.stdout.write(f"plot: {drawn}\n")
            sys.stdout.flush()
    if report is not None and report.entered:
        if error is not None:
            sys.stderr.write(f"error: {error}\n")
        return EXIT_OBSTACLE_ENTERED
    if report is not None and separation_lost(report, vehicle):
        if error is not None:
            sys.stderr.write(f"error: {error}\n")
        return ExitCode.SEPARATION_LOST
    if error is not None:
        raise _ended(error) from error
    if report is not None and report.finish_reason is FinishReason.INTERRUPTED:
        return EXIT_INTERRUPTED
    if report is not None and report.reached_goal:
        return ExitCode.OK
    return ExitCode.NOT_REACHED


async def _check_range_sensor(link: Link, sensor_range_m: float, timeout_s: float) -> None:
    """The first OBSTACLE_DISTANCE: readable, and reaching as far as the planner assumes."""
    packet = await link.recv(m.ObstacleDistance, timeout_s=timeout_s,
                             what="OBSTACLE_DISTANCE from the range sensor (--sensor range)",
                             source=(link.vehicle_source()[0], None))
    msg = packet.message
    assert isinstance(msg, m.ObstacleDistance)
    scan_from_message(msg, Pose(0.0, (0.0, 0.0), 0.0))
    check_sensor_range(msg, sensor_range_m)


def run(args: argparse.Namespace) -> int:
    """Entry point for the CLI registry."""
    return asyncio.run(_fly(args))
