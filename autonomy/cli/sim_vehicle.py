"""``wildlive sim vehicle``: run the simulated multicopter standalone for QGroundControl or a MAVSDK program."""

from __future__ import annotations

import argparse
import time
from collections.abc import Iterable
from typing import TYPE_CHECKING

from perception.configuration import ConfigError

from autonomy.cli.errors import CliError
from autonomy.telemetry import open_telemetry
from autonomy.types import GimbalFrame, VehicleState

if TYPE_CHECKING:
    from sim.vehicle import Playback

_STATUS_EVERY_S = 5.0


def _home(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    try:
        lat, lon, alt = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--home must be LAT,LON,ALT (degrees, degrees, metres AMSL), got {text!r}")
    return lat, lon, alt


def playback_from_states(states: Iterable[VehicleState]) -> Playback:
    """A recording's states with a valid position and attitude, the last one at each time, as a vehicle playback."""
    from sim.vehicle import Playback, PlaybackSample

    samples: dict[float, PlaybackSample] = {}
    for state in states:
        if state.position_valid and state.attitude_valid:
            gimbal = _earth_gimbal(state)
            samples[state.time_s] = PlaybackSample(
                state.time_s,
                state.lat_deg,
                state.lon_deg,
                state.alt_amsl_m,
                state.alt_rel_m,
                tuple(state.vel_ned_mps),
                state.roll_deg,
                state.pitch_deg,
                state.yaw_deg,
                *gimbal,
            )
    if not samples:
        raise ValueError("the recording has no state with a valid position and attitude")
    return Playback(samples[time_s] for time_s in sorted(samples))


def _earth_gimbal(state: VehicleState) -> tuple[float | None, float | None]:
    """The recorded gimbal's pitch and yaw from north, which the vehicle then reports; none without one."""
    if not state.gimbal_valid:
        return None, None
    yaw = state.gimbal_yaw_deg + (state.yaw_deg if state.gimbal_frame is GimbalFrame.VEHICLE else 0.0)
    return state.gimbal_pitch_deg, (yaw + 180.0) % 360.0 - 180.0


def _playback(spec: str) -> Playback:
    try:
        telemetry = open_telemetry(spec)
    except ConfigError as exc:
        raise CliError(str(exc)) from None
    if telemetry.start_s is None:
        raise CliError(
            f"--playback {spec}: a recording is needed (a .tlog, a .ulg or a scene's telemetry.jsonl), "
            "not synthetic telemetry"
        )
    try:
        return playback_from_states(telemetry.source.states)
    except ValueError as exc:
        raise CliError(f"--playback {spec}: {exc}") from None


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "vehicle",
        help="run the simulated MAVLink multicopter",
        description="A MAVLink 2 multicopter that sends to --target as PX4 SITL does; "
        "connect MAVSDK with udpin://HOST:PORT or QGroundControl on that port.",
    )
    parser.add_argument("--autopilot", choices=["px4", "ardupilot"], default="px4", help="autopilot flavour")
    parser.add_argument(
        "--target",
        help="where the client listens (udp://HOST:PORT; default udp://127.0.0.1:14540, where PX4 SITL sends)",
    )
    parser.add_argument(
        "--home",
        type=_home,
        default=None,
        metavar="LAT,LON,ALT",
        help="home position, degrees and metres AMSL; write --home=LAT,... when LAT is negative "
        "(default: the synthetic world's origin, or the ground under a playback's start)",
    )
    parser.add_argument(
        "--playback",
        metavar="SPEC",
        help="fly a recorded trajectory instead of the physics: a .tlog, a .ulg, or a rendered scene's "
        "telemetry.jsonl or its folder; commands are answered but move nothing",
    )
    parser.add_argument("--gimbal", action="store_true", help="add a gimbal manager, gimbal and camera")
    parser.add_argument("--speedup", type=float, default=1.0, help="simulated seconds per wall-clock second")
    parser.add_argument(
        "--duration", type=float, default=0.0, help="stop after this many wall-clock seconds (0: run until Ctrl-C)"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # The simulator is imported only when this command runs, not for `wildlive run`.
    from sim.vehicle import DEFAULT_TARGET, SimVehicle

    target = args.target or DEFAULT_TARGET
    if args.duration < 0:
        raise CliError(f"--duration must be >= 0, got {args.duration}")
    if args.playback is not None and args.home is not None:
        raise CliError("--home and --playback exclude each other: a playback's home is the ground under its start")
    playback = _playback(args.playback) if args.playback is not None else None
    try:
        vehicle = SimVehicle(
            flavour=args.autopilot,
            target=target,
            home=args.home,
            gimbal=args.gimbal,
            speedup=args.speedup,
            playback=playback,
        )
    except ValueError as exc:
        raise CliError(str(exc)) from None
    lat, lon, alt = vehicle.home
    print(
        f"sim vehicle: {args.autopilot} at {lat:.6f}, {lon:.6f}, {alt:.1f} m AMSL, sending to {target} "
        f"from UDP port {vehicle.local_port}"
        + (" with gimbal and camera" if args.gimbal else "")
        + (f", flying {len(playback)} recorded poses ({playback.end_s - playback.start_s:.1f} s)" if playback else ""),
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
