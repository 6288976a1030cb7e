"""``python -m sitl_stub``: command line, logging, signals.

Exit status: 0 after SIGINT/SIGTERM (track and report written), 2 for bad arguments or
configuration (one line on stderr naming the file/field/value, no traceback).
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from types import FrameType

from sitl_stub.dialect import set_signing_key, signing_counts
from sitl_stub.endpoint import parse_url
from sitl_stub.errors import ConfigError, LinkError
from sitl_stub.flavour import Flavour
from sitl_stub.profile import load_profile
from sitl_stub.range_sensor import MAX_RANGE_M, RangeSensorConfig
from sitl_stub.sim import SimConfig, Simulation
from sitl_stub.traffic import AdsbConfig
from sitl_stub.world import load_world

__all__ = ["build_parser", "main"]

log = logging.getLogger(__name__)

DEFAULT_URL = "udpout:127.0.0.1:14540"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (also documents every flag)."""
    p = argparse.ArgumentParser(
        prog="python -m sitl_stub",
        description="Simulated MAVLink 2 autopilot (PX4 or ArduPilot flavour) in a world file.",
    )
    p.add_argument("--world", required=True, type=Path, help="world YAML file")
    p.add_argument(
        "--vehicle",
        type=Path,
        default=None,
        help="vehicle profile YAML (default: the 20 m/s, R_min 200 m fixed wing)",
    )
    p.add_argument(
        "--connect",
        action="append",
        default=None,
        metavar="URL",
        help=f"link, repeatable: udpout:H:P, udpin:H:P, tcpin:H:P, tcp:H:P (default {DEFAULT_URL})",
    )
    p.add_argument(
        "--speedup", type=float, default=1.0, help="simulated seconds per wall second (default 1)"
    )
    p.add_argument(
        "--sysid", type=int, default=1, help="MAVLink system id (default 1; component id is 1)"
    )
    p.add_argument(
        "--flavour",
        "--flavor",
        choices=[f.value for f in Flavour],
        default=Flavour.PX4.value,
        help="autopilot behaviour to imitate (default px4)",
    )
    p.add_argument("--track", type=Path, default=None, help="write the track CSV here on exit")
    p.add_argument(
        "--report",
        type=Path,
        default=None,
        help="write the report JSON here (periodically and on exit)",
    )
    p.add_argument(
        "--report-period-s",
        type=float,
        default=1.0,
        help="wall seconds between report snapshots (0: only on exit / SIGUSR1; default 1)",
    )
    p.add_argument(
        "--warmup-s",
        type=float,
        default=None,
        help="simulated seconds without position / arming (default: px4 2, ardupilot 20)",
    )
    p.add_argument(
        "--boot-s",
        type=float,
        default=None,
        help="simulated seconds of boot, mode changes reverted on ardupilot (default: px4 0, "
        "ardupilot 3; never longer than the warm-up)",
    )
    p.add_argument("--dt-s", type=float, default=0.05, help="simulation time step (default 0.05 s)")
    p.add_argument(
        "--max-protocol-speedup",
        type=float,
        default=10.0,
        help="mission-protocol timers run at most this much faster than wall time (default 10)",
    )
    p.add_argument(
        "--signing-key",
        default=None,
        metavar="HEX",
        help="MAVLink 2 signing key (64 hex digits): sign everything, drop unsigned or "
        "wrongly signed input (counted and logged at exit)",
    )
    p.add_argument(
        "--range-sensor-m",
        type=float,
        default=None,
        metavar="M",
        help=f"simulate a scanning range sensor of this range (at most {MAX_RANGE_M} m) and "
        "publish OBSTACLE_DISTANCE (default: no range sensor)",
    )
    p.add_argument(
        "--range-sensor-hz",
        type=float,
        default=5.0,
        help="range sensor sweeps per simulated second (default 5)",
    )
    p.add_argument(
        "--range-sensor-fov-deg",
        type=float,
        default=360.0,
        help="range sensor field of view, centred on the nose (default 360)",
    )
    p.add_argument(
        "--range-noise-m",
        type=float,
        default=1.0,
        help="standard deviation of the range sensor's noise (default 1 m)",
    )
    p.add_argument(
        "--range-seed", type=int, default=0, help="seed of the range noise (default 0)"
    )
    p.add_argument(
        "--range-frame",
        choices=["north", "body"],
        default="north",
        help="OBSTACLE_DISTANCE sectors from north (MAV_FRAME_GLOBAL, default) or from the "
        "nose (MAV_FRAME_BODY_FRD)",
    )
    p.add_argument(
        "--adsb-rate-hz",
        type=float,
        default=2.0,
        help="ADSB_VEHICLE per traffic aircraft per simulated second, in (0, 10] "
        "(default 2, the 1090ES position rate); traffic comes from the world file",
    )
    p.add_argument(
        "--adsb-noise-m",
        type=float,
        default=3.0,
        help="standard deviation of the traffic's position noise per axis (default 3 m)",
    )
    p.add_argument(
        "--adsb-seed", type=int, default=0, help="seed of the traffic's position noise (default 0)"
    )
    p.add_argument(
        "--log-level",
        default="INFO",
        choices=["DEBUG", "INFO", "WARNING", "ERROR"],
        help="stderr log level (default INFO)",
    )
    return p


def _config(args: argparse.Namespace) -> SimConfig:
    if not args.speedup > 0:
        raise ConfigError(f"--speedup: expected a number > 0, got {args.speedup}")
    if not 0 < args.sysid < 255:
        raise ConfigError(f"--sysid: expected 1..254 (255 is the GCS convention), got {args.sysid}")
    if not 0.001 <= args.dt_s <= 1.0:
        raise ConfigError(f"--dt-s: expected a step in [0.001, 1] s, got {args.dt_s}")
    for name in ("warmup_s", "boot_s"):
        value = getattr(args, name)
        if value is not None and not value >= 0:
            raise ConfigError(f"--{name.replace('_', '-')}: expected a number >= 0, got {value}")
    if not args.max_protocol_speedup > 0:
        raise ConfigError(
            f"--max-protocol-speedup: expected a number > 0, got {args.max_protocol_speedup}"
        )
    if not args.report_period_s >= 0:
        raise ConfigError(f"--report-period-s: expected a number >= 0, got {args.report_period_s}")
    if not 0 < args.adsb_rate_hz <= 10:
        raise ConfigError(f"--adsb-rate-hz: expected a rate in (0, 10] Hz, got {args.adsb_rate_hz}")
    if not args.adsb_noise_m >= 0:
        raise ConfigError(f"--adsb-noise-m: expected a number >= 0, got {args.adsb_noise_m}")
    links = tuple(parse_url(u) for u in (args.connect or [DEFAULT_URL]))
    range_sensor = None
    if args.range_sensor_m is not None:
        if not 0 < args.range_sensor_m <= MAX_RANGE_M:
            raise ConfigError(
                f"--range-sensor-m: expected a range in (0, {MAX_RANGE_M}] m (OBSTACLE_DISTANCE "
                f"carries uint16 cm), got {args.range_sensor_m}"
            )
        if not 0 < args.range_sensor_hz <= 100:
            raise ConfigError(
                f"--range-sensor-hz: expected a rate in (0, 100] Hz, got {args.range_sensor_hz}"
            )
        if not 0 < args.range_sensor_fov_deg <= 360:
            raise ConfigError(
                f"--range-sensor-fov-deg: expected (0, 360] degrees, "
                f"got {args.range_sensor_fov_deg}"
            )
        if not args.range_noise_m >= 0:
            raise ConfigError(f"--range-noise-m: expected a number >= 0, got {args.range_noise_m}")
        range_sensor = RangeSensorConfig(
            range_m=args.range_sensor_m,
            rate_hz=args.range_sensor_hz,
            fov_deg=args.range_sensor_fov_deg,
            noise_m=args.range_noise_m,
            seed=args.range_seed,
            body_frame=args.range_frame == "body",
        )
    return SimConfig(
        world=load_world(args.world),
        profile=load_profile(args.vehicle),
        flavour=Flavour(args.flavour),
        links=links,
        sysid=args.sysid,
        speedup=args.speedup,
        dt_s=args.dt_s,
        warmup_s=args.warmup_s,
        boot_s=args.boot_s,
        max_protocol_speedup=args.max_protocol_speedup,
        track_path=args.track,
        report_path=args.report,
        report_period_s=args.report_period_s,
        range_sensor=range_sensor,
        adsb=AdsbConfig(rate_hz=args.adsb_rate_hz, noise_m=args.adsb_noise_m, seed=args.adsb_seed),
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=args.log_level,
        stream=sys.stderr,
        format="%(asctime)s sitl_stub %(levelname)s %(name)s: %(message)s",
    )
    try:
        if args.signing_key is not None:
            try:
                key = bytes.fromhex(args.signing_key)
            except ValueError:
                key = b""
            if len(key) != 32:
                raise ConfigError("--signing-key: expected 64 hex digits (32 bytes)")
            set_signing_key(key)
        cfg = _config(args)
        sim = Simulation(cfg)
    except (ConfigError, LinkError) as exc:
        print(f"sitl_stub: error: {exc}", file=sys.stderr)
        return 2
    stop = False
    flush = False

    def on_stop(signum: int, _frame: FrameType | None) -> None:
        nonlocal stop
        log.info("signal %d: stopping", signum)
        stop = True

    def on_flush(_signum: int, _frame: FrameType | None) -> None:
        nonlocal flush
        flush = True

    def take_flush() -> bool:
        nonlocal flush
        wanted, flush = flush, False
        return wanted

    signal.signal(signal.SIGINT, on_stop)
    signal.signal(signal.SIGTERM, on_stop)
    signal.signal(signal.SIGUSR1, on_flush)
    sim.run(lambda: stop, take_flush)
    log.info("stopped at t=%.1f s; outputs written", sim.t_s)
    for sep in sim.recorder.traffic_separations():
        if sep.at_t_s is None:
            log.info("traffic %06X %s: never met (the vehicle was not armed and airborne)",
                     sep.icao, sep.callsign or "-")
        else:
            log.info("traffic %06X %s: closest %.1f m horizontally at t=%.1f s (traffic %.1f s), "
                     "%+.1f m vertically", sep.icao, sep.callsign or "-", sep.min_separation_m,
                     sep.at_t_s, sep.at_traffic_t_s, sep.vertical_m)
    if args.signing_key is not None:
        unsigned, badsig = signing_counts()
        log.warning(
            "signing: %d unsigned frames rejected, %d with a bad signature", unsigned, badsig
        )
    return 0
