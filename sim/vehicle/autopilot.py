"""The simulated flight controller: modes, arming, takeoff/land/return, offboard, failsafes, battery, fence.

Pure logic on simulated time; the MAVLink side (sim.vehicle.protocol) turns
messages into calls here and reads the state back out. Results are MAV_RESULT
values so they can go straight into COMMAND_ACK.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from sim.vehicle.flavours import Behaviour, FlavourSpec, Mode
from sim.vehicle.gimbal import Gimbal
from sim.vehicle.params import ParamStore
from sim.vehicle.physics import Guidance, MotionLimits, MulticopterModel, VehicleModel

_ARRIVED_M = 0.3
_LOW_BATTERY_WARN_PCT = 25.0
_LOW_BATTERY_RETURN_PCT = 10.0
_OFFBOARD_ENTRY_WINDOW_S = 1.0  # PX4 refuses OFFBOARD unless a setpoint came this recently


@dataclass(frozen=True)
class StatusText:
    severity: int
    text: str


class FlightController:
    def __init__(
        self, spec: FlavourSpec, params: ParamStore, gimbal: Gimbal | None, model: VehicleModel | None = None
    ) -> None:
        self.spec = spec
        self.params = params
        self.gimbal = gimbal
        self.model: VehicleModel = model or MulticopterModel()
        self.time_s = 0.0
        self.armed = False
        self.mode: Mode = spec.mode_by_name(spec.initial_mode)
        self.battery_pct = 100.0
        self.statustexts: deque[StatusText] = deque(maxlen=32)  # waiting to be sent
        self.announcements: deque[StatusText] = deque(maxlen=200)  # everything said, for inspection
        self.changed = False  # mode or arming changed: the link sends a heartbeat at once
        self._hold_ned = np.zeros(3)
        self._setpoint: Guidance | None = None
        self._setpoint_time_s = -math.inf
        self._guided_target: Guidance | None = None  # ArduPilot GUIDED takeoff target
        self._return_phase = "climb"
        self._return_alt_m = 0.0
        self._fence_breached = False
        self._battery_warned = False
        self._battery_returned = False
        self._airborne_by_recording()

    # ---- commands -------------------------------------------------------------------------

    def arm(self, force: bool = False) -> int:
        if self.armed:
            return mavlink.MAV_RESULT_ACCEPTED
        if not force and self.battery_pct < _LOW_BATTERY_RETURN_PCT:
            self.announce(mavlink.MAV_SEVERITY_CRITICAL, "Arming denied: battery low")
            return mavlink.MAV_RESULT_DENIED
        self.armed = True
        self.changed = True
        self._hold_ned = self.model.position_ned.copy()
        self.announce(mavlink.MAV_SEVERITY_INFO, "Armed")
        return mavlink.MAV_RESULT_ACCEPTED

    def disarm(self, force: bool = False) -> int:
        if not self.armed:
            return mavlink.MAV_RESULT_ACCEPTED
        if not force and not self.model.on_ground:
            self.announce(mavlink.MAV_SEVERITY_WARNING, "Disarming denied: not landed")
            return mavlink.MAV_RESULT_DENIED
        self._disarm("Disarmed")
        return mavlink.MAV_RESULT_ACCEPTED

    def takeoff(self, altitude_rel_m: float | None) -> int:
        if not self.armed:
            self.announce(mavlink.MAV_SEVERITY_WARNING, "Takeoff denied: disarmed")
            return mavlink.MAV_RESULT_DENIED
        altitude = altitude_rel_m if altitude_rel_m and altitude_rel_m > 0.5 else self.params.si("takeoff_alt_m")
        start = self.model.position_ned
        target = Guidance(position_ned=(start[0], start[1], -altitude), yaw_deg=self.model.yaw_deg)
        if self.spec.offboard_mode == self.spec.takeoff_done_mode:
            # ArduPilot flies takeoff inside GUIDED, so it needs GUIDED first
            if self.mode.behaviour is not Behaviour.OFFBOARD:
                return mavlink.MAV_RESULT_DENIED
            self._guided_target = target
            self._setpoint = None
        else:
            self._guided_target = target
            self._enter(self.spec.mode_by_name("TAKEOFF"))
        self.announce(mavlink.MAV_SEVERITY_INFO, f"Takeoff to {altitude:.1f} m")
        return mavlink.MAV_RESULT_ACCEPTED

    def land(self) -> int:
        if not self.armed:
            return mavlink.MAV_RESULT_DENIED
        self._enter(self.spec.mode_by_name("LAND"))
        return mavlink.MAV_RESULT_ACCEPTED

    def return_to_launch(self) -> int:
        if not self.armed:
            return mavlink.MAV_RESULT_DENIED
        self._enter(self.spec.mode_by_name("RTL"))
        return mavlink.MAV_RESULT_ACCEPTED

    def set_mode(self, mode: Mode | None) -> int:
        if mode is None:
            return mavlink.MAV_RESULT_DENIED
        if mode.behaviour is Behaviour.OFFBOARD and self.spec.offboard_mode == "OFFBOARD":
            if self.time_s - self._setpoint_time_s > _OFFBOARD_ENTRY_WINDOW_S:
                self.announce(mavlink.MAV_SEVERITY_WARNING, "Offboard denied: no setpoints")
                return mavlink.MAV_RESULT_TEMPORARILY_REJECTED
        if mode.behaviour in (Behaviour.TAKEOFF, Behaviour.LAND, Behaviour.RETURN) and not self.armed:
            return mavlink.MAV_RESULT_DENIED
        if mode.behaviour is Behaviour.TAKEOFF:
            return self.takeoff(None)
        self._enter(mode)
        return mavlink.MAV_RESULT_ACCEPTED

    def offboard_setpoint(self, guidance: Guidance) -> None:
        self._setpoint = guidance
        self._setpoint_time_s = self.time_s
        if self.mode.behaviour is Behaviour.OFFBOARD:
            self._guided_target = None

    def announce(self, severity: int, text: str) -> None:
        status = StatusText(severity, text)
        self.statustexts.append(status)
        self.announcements.append(status)

    # ---- stepping -------------------------------------------------------------------------

    def step(self, dt: float) -> None:
        self.time_s += dt
        self._check_offboard_loss()
        self._check_fence()
        self._drain_battery(dt)
        guidance = self._guidance()
        wind = np.array([self.params["SIM_WIND_N"], self.params["SIM_WIND_E"], 0.0])
        self.model.step(dt, guidance, self.limits(), wind, thrust=self.armed)
        self._after_motion()
        self._airborne_by_recording()
        if self.gimbal is not None:
            self.gimbal.slew_rate_dps = self.params["SIM_GMB_SLEW"]
            if self.model.recorded_gimbal is None:
                self.gimbal.step(dt, self.model.yaw_deg, self.model.position_ned)
            else:
                self.gimbal.hold(*self.model.recorded_gimbal, self.model.yaw_deg)

    def limits(self) -> MotionLimits:
        return MotionLimits(
            max_speed_xy_mps=self.params.si("max_speed_xy_mps"),
            max_speed_up_mps=self.params.si("max_speed_up_mps"),
            max_speed_down_mps=self.params.si("max_speed_down_mps"),
            max_accel_mps2=self.params.si("max_accel_mps2"),
        )

    def _guidance(self) -> Guidance | None:
        behaviour = self.mode.behaviour
        hold = Guidance(position_ned=tuple(self._hold_ned), yaw_deg=None)
        if behaviour in (Behaviour.IDLE, Behaviour.HOLD):
            return hold
        if behaviour is Behaviour.TAKEOFF:
            return self._guided_target or hold
        if behaviour is Behaviour.LAND:
            return self._landing()
        if behaviour is Behaviour.RETURN:
            return self._returning()
        return self._setpoint or self._guided_target or hold

    def _landing(self) -> Guidance:
        position = self.model.position_ned
        return Guidance(
            position_ned=(self._hold_ned[0], self._hold_ned[1], position[2]),
            velocity_ned=(0.0, 0.0, self.params.si("land_speed_mps")),
        )

    def _returning(self) -> Guidance:
        position = self.model.position_ned
        if self._return_phase == "climb":
            target = (self._hold_ned[0], self._hold_ned[1], -self._return_alt_m)
            if abs(position[2] - target[2]) < _ARRIVED_M:
                self._return_phase = "return"
            return Guidance(position_ned=target)
        if self._return_phase == "return":
            target = (0.0, 0.0, -self._return_alt_m)
            if np.linalg.norm(position - np.array(target)) < _ARRIVED_M:
                self._return_phase = "land"
                self._hold_ned = np.array(target)
            return Guidance(position_ned=target)
        return self._landing()

    def _after_motion(self) -> None:
        behaviour = self.mode.behaviour
        if behaviour is Behaviour.TAKEOFF and self._guided_target is not None:
            target = np.asarray(self._guided_target.position_ned)
            if np.linalg.norm(self.model.position_ned - target) < _ARRIVED_M:
                self._enter(self.spec.mode_by_name(self.spec.takeoff_done_mode))
                self.announce(mavlink.MAV_SEVERITY_INFO, "Takeoff complete")
        landing = behaviour is Behaviour.LAND or (behaviour is Behaviour.RETURN and self._return_phase == "land")
        if landing and self.armed and self.model.landed:
            self._disarm("Landing detected, disarmed")
            self._enter(self.spec.mode_by_name(self.spec.hold_mode))

    def _airborne_by_recording(self) -> None:
        """A recorded flight in the air was armed and flown by its pilot: it is armed, and holds until told otherwise.

        Nothing disarms it in the air for long: a forced disarm is undone at the
        next step, as the recording flies on.
        """
        if self.model.commanded or self.armed or self.model.on_ground:
            return
        self.armed = True
        self.changed = True
        self._enter(self.spec.mode_by_name(self.spec.hold_mode))
        self.announce(mavlink.MAV_SEVERITY_INFO, "Armed: the recorded flight is airborne")

    def _check_offboard_loss(self) -> None:
        if self.mode.behaviour is not Behaviour.OFFBOARD or self._setpoint is None:
            return
        timeout = self.params[self.spec.offboard_loss_timeout_param]
        if self.time_s - self._setpoint_time_s <= timeout:
            return
        action_param = self.spec.offboard_loss_action_param
        behaviour = (
            self.spec.loss_actions.get(int(self.params[action_param]), Behaviour.HOLD)
            if action_param
            else Behaviour.HOLD
        )
        self._setpoint = None
        self._failsafe(behaviour, "Offboard lost")

    def _check_fence(self) -> None:
        enable = self.spec.fence_enable_param
        radius = self.params[self.spec.fence_radius_param]
        ceiling = self.params[self.spec.fence_alt_param]
        enabled = self.params[enable] > 0 if enable else (radius > 0 or ceiling > 0)
        if not enabled or not self.armed or self.model.on_ground:
            self._fence_breached = False
            return
        horizontal = float(np.linalg.norm(self.model.position_ned[:2]))
        outside = (radius > 0 and horizontal > radius) or (ceiling > 0 and self.model.height_m > ceiling)
        if outside and not self._fence_breached:
            action = self.spec.fence_actions.get(int(self.params[self.spec.fence_action_param]))
            if action is None:
                self.announce(mavlink.MAV_SEVERITY_WARNING, "Geofence breached")
            else:
                self._failsafe(action, "Geofence breached")
        self._fence_breached = outside

    def _drain_battery(self, dt: float) -> None:
        if self.armed:
            self.battery_pct = max(0.0, self.battery_pct - 100.0 * dt / self.params["SIM_BAT_DRAIN"])
        if self.battery_pct < _LOW_BATTERY_WARN_PCT and not self._battery_warned:
            self._battery_warned = True
            self.announce(mavlink.MAV_SEVERITY_WARNING, f"Low battery: {self.battery_pct:.0f}% remaining")
        if self.battery_pct < _LOW_BATTERY_RETURN_PCT and self.armed and not self._battery_returned:
            self._battery_returned = True
            self._failsafe(Behaviour.RETURN, "Battery critical")

    def _failsafe(self, behaviour: Behaviour, reason: str) -> None:
        mode_name = {
            Behaviour.RETURN: "RTL",
            Behaviour.LAND: "LAND",
        }.get(behaviour, self.spec.hold_mode)
        mode = self.spec.mode_by_name(mode_name)
        self._enter(mode)
        self.announce(mavlink.MAV_SEVERITY_CRITICAL, f"Failsafe: {reason}, mode {mode.name}")

    def _enter(self, mode: Mode) -> None:
        if mode.behaviour in (Behaviour.HOLD, Behaviour.IDLE, Behaviour.LAND, Behaviour.RETURN):
            self._hold_ned = self.model.position_ned.copy()
        if mode.behaviour is Behaviour.RETURN:
            self._return_phase = "climb"
            self._return_alt_m = max(self.model.height_m, self.params.si("return_alt_m"))
        if mode.behaviour is Behaviour.OFFBOARD and self.spec.offboard_mode == "GUIDED" and mode != self.mode:
            self._guided_target = None
            self._hold_ned = self.model.position_ned.copy()
        if mode != self.mode:
            self.changed = True
        self.mode = mode

    def _disarm(self, text: str) -> None:
        self.armed = False
        self.changed = True
        self._setpoint = None
        self._guided_target = None
        self.announce(mavlink.MAV_SEVERITY_INFO, text)
