"""The onboard autonomy service: an asyncio.TaskGroup of frame source, perception, telemetry, mission and outputs.

Data flow::

    camera --read()--> [frames task] --LatestFrame (1 slot, drops stale)--> [perception thread]
        --result--> [perception task: telemetry.state_at(capture time) -> geotag] --> [writer task]
    [telemetry task: MAVSDK streams, autopilot mode changes]
    [mission task, control_rate_hz: failsafes -> mission step -> SafetyGovernor -> offboard; gimbal;
     GCS tracking status and counts]

Every frame carries its capture time on the app clock, and the vehicle state
is interpolated to that instant before geotagging. The only path to an
offboard setpoint is ``SafetyGovernor.filter``. SIGINT and SIGTERM (or
:meth:`App.request_stop`) end the task group; the shutdown then stops
offboard, commands hold, writes the summary and flushes every output.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import logging
import math
import re
import signal
import time
from collections.abc import Callable, Mapping
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from autonomy.app.perception_worker import (
    CapturedFrame,
    LatestFrame,
    PerceptionFailure,
    PerceptionResult,
    PerceptionWorker,
    lower_thread_priority,
)
from autonomy.app.sources import AppFrameSource
from perception.detection import Detector
from autonomy.failsafe import FailsafeChange, FailsafeMonitor
from autonomy.app.vehicle import Telemetry, VehicleOpener, VehicleSession, mavlink_vehicle
from autonomy.gcs import GcsPublisher, confirmed_counts
from autonomy.geotag import Geotagger
from autonomy.gimbal import GimbalController
from autonomy.mission import MissionEvent, MissionPhase, MissionProfile, MissionStateMachine
from autonomy.mission.patterns import KeepOut
from autonomy.outputs.commands import CommandRecord
from autonomy.outputs.events import EventKind, describe_event
from autonomy.outputs.writer import RunWriter
from autonomy.standoff import GovernorVerdict, SafetyGovernor
from autonomy.types import GeoTrack, Setpoint, SetpointKind, VehicleState
from autonomy.vehicle_link import CommandLink

if TYPE_CHECKING:
    from autonomy.config import AppConfig

log = logging.getLogger(__name__)

_HOLD_MODES = frozenset({"HOLD", "LOITER", "POSHOLD", "BRAKE"})
_OFFBOARD_SETTLE_S = 2.0  # the autopilot's mode report may trail an accepted offboard start
_ROUTE_CLEARANCE_M = 10.0  # the return's path keeps this far outside the governor's keep-outs
_MODE_REPORT_S = 2.0  # the heartbeat (1 Hz) that reports a failsafe's mode may trail the link's return
_WATCH_PERIOD_S = 0.2
_TURN_WINDOW_S = 0.2  # the camera's turn rate is measured over this much telemetry before each frame
_FLUSH_POLL_S = 0.25
_MEASUREMENTS = re.compile(r"\s*\([^)]*\)")  # "(45.3 m AGL)": changes every tick, not a new verdict


class _StopRequested(Exception):
    """Raised inside the task group to end it."""


class App:
    """One mission run: connects, flies ``profile`` and writes ``run_dir``.

    Args:
        config: the resolved configuration (``app``, ``failsafe``, ``standoff``, ...).
        profile: the mission profile.
        source: the camera (see ``autonomy.app.sources``); closed at the end.
        detector: answers ``detect_windows`` / ``detect_sliced``.
        run_dir: the run folder.
        clock: the app clock; frames, telemetry and outputs share it. Its zero is the run's time zero.
        model: what the detector is, for the summary and manifest.
        preflight_forced: failed preflight checks (name -> reason) the operator overrode with ``--force``;
            logged as a ``preflight_forced`` event before arming.
        vehicle: opens the vehicle (``autonomy.app.vehicle``): MAVSDK on ``app.mavlink_url`` by default.
        lockstep: hand each frame on at its capture time and only after the previous one's result is in,
            so every frame is processed (a replay); a live camera instead drops what perception cannot take.
        hold_clock: a context manager under which the app waits for work on other threads (reading a frame,
            perception); a replay's simulated clock stands still inside it.

    With ``config.security.signing`` the vehicle link runs through a signing relay
    (``autonomy.security``); tracking status and counts go to the GCS signed through it,
    else through MAVSDK (``autonomy.gcs``). Every command issued goes to ``commands.jsonl``.
    """

    def __init__(
        self,
        config: AppConfig,
        profile: MissionProfile,
        source: AppFrameSource,
        detector: Detector,
        run_dir: Path | str,
        clock: Callable[[], float] = time.monotonic,
        model: str = "",
        preflight_forced: Mapping[str, str] | None = None,
        vehicle: VehicleOpener = mavlink_vehicle,
        lockstep: bool = False,
        hold_clock: Callable[[], contextlib.AbstractContextManager] = contextlib.nullcontext,
    ) -> None:
        self.config = config
        self.profile = profile
        self.source = source
        self.detector = detector
        self.run_dir = Path(run_dir)
        self.clock = clock
        self.model = model
        self.preflight_forced = dict(preflight_forced or {})
        self._open_vehicle = vehicle
        self.lockstep = lockstep
        self._hold_clock = hold_clock
        self.camera_ended = asyncio.Event()
        self._frame_done = asyncio.Event()
        self._done_index = -1
        self.slot = LatestFrame()
        self.failsafe = FailsafeMonitor(config.failsafe, profile.battery_reserve_pct)
        self.geotagger = Geotagger(config.camera, config.geotag, top_speeds=config.standoff.top_speed_mps)
        self.gimbal = GimbalController(config.gimbal)
        self.started = asyncio.Event()
        self.mission_done = asyncio.Event()
        self.link: CommandLink | None = None
        self.gcs: GcsPublisher | None = None
        self.mission: MissionStateMachine | None = None
        self.phases_entered: list[MissionPhase] = []  # in order, so a watcher misses none however short
        self.writer: RunWriter | None = None
        self.geotracks: dict[int, GeoTrack] = {}
        self._geotagged_ids: set[int] = set()
        self._confirmed_ids: set[int] = set()
        self._spurious_ids: set[int] = set()
        self.stats = _Stats()
        self._stop = asyncio.Event()
        self._stop_reason = "mission complete"
        self._results: asyncio.Queue = asyncio.Queue(maxsize=8)
        self._io = ThreadPoolExecutor(max_workers=1, thread_name_prefix="outputs")
        self._worker: PerceptionWorker | None = None
        self._last_result_s: float | None = None
        self._started_s = 0.0
        self._last_verdict: tuple[str, tuple[str, ...]] | None = None
        self._vehicle_mode = ""
        self._offboard_since_s = -math.inf
        self._resume_wanted = False
        self._pilot_override = False
        self._link_lost_s = -math.inf  # when telemetry was last seen stale
        self._land_tried_s = -math.inf
        self._land_accepted = False
        self._hold_yaw_deg = 0.0  # the last finite heading, kept by holds while the attitude is invalid
        self._telemetry: Telemetry | None = None
        self._loop: asyncio.AbstractEventLoop | None = None

    # ---- lifecycle ----------------------------------------------------------------------

    def vehicle_state(self) -> VehicleState | None:
        """The newest vehicle state, once telemetry runs."""
        return self._telemetry.latest() if self._telemetry is not None else None

    def request_stop(self, reason: str = "stop requested") -> None:
        self._stop_reason = reason
        self._stop.set()

    async def run(self) -> dict:
        """Fly the mission until it ends in RTL, a stop is requested or a signal arrives; returns the summary.

        Raises LinkError when the vehicle cannot be reached, or the signed endpoint cannot be opened
        (a bad key file, a URL the signing relay cannot serve, the port taken).
        """
        self._loop = asyncio.get_running_loop()
        self._install_signal_handlers()
        async with self._open_vehicle(self.config, self.clock) as vehicle:
            await self._fly(vehicle)
        return self.summary()

    async def _fly(self, vehicle: VehicleSession) -> None:
        cfg = self.config.app
        link = self.link = vehicle.link
        try:
            self.gcs = GcsPublisher(vehicle.gcs_sender, self.config.gcs, clock=self.clock)
            self._telemetry = vehicle.telemetry
            await self._telemetry.start()
            state = await self._telemetry.wait_for_position(cfg.connect_timeout_s)
            home = await vehicle.home(state)
            # The geotagger's DEM (geotag.dem_path), so that the governor holds its heights above the same ground.
            self.governor = SafetyGovernor(
                home, self.config.standoff, self.profile.geofence_lat_lon(home), terrain=self.geotagger.terrain
            )
            self.mission = MissionStateMachine(self.profile, home, cfg.return_alt_agl_m)
            self.writer = RunWriter(self.run_dir, self.config, model_path=self._model_path())
            link.on_command = self._log_command
            self._started_s = self.clock()
            self._event(
                EventKind.MODE_CHANGE,
                source="app",
                to="started",
                profile=self.profile.name,
                model=self.model,
                home=[home.lat_deg, home.lon_deg, home.alt_amsl_m],
                signed=vehicle.signed,
            )
            if self.preflight_forced:
                self._event(
                    EventKind.PREFLIGHT_FORCED,
                    checks=sorted(self.preflight_forced),
                    reasons=dict(self.preflight_forced),
                    action="flying despite failed preflight checks (--force)",
                )
            await link.take_gimbal()
            if cfg.auto_arm:
                await link.arm()
            self.started.set()
            await self._run_tasks()
        finally:
            await self._shutdown()

    async def _run_tasks(self) -> None:
        frames_executor = ThreadPoolExecutor(
            max_workers=1,
            thread_name_prefix="frames",
            initializer=lower_thread_priority,
            initargs=(self.config.app.worker_nice,),
        )
        try:
            async with asyncio.TaskGroup() as group:
                group.create_task(self._frames_task(frames_executor), name="frames")
                group.create_task(self._perception_task(), name="perception")
                group.create_task(self._telemetry_task(), name="telemetry")
                group.create_task(self._mission_task(), name="mission")
                group.create_task(self._writer_task(), name="writer")
                group.create_task(self._stop_task(), name="stop")
        except* _StopRequested:
            pass
        finally:
            self.slot.close()
            frames_executor.shutdown(wait=False, cancel_futures=True)

    async def _stop_task(self) -> None:
        await self._stop.wait()
        raise _StopRequested

    def _install_signal_handlers(self) -> None:
        for sig in (signal.SIGINT, signal.SIGTERM):
            with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
                self._loop.add_signal_handler(sig, self.request_stop, f"signal {sig.name}")

    def _model_path(self) -> Path | None:
        path = Path(self.model) if self.model else None
        return path if path is not None and path.is_file() else None

    async def _shutdown(self) -> None:
        if self._worker is not None:
            self._worker.stop(timeout_s=2.0)
        link = self.link
        was_offboard = link is not None and link.offboard_active
        offboard_stopped, held = not was_offboard, False
        if was_offboard:
            state = self._telemetry.latest() if self._telemetry else None
            yaw = state.yaw_deg if state is not None and state.attitude_valid else self._hold_yaw_deg
            await link.send_setpoint(
                Setpoint(self.clock(), SetpointKind.VELOCITY_NED, 0.0, 0.0, 0.0, yaw),
                action="hold",
                reasons=("app shutting down: stop where it is",),
            )
            offboard_stopped = await link.stop_offboard()
            held = await link.hold()
        if link is not None:
            link.on_command = None
        if self.writer is not None:
            self._event(
                EventKind.SHUTDOWN,
                reason=self._stop_reason,
                offboard_was_active=was_offboard,
                offboard_stopped=offboard_stopped,
                held=held,
            )
            self._submit(self.writer.write_summary, self.summary())
            self._submit(self.writer.close)
        self._io.shutdown(wait=True)
        if self._telemetry is not None:
            await self._telemetry.stop()
        with contextlib.suppress(Exception):
            self.source.close()

    # ---- frames and perception ----------------------------------------------------------

    async def _frames_task(self, executor: ThreadPoolExecutor) -> None:
        loop = asyncio.get_running_loop()
        self._start_worker()
        while True:
            with self._hold_clock():
                frame = await loop.run_in_executor(executor, self.source.read)
            if frame is None:
                self._event(EventKind.CAMERA_ENDED, detail="the frame source has no more frames")
                self.camera_ended.set()
                return
            index, capture_time_s, image = frame
            if self.lockstep:
                await asyncio.sleep(max(capture_time_s - self.clock(), 0.0))
            self.slot.put(CapturedFrame(index, capture_time_s, image))
            self.stats.frames += 1
            if self.lockstep:
                with self._hold_clock():
                    await self._frame_processed(index)

    async def _frame_processed(self, index: int) -> None:
        """Until the perception task is done with frame ``index`` (a result or a failure)."""
        while self._done_index < index:
            self._frame_done.clear()
            await self._frame_done.wait()

    def _mark_done(self, index: int) -> None:
        self._done_index = max(self._done_index, index)
        self._frame_done.set()

    def _start_worker(self) -> None:
        def deliver(item: PerceptionResult | PerceptionFailure) -> None:
            self._loop.call_soon_threadsafe(self._accept_result, item)

        self._worker = PerceptionWorker(
            self.slot,
            self.detector,
            self.config.tracker,
            deliver,
            self.clock,
            nice=self.config.app.worker_nice,
            pipeline_config=self.config.pipeline,
        ).start()

    def _accept_result(self, item: PerceptionResult | PerceptionFailure) -> None:
        if self._results.full():
            dropped = self._results.get_nowait()
            if isinstance(dropped, PerceptionResult):
                self._spurious_ids.update(dropped.spurious_ids)
            self.stats.results_dropped += 1
        self._results.put_nowait(item)

    async def _perception_task(self) -> None:
        while True:
            item = await self._results.get()
            now = self.clock()
            if isinstance(item, PerceptionFailure):
                self.stats.perception_failures += 1
                self._report_failsafe(self.failsafe.perception_failed(now, item.error))
                self._event(EventKind.PERCEPTION_ERROR, frame=item.frame_index, error=item.error)
                self._mark_done(item.frame_index)
                await self._status_text("WL perception failed: restarting", "warning")
                await asyncio.sleep(self.config.app.perception_restart_s)
                self._start_worker()
                self.stats.perception_restarts += 1
                self._event(EventKind.PERCEPTION_RESTARTED, restarts=self.stats.perception_restarts)
                continue
            self._last_result_s = now
            self.stats.processed += 1
            self.stats.latency_s.append(item.latency_s)
            geotracks, changes = self._geotag(item)
            self.stats.geotags += len(geotracks)
            self._submit(self._write, item, geotracks)
            self._mark_done(item.frame.index)
            await self._announce_failsafe(changes)

    def _geotag(self, result: PerceptionResult) -> tuple[list[GeoTrack], list[FailsafeChange]]:
        """The result's GeoTracks, and the failsafe changes of geotagging it or failing to.

        Only the vehicle state at the frame's capture time decides: a hold in force (the stall this
        very result ends, say) must not drop it.
        """
        self._forget_spurious(result.spurious_ids)
        tracks = list(result.tracks)
        try:
            state = self._telemetry.state_at(result.frame.capture_time_s)
            reason = self.geotagger.unavailable(state)
        except LookupError:
            reason = "no vehicle state yet"
        changes = self.failsafe.geotagging(self.clock(), bool(tracks), reason)
        if reason is not None:
            return [], changes
        if self._camera_turning(state):
            self.stats.frames_turning += 1
            return [], changes
        # The geotagged point sits geotag_height_m above the ground, not on it.
        plane = dataclasses.replace(state, alt_rel_m=state.alt_rel_m - self.config.app.geotag_height_m)
        geotracks = self.geotagger.update(tracks, plane)
        speed_cap = self.config.app.max_animal_speed_mps
        for track in geotracks:
            if track.ground_speed_mps > speed_cap:
                track = dataclasses.replace(track, ground_speed_mps=speed_cap)
            self.geotracks[track.track_id] = track
            self._geotagged_ids.add(track.track_id)
            if track.confident:
                self._confirmed_ids.add(track.track_id)
        return geotracks, changes

    def _forget_spurious(self, ids: tuple[int, ...]) -> None:
        """Stop remembering the tracks the tracker ended as false detections (also those of dropped results).

        They are kept while live, as any track may be an animal; once the confidence accumulator has ruled
        one spurious (a single sighting, never found again where it was), remembering it for standoff.memory_s
        would widen a keep-out around nothing, which on the way home can block the path for minutes.
        """
        self._spurious_ids.update(ids)
        for track_id in self._spurious_ids:
            self.geotracks.pop(track_id, None)
        self._spurious_ids.clear()

    def _camera_turning(self, state: VehicleState) -> bool:
        """Whether the camera turned too fast over the last _TURN_WINDOW_S for this frame's geotags to be trusted."""
        try:
            before = self._telemetry.state_at(state.time_s - _TURN_WINDOW_S)
        except LookupError:
            return False
        if self.geotagger.unavailable(before) is not None:
            return False
        return self.geotagger.camera_rate_deg_s(before, state) > self.config.geotag.max_camera_rate_deg_s

    async def _announce_failsafe(self, changes: list[FailsafeChange]) -> None:
        """Log each change and tell the GCS, as the control loop does for its own."""
        self._report_failsafe(changes)
        for change in changes:
            await self._status_text(change.statustext, "critical" if change.active else "info")

    async def _writer_task(self) -> None:
        # Files are written (and fsync'd) on their own thread: a slow disk must not stall the control loop.
        while True:
            await asyncio.sleep(_FLUSH_POLL_S)
            self._submit(self.writer.flush_if_due)

    def _write(self, result: PerceptionResult, geotracks: list[GeoTrack]) -> None:
        self.writer.write_tracks(result.frame.index, result.tracks, result.windows)
        self.writer.write_geotags(result.frame.capture_time_s, result.frame.index, geotracks, result.latency_s)

    # ---- telemetry -----------------------------------------------------------------------

    async def _telemetry_task(self) -> None:
        while True:
            state = self._telemetry.latest()
            if state.flight_mode != self._vehicle_mode:
                self._event(
                    EventKind.MODE_CHANGE,
                    source="autopilot",
                    mode_from=self._vehicle_mode or None,
                    to=state.flight_mode,
                )
                self._vehicle_mode = state.flight_mode
            await asyncio.sleep(_WATCH_PERIOD_S)

    # ---- mission and control --------------------------------------------------------------

    async def _mission_task(self) -> None:
        period = 1.0 / self.config.app.control_rate_hz
        next_tick = self.clock()
        while True:
            await self._control_step()
            next_tick += period
            delay = next_tick - self.clock()
            if delay < -period:
                next_tick = self.clock()
            await asyncio.sleep(max(delay, 0.0))

    async def _control_step(self) -> None:
        now = self.clock()
        state = self._telemetry.latest()
        if state.attitude_valid:
            self._hold_yaw_deg = state.yaw_deg
        status, changes = self.failsafe.update(now, state, self._last_result_s, self._started_s)
        self._report_failsafe(changes)
        for change in changes:
            await self._status_text(change.statustext, "critical" if change.active else "info")
        mission = self.mission
        self._submit(self.writer.write_vehicle, now, state, mission.phase.value)
        if status.return_home:
            event = mission.abort(now, "battery below reserve")
            if event is not None:
                await self._mission_events([event])
        await self._watch_offboard(state, now)
        if self._pilot_override:
            return
        if mission.phase is MissionPhase.LAND:
            await self._land(now)
            return
        herd = self._herd_tracks(now)
        remembered = self._remembered_tracks(now)
        # A fresh but invalid state (NaN attitude, lost position) is held on at once, before the
        # failsafe's telemetry_stale_s timer fires: the mission and gimbal only ever see valid states.
        if status.hold or not state.valid:
            proposal = Setpoint(now, SetpointKind.VELOCITY_NED, 0.0, 0.0, 0.0, self._hold_yaw_deg)
            if mission.phase is MissionPhase.PREFLIGHT:
                proposal = None
        else:
            step = mission.step(state, herd, now, self._keep_outs(remembered, now))
            await self._mission_events(step.events)
            if mission.phase is MissionPhase.LAND:
                await self._land(now)
                return
            proposal = step.setpoint
        if proposal is not None:
            verdict = self.governor.filter(proposal, state, remembered)
            self._log_verdict(verdict)
            await self._command(verdict, now)
        if state.valid:
            await self._point_gimbal(state, herd, now)
        # Counts are of animals in view now: remembered tracks include ids a fragmented track left behind.
        self.gcs.update([t for t in herd if t.confident] if state.valid else [], confirmed_counts(herd), state)

    async def _command(self, verdict: GovernorVerdict, now: float) -> None:
        link = self.link
        governed = (verdict.setpoint, verdict.proposed, verdict.action, verdict.reasons)
        if link.offboard_active:
            await link.send_setpoint(*governed)
            return
        if now - self._offboard_since_s < self.config.failsafe.resume_retry_s:
            return  # the last attempt failed (or the link just dropped): do not flood the autopilot
        self._offboard_since_s = now
        if await link.start_offboard(*governed):
            self._event(
                EventKind.LINK_RESTORED if self._resume_wanted else EventKind.MODE_CHANGE, source="app", to="offboard"
            )
            self._resume_wanted = False

    async def _watch_offboard(self, state: VehicleState, now: float) -> None:
        """The autopilot left offboard without the app asking: after a link loss, its failsafe; else the pilot's
        (or the autopilot's own) decision, which the app does not override."""
        link = self.link
        if state.stale:
            self._link_lost_s = now
        if not link.offboard_active or now - self._offboard_since_s < _OFFBOARD_SETTLE_S or state.stale:
            return
        mode = state.flight_mode
        if mode == "OFFBOARD":
            return
        link.offboard_lost()
        # Fresh telemetry proves the downlink only; a failsafe for setpoints that stopped arriving
        # leaves it intact, so the autopilot is asked for an answer, which needs the uplink too.
        link_lost = now - self._link_lost_s <= _MODE_REPORT_S or not await link.hears_us()
        if link_lost:
            self._after_link_loss(mode, now)
        else:
            self._after_pilot(mode, now)

    def _after_link_loss(self, mode: str, now: float) -> None:
        if mode in _HOLD_MODES and self.config.failsafe.resume_after_link_loss:
            self._resume_wanted = True
            self._offboard_since_s = now
            self._event(EventKind.LINK_LOST, mode=mode, action="autopilot failsafe; resuming when the link returns")
        else:
            self._pilot_override = True
            self._event(EventKind.LINK_LOST, mode=mode, action="autopilot failsafe; app stops commanding")

    def _after_pilot(self, mode: str, now: float) -> None:
        if mode in _HOLD_MODES and self.config.app.resume_after_pilot_hold:
            self._offboard_since_s = now
            self._event(
                EventKind.FORCED,
                mode=mode,
                action="pilot or autopilot chose the mode; resuming offboard (app.resume_after_pilot_hold)",
            )
        else:
            self._pilot_override = True
            self._event(EventKind.FORCED, mode=mode, action="pilot or autopilot chose the mode; app stops commanding")

    async def _land(self, now: float) -> None:
        """Above home the autopilot lands: its descent must pass below the governor's minimum height."""
        if self._land_accepted or now - self._land_tried_s < self.config.failsafe.resume_retry_s:
            return
        self._land_tried_s = now
        await self.link.stop_offboard()
        self._land_accepted = await self.link.land()
        self.mission_done.set()

    async def _point_gimbal(self, state: VehicleState, herd: list[GeoTrack], now: float) -> None:
        if self.mission.phase is MissionPhase.RTL:
            target = []  # the camera watches the way home, where an animal not yet seen may be
        else:
            # A herd just lost from view is most likely where it was last seen: look there for as long as
            # the mission waits for it to come back before it searches again.
            lost_s = self.profile.lost_herd_timeout_s
            target = herd or [
                t
                for t in self.geotracks.values()
                if t.track_id in self._confirmed_ids and now - t.last_seen_s <= lost_s
            ]
        command = self.gimbal.command(state, target)
        if command is not None:
            await self.link.point_gimbal(command)
        elif state.attitude_valid:
            pitch = self.config.app.search_gimbal_pitch_deg
            if self.mission.phase is MissionPhase.RTL:
                # Down to the keep-out's edge: an animal walking in below the search pitch would go unseen.
                pitch = min(
                    pitch, -math.degrees(math.atan2(max(state.alt_rel_m, 1.0), self.config.standoff.min_distance_m))
                )
            await self.link.point_gimbal_at(pitch, state.yaw_deg)

    def _herd_tracks(self, now: float) -> list[GeoTrack]:
        """Tracks the mission and gimbal aim at: seen just now, and tracked long enough to be animals."""
        cfg = self.config.app
        return [
            t
            for t in self.geotracks.values()
            if now - t.last_seen_s <= cfg.herd_fresh_s and t.last_seen_s - t.first_seen_s >= cfg.herd_min_age_s
        ]

    def _remembered_tracks(self, now: float) -> list[GeoTrack]:
        """Every animal seen, confirmed or not, for as long as the governor remembers it (standoff.memory_s).

        An animal the tracker lost and found again comes back under a new track id: a track that ended
        before another of the same species began where it was last seen (within their two position
        errors) is that animal's earlier sighting, and is forgotten for the later one. Otherwise each of
        its lost ids would linger as a separate animal whose keep-out the governor widens while unseen.
        """
        tracks = [t for t in self.geotracks.values() if self.governor.remembers(t, now)]
        if tracks:
            ned = self.governor.home.to_ned_many(
                [t.lat_deg for t in tracks], [t.lon_deg for t in tracks], [t.alt_amsl_m for t in tracks]
            )[:, :2]
            gap = np.hypot(*(ned[:, None, :] - ned[None, :, :]).transpose(2, 0, 1))
            errors = np.array([t.error_m for t in tracks])
            species = np.array([t.species for t in tracks])
            ended = np.array([t.last_seen_s for t in tracks])[:, None] < np.array([t.first_seen_s for t in tracks])
            found_again = ended & (species[:, None] == species) & (gap <= errors[:, None] + errors)
            tracks = [t for t, again in zip(tracks, found_again.any(axis=1)) if not again]
        self.geotracks = {t.track_id: t for t in tracks}
        return tracks

    def _keep_outs(self, tracks: list[GeoTrack], now: float) -> list[KeepOut]:
        """The circles the return home flies around: the governor's keep-out of each remembered animal, and a
        clearance beyond it so that the path does not run along the governor's braking limit."""
        if not tracks:
            return []
        governor = self.governor
        ned = governor.home.to_ned_many(
            [t.lat_deg for t in tracks], [t.lon_deg for t in tracks], [t.alt_amsl_m for t in tracks]
        )
        radii = governor.keep_out_m(tracks, now) + _ROUTE_CLEARANCE_M
        return [KeepOut(float(n), float(e), float(r)) for (n, e, _), r in zip(ned, radii)]

    # ---- events ----------------------------------------------------------------------------

    def _submit(self, function, *args, **kwargs) -> None:
        """Run an output call on the outputs thread; a failure is logged, never lost."""

        def check(future) -> None:
            if future.exception() is not None:
                log.error("writing outputs failed: %s", future.exception())

        self._io.submit(function, *args, **kwargs).add_done_callback(check)

    def _event(self, kind: EventKind, **fields: object) -> None:
        if self.writer is not None:
            self._submit(self.writer.log_event, self.clock(), kind, **fields)
        # Governor interventions come at the control rate; events.jsonl keeps each, the console does not.
        level = logging.DEBUG if kind is EventKind.GOVERNOR_INTERVENTION else logging.INFO
        log.log(level, "%s", describe_event(kind, fields), extra={"event": fields})

    def _report_failsafe(self, changes: list[FailsafeChange]) -> None:
        for change in changes:
            self.stats.failsafes += int(change.active)
            kind = EventKind.FAILSAFE if change.active else EventKind.FAILSAFE_CLEARED
            self._event(
                kind,
                condition=change.condition,
                detail=change.detail,
                action="hold, geotagging paused" if change.active else "resume",
            )

    async def _mission_events(self, events: tuple[MissionEvent, ...] | list[MissionEvent]) -> None:
        for event in events:
            self.phases_entered.append(event.to_phase)
            self._event(
                EventKind.MODE_CHANGE,
                source="mission",
                mode_from=event.from_phase.value,
                to=event.to_phase.value,
                reason=event.reason,
            )
            await self._status_text(event.statustext)

    def _log_verdict(self, verdict: GovernorVerdict) -> None:
        key = (verdict.action, tuple(_MEASUREMENTS.sub("", reason) for reason in verdict.reasons))
        if verdict.action != "pass":
            self.stats.interventions += 1
        if key != self._last_verdict and verdict.action != "pass":
            sp = verdict.setpoint
            self._event(
                EventKind.GOVERNOR_INTERVENTION,
                action=verdict.action,
                reasons=list(verdict.reasons),
                velocity_ned=[round(sp.north, 2), round(sp.east, 2), round(sp.down, 2)],
            )
        self._last_verdict = key

    def _log_command(self, record: CommandRecord) -> None:
        self.stats.commands += 1
        self._submit(self.writer.log_command, record)

    async def _status_text(self, text: str, severity: str = "info") -> None:
        if self.link is not None:
            await self.link.status_text(text, severity)

    # ---- summary ---------------------------------------------------------------------------

    def summary(self) -> dict:
        duration = max(self.clock() - self._started_s, 1e-9)
        stats = self.stats
        latency = sorted(stats.latency_s)
        return {
            "profile": self.profile.name,
            "model": self.model,
            "mission_phase": self.mission.phase.value if self.mission else None,
            "duration_s": round(duration, 3),
            "frames": stats.frames,
            "frames_processed": stats.processed,
            "frames_dropped": self.slot.dropped + stats.results_dropped,
            "fps": round(stats.processed / duration, 3),
            "perception_latency_median_s": round(latency[len(latency) // 2], 4) if latency else None,
            "perception_failures": stats.perception_failures,
            "perception_restarts": stats.perception_restarts,
            "failsafes": stats.failsafes,
            "governor_interventions": stats.interventions,
            "setpoints": self.link.stream.count if self.link else 0,
            "setpoint_max_gap_s": round(self.link.stream.max_gap_s, 4) if self.link else None,
            "tracks_geotagged": len(self._geotagged_ids),
            "tracks_confirmed": len(self._confirmed_ids),
            "geotags": stats.geotags,
            "frames_not_geotagged_camera_turning": stats.frames_turning,
            "geotags_rejected_as_jumps": self.geotagger.jumps_rejected,
            "commands": stats.commands,
            "stop_reason": self._stop_reason,
        }


@dataclasses.dataclass
class _Stats:
    frames: int = 0
    processed: int = 0
    results_dropped: int = 0
    perception_failures: int = 0
    perception_restarts: int = 0
    failsafes: int = 0
    interventions: int = 0
    commands: int = 0
    geotags: int = 0
    frames_turning: int = 0
    latency_s: list[float] = dataclasses.field(default_factory=list)
