"""The fault-injection matrix: one closed-loop mission per fault, each row held to the same four checks.

Every row flies the fast closed loop (real MAVSDK against the simulated PX4
through a relay that can cut or corrupt the link, the world rendered at the
vehicle's pose), injects its fault once the vehicle cruises in offboard past
take-off, and asserts:

* the safe action taken and how fast (the reaction, on the run clock, is
  bounded by the row's ``bound_s``; for a fault the app must ride through it is
  the longest gap between processed frames); a hold must also brake the vehicle;
* the event that records it in ``events.jsonl``;
* the outputs are valid after the fault and the restart or shutdown
  (GeoJSON, CSV and JSON lines parse, times ordered), and during the fault
  the files on disk already held every frame older than the flush interval;
* the mission resumes or ends cleanly.

A row whose fault exposes a known app bug is a strict xfail naming the bug, so
it turns into a failure (remove the mark) once the bug is fixed. The measured
matrix is printed as a markdown table at the end of the module and written to
``runs/fault_matrix.md`` (the rows of that session).
"""

from __future__ import annotations

import asyncio
import logging
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from autonomy.cli.demo_cmd import ClosedLoop
from autonomy.cli.errors import CliError
from sim.faults import nan_attitude, without_position
from tests.autonomy.fault_harness import (
    CLOCK_ZERO_PREFIX,
    FaultyLoop,
    cruising,
    faulty_loop,
    first_event,
    frame_times,
    low_config,
    low_profile,
    validate_outputs,
)
from tests.autonomy.fault_injection import FailsOnCall
from tests.autonomy.test_app_closed_loop import events, until
from tests.helpers import REPO, shared_file

FLUSH_INTERVAL_S = 1.0
# Perception latency between a frame's capture and its row in frames.csv, plus one poll of the writer.
FLUSH_SLACK_S = 0.6
HELD_SPEED_MPS = 1.5
MIN_BRAKING_MPS2 = 0.2
MATRIX_FILE = REPO / "runs" / "fault_matrix.md"


@dataclass
class Measured:
    """What one row observed; the test asserts on it and the matrix prints it."""

    action: str = ""
    reaction_s: float | None = None
    event: str = ""
    problems: list[str] = field(default_factory=list)
    outcome: str = ""
    notes: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Row:
    fault: str
    expected_action: str
    bound_s: float | None
    outcomes: tuple[str, ...]
    run: Callable[[Path], Measured]
    slow: bool = False
    known_bug: str = ""


# ---- shared pieces of a row ---------------------------------------------------------------------


def speed_mps(loop: ClosedLoop) -> float:
    return math.hypot(*loop.vehicle.truth().vel_ned)


def check_held(loop: ClosedLoop, speed_at_hold: float, held_for_s: float, measured: Measured) -> float:
    """The vehicle's true speed now; a problem unless it has stopped or is braking at ``MIN_BRAKING_MPS2``.

    The governor slews the commanded velocity from the measured one, so a hold from a fast climb
    brakes over seconds; the braking rate measured goes into the matrix.
    """
    held = speed_mps(loop)
    rate = (speed_at_hold - held) / max(held_for_s, 1e-3)
    measured.notes.append(f"braking {rate:.2f} m/s2")
    if held > HELD_SPEED_MPS and rate < MIN_BRAKING_MPS2:
        measured.problems.append(
            f"still moving at {held:.1f} m/s ({speed_at_hold:.1f} m/s when the hold began {held_for_s:.1f} s before)"
        )
    return held


def flushed_through(out: Path, fault_s: float, measured: Measured) -> None:
    """Record a problem unless frames.csv on disk already reaches back to the flush interval before the fault."""
    times = [t for t in frame_times(out) if t <= fault_s]
    newest = max(times, default=-math.inf)
    if newest < fault_s - FLUSH_INTERVAL_S - FLUSH_SLACK_S:
        measured.problems.append(f"frames.csv on disk ends at {newest:.2f} s, fault at {fault_s:.2f} s")


def perception_gap(out: Path, start_s: float, end_s: float) -> float:
    """The longest wait between processed frames (frames.csv) from just before ``start_s`` to ``end_s``."""
    times = [t for t in frame_times(out) if start_s - FLUSH_INTERVAL_S <= t <= end_s]
    return max((b - a for a, b in zip(times, times[1:])), default=math.inf)


async def react(out: Path, fault_s: float, kind: str, timeout_s: float, **fields: object) -> dict:
    await until(lambda: first_event(out, kind, after_s=fault_s, **fields) is not None, timeout_s=timeout_s)
    return first_event(out, kind, after_s=fault_s, **fields)


def hold_row(
    inject: Callable[[FaultyLoop], None], clear: Callable[[FaultyLoop], None], condition: str, fault_s: float = 2.5
) -> Callable[[Path], Measured]:
    """A fault the app must answer with a failsafe hold on ``condition``, then resume when it clears."""

    def run(tmp_path: Path) -> Measured:
        measured = Measured()
        fl = faulty_loop(tmp_path)
        out = fl.out

        async def script(loop: ClosedLoop) -> None:
            await until(lambda: cruising(loop), timeout_s=30.0)
            start = loop.clock()
            inject(fl)
            event = await react(out, start, "failsafe", 5.0, condition=condition)
            hold_s, moving = loop.clock(), speed_mps(loop)
            measured.reaction_s = event["time_s"] - start
            measured.event = f"failsafe {condition}"
            await asyncio.sleep(max(start + fault_s - loop.clock(), 1.0))
            flushed_through(out, start, measured)
            held = check_held(loop, moving, loop.clock() - hold_s, measured)
            measured.action = f"hold ({event['action']}; {moving:.1f} -> {held:.1f} m/s)"
            cleared_from = loop.clock()
            clear(fl)
            await react(out, cleared_from, "failsafe_cleared", 10.0, condition=condition)
            processed = loop.app.stats.processed
            await until(lambda: loop.app.stats.processed >= processed + 5, timeout_s=10.0)
            measured.outcome = "resumed"
            loop.app.request_stop("fault row complete")

        summary = fl.run(script)
        measured.problems += validate_outputs(out)
        if summary["stop_reason"] != "fault row complete":
            measured.outcome = f"ended: {summary['stop_reason']}"
        return measured

    return run


# ---- the rows -------------------------------------------------------------------------------------


def link_cut(cut_s: float) -> Callable[[Path], Measured]:
    """The radio goes silent both ways: the app holds on stale telemetry, the autopilot's own failsafe holds
    the vehicle, and the app re-enters offboard once the link returns."""

    def run(tmp_path: Path) -> Measured:
        measured = Measured()
        fl = faulty_loop(tmp_path)
        out = fl.out

        async def script(loop: ClosedLoop) -> None:
            await until(lambda: cruising(loop), timeout_s=30.0)
            start = loop.clock()
            fl.relay.cut(True)
            event = await react(out, start, "failsafe", 5.0, condition="telemetry_stale")
            measured.reaction_s = event["time_s"] - start
            await until(lambda: loop.vehicle.truth().mode == "HOLD", timeout_s=5.0)
            hold_s, moving = loop.clock(), speed_mps(loop)
            autopilot_s = hold_s - start
            await asyncio.sleep(max(start + cut_s - loop.clock(), 0.0))
            flushed_through(out, start, measured)
            held = check_held(loop, moving, loop.clock() - hold_s, measured)
            measured.action = (
                f"app hold in {measured.reaction_s:.2f} s + autopilot HOLD in {autopilot_s:.1f} s "
                f"({moving:.1f} -> {held:.1f} m/s)"
            )
            back = loop.clock()
            fl.relay.cut(False)
            await react(out, back, "link_restored", 15.0)
            await until(lambda: loop.vehicle.truth().mode == "OFFBOARD", timeout_s=5.0)
            measured.event = "failsafe telemetry_stale, link_lost, link_restored"
            measured.notes.append(f"offboard again {loop.clock() - back:.1f} s after the link returned")
            measured.outcome = "resumed"
            loop.app.request_stop("fault row complete")

        summary = fl.run(script)
        measured.problems += validate_outputs(out)
        if first_event(out, "link_lost") is None:
            measured.problems.append("no link_lost event")
        if first_event(out, "forced") is not None:
            measured.problems.append("the link-loss hold was taken for a pilot takeover")
        if summary["stop_reason"] != "fault row complete":
            measured.outcome = f"ended: {summary['stop_reason']}"
        return measured

    return run


def camera_disappears(tmp_path: Path) -> Measured:
    """The camera is unplugged: frames end for good; the app holds on stalled perception and keeps flying
    safely (telemetry, governor) until stopped."""
    measured = Measured()
    fl = faulty_loop(tmp_path)
    out = fl.out

    async def script(loop: ClosedLoop) -> None:
        await until(lambda: cruising(loop), timeout_s=30.0)
        start = loop.clock()
        fl.camera.disappear()
        await react(out, start, "camera_ended", 3.0)
        event = await react(out, start, "failsafe", 5.0, condition="perception_stalled")
        hold_s, moving = loop.clock(), speed_mps(loop)
        measured.reaction_s = event["time_s"] - start
        await asyncio.sleep(2.0)
        flushed_through(out, start, measured)
        held = check_held(loop, moving, loop.clock() - hold_s, measured)
        measured.action = f"hold ({moving:.1f} -> {held:.1f} m/s)"
        measured.event = "camera_ended, failsafe perception_stalled"
        loop.app.request_stop("camera lost")

    summary = fl.run(script)
    measured.problems += validate_outputs(out)
    shutdown = first_event(out, "shutdown")
    if shutdown is None or not shutdown["offboard_stopped"]:
        measured.problems.append(f"no clean shutdown: {shutdown}")
    measured.outcome = (
        "ended cleanly (hold until stopped)"
        if summary["stop_reason"] == "camera lost"
        else f"ended: {summary['stop_reason']}"
    )
    return measured


def perception_exception(tmp_path: Path) -> Measured:
    measured = Measured()
    wrapped: list[FailsOnCall] = []

    def wrap(detector):
        wrapped.append(FailsOnCall(detector))
        return wrapped[0]

    fl = faulty_loop(tmp_path, wrap_detector=wrap)
    out = fl.out

    async def script(loop: ClosedLoop) -> None:
        await until(lambda: cruising(loop), timeout_s=30.0)
        start = loop.clock()
        wrapped[0].arm()
        event = await react(out, start, "failsafe", 5.0, condition="perception_stalled")
        measured.reaction_s = event["time_s"] - start
        measured.action = "hold, worker restarted"
        await react(out, start, "perception_restarted", 5.0)
        await react(out, start, "failsafe_cleared", 10.0, condition="perception_stalled")
        flushed_through(out, start, measured)
        processed = loop.app.stats.processed
        await until(lambda: loop.app.stats.processed >= processed + 5, timeout_s=10.0)
        measured.event = "perception_error, failsafe perception_stalled, perception_restarted"
        measured.outcome = "resumed"
        loop.app.request_stop("fault row complete")

    summary = fl.run(script)
    measured.problems += validate_outputs(out)
    if first_event(out, "perception_error") is None:
        measured.problems.append("no perception_error event")
    if summary["stop_reason"] != "fault row complete":
        measured.outcome = f"ended: {summary['stop_reason']}"
    return measured


def model_deleted(tmp_path: Path) -> Measured:
    """The ONNX file vanishes mid-run: the loaded session keeps perceiving; a restart refuses the missing model."""
    source = shared_file("models/yolov8n-seg-320-fp32.onnx")
    model = tmp_path / "model" / source.name
    model.parent.mkdir()
    shutil.copyfile(source, model)
    measured = Measured()
    fl = faulty_loop(tmp_path / "run", model=str(model))
    out = fl.out
    window: list[float] = []

    async def script(loop: ClosedLoop) -> None:
        await until(lambda: cruising(loop), timeout_s=30.0)
        start = loop.clock()
        model.unlink()
        processed = loop.app.stats.processed
        await until(lambda: loop.app.stats.processed >= processed + 5, timeout_s=10.0)
        window.extend((start, loop.clock()))
        flushed_through(out, start, measured)
        measured.action = "continue (the session is in memory)"
        loop.app.request_stop("fault row complete")

    summary = fl.run(script)
    measured.reaction_s = perception_gap(out, *window)
    measured.problems += validate_outputs(out)
    if first_event(out, "perception_error") is not None:
        measured.problems.append("perception failed although the session was loaded")
    try:
        ClosedLoop(tmp_path / "restart", config=low_config(), profile=low_profile(), model=str(model))
        measured.problems.append("a restart accepted the deleted model")
    except CliError as exc:
        if str(model) not in str(exc):
            measured.problems.append(f"the restart error does not name the model: {exc}")
        measured.notes.append(f"restart refused: {str(exc)[:60]}")
    measured.event = "none in flight; restart refused naming the path"
    measured.outcome = (
        "ended cleanly; restart refused"
        if summary["stop_reason"] == "fault row complete"
        else f"ended: {summary['stop_reason']}"
    )
    return measured


def disk_full(tmp_path: Path) -> Measured:
    """The run folder's file system fills up, then frees: the app flies on, and nothing buffered is lost."""
    disk = tmp_path / "disk"
    disk.mkdir()
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=8m", "tmpfs", str(disk)], capture_output=True, text=True
    )
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs to fill ({mounted.stderr.strip()}); no disk-full row")
    measured = Measured(notes=["tmpfs 8 MiB"])
    try:
        out = disk / "run"
        out.mkdir()
        # The simulator's own truth is not the app's output: it stays off the full disk.
        (tmp_path / "world").mkdir()
        (out / "world").symlink_to(tmp_path / "world")
        fl = faulty_loop(out)
        filler = disk / "filler"
        errors = _LogErrors()

        async def script(loop: ClosedLoop) -> None:
            await until(lambda: cruising(loop), timeout_s=30.0)
            start = loop.clock()
            fill(filler)
            await asyncio.sleep(2.5)
            flushed_through(out, start, measured)
            measured.action = "continue flying"
            if loop.vehicle.truth().mode != "OFFBOARD":
                measured.problems.append(f"vehicle left offboard on a full disk: {loop.vehicle.truth().mode}")
            full_until = loop.clock()
            in_flight = sum("No space left" in m for m in errors.messages)
            measured.notes.append(f"{in_flight} writes met ENOSPC in flight (tmpfs pages absorb small appends)")
            filler.unlink()
            await asyncio.sleep(FLUSH_INTERVAL_S + 1.0)
            measured.reaction_s = perception_gap(out, start, loop.clock())
            kept = [t for t in frame_times(out) if start + 0.5 <= t <= full_until - 0.5]
            if not kept:
                measured.problems.append("frames processed while the disk was full were lost")
            measured.notes.append(f"{len(kept)} frames from the full-disk window written after it freed")
            # Full again for the shutdown: its new files (summary, manifest) cannot be written at all.
            fill(filler)
            loop.app.request_stop("fault row complete")

        with errors:
            try:
                fl.run(script)
            except OSError as exc:
                # ClosedLoop.run's own scored summary.json, after the app ended, meets the full disk too.
                measured.notes.append(f"demo summary not written: {exc.strerror}")
        filler.unlink(missing_ok=True)
        enospc = [message for message in errors.messages if "No space left" in message]
        measured.event = f"{len(enospc)} ENOSPC errors logged ('writing outputs failed')" if enospc else ""
        if not enospc:
            measured.problems.append("the full disk was never logged")
        measured.problems += validate_outputs(out)
        shutdown = first_event(out, "shutdown")
        measured.outcome = (
            "resumed, then shut down on a full disk"
            if shutdown is not None and shutdown["reason"] == "fault row complete" and shutdown["offboard_stopped"]
            else f"shutdown: {shutdown}"
        )
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True)
    return measured


def fill(path: Path) -> None:
    """Write ``path`` until its file system has not one byte left."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT)
    try:
        for chunk in (1 << 20, 1 << 12, 1):
            try:
                while True:
                    os.write(fd, b"\0" * chunk)
            except OSError:
                pass
    finally:
        os.close(fd)


class _LogErrors:
    """Collects the error records logged while active (the log file itself may sit on the full disk)."""

    def __init__(self) -> None:
        self.messages: list[str] = []

    def __enter__(self) -> "_LogErrors":
        outer = self

        class Handler(logging.Handler):
            def emit(self, record: logging.LogRecord) -> None:
                outer.messages.append(record.getMessage())

        self._handler = Handler(level=logging.ERROR)
        logging.getLogger().addHandler(self._handler)
        return self

    def __exit__(self, *_exc: object) -> None:
        logging.getLogger().removeHandler(self._handler)


def clock_jump(tmp_path: Path) -> Measured:
    """The wall clock jumps an hour forward, then back: the app runs on monotonic time and does not notice."""
    measured = Measured()
    fl = faulty_loop(tmp_path)
    out = fl.out
    real_time = time.time
    offset = {"s": 0.0}
    jump = {"start_s": math.inf}

    async def script(loop: ClosedLoop) -> None:
        await until(lambda: cruising(loop), timeout_s=30.0)
        start = jump["start_s"] = loop.clock()
        offset["s"] = 3600.0
        await asyncio.sleep(1.5)
        offset["s"] = -3600.0
        await asyncio.sleep(1.5)
        offset["s"] = 0.0
        flushed_through(out, start, measured)
        processed = loop.app.stats.processed
        await until(lambda: loop.app.stats.processed >= processed + 5, timeout_s=10.0)
        measured.reaction_s = perception_gap(out, start, loop.clock())
        measured.outcome = "continued"
        loop.app.request_stop("fault row complete")

    patch = pytest.MonkeyPatch()
    patch.setattr(time, "time", lambda: real_time() + offset["s"])
    try:
        summary = fl.run(script)
    finally:
        patch.undo()
    # A start-up stall on a loaded machine is not the jump's doing: judge only what followed it.
    failsafes = [e for e in events(out) if e["kind"] == "failsafe" and e["time_s"] >= jump["start_s"]]
    if failsafes:
        measured.problems.append(f"a wall-clock jump raised failsafes: {failsafes}")
    measured.action = "continue (no failsafe)"
    measured.event = "none (times stay ordered)"
    measured.problems += validate_outputs(out)
    if summary["stop_reason"] != "fault row complete":
        measured.outcome = f"ended: {summary['stop_reason']}"
    return measured


# ---- the signal rows: the mission as its own process ------------------------------------------------


class Mission:
    """``python -m tests.autonomy.fault_harness`` into ``out``, with its run clock known to this process."""

    def __init__(self, out: Path) -> None:
        self.out = out
        self.process = subprocess.Popen(
            [sys.executable, "-m", "tests.autonomy.fault_harness", "--out", str(out)],
            cwd=REPO,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        line = self.process.stdout.readline()
        if not line.startswith(CLOCK_ZERO_PREFIX):
            self.process.kill()
            raise AssertionError(f"the mission did not start: {line}{self.process.stdout.read()}")
        self.zero = float(line[len(CLOCK_ZERO_PREFIX) :])

    def clock(self) -> float:
        return time.monotonic() - self.zero

    def wait_airborne(self, timeout_s: float = 40.0) -> None:
        deadline = time.monotonic() + timeout_s
        while first_event(self.out, "mode_change", source="mission", to="TRANSIT") is None:
            assert self.process.poll() is None, self.process.stdout.read()
            assert time.monotonic() < deadline, "the mission never got airborne in offboard"
            time.sleep(0.1)

    def finish(self, timeout_s: float = 30.0) -> tuple[int, str]:
        try:
            output, _ = self.process.communicate(timeout=timeout_s)
        finally:
            if self.process.poll() is None:
                self.process.kill()
        return self.process.returncode, output


def sigterm(tmp_path: Path) -> Measured:
    measured = Measured()
    out = tmp_path / "run"
    mission = Mission(out)
    mission.wait_airborne()
    time.sleep(1.5)
    start = mission.clock()
    mission.process.send_signal(signal.SIGTERM)
    code, output = mission.finish()
    if code != 0:
        measured.problems.append(f"exit {code}: {output[-500:]}")
    shutdown = first_event(out, "shutdown")
    if shutdown is None:
        measured.problems.append("no shutdown event")
        return measured
    measured.reaction_s = shutdown["time_s"] - start
    measured.event = f"shutdown (reason {shutdown['reason']})"
    if shutdown["reason"] != "signal SIGTERM" or not shutdown["offboard_stopped"] or not shutdown["held"]:
        measured.problems.append(f"shutdown did not stop offboard and hold: {shutdown}")
    flushed_through(out, start, measured)
    measured.action = "stop offboard, hold, flush, exit 0"
    measured.problems += validate_outputs(out)
    measured.outcome = "ended cleanly" if code == 0 else f"exit {code}"
    return measured


def sigkill(tmp_path: Path) -> Measured:
    """Killed outright: nothing runs, so the files on disk must already be valid; a restart (a new run
    folder, as every start gets) flies again."""
    measured = Measured()
    out = tmp_path / "run"
    mission = Mission(out)
    mission.wait_airborne()
    time.sleep(1.5)
    start = mission.clock()
    mission.process.send_signal(signal.SIGKILL)
    mission.finish()
    measured.action = "none (process gone; the vehicle dies with it in this sim)"
    measured.problems += [f"after the kill: {p}" for p in validate_outputs(out)]
    flushed_through(out, start, measured)
    if first_event(out, "shutdown") is not None:
        measured.problems.append("a killed process logged a shutdown")
    restart = Mission(tmp_path / "restart")
    restart.wait_airborne()
    restart_s = restart.clock()
    restart.process.send_signal(signal.SIGTERM)
    code, output = restart.finish()
    if code != 0:
        measured.problems.append(f"the restart exited {code}: {output[-500:]}")
    measured.notes.append(f"restart cruising after {restart_s:.1f} s")
    measured.problems += [f"after the restart: {p}" for p in validate_outputs(tmp_path / "restart")]
    measured.problems += [f"killed run after the restart: {p}" for p in validate_outputs(out)]
    measured.event = "none (killed); the restart logs started .. shutdown"
    measured.outcome = "restart resumed the mission, then ended cleanly" if code == 0 else f"restart exit {code}"
    return measured


ROWS = (
    Row(
        "MAVLink link cut 2 s",
        "hold (app) + autopilot HOLD, resume offboard",
        1.5,
        ("resumed",),
        link_cut(2.0),
        slow=True,
    ),  # the default suite has it end to end in test_app_closed_loop's link-loss test
    Row(
        "MAVLink link cut 10 s",
        "hold (app) + autopilot HOLD, resume offboard",
        1.5,
        ("resumed",),
        link_cut(10.0),
        slow=True,
    ),
    Row(
        "telemetry NaNs (attitude)",
        "hold, stop geotagging",
        1.5,
        ("resumed",),
        hold_row(lambda fl: fl.relay.set_filter(nan_attitude), lambda fl: fl.relay.set_filter(None), "telemetry_stale"),
        slow=True,
    ),
    Row(
        "GPS loss",
        "hold, stop geotagging",
        1.5,
        ("resumed",),
        hold_row(
            lambda fl: (fl.loop.vehicle.set_gps_fix(False), fl.relay.set_filter(without_position)),
            lambda fl: (fl.loop.vehicle.set_gps_fix(True), fl.relay.set_filter(None)),
            "telemetry_stale",
        ),
    ),
    Row(
        "frozen frames (camera stalls 3 s)",
        "hold, stop geotagging",
        1.5,
        ("resumed",),
        hold_row(
            lambda fl: fl.camera.freeze(True), lambda fl: fl.camera.freeze(False), "perception_stalled", fault_s=3.0
        ),
        slow=True,
    ),
    Row(
        "camera disappears",
        "hold until stopped",
        1.5,
        ("ended cleanly (hold until stopped)",),
        camera_disappears,
        slow=True,
    ),
    Row(
        "model file deleted mid-run",
        "continue (no perception gap)",
        1.0,
        ("ended cleanly; restart refused",),
        model_deleted,
        slow=True,
    ),
    Row(
        "perception exception", "hold, restart worker", 1.5, ("resumed",), perception_exception, slow=True
    ),  # likewise test_app_closed_loop's perception-failure test
    Row(
        "disk full (tmpfs)",
        "continue flying, buffer outputs",
        1.0,
        ("resumed, then shut down on a full disk",),
        disk_full,
        slow=True,
    ),
    Row(
        "SIGTERM mid-mission", "stop offboard, hold, flush, exit 0", 1.5, ("ended cleanly",), sigterm, slow=True
    ),  # likewise its SIGTERM test
    Row(
        "SIGKILL mid-mission",
        "none possible; files already valid; restart flies",
        None,
        ("restart resumed the mission, then ended cleanly",),
        sigkill,
        slow=True,
    ),
    Row("wall clock jumps +1 h / -1 h", "continue (no failsafe, no gap)", 1.0, ("continued",), clock_jump, slow=True),
)


def row_marks(row: Row) -> list:
    marks = [pytest.mark.slow] if row.slow else []
    if row.known_bug:
        marks.append(pytest.mark.xfail(reason=row.known_bug, strict=True))
    return marks


def row_id(row: Row) -> str:
    return re.sub(r"[^a-z0-9]+", "_", row.fault.lower()).strip("_")


@pytest.fixture(scope="module")
def matrix(request):
    results: dict[str, tuple[Row, Measured | None]] = {}
    yield results
    if not results:
        return
    table = format_matrix(results)
    MATRIX_FILE.parent.mkdir(parents=True, exist_ok=True)
    MATRIX_FILE.write_text(table + "\n")
    reporter = request.config.pluginmanager.getplugin("terminalreporter")
    capture = request.config.pluginmanager.getplugin("capturemanager")
    if reporter is not None and capture is not None:
        with capture.global_and_fixture_disabled():
            reporter.write_line("")
            reporter.write_line(f"fault matrix ({MATRIX_FILE}):")
            for line in table.splitlines():
                reporter.write_line(line)


def format_matrix(results: dict[str, tuple[Row, Measured | None]]) -> str:
    lines = [
        "| fault | expected action | action taken | reaction or max perception gap (s) | bound (s) | event logged | outputs valid | outcome |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row, measured in results.values():
        if measured is None:
            lines.append(f"| {row.fault} | {row.expected_action} | (did not finish) | | | | | FAILED |")
            continue
        reaction = "n/a" if measured.reaction_s is None else f"{measured.reaction_s:.2f}"
        bound = "n/a" if row.bound_s is None else f"{row.bound_s:.1f}"
        valid = "yes" if not measured.problems else "NO: " + "; ".join(measured.problems)[:120]
        outcome = measured.outcome + (f" ({'; '.join(measured.notes)})" if measured.notes else "")
        lines.append(
            f"| {row.fault} | {row.expected_action} | {measured.action} | {reaction} | {bound} | "
            f"{measured.event} | {valid} | {outcome} |"
        )
    return "\n".join(lines)


@pytest.mark.timeout(150)
@pytest.mark.parametrize("row", [pytest.param(r, id=row_id(r), marks=row_marks(r)) for r in ROWS])
def test_fault_row(row: Row, tmp_path: Path, matrix) -> None:
    matrix[row.fault] = (row, None)
    try:
        measured = row.run(tmp_path)
    except Exception as exc:
        matrix[row.fault] = (row, Measured(problems=[f"crashed: {exc!r}"[:200]], outcome="crashed"))
        raise
    matrix[row.fault] = (row, measured)
    assert not measured.problems, measured.problems
    assert measured.action, "no safe action was recorded"
    if row.bound_s is not None:
        assert measured.reaction_s is not None and measured.reaction_s <= row.bound_s + 1e-9, (
            f"reaction {measured.reaction_s} s exceeds {row.bound_s} s"
        )
    assert measured.event, "no event recorded the fault"
    assert measured.outcome in row.outcomes, measured.outcome
