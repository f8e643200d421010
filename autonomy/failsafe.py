"""Failsafe decisions of the companion computer, kept apart from the autopilot's own.

These conditions are watched:

* perception stalled (no perception result for ``perception_stall_s``),
  telemetry stale (no fresh, valid vehicle state for ``telemetry_stale_s``) and
  geotagging unavailable while tracks are in view (no fresh gimbal attitude
  within ``gimbal_stale_s``, telemetry unusable at the frame's capture time):
  each makes the app hold position until it recovers. Flying on with animals
  in view that the governor cannot place would be flying blind;
* battery below the mission's reserve: return to launch (latched);
* link loss is not decided here: the autopilot's own failsafe flies the
  vehicle, and the app resumes when the link returns (see ``autonomy.app``).

The monitor is pure: the app feeds it the time, the vehicle state, the time
of the last perception result and the outcome of geotagging each result, and
logs every change it reports. Whether one frame can be geotagged is decided by
the vehicle state at its capture time, never by a hold: the result that ends a
perception stall is geotagged like any other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pydantic import Field

from autonomy.types import VehicleState
from perception.configuration import StrictModel

PERCEPTION_STALLED = "perception_stalled"
TELEMETRY_STALE = "telemetry_stale"
BATTERY_LOW = "battery_low"
GEOTAG_UNAVAILABLE = "geotag_unavailable"


class FailsafeConfig(StrictModel):
    perception_stall_s: float = Field(
        1.0, gt=0.0, le=30.0, description="hold when no perception result arrived for this long"
    )
    telemetry_stale_s: float = Field(
        1.0, gt=0.0, le=30.0, description="hold when the vehicle state has been stale or invalid for this long"
    )
    gimbal_stale_s: float = Field(
        1.0,
        gt=0.0,
        le=30.0,
        description="gimbal attitude older than this (or never received) makes geotagging unavailable",
    )
    resume_after_link_loss: bool = Field(
        True, description="re-enter offboard once the link returns after an autopilot link-loss failsafe"
    )
    resume_retry_s: float = Field(
        2.0, gt=0.0, le=60.0, description="seconds between attempts to enter offboard (after a refusal or a link loss)"
    )


@dataclass(frozen=True)
class FailsafeStatus:
    """What the app must do now."""

    hold: bool
    return_home: bool
    active: tuple[str, ...]


@dataclass(frozen=True)
class FailsafeChange:
    """A condition that became active or cleared."""

    time_s: float
    condition: str
    active: bool
    detail: str

    @property
    def statustext(self) -> str:
        verb = "FAILSAFE" if self.active else "cleared"
        return f"WL {verb} {self.condition}"[:50]


class FailsafeMonitor:
    """Tracks the failsafe conditions over time and reports their changes."""

    def __init__(self, config: FailsafeConfig | None = None, battery_reserve_pct: float = 25.0) -> None:
        self.config = config or FailsafeConfig()
        self.battery_reserve_pct = battery_reserve_pct
        self._active: dict[str, bool] = {
            PERCEPTION_STALLED: False,
            TELEMETRY_STALE: False,
            GEOTAG_UNAVAILABLE: False,
            BATTERY_LOW: False,
        }
        self._bad_state_since: float | None = None
        self._failed_at: float | None = None

    def perception_failed(self, now_s: float, error: str) -> list[FailsafeChange]:
        """The perception worker raised: perception counts as stalled until a later result arrives."""
        self._failed_at = now_s
        changes: list[FailsafeChange] = []
        self._set(PERCEPTION_STALLED, True, now_s, f"perception worker failed: {error}", changes)
        return changes

    def geotagging(self, now_s: float, tracks_in_view: bool, unavailable: str | None) -> list[FailsafeChange]:
        """One perception result was geotagged (``unavailable`` None) or could not be, for that reason.

        The hold starts only with tracks in view, but ends only once geotagging works again: animals
        that just left the view are still near.
        """
        changes: list[FailsafeChange] = []
        if unavailable is None or tracks_in_view:
            self._set(
                GEOTAG_UNAVAILABLE,
                unavailable is not None,
                now_s,
                f"tracks in view but geotagging unavailable: {unavailable}",
                changes,
            )
        return changes

    def update(
        self, now_s: float, state: VehicleState | None, last_perception_s: float | None, started_s: float
    ) -> tuple[FailsafeStatus, list[FailsafeChange]]:
        """Status at ``now_s``; ``last_perception_s`` None means no result yet since ``started_s``."""
        cfg = self.config
        changes: list[FailsafeChange] = []
        since = started_s if last_perception_s is None else last_perception_s
        silent_s = now_s - since
        if self._failed_at is not None and last_perception_s is not None and last_perception_s > self._failed_at:
            self._failed_at = None
        self._set(
            PERCEPTION_STALLED,
            self._failed_at is not None or silent_s > cfg.perception_stall_s,
            now_s,
            f"no perception result for {silent_s:.1f} s",
            changes,
        )
        fresh = state is not None and state.valid
        if fresh:
            self._bad_state_since = None
        elif self._bad_state_since is None:
            self._bad_state_since = now_s if state is None or not state.stale else now_s - cfg.telemetry_stale_s
        bad_s = 0.0 if self._bad_state_since is None else now_s - self._bad_state_since
        self._set(
            TELEMETRY_STALE,
            bad_s >= cfg.telemetry_stale_s,
            now_s,
            "vehicle state stale or invalid" if state is None or state.stale else "vehicle state invalid",
            changes,
        )
        battery = math.nan if state is None else state.battery_pct
        if not self._active[BATTERY_LOW] and math.isfinite(battery) and battery < self.battery_reserve_pct:
            self._set(
                BATTERY_LOW, True, now_s, f"battery {battery:.0f}% < reserve {self.battery_reserve_pct:.0f}%", changes
            )
        return self.status(), changes

    def status(self) -> FailsafeStatus:
        hold = self._active[PERCEPTION_STALLED] or self._active[TELEMETRY_STALE] or self._active[GEOTAG_UNAVAILABLE]
        active = tuple(name for name, on in self._active.items() if on)
        return FailsafeStatus(hold=hold, return_home=self._active[BATTERY_LOW], active=active)

    def _set(self, condition: str, active: bool, now_s: float, detail: str, changes: list[FailsafeChange]) -> None:
        if self._active[condition] != active:
            self._active[condition] = active
            changes.append(FailsafeChange(now_s, condition, active, detail if active else "recovered"))
