"""A time-ordered history of VehicleStates with interpolation between samples."""

from __future__ import annotations

import bisect
import dataclasses
import math
from collections.abc import Iterable, Iterator, Sequence

from autonomy.telemetry.validation import wrap_deg
from autonomy.types import VehicleState

DEFAULT_MAX_GAP_S = 1.0


def _lerp(a: float, b: float, w: float) -> float:
    return a + (b - a) * w


def _lerp_angle(a: float, b: float, w: float) -> float:
    return wrap_deg(a + wrap_deg(b - a) * w)


def interpolate(before: VehicleState, after: VehicleState, time_s: float) -> VehicleState:
    """The state at time_s between two samples; discrete fields come from the earlier one.

    A group is valid only if it is valid at both ends, so an invalid sample
    never leaks into its neighbours' interpolation.
    """
    span = after.time_s - before.time_s
    w = 0.0 if span <= 0 else min(1.0, max(0.0, (time_s - before.time_s) / span))
    position = before.position_valid and after.position_valid
    attitude = before.attitude_valid and after.attitude_valid
    gimbal = before.gimbal_valid and after.gimbal_valid and before.gimbal_frame == after.gimbal_frame
    nan = math.nan
    return dataclasses.replace(
        before,
        time_s=time_s,
        lat_deg=_lerp(before.lat_deg, after.lat_deg, w) if position else nan,
        lon_deg=_lerp(before.lon_deg, after.lon_deg, w) if position else nan,
        alt_amsl_m=_lerp(before.alt_amsl_m, after.alt_amsl_m, w) if position else nan,
        alt_rel_m=_lerp(before.alt_rel_m, after.alt_rel_m, w) if position else nan,
        vel_ned_mps=tuple(_lerp(a, b, w) for a, b in zip(before.vel_ned_mps, after.vel_ned_mps))
        if position
        else (nan, nan, nan),
        roll_deg=_lerp_angle(before.roll_deg, after.roll_deg, w) if attitude else nan,
        pitch_deg=_lerp(before.pitch_deg, after.pitch_deg, w) if attitude else nan,
        yaw_deg=_lerp_angle(before.yaw_deg, after.yaw_deg, w) if attitude else nan,
        gimbal_roll_deg=_lerp_angle(before.gimbal_roll_deg, after.gimbal_roll_deg, w) if gimbal else nan,
        gimbal_pitch_deg=_lerp(before.gimbal_pitch_deg, after.gimbal_pitch_deg, w) if gimbal else nan,
        gimbal_yaw_deg=_lerp_angle(before.gimbal_yaw_deg, after.gimbal_yaw_deg, w) if gimbal else nan,
        battery_pct=_lerp(before.battery_pct, after.battery_pct, w),
        position_valid=position,
        attitude_valid=attitude,
        gimbal_valid=gimbal,
        stale=before.stale or after.stale,
    )


class StateHistory:
    """States sorted by time, answering state_at(t).

    Between two samples farther apart than max_gap_s, or outside the covered
    span by more than max_gap_s, the answer is marked stale: the source had
    nothing to say about that moment.
    """

    def __init__(self, states: Iterable[VehicleState] = (), max_gap_s: float = DEFAULT_MAX_GAP_S) -> None:
        if not max_gap_s > 0:
            raise ValueError(f"max_gap_s must be > 0, got {max_gap_s}")
        self.max_gap_s = max_gap_s
        self._states: list[VehicleState] = sorted(states, key=lambda s: s.time_s)
        self._times: list[float] = [s.time_s for s in self._states]

    def append(self, state: VehicleState) -> None:
        if self._times and state.time_s < self._times[-1]:
            index = bisect.bisect_right(self._times, state.time_s)
            self._states.insert(index, state)
            self._times.insert(index, state.time_s)
            return
        self._states.append(state)
        self._times.append(state.time_s)

    def drop_before(self, time_s: float) -> None:
        cut = bisect.bisect_left(self._times, time_s)
        del self._states[:cut]
        del self._times[:cut]

    @property
    def states(self) -> Sequence[VehicleState]:
        return self._states

    def __len__(self) -> int:
        return len(self._states)

    def __iter__(self) -> Iterator[VehicleState]:
        return iter(self._states)

    @property
    def start_s(self) -> float:
        self._require_states()
        return self._times[0]

    @property
    def end_s(self) -> float:
        self._require_states()
        return self._times[-1]

    def state_at(self, time_s: float) -> VehicleState:
        self._require_states()
        index = bisect.bisect_left(self._times, time_s)
        if index < len(self._times) and self._times[index] == time_s:
            return self._states[index]
        if index == 0 or index == len(self._states):
            nearest = self._states[0 if index == 0 else -1]
            stale = nearest.stale or abs(time_s - nearest.time_s) > self.max_gap_s
            return dataclasses.replace(nearest, time_s=time_s, stale=stale)
        before, after = self._states[index - 1], self._states[index]
        state = interpolate(before, after, time_s)
        if after.time_s - before.time_s > self.max_gap_s:
            state = dataclasses.replace(state, stale=True)
        return state

    def _require_states(self) -> None:
        if not self._states:
            raise LookupError("no telemetry states yet")


class RecordedTelemetry:
    """A telemetry source read whole from a recording into ``self.history``."""

    history: StateHistory

    @property
    def states(self) -> Sequence[VehicleState]:
        return self.history.states

    def __len__(self) -> int:
        return len(self.history)

    def __iter__(self) -> Iterator[VehicleState]:
        return iter(self.history)

    def state_at(self, time_s: float) -> VehicleState:
        return self.history.state_at(time_s)
