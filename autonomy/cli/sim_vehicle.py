"""``wildlive sim vehicle``: run the simulated multicopter standalone for QGroundControl or a MAVSDK program."""

from __future__ import annotations

import argparse
import time

from autonomy.cli.errors import CliError
from sim.vehicle import DEFAULT_HOME, DEFAULT_TARGET, SimVehicle

_STATUS_EVERY_S = 5.0


def _home(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    try:
        lat, lon, alt = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--home must be LAT,LON,ALT (degrees, degrees, metres AMSL), got {text!r}")
    return lat, lon, alt


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "vehicle",
        help="run the simulated MAVLink multicopter",
        description="A MAVLink 2 multicopter that sends to --target as PX4 SITL does; "
        "connect MAVSDK with udpin://HOST:PORT or QGroundControl on that port.",
    )
    parser.add_argument("--autopilot", choices=["px4", "ardupilot"], default="px4", help="autopilot flavour")
    parser.add_argument("--target", default=DEFAULT_TARGET, help="where the client listens (udp://HOST:PORT)")
    parser.add_argument(
        "--home", type=_home, default=DEFAULT_HOME, metavar="LAT,LON,ALT",
        help="home position, degrees and metres AMSL; write --home=LAT,... when LAT is negative "
        "(default: the synthetic world's origin)",
    )
    parser.add_argument("--gimbal", action="store_true", help="add a gimbal manager, gimbal and camera")
    parser.add_argument("--speedup", type=float, default=1.0, help="simulated seconds per wall-clock second")
    parser.add_argument("--duration", type=float, default=0.0, help="stop after this many wall-clock seconds (0: run until Ctrl-C)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.duration < 0:
        raise CliError(f"--duration must be >= 0, got {args.duration}")
    try:
        vehicle = SimVehicle(
            flavour=args.autopilot, target=args.target, home=args.home, gimbal=args.gimbal, speedup=args.speedup
        )
    except ValueError as exc:
        raise CliError(str(exc)) from None
    lat, lon, alt = vehicle.home
    print(
        f"sim vehicle: {args.autopilot} at {lat:.6f}, {lon:.6f}, {alt:.1f} m AMSL, sending to {args.target} "
        f"from UDP port {vehicle.local_port}" + (" with gimbal and camera" if args.gimbal else ""),
        flush=True,
    )
    vehicle.start()
    started = time.monotonic()
    try:
        while args.duration == 0 or time.monotonic() - started < args.duration:
            time.sleep(min(_STATUS_EVERY_S, args.duration or _STATUS_EVERY_S))
            truth = vehicle.truth()
            print(
                f"t={truth.time_s:7.1f} s  {truth.mode:<9} {'ARMED' if truth.armed else 'disarmed':<8} "
                f"alt {truth.alt_agl:6.1f} m  battery {truth.battery_pct:5.1f}%",
                flush=True,
            )
    finally:
        vehicle.stop()
    return 0
