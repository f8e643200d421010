"""``wildlive replay --telemetry SPEC``: each kind of SPEC opens the right telemetry; a bad one is a one-line error."""

from __future__ import annotations

import json
import math

import pytest
from pymap3d.vincenty import vdist

from autonomy.telemetry import (
    SpecTelemetry,
    SyntheticTelemetry,
    TlogReplay,
    UlogReplay,
    open_telemetry,
)
from perception.camera import CameraConfig, CameraMount
from perception.configuration import ConfigError
from tests.helpers import SHARED, shared_file

HOVER = "synthetic:lat=-0.0123,lon=36.9,alt=60,heading=30,pitch=-45"


def one_line_error(spec: str) -> str:
    with pytest.raises(ConfigError) as error:
        open_telemetry(spec)
    message = str(error.value)
    assert "\n" not in message and message.strip() == message, message
    return message


def write_scene(folder, truth: bool = True) -> list[dict]:
    """A rendered scene's telemetry.jsonl (five frames at 10 fps, flying north) and, with ``truth``, animals.csv."""
    folder.mkdir(parents=True, exist_ok=True)
    records = [
        {
            "time_s": i / 10.0,
            "lat": -0.2 + i * 1e-5,
            "lon": 36.8,
            "alt_amsl_m": 1660.0,
            "alt_rel_m": 60.0,
            "roll_deg": 0.0,
            "pitch_deg": 0.0,
            "yaw_deg": 0.0,
            "gimbal_pitch_deg": -60.0,
            "gimbal_yaw_deg": 0.0,
            "gimbal_frame": "body",
        }
        for i in range(5)
    ]
    (folder / "telemetry.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    if truth:
        (folder / "animals.csv").write_text(
            "frame,time_s,animal_id,species,lat,lon,alt_amsl_m,east_m,north_m,heading_deg,in_view\n"
            "1,0.0,1,zebra,-0.1995,36.8,1600.0,0.0,55.0,90.0,1\n"
        )
    return records


# ---- recorded logs ---------------------------------------------------------------------------


def test_tlog_spec_replays_the_log_over_its_span():
    path = shared_file("telemetry/vtol.tlog")
    telemetry = open_telemetry(str(path))
    assert telemetry.kind == "tlog" and isinstance(telemetry.source, TlogReplay)
    states = telemetry.source.states
    assert (telemetry.start_s, telemetry.end_s) == (states[0].time_s, states[-1].time_s)
    assert telemetry.end_s - telemetry.start_s > 200.0  # the log is 207 s long
    assert telemetry.hfov_deg is None and telemetry.scene_dir is None
    middle = telemetry.source.state_at((telemetry.start_s + telemetry.end_s) / 2)
    assert middle.position_valid and -90.0 <= middle.lat_deg <= 90.0


def test_a_log_without_gimbal_messages_puts_the_camera_at_the_configured_mount():
    path = shared_file("telemetry/vtol.tlog")
    camera = CameraConfig(mount=CameraMount.FIXED, mount_pitch_deg=-30.0, mount_yaw_deg=15.0)
    states = open_telemetry(str(path), camera).source.states
    assert {(s.gimbal_pitch_deg, s.gimbal_yaw_deg) for s in states if s.gimbal_valid} == {(-30.0, 15.0)}
    nadir = open_telemetry(str(path)).source.states
    assert {(s.gimbal_pitch_deg, s.gimbal_yaw_deg) for s in nadir if s.gimbal_valid} == {(-90.0, 0.0)}


def ulog_files() -> list:
    return sorted((SHARED / "telemetry").glob("*.ulg"))


@pytest.mark.parametrize("name", [p.name for p in ulog_files()] or ["(no .ulg in ../shared/telemetry)"])
def test_ulg_spec_replays_the_ulog(name):
    path = shared_file(f"telemetry/{name}")
    telemetry = open_telemetry(str(path))
    assert telemetry.kind == "ulog" and isinstance(telemetry.source, UlogReplay)
    states = telemetry.source.states
    assert (telemetry.start_s, telemetry.end_s) == (states[0].time_s, states[-1].time_s)
    assert telemetry.end_s > telemetry.start_s
    assert telemetry.hfov_deg is None and telemetry.scene_dir is None


# ---- rendered scenes -------------------------------------------------------------------------


@pytest.mark.parametrize("by", ["file", "folder"])
def test_scene_telemetry_by_file_or_folder_names_the_scene_folder(tmp_path, by):
    scene = tmp_path / "scene"
    records = write_scene(scene)
    telemetry = open_telemetry(str(scene / "telemetry.jsonl" if by == "file" else scene))
    assert telemetry.kind == "scene" and isinstance(telemetry.source, SyntheticTelemetry)
    assert telemetry.scene_dir == scene
    assert (telemetry.start_s, telemetry.end_s) == (0.0, 0.4)
    state = telemetry.source.state_at(0.2)
    assert state.lat_deg == pytest.approx(records[2]["lat"], abs=1e-12)
    assert state.gimbal_pitch_deg == -60.0


def test_scene_without_animals_has_no_truth_to_score_against(tmp_path):
    write_scene(tmp_path / "scene", truth=False)
    telemetry = open_telemetry(str(tmp_path / "scene"))
    assert telemetry.kind == "scene" and telemetry.scene_dir is None


# ---- synthetic -------------------------------------------------------------------------------


def test_synthetic_hover_stays_put_with_the_camera_as_given():
    telemetry = open_telemetry(HOVER + ",yaw=-20,hfov=68.2,ground=1620")
    assert telemetry.kind == "synthetic" and isinstance(telemetry.source, SpecTelemetry)
    assert telemetry.start_s is None and telemetry.end_s is None  # answers any time
    assert telemetry.hfov_deg == 68.2 and telemetry.scene_dir is None
    for t in (-5.0, 0.0, 0.5, 3600.0):
        state = telemetry.source.state_at(t)
        assert state.time_s == t
        assert (state.lat_deg, state.lon_deg) == pytest.approx((-0.0123, 36.9), abs=1e-12)
        assert (state.alt_rel_m, state.alt_amsl_m) == (60.0, 1680.0)
        assert state.vel_ned_mps == (0.0, 0.0, 0.0)
        assert (state.roll_deg, state.pitch_deg, state.yaw_deg) == (0.0, 0.0, 30.0)
        assert (state.gimbal_pitch_deg, state.gimbal_yaw_deg, state.gimbal_frame.value) == (-45.0, -20.0, "vehicle")
        assert state.valid and state.gimbal_valid and state.armed and state.flight_mode == "SYNTHETIC"


def test_synthetic_defaults_no_gimbal_yaw_no_hfov_and_ground_at_sea_level():
    telemetry = open_telemetry(HOVER)
    state = telemetry.source.state_at(0.0)
    assert telemetry.hfov_deg is None
    assert state.gimbal_yaw_deg == 0.0 and state.alt_amsl_m == 60.0


@pytest.mark.parametrize("course", [0.0, 90.0, 225.0, -45.0, 359.0])
def test_synthetic_flight_covers_speed_times_t_along_the_course(course):
    speed = 12.0
    source = open_telemetry(f"{HOVER},speed={speed},course={course}").source
    start = source.state_at(0.0)
    for t in (1.0, 25.0, -10.0):
        state = source.state_at(t)
        distance, azimuth = vdist(start.lat_deg, start.lon_deg, state.lat_deg, state.lon_deg)
        assert float(distance) == pytest.approx(speed * abs(t), abs=0.02)
        expected = course % 360.0 if t > 0 else (course + 180.0) % 360.0
        assert abs((float(azimuth) - expected + 180.0) % 360.0 - 180.0) < 0.01
        assert state.alt_amsl_m == 60.0 and state.yaw_deg == 30.0  # level flight, nose still at heading
        north, east, down = state.vel_ned_mps
        assert (north, east, down) == pytest.approx(
            (speed * math.cos(math.radians(course)), speed * math.sin(math.radians(course)), 0.0), abs=1e-9
        )


def test_synthetic_flight_without_a_course_flies_nose_first():
    source = open_telemetry(f"{HOVER},speed=8").source
    start, later = source.state_at(0.0), source.state_at(10.0)
    distance, azimuth = vdist(start.lat_deg, start.lon_deg, later.lat_deg, later.lon_deg)
    assert float(distance) == pytest.approx(80.0, abs=0.02) and float(azimuth) == pytest.approx(30.0, abs=0.01)


REQUIRED = "lat=-0.0123,lon=36.9,alt=60,heading=30,pitch=-45"


@pytest.mark.parametrize(
    "spec, key",
    [
        (f"synthetic:{REQUIRED},altitude=60", "altitude"),
        ("synthetic:lon=36.9,alt=60,heading=30,pitch=-45", "lat"),
        ("synthetic:lat=-0.0123,alt=60,heading=30,pitch=-45", "lon"),
        ("synthetic:lat=-0.0123,lon=36.9,heading=30,pitch=-45", "alt"),
        ("synthetic:lat=-0.0123,lon=36.9,alt=60,pitch=-45", "heading"),
        ("synthetic:lat=-0.0123,lon=36.9,alt=60,heading=30", "pitch"),
        ("synthetic:lat=north,lon=36.9,alt=60,heading=30,pitch=-45", "lat"),
        (f"synthetic:{REQUIRED},speed=fast", "speed"),
        (f"synthetic:{REQUIRED},hfov=true", "hfov"),
        (f"synthetic:{REQUIRED},yaw=nan", "yaw"),
        (f"synthetic:{REQUIRED},course=inf", "course"),
        ("synthetic:lat=90.5,lon=36.9,alt=60,heading=30,pitch=-45", "lat"),
        ("synthetic:lat=-90.5,lon=36.9,alt=60,heading=30,pitch=-45", "lat"),
        ("synthetic:lat=-0.0123,lon=180.5,alt=60,heading=30,pitch=-45", "lon"),
        ("synthetic:lat=-0.0123,lon=36.9,alt=0,heading=30,pitch=-45", "alt"),
        ("synthetic:lat=-0.0123,lon=36.9,alt=1000.5,heading=30,pitch=-45", "alt"),
        ("synthetic:lat=-0.0123,lon=36.9,alt=60,heading=360.5,pitch=-45", "heading"),
        ("synthetic:lat=-0.0123,lon=36.9,alt=60,heading=30,pitch=-90.5", "pitch"),
        ("synthetic:lat=-0.0123,lon=36.9,alt=60,heading=30,pitch=30.5", "pitch"),
        (f"synthetic:{REQUIRED},yaw=-360.5", "yaw"),
        (f"synthetic:{REQUIRED},course=400", "course"),
        (f"synthetic:{REQUIRED},speed=-1", "speed"),
        (f"synthetic:{REQUIRED},speed=40.5", "speed"),
        (f"synthetic:{REQUIRED},hfov=0.5", "hfov"),
        (f"synthetic:{REQUIRED},hfov=179.5", "hfov"),
        (f"synthetic:{REQUIRED},ground=-600", "ground"),
        (f"synthetic:{REQUIRED},lat=1", "lat"),
        (f"synthetic:{REQUIRED},speed", "speed"),
        (f"synthetic:{REQUIRED},", "an empty entry"),
        (f"synthetic:{REQUIRED},=3", "'=3' is not key=value"),
        (f"synthetic:{REQUIRED},yaw=", "yaw"),
        ("synthetic:lat=0,lon=0,alt=60,heading=30,pitch=-45", "lat, lon"),
    ],
)
def test_bad_synthetic_key_is_a_one_line_error_naming_it(spec, key):
    message = one_line_error(spec)
    assert message.startswith(spec) and f": {key}" in message, message


def test_every_bad_key_is_named_in_the_one_line():
    message = one_line_error("synthetic:lat=100,lon=36.9,alt=60,heading=30,pitch=-45,zoom=2")
    assert ": lat: " in message and "zoom: unknown key" in message


@pytest.mark.parametrize(
    "spec",
    [
        f"synthetic:{REQUIRED}",
        "synthetic:lat=-90,lon=-180,alt=1000,heading=-360,pitch=-90,yaw=360,speed=40,course=360,hfov=179,ground=-500",
        "synthetic:lat=90,lon=180,alt=0.1,heading=360,pitch=30,speed=0,hfov=1",
    ],
)
def test_synthetic_limits_are_inclusive_where_documented(spec):
    assert open_telemetry(spec).source.state_at(1.0).position_valid


# ---- what is not a SPEC ----------------------------------------------------------------------


def test_missing_file_is_a_one_line_error_naming_it(tmp_path):
    missing = tmp_path / "flight.tlog"
    message = one_line_error(str(missing))
    assert str(missing) in message and "no such file" in message


@pytest.mark.parametrize("name", ["flight.csv", "flight.bin", "video.mp4"])
def test_other_files_are_refused_with_what_is_accepted(tmp_path, name):
    path = tmp_path / name
    path.write_bytes(b"0,1,2\n")
    message = one_line_error(str(path))
    assert str(path) in message
    assert all(kind in message for kind in ("synthetic:", ".tlog", ".ulg", "telemetry.jsonl"))


def test_folder_without_scene_telemetry_is_refused(tmp_path):
    message = one_line_error(str(tmp_path))
    assert str(tmp_path) in message and "telemetry.jsonl" in message


@pytest.mark.parametrize(
    "name, content",
    [
        ("flight.tlog", b"\x00" * 64),
        ("flight.ulg", b"not a ulog at all, just text\n" * 4),
        ("telemetry.jsonl", b'{"time_s": 0.0, "lat": -0.2}\n'),
        ("telemetry.jsonl", b"{not json\n"),
    ],
)
def test_unreadable_log_is_a_one_line_error_naming_the_file(tmp_path, name, content):
    path = tmp_path / name
    path.write_bytes(content)
    assert str(path) in one_line_error(str(path))
