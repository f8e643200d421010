"""The run-folder writer: one synchronous object the app's output task drives.

Append files (``tracks_geo.csv``, ``tracks.txt``, ``frames.csv``, ``vehicle.csv``, ``frame_tracks.txt``,
``windows.csv``, ``commands.jsonl``) are buffered
and written, flushed and fsync'd by :meth:`RunWriter.flush_if_due` at least
every ``flush_interval_s``; every ``write_*`` call checks the interval too, and
the app should also call it on a timer so a quiet period still flushes. Events
reach the OS at once (a failsafe must not wait in a buffer). ``tracks.geojson``
and ``summary.json`` are replaced atomically, so they parse after any crash.
"""

from __future__ import annotations

import csv
import io
import time
from collections.abc import Iterable
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING

from perception.motio import format_mot_row
from perception.types import Track, Window

from autonomy.outputs import layout
from autonomy.outputs.atomic import AppendFile, atomic_write_json
from autonomy.outputs.commands import CommandRecord
from autonomy.outputs.events import EventKind, RunEvent
from autonomy.outputs.geojson import feature_collection
from autonomy.outputs.manifest import build_manifest
from autonomy.types import GeoTrack, VehicleState

if TYPE_CHECKING:
    from autonomy.config import AppConfig


def _csv_line(values: Iterable[object]) -> str:
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="").writerow(values)
    return buffer.getvalue()


class RunWriter:
    """Writes one run folder.

    Args:
        run_dir: the folder, created if absent; its name is the run id.
        config: the resolved application config; its hash goes into the
            manifest, its ``outputs`` section sets the flush interval and datum.
        model_path: the detector model, hashed into the manifest; None for none.
        time_origin: the UTC instant at which the run clock ``time_s`` is 0
            (default: now); exports turn ``time_s`` into absolute times with it.
        clock: the monotonic clock the flush interval is measured on.
    """

    def __init__(
        self,
        run_dir: Path | str,
        config: AppConfig,
        model_path: Path | str | None = None,
        time_origin: datetime | None = None,
        clock=time.monotonic,
    ) -> None:
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.run_id = self.run_dir.resolve().name
        self._settings = config.outputs
        self._config = config
        self._model_path = model_path
        self._clock = clock
        self.started = datetime.now(timezone.utc)
        self.time_origin = time_origin or self.started
        self._latest: dict[int, GeoTrack] = {}
        self._geojson_dirty = True
        self._closed = False
        atomic_write_json(self.run_dir / layout.CONFIG_JSON, config)
        self._write_manifest(ended=None)
        self._geotags = AppendFile(self.run_dir / layout.GEOTAGS_CSV, header=",".join(layout.GEOTAG_COLUMNS))
        self._frames = AppendFile(self.run_dir / layout.FRAMES_CSV, header=",".join(layout.FRAME_COLUMNS))
        self._mot = AppendFile(self.run_dir / layout.TRACKS_MOT)
        self._vehicle = AppendFile(self.run_dir / layout.VEHICLE_CSV, header=",".join(layout.VEHICLE_COLUMNS))
        self._frame_tracks = AppendFile(self.run_dir / layout.FRAME_TRACKS_TXT)
        self._windows = AppendFile(self.run_dir / layout.WINDOWS_CSV, header=",".join(layout.WINDOW_COLUMNS))
        self._events = AppendFile(self.run_dir / layout.EVENTS_JSONL)
        self._commands = AppendFile(self.run_dir / layout.COMMANDS_JSONL)
        self._append_files = (
            self._geotags,
            self._frames,
            self._vehicle,
            self._frame_tracks,
            self._windows,
            self._mot,
            self._events,
            self._commands,
        )
        self._last_flush = self._clock()
        self.flush()

    @property
    def flush_interval_s(self) -> float:
        return self._settings.flush_interval_s

    def write_geotags(
        self, time_s: float, frame: int, geotracks: Iterable[GeoTrack], latency_s: float | None = None
    ) -> None:
        """One ``tracks_geo.csv`` row per geotag, all at run-clock ``time_s`` of MOT frame ``frame`` (1-based).

        ``frames.csv`` gets the frame, with its capture-to-tracks ``latency_s`` where known.
        """
        self._check_open()
        if frame < 1:
            raise ValueError(f"frame numbers are 1-based as in MOT files, got {frame}")
        stamp = layout.format_time_s(time_s)
        self._frames.append(f"{frame},{stamp},{'' if latency_s is None else f'{latency_s:.4f}'}")
        for track in geotracks:
            self._geotags.append(
                _csv_line(
                    (
                        stamp,
                        track.track_id,
                        track.species,
                        f"{track.lat_deg:.8f}",
                        f"{track.lon_deg:.8f}",
                        f"{track.alt_amsl_m:.3f}",
                        f"{track.error_m:.3f}",
                        1 if track.confident else 0,
                    )
                )
            )
            self._latest[track.track_id] = track
            self._geojson_dirty = True
        self.flush_if_due()

    def write_vehicle(self, time_s: float, state: VehicleState, phase: str) -> None:
        """One ``vehicle.csv`` row: the vehicle's state as the app used it at run-clock ``time_s``."""
        self._check_open()
        self._vehicle.append(
            _csv_line(
                (
                    layout.format_time_s(time_s),
                    f"{state.lat_deg:.8f}",
                    f"{state.lon_deg:.8f}",
                    f"{state.alt_amsl_m:.3f}",
                    f"{state.alt_rel_m:.3f}",
                    f"{state.yaw_deg:.2f}",
                    f"{state.gimbal_pitch_deg:.2f}",
                    f"{state.gimbal_yaw_deg:.2f}",
                    state.flight_mode,
                    phase,
                )
            )
        )

    def write_tracks(self, frame: int, tracks: Iterable[Track], windows: Iterable[Window] = ()) -> None:
        """MOT rows ``frame,id,x,y,w,h,score,-1,-1,-1`` of the confident tracks of ``frame`` (1-based).

        ``frame_tracks.txt`` gets every track, ``frame,id,x,y,w,h,score,confident,class_id,-1``, and
        ``windows.csv`` the windows detected on the frame.
        """
        self._check_open()
        if frame < 1:
            raise ValueError(f"frame numbers are 1-based as in MOT files, got {frame}")
        for track in tracks:
            if track.confident:
                self._mot.append(format_mot_row(frame, track.track_id, track.box, track.score))
            self._frame_tracks.append(
                format_mot_row(
                    frame, track.track_id, track.box, track.score, (int(track.confident), track.class_id, -1)
                )
            )
        for window in windows:
            self._windows.append(f"{frame},{window.x},{window.y},{window.width},{window.height},{window.kind.value}")
        self.flush_if_due()

    def log_event(self, time_s: float, kind: EventKind | str, **fields: object) -> RunEvent:
        """Append one event to ``events.jsonl`` and hand it to the OS at once."""
        self._check_open()
        event = RunEvent(time_s=time_s, kind=kind, fields=fields)
        self._events.append(event.to_json_line())
        self._events.flush(sync=False)
        self.flush_if_due()
        return event

    def log_command(self, command: CommandRecord) -> None:
        """Append one command to ``commands.jsonl`` (buffered: the control rate would otherwise fsync 10 times a second)."""
        self._check_open()
        self._commands.append(command.to_json_line())
        self.flush_if_due()

    def write_summary(self, summary: object) -> None:
        """Replace ``summary.json`` with ``summary`` (a mapping or dataclass)."""
        self._check_open()
        atomic_write_json(self.run_dir / layout.SUMMARY_JSON, summary)

    def flush_if_due(self, now: float | None = None) -> bool:
        """Flush when ``flush_interval_s`` has passed since the last flush; True if it did."""
        now = self._clock() if now is None else now
        if now - self._last_flush < self._settings.flush_interval_s:
            return False
        self.flush()
        return True

    def flush(self) -> None:
        """Write, flush and fsync every append file, and rewrite ``tracks.geojson`` if it changed.

        Every file is attempted even when one fails; the first OSError (e.g. a
        full disk) is raised afterwards. Unwritten lines stay buffered and go
        out on the next flush, so a disk that frees up loses nothing.
        """
        errors: list[OSError] = []
        for handle in self._append_files:
            try:
                handle.flush()
            except OSError as exc:
                errors.append(exc)
        if self._geojson_dirty:
            try:
                atomic_write_json(self.run_dir / layout.TRACKS_GEOJSON, self.geojson())
                self._geojson_dirty = False
            except OSError as exc:
                errors.append(exc)
        self._last_flush = self._clock()
        if errors:
            raise errors[0]

    def geojson(self) -> dict:
        """The current ``tracks.geojson`` document: the latest position of every track seen."""
        return feature_collection(self._latest.values(), self._settings.geoid_separation_m, run_id=self.run_id)

    def close(self) -> None:
        """Flush everything and stamp the end time into the manifest; safe to call twice."""
        if self._closed:
            return
        self._closed = True
        errors: list[OSError] = []
        steps = [self.flush, *(h.close for h in self._append_files)]
        steps.append(lambda: self._write_manifest(ended=datetime.now(timezone.utc)))
        for step in steps:
            try:
                step()
            except OSError as exc:
                errors.append(exc)
        if errors:
            raise errors[0]

    def _write_manifest(self, ended: datetime | None) -> None:
        manifest = build_manifest(self.run_id, self._config, self._model_path, self.started, self.time_origin, ended)
        atomic_write_json(self.run_dir / layout.MANIFEST_JSON, manifest)

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError(f"run writer for {self.run_dir} is closed")

    def __enter__(self) -> RunWriter:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
