"""SimVehicle: the flight controller, its MAVLink endpoint and a fixed-step clock, in one thread."""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from dataclasses import asdict, dataclass

from pymavlink.dialects.v20 import common as mavlink

from perception.camera import CameraConfig
from sim.vehicle.autopilot import FlightController
from sim.vehicle.flavours import VehicleFlavour, flavour_spec
from sim.vehicle.gimbal import Gimbal
from sim.vehicle.link import MavlinkLink, UdpTarget
from sim.vehicle.params import ParamStore
from sim.vehicle.playback import Playback, PlaybackModel
from sim.vehicle.protocol import SYSTEM_ID, VehicleEndpoint

log = logging.getLogger(__name__)

DEFAULT_HOME = (0.02, 36.90, 1780.0)  # the synthetic world's origin
DEFAULT_TARGET = "udp://127.0.0.1:14540"
_MAX_LAG_S = 0.5  # beyond this the clock stops catching up and restarts from now
# about 1 kB each: tens of minutes of 20 Hz setpoints and gimbal streams, bounded for a vehicle left running
_COMMANDS_KEPT = 50_000
_SETPOINT_MESSAGES = ("SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT")
_GIMBAL_MESSAGES = ("GIMBAL_MANAGER_SET_ATTITUDE", "GIMBAL_MANAGER_SET_PITCHYAW")
_GIMBAL_COMMANDS = (
    mavlink.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW,
    mavlink.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE,
    mavlink.MAV_CMD_DO_SET_ROI_LOCATION,
    mavlink.MAV_CMD_DO_SET_ROI_NONE,
)
_MODE_COMMANDS = (
    mavlink.MAV_CMD_DO_SET_MODE,
    mavlink.MAV_CMD_COMPONENT_ARM_DISARM,
    mavlink.MAV_CMD_NAV_TAKEOFF,
    mavlink.MAV_CMD_NAV_LAND,
    mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH,
)


@dataclass(frozen=True)
class VehicleTruth:
    """The vehicle's true pose. Degrees, metres; gimbal angles in the earth frame (yaw from north)."""

    time_s: float
    lat: float
    lon: float
    alt_amsl: float
    alt_agl: float
    vel_ned: tuple[float, float, float]
    roll: float
    pitch: float
    yaw: float
    gimbal_roll: float
    gimbal_pitch: float
    gimbal_yaw: float
    armed: bool
    mode: str
    battery_pct: float

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


@dataclass(frozen=True)
class ReceivedCommand:
    """A command addressed to the vehicle and the simulated time (``truth().time_s``) it was handled at.

    ``kind`` is "setpoint", "gimbal" or "mode", as the app's commands.jsonl
    names them. The message is what arrived, retransmissions included (a
    repeated COMMAND_LONG has a higher ``confirmation``); MAVSDK itself
    repeats the last offboard setpoint and a streamed gimbal attitude.
    """

    time_s: float
    kind: str
    message: mavlink.MAVLink_message


def command_kind(message: mavlink.MAVLink_message) -> str | None:
    """ "setpoint", "gimbal" or "mode" for the messages that command the vehicle; None for the rest."""
    kind = message.get_type()
    if kind in _SETPOINT_MESSAGES:
        return "setpoint"
    if kind in _GIMBAL_MESSAGES:
        return "gimbal"
    if kind == "SET_MODE":
        return "mode"
    if kind in ("COMMAND_LONG", "COMMAND_INT"):
        if message.command in _GIMBAL_COMMANDS:
            return "gimbal"
        if message.command in _MODE_COMMANDS:
            return "mode"
    return None


class SimVehicle:
    """A MAVLink 2 multicopter that sends to ``target`` and listens for replies on the same socket.

    Physics advance in fixed steps of 1/step_hz simulated seconds, so a run is
    deterministic for a given input sequence. ``speedup`` only sets how fast
    simulated time passes against the wall clock.

    With a ``playback`` the vehicle flies the recording instead of its physics:
    everything it reports of its pose comes from the playback at recording time
    ``playback_start_s`` (default: the first sample's) plus the simulated time,
    and home is the ground under the first sample. Commands are handled as
    ever (modes, arming, offboard and its loss failsafe, gimbal, params) but
    move nothing. While the recording is airborne (more than 1 m above home)
    the vehicle is armed; it arms itself into the hold mode when the recording
    is in the air and it is not, as when it starts in flight.
    """

    def __init__(
        self,
        flavour: VehicleFlavour | str = VehicleFlavour.PX4,
        target: str = DEFAULT_TARGET,
        home: tuple[float, float, float] | None = None,
        gimbal: bool = True,
        speedup: float = 1.0,
        step_hz: float = 50.0,
        camera: CameraConfig | None = None,
        signing_key: bytes | None = None,
        gps_fix: bool = True,
        playback: Playback | None = None,
        playback_start_s: float | None = None,
    ) -> None:
        if playback is None and playback_start_s is not None:
            raise ValueError("playback_start_s needs a playback")
        if playback is not None and home is not None:
            raise ValueError("a playback sets home (the ground under its first sample); give one or the other")
        if playback is not None:
            home = playback.home
        elif home is None:
            home = DEFAULT_HOME
        lat, lon, alt = home
        if not (-90 <= lat <= 90 and -180 <= lon <= 180 and -500 <= alt <= 9000):
            raise ValueError(f"home must be lat, lon, alt AMSL in range, got {home}")
        if not 0.1 <= speedup <= 50:
            raise ValueError(f"speedup must be within 0.1..50, got {speedup}")
        if not 10 <= step_hz <= 1000:
            raise ValueError(f"step_hz must be within 10..1000, got {step_hz}")
        self.spec = flavour_spec(flavour)
        self.home = (float(lat), float(lon), float(alt))
        self.speedup = float(speedup)
        self.step_s = 1.0 / step_hz
        self.params = ParamStore(self.spec)
        gimbal_device = Gimbal(self.params["SIM_GMB_SLEW"]) if gimbal else None
        self.playback_start_s: float | None = None
        model = None
        if playback is not None:
            self.playback_start_s = playback.start_s if playback_start_s is None else float(playback_start_s)
            model = PlaybackModel(playback, self.home, self.playback_start_s)
        self.controller = FlightController(self.spec, self.params, gimbal_device, model)
        self.camera = (camera or CameraConfig()) if gimbal else None
        self._link = MavlinkLink(UdpTarget.parse(target), SYSTEM_ID, signing_key)
        self._endpoint = VehicleEndpoint(self.controller, self._link, self.home, self.camera)
        self._endpoint.factory.gps_fix = gps_fix
        self._lock = threading.Lock()
        self._commands: deque[ReceivedCommand] = deque(maxlen=_COMMANDS_KEPT)
        self._commands_total = 0
        self._truth = self._snapshot()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def flavour(self) -> VehicleFlavour:
        return self.spec.flavour

    @property
    def local_port(self) -> int:
        """The UDP port the vehicle sends from and listens on."""
        return self._link.local_port

    def start(self) -> "SimVehicle":
        if self._thread is not None:
            raise RuntimeError("vehicle already started")
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name=f"sim-vehicle-{self.flavour.value}", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop stepping and go silent; the socket closes, so a client sees the link drop."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        self._link.close()

    def __enter__(self) -> "SimVehicle":
        return self.start()

    def __exit__(self, *_exc: object) -> None:
        self.stop()

    def truth(self) -> VehicleTruth:
        return self._truth

    def step(self) -> None:
        """One fixed step: handle what arrived, advance physics, send what is due."""
        with self._lock:
            for message in self._link.receive():
                self._endpoint.handle(message)
                self._record_command(message)
            self.controller.step(self.step_s)
            # publish the truth before telemetry leaves, so no client ever sees news the truth lacks
            self._truth = self._snapshot()
            self._endpoint.emit_due()

    def set_uplink_lost(self, lost: bool) -> None:
        """Fault injection: drop everything the ground sends (telemetry still flows), as a radio fade would."""
        self._link.uplink_blocked = lost

    def set_gps_fix(self, fixed: bool) -> None:
        """Fault injection: without a fix GPS_RAW_INT reports NO_FIX with no satellites, and SYSTEM_TIME no UTC."""
        self._endpoint.factory.gps_fix = fixed

    def heard(self, kind: str) -> list[mavlink.MAVLink_message]:
        """The newest messages of type ``kind`` (e.g. "STATUSTEXT") received and accepted, oldest first."""
        with self._lock:
            return list(self._endpoint.heard.get(kind, ()))

    def received_commands(self) -> list[ReceivedCommand]:
        """Every setpoint, gimbal and mode command addressed to this vehicle, oldest first (the newest 50 000)."""
        with self._lock:
            return list(self._commands)

    @property
    def commands_dropped(self) -> int:
        """Commands received but no longer in ``received_commands()``, the oldest beyond its bound."""
        with self._lock:
            return self._commands_total - len(self._commands)

    def _record_command(self, message: mavlink.MAVLink_message) -> None:
        kind = command_kind(message)
        if kind is None or getattr(message, "target_system", 0) not in (0, SYSTEM_ID):
            return
        self._commands.append(ReceivedCommand(self.controller.time_s, kind, message))
        self._commands_total += 1

    @property
    def rejected_unsigned(self) -> int:
        """Messages dropped for a missing or wrong signature (always 0 without a signing key)."""
        return self._link.rejected

    def set_param(self, name: str, value: float) -> None:
        with self._lock:
            if not self.params.set(name, value):
                raise ValueError(f"parameter {name}={value} is unknown or out of range")

    def _run(self) -> None:
        period = self.step_s / self.speedup
        next_tick = time.monotonic()
        while not self._stop.is_set():
            self.step()
            next_tick += period
            delay = next_tick - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)
            elif -delay > _MAX_LAG_S:
                log.warning("simulation fell %.2f s behind the wall clock; resyncing", -delay)
                next_tick = time.monotonic()

    def _snapshot(self) -> VehicleTruth:
        fc = self.controller
        model = fc.model
        lat, lon, alt = self._endpoint.factory.geodetic()
        gimbal = fc.gimbal
        return VehicleTruth(
            time_s=fc.time_s,
            lat=lat,
            lon=lon,
            alt_amsl=alt,
            alt_agl=model.height_m,
            vel_ned=tuple(float(v) for v in model.velocity_ned),
            roll=model.roll_deg,
            pitch=model.pitch_deg,
            yaw=model.yaw_deg,
            gimbal_roll=0.0,
            gimbal_pitch=gimbal.pitch_deg if gimbal else -90.0,
            gimbal_yaw=gimbal.yaw_earth_deg(model.yaw_deg) if gimbal else model.yaw_deg,
            armed=fc.armed,
            mode=fc.mode.name,
            battery_pct=fc.battery_pct,
        )
