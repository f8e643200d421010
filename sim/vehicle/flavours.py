"""What differs between the PX4 and ArduPilot flavours: mode encoding, failsafe defaults, params."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from pymavlink.dialects.v20 import common as mavlink


class VehicleFlavour(str, Enum):
    PX4 = "px4"
    ARDUPILOT = "ardupilot"


class Behaviour(str, Enum):
    """What the flight controller does in a mode, independent of the autopilot's name for it."""

    IDLE = "idle"  # on the ground, or hold position when airborne
    HOLD = "hold"
    TAKEOFF = "takeoff"
    LAND = "land"
    RETURN = "return"
    OFFBOARD = "offboard"  # follow the latest external setpoint (PX4 OFFBOARD, ArduPilot GUIDED)


@dataclass(frozen=True)
class Mode:
    name: str
    custom_mode: int
    behaviour: Behaviour


def _px4_mode(main: int, sub: int = 0) -> int:
    return (main << 16) | (sub << 24)


_PX4_MODES = (
    Mode("MANUAL", _px4_mode(1), Behaviour.IDLE),
    Mode("POSCTL", _px4_mode(3), Behaviour.HOLD),
    Mode("TAKEOFF", _px4_mode(4, 2), Behaviour.TAKEOFF),
    Mode("HOLD", _px4_mode(4, 3), Behaviour.HOLD),
    Mode("MISSION", _px4_mode(4, 4), Behaviour.HOLD),
    Mode("RTL", _px4_mode(4, 5), Behaviour.RETURN),
    Mode("LAND", _px4_mode(4, 6), Behaviour.LAND),
    Mode("OFFBOARD", _px4_mode(6), Behaviour.OFFBOARD),
)

_ARDUCOPTER_MODES = (
    Mode("STABILIZE", 0, Behaviour.IDLE),
    Mode("AUTO", 3, Behaviour.HOLD),
    Mode("GUIDED", 4, Behaviour.OFFBOARD),
    Mode("LOITER", 5, Behaviour.HOLD),
    Mode("RTL", 6, Behaviour.RETURN),
    Mode("LAND", 9, Behaviour.LAND),
    Mode("POSHOLD", 16, Behaviour.HOLD),
    Mode("BRAKE", 17, Behaviour.HOLD),
)


@dataclass(frozen=True)
class ParamSpec:
    name: str
    default: float
    minimum: float
    maximum: float
    is_int: bool = False


@dataclass(frozen=True)
class FlavourSpec:
    """The autopilot-specific surface of the simulated vehicle."""

    flavour: VehicleFlavour
    autopilot: int
    modes: tuple[Mode, ...]
    initial_mode: str
    hold_mode: str
    offboard_mode: str
    takeoff_done_mode: str  # mode the vehicle enters once a takeoff reaches its altitude
    params: tuple[ParamSpec, ...]
    offboard_loss_timeout_param: str
    offboard_loss_action_param: str | None
    # loss/fence action parameter values mapped to the behaviour they select
    loss_actions: dict[int, Behaviour]
    fence_actions: dict[int, Behaviour]
    fence_enable_param: str | None  # None: the fence is on whenever its radius is > 0
    fence_radius_param: str
    fence_alt_param: str
    fence_action_param: str
    # (param name, factor to SI units): ArduPilot keeps distances in centimetres
    scaled_params: dict[str, tuple[str, float]]
    params_bytewise: bool  # PX4 packs int params bit-for-bit into PARAM_VALUE's float

    def mode_by_name(self, name: str) -> Mode:
        for mode in self.modes:
            if mode.name == name:
                return mode
        raise KeyError(f"{self.flavour.value} has no mode {name!r}")

    def mode_by_custom(self, custom_mode: int) -> Mode | None:
        for mode in self.modes:
            if mode.custom_mode == custom_mode:
                return mode
        return None

    def mode_from_px4_parts(self, main: int, sub: int) -> Mode | None:
        """PX4 DO_SET_MODE carries main and sub mode as separate params."""
        exact = self.mode_by_custom(_px4_mode(main, sub))
        return exact if exact is not None else self.mode_by_custom(_px4_mode(main))


_COMMON_SIM_PARAMS = (
    ParamSpec("SIM_BAT_DRAIN", 1500.0, 60.0, 36000.0),  # seconds of hover from full to empty
    ParamSpec("SIM_WIND_N", 0.0, -20.0, 20.0),  # wind velocity (where the air goes), m/s
    ParamSpec("SIM_WIND_E", 0.0, -20.0, 20.0),
    ParamSpec("SIM_GMB_SLEW", 60.0, 1.0, 360.0),  # gimbal slew rate, deg/s
)

PX4 = FlavourSpec(
    flavour=VehicleFlavour.PX4,
    autopilot=mavlink.MAV_AUTOPILOT_PX4,
    modes=_PX4_MODES,
    initial_mode="HOLD",
    hold_mode="HOLD",
    offboard_mode="OFFBOARD",
    takeoff_done_mode="HOLD",
    params=(
        ParamSpec("COM_OF_LOSS_T", 1.0, 0.0, 60.0),
        ParamSpec("COM_OBL_RC_ACT", 5, 0, 7, is_int=True),
        ParamSpec("MIS_TAKEOFF_ALT", 2.5, 0.0, 100.0),
        ParamSpec(
            "RTL_RETURN_ALT", 80.0, 0.0, 150.0
        ),  # metres; wildlive preflight needs 65 (standoff floor 60 + margin 5)
        ParamSpec("MPC_XY_VEL_MAX", 12.0, 0.0, 20.0),
        ParamSpec("MPC_Z_VEL_MAX_UP", 3.0, 0.5, 8.0),
        ParamSpec("MPC_Z_VEL_MAX_DN", 1.5, 0.5, 4.0),
        ParamSpec("MPC_ACC_HOR", 3.0, 0.5, 15.0),
        ParamSpec("MPC_LAND_SPEED", 0.7, 0.2, 3.0),
        ParamSpec("GF_MAX_HOR_DIST", 0.0, 0.0, 10000.0),
        ParamSpec("GF_MAX_VER_DIST", 0.0, 0.0, 10000.0),
        ParamSpec("GF_ACTION", 2, 0, 5, is_int=True),
        *_COMMON_SIM_PARAMS,
    ),
    offboard_loss_timeout_param="COM_OF_LOSS_T",
    offboard_loss_action_param="COM_OBL_RC_ACT",
    loss_actions={3: Behaviour.RETURN, 4: Behaviour.LAND},
    fence_actions={2: Behaviour.HOLD, 3: Behaviour.RETURN, 5: Behaviour.LAND},
    fence_enable_param=None,
    fence_radius_param="GF_MAX_HOR_DIST",
    fence_alt_param="GF_MAX_VER_DIST",
    fence_action_param="GF_ACTION",
    scaled_params={
        "takeoff_alt_m": ("MIS_TAKEOFF_ALT", 1.0),
        "return_alt_m": ("RTL_RETURN_ALT", 1.0),
        "max_speed_xy_mps": ("MPC_XY_VEL_MAX", 1.0),
        "max_speed_up_mps": ("MPC_Z_VEL_MAX_UP", 1.0),
        "max_speed_down_mps": ("MPC_Z_VEL_MAX_DN", 1.0),
        "max_accel_mps2": ("MPC_ACC_HOR", 1.0),
        "land_speed_mps": ("MPC_LAND_SPEED", 1.0),
    },
    params_bytewise=True,
)

ARDUPILOT = FlavourSpec(
    flavour=VehicleFlavour.ARDUPILOT,
    autopilot=mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
    modes=_ARDUCOPTER_MODES,
    initial_mode="STABILIZE",
    hold_mode="LOITER",
    offboard_mode="GUIDED",
    takeoff_done_mode="GUIDED",
    params=(
        ParamSpec("GUID_TIMEOUT", 3.0, 0.1, 5.0),
        ParamSpec("PILOT_TKOFF_ALT", 250.0, 0.0, 1000.0),  # centimetres
        ParamSpec("RTL_ALT", 8000.0, 200.0, 30000.0),  # centimetres; wildlive preflight needs 6500
        ParamSpec("WPNAV_SPEED", 1000.0, 20.0, 2000.0),  # cm/s
        ParamSpec("WPNAV_SPEED_UP", 250.0, 10.0, 1000.0),
        ParamSpec("WPNAV_SPEED_DN", 150.0, 10.0, 500.0),
        ParamSpec("WPNAV_ACCEL", 250.0, 50.0, 500.0),
        ParamSpec("LAND_SPEED", 50.0, 30.0, 200.0),
        ParamSpec("FENCE_ENABLE", 0, 0, 1, is_int=True),
        ParamSpec("FENCE_RADIUS", 300.0, 30.0, 10000.0),
        ParamSpec("FENCE_ALT_MAX", 100.0, 10.0, 1000.0),
        ParamSpec("FENCE_ACTION", 1, 0, 5, is_int=True),
        *_COMMON_SIM_PARAMS,
    ),
    offboard_loss_timeout_param="GUID_TIMEOUT",
    offboard_loss_action_param=None,
    loss_actions={},
    fence_actions={1: Behaviour.RETURN, 2: Behaviour.LAND, 4: Behaviour.HOLD},
    fence_enable_param="FENCE_ENABLE",
    fence_radius_param="FENCE_RADIUS",
    fence_alt_param="FENCE_ALT_MAX",
    fence_action_param="FENCE_ACTION",
    scaled_params={
        "takeoff_alt_m": ("PILOT_TKOFF_ALT", 0.01),
        "return_alt_m": ("RTL_ALT", 0.01),
        "max_speed_xy_mps": ("WPNAV_SPEED", 0.01),
        "max_speed_up_mps": ("WPNAV_SPEED_UP", 0.01),
        "max_speed_down_mps": ("WPNAV_SPEED_DN", 0.01),
        "max_accel_mps2": ("WPNAV_ACCEL", 0.01),
        "land_speed_mps": ("LAND_SPEED", 0.01),
    },
    params_bytewise=False,
)


def flavour_spec(flavour: VehicleFlavour | str) -> FlavourSpec:
    try:
        key = VehicleFlavour(flavour)
    except ValueError:
        choices = ", ".join(f.value for f in VehicleFlavour)
        raise ValueError(f"unknown autopilot flavour {flavour!r}; choose one of {choices}") from None
    return PX4 if key is VehicleFlavour.PX4 else ARDUPILOT
