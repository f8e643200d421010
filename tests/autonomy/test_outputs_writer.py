import csv
import errno
import hashlib
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

import geojson
import numpy as np
import pytest

from autonomy.config import AppConfig
from autonomy.geotag import Geotagger
from autonomy.outputs.atomic import AppendFile
from autonomy.outputs.events import EventKind, RunEvent
from autonomy.outputs.layout import create_run_folder
from autonomy.outputs.writer import RunWriter
from autonomy.types import GeoTrack, GimbalFrame, VehicleState
from perception.camera import CameraConfig
from perception.motio import read_mot
from perception.types import Track
from tests.helpers import REPO


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def geotrack(track_id: int, lat: float, lon: float, confident: bool = True, t: float = 1.0, **kw) -> GeoTrack:
    values = dict(
        track_id=track_id,
        species="zebra",
        confident=confident,
        lat_deg=lat,
        lon_deg=lon,
        alt_amsl_m=1780.25,
        error_m=3.5,
        ground_speed_mps=1.2,
        course_deg=45.0,
        first_seen_s=0.0,
        last_seen_s=t,
    )
    values.update(kw)
    return GeoTrack(**values)


def track(track_id: int, box, confident: bool, score: float = 0.8) -> Track:
    return Track(
        track_id=track_id,
        box=box,
        class_id=22,
        class_name="zebra",
        points=np.zeros((0, 2)),
        score=score,
        confident=confident,
        age=3,
    )


def test_geotags_csv_has_the_contracted_header_and_one_row_per_geotag(tmp_path: Path):
    with RunWriter(tmp_path / "run", AppConfig()) as writer:
        writer.write_geotags(0.5, 1, [geotrack(1, 0.02, 36.9), geotrack(2, 0.021, 36.901, confident=False)])
        writer.write_geotags(1.0, 2, [geotrack(1, 0.0201, 36.9001)])
    lines = (tmp_path / "run" / "tracks_geo.csv").read_text().splitlines()
    assert lines[0] == "time_s,track_id,species,lat,lon,alt,error_m,confident"
    rows = list(csv.DictReader(lines))
    assert [(float(r["time_s"]), int(r["track_id"]), r["confident"]) for r in rows] == [
        (0.5, 1, "1"),
        (0.5, 2, "0"),
        (1.0, 1, "1"),
    ]
    assert float(rows[2]["lat"]) == pytest.approx(0.0201, abs=1e-9)
    assert float(rows[2]["lon"]) == pytest.approx(36.9001, abs=1e-9)
    assert float(rows[0]["alt"]) == pytest.approx(1780.25) and float(rows[0]["error_m"]) == pytest.approx(3.5)


def test_mot_file_holds_only_confident_tracks_and_reads_back(tmp_path: Path):
    with RunWriter(tmp_path / "run", AppConfig()) as writer:
        writer.write_tracks(1, [track(4, (10, 20, 50, 80), True, 0.9), track(5, (0, 0, 5, 5), False)])
        writer.write_tracks(2, [track(4, (12, 22, 52, 82), True, 0.7)])
    rows = read_mot(tmp_path / "run" / "tracks.txt")
    np.testing.assert_allclose(rows[:, :7], [[1, 4, 10, 20, 40, 60, 0.9], [2, 4, 12, 22, 40, 60, 0.7]])
    assert (rows[:, 7:] == -1).all()


def test_tracks_geojson_is_rfc7946_with_latest_positions_and_stated_datum(tmp_path: Path):
    config = AppConfig.model_validate({"outputs": {"geoid_separation_m": -12.5}})
    with RunWriter(tmp_path / "run", config) as writer:
        writer.write_geotags(1.0, 1, [geotrack(7, 0.02, 36.9, t=1.0), geotrack(3, 0.03, 36.8, confident=False, t=1.0)])
        writer.write_geotags(
            2.0,
            2,
            [geotrack(7, 0.025, 36.95, t=2.0, alt_amsl_m=1790.0, error_m=4.25, ground_speed_mps=2.5, course_deg=300.0)],
        )
    text = (tmp_path / "run" / "tracks.geojson").read_text()
    document = geojson.loads(text)
    assert document.is_valid, document.errors()
    raw = json.loads(text)
    assert raw["type"] == "FeatureCollection"
    assert raw["altitude_datum"] == "WGS84 ellipsoid"
    by_id = {f["properties"]["track_id"]: f for f in raw["features"]}
    assert sorted(by_id) == [3, 7]
    lon, lat, alt = by_id[7]["geometry"]["coordinates"]
    assert (lon, lat) == (36.95, 0.025)  # RFC 7946: longitude first
    assert alt == pytest.approx(1790.0 - 12.5)  # height above the ellipsoid = MSL + N
    props = by_id[7]["properties"]
    assert props["alt_msl_m"] == pytest.approx(1790.0)
    assert props["last_seen_s"] == 2.0 and props["confident"] is True
    # The latest geotag's figures, not the first one's (3.5 m, 1.2 m/s, 45 degrees); first seen stays the first.
    assert (props["species"], props["error_m"], props["speed_mps"], props["course_deg"]) == ("zebra", 4.25, 2.5, 300.0)
    assert props["first_seen_s"] == 0.0
    assert by_id[3]["properties"]["confident"] is False
    assert (by_id[3]["properties"]["speed_mps"], by_id[3]["properties"]["course_deg"]) == (1.2, 45.0)


def test_geojson_speed_course_and_error_of_a_walking_zebra_match_the_worked_figures(tmp_path: Path):
    # Seen straight down from 100 m, a zebra walks south-east at 2 m/s for 12 s, geotagged at 5 frames a second,
    # and is right below the camera on the last frame.
    config = AppConfig()
    camera = CameraConfig(width=1920, height=1080, hfov_deg=70.0)
    focal = 960.0 / math.tan(math.radians(35.0))
    geotagger = Geotagger(camera, config.geotag.model_copy(update={"velocity_time_constant_s": 1.0}))
    with RunWriter(tmp_path / "run", config) as writer:
        for k in range(60):
            t = 0.2 * k
            north, east = math.sqrt(2.0) * (11.8 - t), -math.sqrt(2.0) * (11.8 - t)
            u, v = 960.0 + focal * east / 100.0, 540.0 - focal * north / 100.0
            state = VehicleState(
                t,
                -0.35,
                36.90,
                1880.0,
                100.0,
                (0.0, 0.0, 0.0),
                0.0,
                0.0,
                0.0,
                gimbal_pitch_deg=-90.0,
                gimbal_frame=GimbalFrame.EARTH,
            )
            writer.write_geotags(t, k + 1, geotagger.update([track(1, (u - 10, v - 10, u + 10, v + 10), True)], state))
    (feature,) = json.loads((tmp_path / "run" / "tracks.geojson").read_text())["features"]
    props = feature["properties"]
    assert props["speed_mps"] == pytest.approx(2.0, rel=0.01)
    assert props["course_deg"] == pytest.approx(135.0, abs=0.5)
    # At nadir only the tilt (both axes) and the GNSS terms remain: sqrt(2) * h * sigma_tilt with sigma_position.
    sigma = config.geotag
    nadir_error = math.hypot(math.sqrt(2.0) * 100.0 * math.radians(sigma.attitude_sigma_deg), sigma.position_sigma_m)
    assert props["error_m"] == pytest.approx(nadir_error, rel=1e-6)
    assert (props["first_seen_s"], props["last_seen_s"]) == (0.0, pytest.approx(11.8))


def test_events_are_one_json_object_per_line(tmp_path: Path):
    with RunWriter(tmp_path / "run", AppConfig()) as writer:
        writer.log_event(1.5, EventKind.MODE_CHANGE, old="TRANSIT", new="SEARCH")
        writer.log_event(2.0, EventKind.GOVERNOR_INTERVENTION, limit="min_distance_m", clearance_m=math.nan)
        writer.log_event(3.25, "failsafe", reason="telemetry stale", action="hold")
    records = [json.loads(line) for line in (tmp_path / "run" / "events.jsonl").read_text().splitlines()]
    assert records == [
        {"time_s": 1.5, "kind": "mode_change", "old": "TRANSIT", "new": "SEARCH"},
        {"time_s": 2.0, "kind": "governor_intervention", "limit": "min_distance_m", "clearance_m": None},
        {"time_s": 3.25, "kind": "failsafe", "reason": "telemetry stale", "action": "hold"},
    ]


def test_event_rejects_bad_kind_and_reserved_field_names():
    with pytest.raises(ValueError, match="snake_case"):
        RunEvent(0.0, "Mode Change")
    with pytest.raises(ValueError, match="time_s"):
        RunEvent(0.0, EventKind.FAILSAFE, {"time_s": 1})


def test_summary_is_replaced_whole(tmp_path: Path):
    with RunWriter(tmp_path / "run", AppConfig()) as writer:
        writer.write_summary({"animals_in_view": 3, "fps": 29.5})
        writer.write_summary({"animals_in_view": 4, "fps": float("inf")})
    assert json.loads((tmp_path / "run" / "summary.json").read_text()) == {"animals_in_view": 4, "fps": None}
    assert not list((tmp_path / "run").glob(".*.tmp"))


def test_manifest_traces_config_model_software_and_times(tmp_path: Path):
    model = tmp_path / "model.onnx"
    model.write_bytes(b"not really a model, but bytes to hash")
    config = AppConfig()
    before = datetime.now(timezone.utc)
    writer = RunWriter(tmp_path / "run-a", config, model_path=model)
    started = json.loads((tmp_path / "run-a" / "manifest.json").read_text())
    assert started["ended_utc"] is None
    writer.close()
    manifest = json.loads((tmp_path / "run-a" / "manifest.json").read_text())
    assert manifest["run_id"] == "run-a"
    assert manifest["model"]["sha256"] == hashlib.sha256(model.read_bytes()).hexdigest()
    assert manifest["software"]["version"] == metadata.version("wildlive")
    commit = manifest["software"]["git_commit"]
    assert commit is None or len(commit) == 40
    start = datetime.fromisoformat(manifest["started_utc"])
    end = datetime.fromisoformat(manifest["ended_utc"])
    assert start.tzinfo is not None and end.tzinfo is not None
    assert before.replace(microsecond=before.microsecond // 1000 * 1000) <= start <= end
    recorded = json.loads((tmp_path / "run-a" / "config.json").read_text())
    canonical = json.dumps(recorded, sort_keys=True, separators=(",", ":"))
    assert manifest["config_sha256"] == hashlib.sha256(canonical.encode()).hexdigest()
    other = AppConfig.model_validate({"outputs": {"flush_interval_s": 0.25}})
    RunWriter(tmp_path / "run-b", other).close()
    assert json.loads((tmp_path / "run-b" / "manifest.json").read_text())["config_sha256"] != manifest["config_sha256"]


def test_append_files_reach_disk_once_the_flush_interval_passes(tmp_path: Path):
    clock = FakeClock()
    writer = RunWriter(tmp_path / "run", AppConfig(), clock=clock)
    csv_path = tmp_path / "run" / "tracks_geo.csv"
    writer.write_geotags(0.1, 1, [geotrack(1, 0.02, 36.9)])
    assert len(csv_path.read_text().splitlines()) == 1, "a row reached disk before the flush interval"
    clock.now += writer.flush_interval_s * 0.5
    assert not writer.flush_if_due()
    clock.now += writer.flush_interval_s * 0.6
    assert writer.flush_if_due()
    assert len(csv_path.read_text().splitlines()) == 2
    writer.close()


def test_writing_after_close_is_an_error(tmp_path: Path):
    writer = RunWriter(tmp_path / "run", AppConfig())
    writer.close()
    writer.close()
    with pytest.raises(RuntimeError, match="closed"):
        writer.log_event(0.0, EventKind.SHUTDOWN)


_CRASHING_WRITER = textwrap.dedent(
    """
    import sys, time
    from autonomy.config import AppConfig
    from autonomy.outputs.writer import RunWriter
    from autonomy.types import GeoTrack

    writer = RunWriter(sys.argv[1], AppConfig.model_validate({"outputs": {"flush_interval_s": float(sys.argv[2])}}))
    print("ready", flush=True)
    frame = 0
    while True:
        frame += 1
        now = time.time()
        track = GeoTrack(frame % 5, "zebra", True, 0.02, 36.9, 1780.0, 2.0, 1.0, 0.0, 0.0, 1.0)
        writer.write_geotags(now, frame, [track])
        if frame % 10 == 0:
            writer.log_event(now, "heartbeat", frame=frame)
        time.sleep(0.005)
    """
)


def test_sigkill_loses_at_most_the_last_flush_interval(tmp_path: Path):
    interval = 0.3
    run_dir = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    child = subprocess.Popen(
        [sys.executable, "-c", _CRASHING_WRITER, str(run_dir), str(interval)],
        stdout=subprocess.PIPE,
        env=env,
        cwd=REPO,
    )
    try:
        assert child.stdout.readline().strip() == b"ready"
        time.sleep(1.5)
        killed_at = time.time()
        child.send_signal(signal.SIGKILL)
    finally:
        child.wait(timeout=10)
    assert child.returncode == -signal.SIGKILL

    text = (run_dir / "tracks_geo.csv").read_text()
    assert text.endswith("\n"), "a torn row was left behind"
    rows = list(csv.DictReader(text.splitlines()))
    times = [float(r["time_s"]) for r in rows]
    assert len(rows) > 20
    assert times == sorted(times)
    # Everything written before the last flush interval is on disk (slack for a loaded machine).
    assert times[-1] >= killed_at - interval - 0.35
    frames = [int(line.split(",")[0]) for line in (run_dir / "frames.csv").read_text().splitlines()[1:]]
    assert frames == list(range(1, len(frames) + 1)), "frames are missing in the middle"
    for line in (run_dir / "events.jsonl").read_text().splitlines():
        assert json.loads(line)["kind"] == "heartbeat"
    assert geojson.loads((run_dir / "tracks.geojson").read_text()).is_valid
    assert json.loads((run_dir / "manifest.json").read_text())["ended_utc"] is None


def test_a_full_disk_keeps_unwritten_lines_for_the_next_flush():
    full = Path("/dev/full")
    if not full.exists():
        pytest.skip("/dev/full is absent")
    handle = AppendFile(full)
    handle.append("time_s,track_id")
    with pytest.raises(OSError) as err:
        handle.flush(sync=False)
    assert err.value.errno == errno.ENOSPC
    assert handle.pending_bytes == len("time_s,track_id\n")


def test_starts_in_the_same_second_get_their_own_run_folders(tmp_path: Path):
    moment = time.time()
    first, second = create_run_folder(tmp_path, moment=moment), create_run_folder(tmp_path, moment=moment)
    assert first != second and first.is_dir() and second.is_dir()
    assert first.name == time.strftime("run-%Y%m%d-%H%M%S", time.localtime(moment))
    assert sorted([second.name, first.name]) == [first.name, second.name], "names still sort in start order"
    with ThreadPoolExecutor(8) as pool:
        together = list(pool.map(lambda _: create_run_folder(tmp_path, prefix="demo", moment=moment), range(8)))
    assert len(set(together)) == 8 and all(folder.is_dir() for folder in together)
