"""The vehicle's parameter table and its MAVLink encoding (PARAM_VALUE / PARAM_SET)."""

from __future__ import annotations

import math
import struct

from pymavlink.dialects.v20 import common as mavlink

from sim.vehicle.flavours import FlavourSpec, ParamSpec


class ParamStore:
    """Named, range-checked parameters in a fixed order (PARAM_VALUE indices are stable)."""

    def __init__(self, spec: FlavourSpec) -> None:
        self._spec = spec
        self._order: list[ParamSpec] = list(spec.params)
        self._values: dict[str, float] = {p.name: float(p.default) for p in self._order}

    def __len__(self) -> int:
        return len(self._order)

    def __getitem__(self, name: str) -> float:
        return self._values[name]

    def names(self) -> list[str]:
        return [p.name for p in self._order]

    def index(self, name: str) -> int:
        return self.names().index(name)

    def spec(self, name: str) -> ParamSpec:
        for param in self._order:
            if param.name == name:
                return param
        raise KeyError(name)

    def set(self, name: str, value: float) -> bool:
        """Set a known parameter; False if unknown, not finite or out of its range."""
        if name not in self._values or not math.isfinite(value):
            return False
        param = self.spec(name)
        if not (param.minimum <= value <= param.maximum):
            return False
        self._values[name] = float(round(value)) if param.is_int else float(value)
        return True

    def si(self, key: str) -> float:
        """A parameter converted to SI units via the flavour's scale table."""
        name, scale = self._spec.scaled_params[key]
        return self._values[name] * scale

    def mavlink_type(self, name: str) -> int:
        return mavlink.MAV_PARAM_TYPE_INT32 if self.spec(name).is_int else mavlink.MAV_PARAM_TYPE_REAL32

    def encode(self, name: str) -> float:
        """The float that PARAM_VALUE carries for this parameter."""
        value = self._values[name]
        if self.spec(name).is_int and self._spec.params_bytewise:
            return struct.unpack("<f", struct.pack("<i", int(value)))[0]
        return value

    def decode(self, name: str, wire_value: float, wire_type: int) -> float:
        """The value a PARAM_SET means, given the flavour's int encoding."""
        is_int_wire = wire_type in (
            mavlink.MAV_PARAM_TYPE_INT32,
            mavlink.MAV_PARAM_TYPE_UINT32,
            mavlink.MAV_PARAM_TYPE_INT16,
            mavlink.MAV_PARAM_TYPE_UINT16,
            mavlink.MAV_PARAM_TYPE_INT8,
            mavlink.MAV_PARAM_TYPE_UINT8,
        )
        if is_int_wire and self._spec.params_bytewise:
            return float(struct.unpack("<i", struct.pack("<f", wire_value))[0])
        return float(wire_value)

    def value_message(self, name: str) -> mavlink.MAVLink_param_value_message:
        return mavlink.MAVLink_param_value_message(
            name.encode("ascii"),
            self.encode(name),
            self.mavlink_type(name),
            len(self._order),
            self.index(name),
        )
