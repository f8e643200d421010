"""A MAVLink 2 multicopter simulator that real MAVSDK (and QGroundControl) can connect to and fly.

Flavours: ``"px4"`` (autopilot 12, PX4 custom modes, OFFBOARD, offboard-loss after
COM_OF_LOSS_T = 1 s) and ``"ardupilot"`` (autopilot 3, ArduCopter modes, GUIDED,
setpoint loss after GUID_TIMEOUT = 3 s). The vehicle sends to ``target`` the way
PX4 SITL sends to port 14540, and hears the client on the same socket.

Use in-process (the demo renders the world from ``truth()``)::

    from sim.vehicle import SimVehicle, VehicleFlavour

    vehicle = SimVehicle(flavour="px4", target="udp://127.0.0.1:14540",
                         home=(0.02, 36.90, 1780.0), gimbal=True, speedup=1.0)
    vehicle.start()                 # own daemon thread, fixed 50 Hz physics steps
    truth = vehicle.truth()         # VehicleTruth, a frozen snapshot of the last step
    truth.lat, truth.lon, truth.alt_amsl, truth.alt_agl     # degrees, metres
    truth.roll, truth.pitch, truth.yaw                      # degrees, NED body angles
    truth.gimbal_pitch, truth.gimbal_yaw                    # degrees, earth frame (yaw from north)
    truth.time_s, truth.armed, truth.mode                   # simulated seconds, mode name
    vehicle.stop()

``vehicle.step()`` advances one step without the thread (deterministic, for
tests and lock-step rendering). ``set_uplink_lost(True)`` drops everything the
ground sends, to exercise the failsafes. ``set_param(name, value)`` changes a
parameter (SIM_WIND_N/E, SIM_BAT_DRAIN, SIM_GMB_SLEW, the flavour's failsafe
and fence params); ``vehicle.params.names()`` lists them.
``SimVehicle(..., signing_key=KEY)`` turns on MAVLink 2 signing with a 32-byte
key: everything sent is signed and anything received unsigned or badly signed
is dropped (``vehicle.rejected_unsigned`` counts them). ``gps_fix=False`` or
``set_gps_fix(False)`` makes GPS_RAW_INT report no fix and SYSTEM_TIME no UTC.
``vehicle.controller.announcements`` holds every STATUSTEXT said so far;
``vehicle.heard("STATUSTEXT")`` the newest ones received (any message type).
``vehicle.camera`` is the perception.camera.CameraConfig that
CAMERA_INFORMATION describes (None without a gimbal); ``vehicle.local_port`` is
the UDP port it sends from.

Playback (SITL-style replay of a recorded flight)::

    from sim.vehicle import Playback, PlaybackSample

    playback = Playback([PlaybackSample(time_s, lat, lon, alt_amsl, alt_rel, (vn, ve, vd), roll, pitch, yaw), ...])
    vehicle = SimVehicle(target=..., playback=playback, playback_start_s=None)  # home: ground under sample 0

Its reported pose is the playback at recording time ``vehicle.playback_start_s
+ truth().time_s`` (interpolated, held at the ends); commands are handled but
move nothing; it is armed, in the hold mode, while the recording is more than
1 m up. ``vehicle.received_commands()`` lists every setpoint, gimbal and mode
command received (``ReceivedCommand``: time_s on the vehicle clock, kind
"setpoint" | "gimbal" | "mode", the MAVLink message), oldest first.

Conventions: roll, pitch, yaw are ZYX Euler angles of the body in NED (yaw
clockwise from north, nose-down pitch negative); gimbal pitch -90 looks
straight down; terrain is flat at the home altitude, so alt_agl is height above
home. ``truth().time_s`` is simulated seconds since the vehicle was built.

A client connects with MAVSDK 4.x listening on the target port::

    await mavsdk.add_any_connection("udpin://127.0.0.1:14540")
"""

from sim.vehicle.flavours import VehicleFlavour
from sim.vehicle.playback import Playback, PlaybackSample
from sim.vehicle.vehicle import DEFAULT_HOME, DEFAULT_TARGET, ReceivedCommand, SimVehicle, VehicleTruth

__all__ = [
    "DEFAULT_HOME",
    "DEFAULT_TARGET",
    "Playback",
    "PlaybackSample",
    "ReceivedCommand",
    "SimVehicle",
    "VehicleFlavour",
    "VehicleTruth",
]
