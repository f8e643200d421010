"""Scenario trajectory kind ``log``: a scene flown along a real autopilot log, with the camera fixed to the body."""

from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path

import cv2
import numpy as np
import pymap3d
import pytest
import yaml
from pyulog import ULog
from scipy.spatial.transform import Rotation

from autonomy.cli import main
from autonomy.geotag import Geotagger
from autonomy.telemetry import SyntheticTelemetry, TlogReplay, UlogReplay
from autonomy.telemetry.tlog import read_tlog_records
from perception.camera import CameraConfig, CameraMount
from perception.configuration import ConfigError
from sim.log_path import read_log_path
from sim.scenario import Scenario, load_scenario
from sim.world import PinholeView, World, sample_trajectory
from sim.world.species import SPECIES
from tests.helpers import REPO, shared_file

VTOL_SCENE = REPO / "configs" / "scenarios" / "vtol-log.yaml"


def angle_gap(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def scene(path: Path, **trajectory) -> dict:
    """A small scenario along ``path`` with its origin at the log's first position."""
    return {
        "name": "log_scene",
        "seed": 3,
        "duration_s": 2.0,
        "origin": "from_log",
        "camera": {"width": 320, "height": 180, "hfov_deg": 60.0, "fps": 2.0},
        "trajectory": {
            "kind": "log",
            "path": str(path),
            "start_s": 56.0,
            "gimbal_pitch_deg": -70.0,
            "gimbal_yaw_deg": 115.0,
            **trajectory,
        },
        "herds": [{"species": "zebra", "count": 2}],
    }


def write(tmp_path: Path, data: dict, name: str = "scene.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def test_tlog_path_is_the_raw_messages_at_their_own_receive_times_since_the_first_record():
    tlog = shared_file("telemetry/vtol.tlog")
    records, _ = read_tlog_records(tlog)
    start_us = records[0].time_us
    log = read_log_path(tlog)
    positions = [r for r in records if r.message.get_type() == "GLOBAL_POSITION_INT"]
    attitudes = [r for r in records if r.message.get_type() == "ATTITUDE"]
    assert len(positions) > 700 and len(attitudes) > 700
    for record in positions[5:-5:7]:
        m, sample = record.message, log.at((record.time_us - start_us) / 1e6)
        assert (sample.lat_deg, sample.lon_deg) == pytest.approx((m.lat / 1e7, m.lon / 1e7), abs=1e-9)
        assert sample.alt_amsl_m == pytest.approx(m.alt / 1e3, abs=1e-6)
        assert sample.alt_rel_m == pytest.approx(m.relative_alt / 1e3, abs=1e-6)
        assert sample.vel_ned_m_s == pytest.approx((m.vx / 100, m.vy / 100, m.vz / 100), abs=1e-6)
    for record in attitudes[5:-5:7]:
        m, sample = record.message, log.at((record.time_us - start_us) / 1e6)
        for got, logged in ((sample.roll_deg, m.roll), (sample.pitch_deg, m.pitch), (sample.yaw_deg, m.yaw)):
            assert angle_gap(got, math.degrees(logged)) < 1e-6


def test_log_time_is_the_replay_clock_of_the_same_tlog_and_ulog():
    """So that ``--offset start_s`` aligns a replay of the log with a scene rendered from ``start_s``."""
    tlog = shared_file("telemetry/vtol.tlog")
    replay, log = TlogReplay(tlog), read_log_path(tlog)
    for time_s in np.arange(40.0, 90.0, 0.37):
        state, sample = replay.state_at(float(time_s)), log.at(float(time_s))
        assert (sample.lat_deg, sample.lon_deg) == pytest.approx((state.lat_deg, state.lon_deg), abs=1e-9)
        assert sample.alt_rel_m == pytest.approx(state.alt_rel_m, abs=1e-6)
    ulog = shared_file("telemetry/sample_px4_events.ulg")
    replay, log = UlogReplay(ulog), read_log_path(ulog)
    for state in [s for s in replay.states if log.start_s <= s.time_s <= log.end_s][::9]:
        sample = log.at(state.time_s)
        assert (sample.lat_deg, sample.lon_deg) == pytest.approx((state.lat_deg, state.lon_deg), abs=1e-9)
        assert sample.alt_rel_m == pytest.approx(state.alt_rel_m, abs=1e-4)


@pytest.mark.parametrize(
    "name, position_topic, degrees_per_unit",
    [
        ("sample_px4_events.ulg", "vehicle_global_position", 1.0),
        # This log has no position estimate: its GPS receiver's 3D fixes (in 1e-7 degrees) stand in.
        ("sample_logging_tagged_and_default_params.ulg", "vehicle_gps_position", 1e-7),
    ],
)
def test_ulog_path_is_the_raw_topics_at_their_own_times(name, position_topic, degrees_per_unit):
    path = shared_file(f"telemetry/{name}")
    ulog = ULog(str(path))
    topics = {d.name: d.data for d in ulog.data_list if d.multi_id == 0}
    log = read_log_path(path)

    def covered(data):
        times = (data["timestamp"].astype(np.int64) - ulog.start_timestamp) / 1e6
        return [(k, float(t)) for k, t in enumerate(times) if log.start_s <= t <= log.end_s]

    position = topics[position_topic]
    fixed = position["fix_type"] >= 3 if "fix_type" in position else np.ones(len(position["timestamp"]), bool)
    fixes = [(k, t) for k, t in covered(position) if fixed[k]]
    assert len(fixes) >= 8
    for k, time_s in fixes:
        sample = log.at(time_s)
        expected = (position["lat"][k] * degrees_per_unit, position["lon"][k] * degrees_per_unit)
        assert (sample.lat_deg, sample.lon_deg) == pytest.approx(expected, abs=1e-9)
    attitude = topics["vehicle_attitude"]
    for k, time_s in covered(attitude)[::37]:
        w, x, y, z = (float(attitude[f"q[{n}]"][k]) for n in range(4))
        yaw, pitch, roll = Rotation.from_quat([x, y, z, w]).as_euler("ZYX", degrees=True)
        sample = log.at(time_s)
        assert angle_gap(sample.roll_deg, roll) < 1e-4 and angle_gap(sample.pitch_deg, pitch) < 1e-4
        assert angle_gap(sample.yaw_deg, yaw) < 1e-4


def test_log_poses_are_the_log_at_start_plus_t_about_the_scenario_origin():
    tlog = shared_file("telemetry/vtol.tlog")
    log = read_log_path(tlog)
    home_lat, home_lon, home_ground = log.home
    from_log = Scenario.model_validate(scene(tlog))
    assert (from_log.origin.lat_deg, from_log.origin.lon_deg) == (home_lat, home_lon)
    # An origin of the scenario's own, 300 m from the log's start: positions are relative to it.
    elsewhere = Scenario.model_validate(
        dict(scene(tlog), origin={"lat_deg": -35.3645, "lon_deg": 149.1680, "ground_alt_amsl_m": 1200.0})
    )
    for scenario in (from_log, elsewhere):
        origin = scenario.origin
        for t in (0.0, 0.6, 1.3, 7.9):
            pose = sample_trajectory(scenario.trajectory, t, origin).pose
            logged = log.at(56.0 + t)
            east, north, _ = pymap3d.geodetic2enu(
                logged.lat_deg,
                logged.lon_deg,
                origin.ground_alt_amsl_m,
                origin.lat_deg,
                origin.lon_deg,
                origin.ground_alt_amsl_m,
            )
            assert (pose.east_m, pose.north_m) == pytest.approx((east, north), abs=0.01)
            assert pose.up_m == pytest.approx(logged.alt_rel_m, abs=1e-9)
            assert (pose.roll_deg, pose.pitch_deg, pose.yaw_deg) == (logged.roll_deg, logged.pitch_deg, logged.yaw_deg)
            assert (pose.gimbal_frame, pose.gimbal_pitch_deg, pose.gimbal_yaw_deg) == ("body", -70.0, 115.0)
    with pytest.raises(ValueError, match="needs the scenario's origin"):
        sample_trajectory(from_log.trajectory, 0.0)


def test_relative_log_path_is_relative_to_the_scenario_file(tmp_path, monkeypatch):
    tlog = shared_file("telemetry/vtol.tlog")
    path = write(tmp_path, scene(Path(os.path.relpath(tlog, tmp_path))))
    monkeypatch.chdir(REPO / "sim")
    assert Path(load_scenario(path).trajectory.path) == tlog.resolve()
    assert Path(load_scenario(VTOL_SCENE).trajectory.path) == tlog.resolve()


@pytest.fixture(scope="module")
def vtol_render(tmp_path_factory) -> Path:
    shared_file("telemetry/vtol.tlog")
    out = tmp_path_factory.mktemp("vtol") / "run"
    assert main(["sim", "render", str(VTOL_SCENE), "--out", str(out), "--frames", "3", "--format", "frames"]) == 0
    return out


def test_rendered_telemetry_is_the_log_with_the_body_fixed_camera(vtol_render: Path):
    scenario = load_scenario(VTOL_SCENE)
    log = scenario.trajectory.log
    records = [json.loads(line) for line in (vtol_render / "telemetry.jsonl").read_text().splitlines()]
    assert len(records) == 3
    for record in records:
        logged = log.at(scenario.trajectory.start_s + record["time_s"])
        assert (record["lat"], record["lon"]) == pytest.approx((logged.lat_deg, logged.lon_deg), abs=2e-9)
        assert record["alt_rel_m"] == pytest.approx(logged.alt_rel_m, abs=1e-4)
        assert record["alt_amsl_m"] == pytest.approx(logged.alt_amsl_m, abs=0.01)  # the origin's ground is home's
        for key in ("roll_deg", "pitch_deg", "yaw_deg"):
            assert angle_gap(record[key], getattr(logged, key)) < 1e-4, key
        assert record["gimbal_frame"] == "body"
        assert (record["gimbal_roll_deg"], record["gimbal_pitch_deg"], record["gimbal_yaw_deg"]) == (0.0, -70.0, 115.0)
    resolved = load_scenario(vtol_render / "scenario.yaml")
    assert resolved.trajectory == scenario.trajectory and resolved.origin == scenario.origin


def test_vtol_scene_shows_zebras_in_the_masks(vtol_render: Path):
    rows = [line.split(",") for line in (vtol_render / "gt" / "gt.txt").read_text().splitlines()]
    for number in (1, 2, 3):
        ids = cv2.imread(str(vtol_render / "masks" / f"{number:06d}.png"), cv2.IMREAD_UNCHANGED)
        assert ids.shape == (720, 1280)
        in_mask = set(np.unique(ids)) - {0}
        assert len(in_mask) >= 2
        assert in_mask == {int(r[1]) for r in rows if int(r[0]) == number}
        assert {int(r[7]) for r in rows if int(r[0]) == number} == {22}


def test_vtol_scene_keeps_zebras_in_view_over_its_whole_length():
    shared_file("telemetry/vtol.tlog")
    scenario = load_scenario(VTOL_SCENE)
    camera, world = scenario.camera, World.from_scenario(scenario)
    in_view = []
    for number in range(scenario.frame_count):
        view = PinholeView(sample_trajectory(scenario.trajectory, number / camera.fps, scenario.origin).pose, camera)
        pixels = view.project(np.array([[a.east_m, a.north_m, a.up_m] for a in world.animals]))
        inside = (
            (pixels[:, 0] >= 0) & (pixels[:, 0] < camera.width) & (pixels[:, 1] >= 0) & (pixels[:, 1] < camera.height)
        )
        in_view.append(int(inside.sum()))
        world.step(1.0 / camera.fps)
    assert scenario.frame_count == 48 and min(in_view) >= 2
    heights = [sample_trajectory(scenario.trajectory, t, scenario.origin).pose.up_m for t in np.arange(0, 12, 0.5)]
    assert 40.0 <= min(heights) and max(heights) <= 63.0


def test_geotagging_the_rendered_boxes_with_a_fixed_mount_lands_on_the_animals(vtol_render: Path):
    """The camera the renderer used is the one autonomy's ``camera.mount: fixed`` geotagging assumes.

    Each ray is met with the plane of the zebras' backs (where the box centres are), so what is left is
    any disagreement between the renderer's and the geotagger's camera, not the animals' height.
    """
    telemetry = SyntheticTelemetry(vtol_render)
    scenario = load_scenario(vtol_render / "scenario.yaml")
    camera = scenario.camera.model_copy(
        update={"mount": CameraMount.FIXED, "mount_pitch_deg": -70.0, "mount_yaw_deg": 115.0}
    )
    geotagger = Geotagger(camera)
    back = SPECIES["zebra"].back_height_m
    truth = {}
    for line in (vtol_render / "animals.csv").read_text().splitlines()[1:]:
        row = line.split(",")
        truth[int(row[0]), int(row[2])] = (float(row[4]), float(row[5]))
    errors = []
    for line in (vtol_render / "gt" / "gt.txt").read_text().splitlines():
        frame, animal, x, y, w, h = (int(v) for v in line.split(",")[:6])
        if float(line.split(",")[8]) < 1.0:
            continue
        state = telemetry.state_at((frame - 1) / scenario.camera.fps)
        on_backs = dataclasses.replace(state, alt_rel_m=state.alt_rel_m - back)
        fix = geotagger.locate(x + w / 2.0, y + h / 2.0, on_backs)
        north, east, _ = pymap3d.geodetic2ned(fix.lat_deg, fix.lon_deg, 0.0, *truth[frame, animal], 0.0)
        errors.append(math.hypot(north, east))
    assert len(errors) >= 6
    assert max(errors) < 0.1


def test_a_body_camera_banks_with_the_airframe():
    """Banked right wing down by the logged roll, a nadir camera sees the point below it f*tan(roll) right of centre."""
    tlog = shared_file("telemetry/vtol.tlog")
    scenario = Scenario.model_validate(scene(tlog, gimbal_pitch_deg=-90.0, gimbal_yaw_deg=0.0))
    pose = dataclasses.replace(sample_trajectory(scenario.trajectory, 0.0, scenario.origin).pose, pitch_deg=0.0)
    assert pose.roll_deg > 10.0
    camera = CameraConfig(width=640, height=360, hfov_deg=60.0)
    u, v = PinholeView(pose, camera).project(np.array([[pose.east_m, pose.north_m, 0.0]]))[0]
    assert (u, v) == pytest.approx((320.0 + camera.fx * math.tan(math.radians(pose.roll_deg)), 180.0), abs=1e-6)


def test_bad_log_path_is_a_one_line_error_naming_the_key(tmp_path, capsys):
    garbage = tmp_path / "garbage.tlog"
    garbage.write_bytes(b"not a tlog " * 50)
    cut_ulog = tmp_path / "cut.ulg"
    cut_ulog.write_bytes(b"ULog\x01\x12")
    notes = tmp_path / "notes.txt"
    notes.write_text("a flight")
    cases = {
        tmp_path / "missing.tlog": "file not found",
        notes: "must end in .tlog or .ulg",
        garbage: "no MAVLink records",
        cut_ulog: "not a readable .ulg log",
        tmp_path: "must end in .tlog or .ulg",
    }
    for path, problem in cases.items():
        scenario = write(tmp_path, scene(path), f"bad_{path.stem}.yaml")
        assert main(["sim", "render", str(scenario), "--out", str(tmp_path / "out")]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "Traceback" not in err
        assert f"{scenario}: trajectory.log.path:" in err and problem in err and str(path.name) in err


def test_start_past_the_log_and_scenes_off_the_log_are_errors_naming_the_key(tmp_path):
    tlog = shared_file("telemetry/vtol.tlog")
    end = read_log_path(tlog).end_s
    with pytest.raises(ConfigError, match=r"trajectory\.log\.start_s: .*covers 0\.\d+\.\.207\.\d+ s") as error:
        load_scenario(write(tmp_path, scene(tlog, start_s=end + 1.0)))
    assert len(str(error.value).splitlines()) == 1
    with pytest.raises(ConfigError, match=r"trajectory: .*start_s \+ duration_s = .* runs past the end of the log"):
        load_scenario(write(tmp_path, dict(scene(tlog, start_s=end - 1.0))))
    with pytest.raises(ConfigError, match=r"trajectory: .*-2\.\d+ m above home .* at least 2 m"):
        load_scenario(write(tmp_path, scene(tlog, start_s=185.0)))
    with pytest.raises(ConfigError, match=r"trajectory: .* km east, .* km north of the origin"):
        load_scenario(write(tmp_path, {key: value for key, value in scene(tlog).items() if key != "origin"}))
    hover = dict(scene(tlog), trajectory={"kind": "hover"})
    with pytest.raises(ConfigError, match=r"origin: Value error, from_log needs a trajectory of kind log"):
        load_scenario(write(tmp_path, hover))
    with pytest.raises(ConfigError, match=r"trajectory\.log\.gimbal_pitch_deg"):
        load_scenario(write(tmp_path, scene(tlog, gimbal_pitch_deg=-95.0)))
