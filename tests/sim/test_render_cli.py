"""``wildlive sim render`` end to end: the output layout other tools rely on."""

from __future__ import annotations

import json
import math
from pathlib import Path

import av
import cv2
import numpy as np
import pymap3d
import pytest
import yaml

from autonomy.cli import main
from perception.configuration import ConfigError
from sim.scenario import load_scenario
from tests.helpers import SHARED

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = sorted((REPO / "configs" / "scenarios").glob("*.yaml"))

HOVER = {
    "name": "tiny_hover",
    "seed": 4,
    "duration_s": 1.0,
    "camera": {"width": 640, "height": 360, "hfov_deg": 70.0},
    "trajectory": {"kind": "hover", "alt_rel_m": 40.0, "yaw_deg": 0.0, "gimbal_pitch_deg": -90.0},
    "herds": [
        {"species": "zebra", "count": 8, "spread_m": 10.0, "heading_deg": 90.0, "behaviour": "walk"},
        {"species": "elephant", "count": 2, "center_east_m": 14.0, "center_north_m": 5.0, "spread_m": 4.0},
    ],
}


def write_scenario(tmp_path: Path, data: dict, name: str = "scenario.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def render(tmp_path: Path, scenario: Path, out: str, *extra: str) -> Path:
    target = tmp_path / out
    assert main(["sim", "render", str(scenario), "--out", str(target), *extra]) == 0
    return target


def read_gt(path: Path) -> list[list[float]]:
    return [[float(v) for v in line.split(",")] for line in path.read_text().splitlines()]


@pytest.fixture(scope="module")
def hover_run(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("hover")
    return render(tmp, write_scenario(tmp, HOVER), "run", "--frames", "4")


def test_render_writes_the_contracted_layout(hover_run: Path):
    out = hover_run
    for name in ("video.mp4", "gt/gt.txt", "animals.csv", "telemetry.jsonl", "scenario.yaml"):
        assert (out / name).is_file(), name
    assert sorted(p.name for p in (out / "masks").iterdir()) == [f"{i:06d}.png" for i in range(1, 5)]
    with av.open(str(out / "video.mp4")) as container:
        stream = container.streams.video[0]
        assert stream.codec_context.name == "h264" and stream.codec_context.pix_fmt == "yuv420p"
        assert float(stream.average_rate) == pytest.approx(30.0)
        frames = [f.to_ndarray(format="bgr24") for f in container.decode(stream)]
    assert len(frames) == 4 and frames[0].shape == (360, 640, 3)
    resolved = load_scenario(out / "scenario.yaml")
    assert resolved.frame_count == 4 and resolved.seed == 4


def test_gt_rows_match_the_masks(hover_run: Path):
    rows = read_gt(hover_run / "gt" / "gt.txt")
    assert rows and all(len(r) == 9 and r[6] == 1 for r in rows)
    assert {int(r[0]) for r in rows} == {1, 2, 3, 4}
    classes = {int(r[1]): int(r[7]) for r in rows}
    assert set(classes.values()) <= {20, 22} and all(1 <= i <= 10 for i in classes)
    for frame_number in range(1, 5):
        ids = cv2.imread(str(hover_run / "masks" / f"{frame_number:06d}.png"), cv2.IMREAD_UNCHANGED)
        assert ids.dtype == np.uint16 and ids.shape == (360, 640)
        frame_rows = [r for r in rows if r[0] == frame_number]
        assert {int(r[1]) for r in frame_rows} == set(np.unique(ids)) - {0}
        for _, animal_id, x, y, w, h, _, _, visibility in frame_rows:
            ys, xs = np.nonzero(ids == animal_id)
            assert (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1) == (x, y, x + w, y + h)
            assert 0.0 < visibility <= 1.0


def test_animals_csv_positions_project_to_box_centres_at_nadir(hover_run: Path):
    telemetry = [json.loads(line) for line in (hover_run / "telemetry.jsonl").read_text().splitlines()]
    lines = (hover_run / "animals.csv").read_text().splitlines()
    assert lines[0] == "frame,time_s,animal_id,species,lat,lon,alt_amsl_m,east_m,north_m,heading_deg,in_view"
    animals = [line.split(",") for line in lines[1:]]
    assert len(animals) == 4 * 10
    boxes = {(int(r[0]), int(r[1])): r for r in read_gt(hover_run / "gt" / "gt.txt")}
    checked = 0
    for row in animals:
        frame_number, animal_id = int(row[0]), int(row[2])
        t = telemetry[frame_number - 1]
        assert t["frame"] == frame_number and t["gimbal_pitch_deg"] == -90.0 and t["gimbal_yaw_deg"] == 0.0
        cam = t["camera"]
        # Camera and animal in the camera's own ENU frame: at nadir with yaw 0, image right = east, down = south.
        east, north, up = pymap3d.geodetic2enu(
            float(row[4]), float(row[5]), float(row[6]), t["lat"], t["lon"], t["alt_amsl_m"]
        )
        u = cam["cx"] + cam["fx"] * east / -up
        v = cam["cy"] - cam["fy"] * north / -up
        box = boxes.get((frame_number, animal_id))
        assert (box is not None) == (row[10] == "1")
        if box is not None and box[8] == 1.0:
            assert math.dist((u, v), (box[2] + box[4] / 2, box[3] + box[5] / 2)) <= 2.0, row
            checked += 1
    assert checked >= 20


def test_telemetry_has_every_contracted_key(hover_run: Path):
    record = json.loads((hover_run / "telemetry.jsonl").read_text().splitlines()[0])
    assert set(record) == {
        "frame",
        "time_s",
        "lat",
        "lon",
        "alt_amsl_m",
        "alt_rel_m",
        "roll_deg",
        "pitch_deg",
        "yaw_deg",
        "gimbal_roll_deg",
        "gimbal_pitch_deg",
        "gimbal_yaw_deg",
        "gimbal_frame",
        "camera",
    }
    assert record["gimbal_frame"] == "earth" and record["alt_rel_m"] == 40.0
    assert record["alt_amsl_m"] == pytest.approx(1820.0, abs=0.01)
    assert (record["lat"], record["lon"]) == pytest.approx((0.02, 36.90))
    camera = record["camera"]
    assert set(camera) == {"width", "height", "fx", "fy", "cx", "cy", "hfov_deg", "distortion"}
    assert camera["fx"] == pytest.approx(320.0 / math.tan(math.radians(35.0)))
    assert len(camera["distortion"]) == 5


def test_same_seed_gives_identical_ground_truth_bytes(tmp_path: Path, hover_run: Path):
    scenario = write_scenario(tmp_path, HOVER)
    again = render(tmp_path, scenario, "again", "--frames", "4")
    other = render(tmp_path, scenario, "other", "--frames", "4", "--seed", "5")
    for name in ("gt/gt.txt", "animals.csv", "telemetry.jsonl", "masks/000004.png"):
        assert (again / name).read_bytes() == (hover_run / name).read_bytes(), name
    assert (other / "gt" / "gt.txt").read_bytes() != (hover_run / "gt" / "gt.txt").read_bytes()


def test_frames_format_writes_numbered_pngs(tmp_path: Path):
    out = render(tmp_path, write_scenario(tmp_path, HOVER), "frames", "--frames", "2", "--format", "frames")
    assert sorted(p.name for p in (out / "frames").iterdir()) == ["000001.png", "000002.png"]
    assert not (out / "video.mp4").exists()
    image = cv2.imread(str(out / "frames" / "000002.png"))
    assert image.shape == (360, 640, 3)


def test_bad_scenario_key_fails_naming_file_and_key(tmp_path: Path, capsys):
    bad = dict(HOVER, herds=[{"species": "zebra", "count": 0}])
    path = write_scenario(tmp_path, bad, "bad.yaml")
    assert main(["sim", "render", str(path), "--out", str(tmp_path / "x")]) == 2
    assert f"{path}: herds.0.count:" in capsys.readouterr().err
    typo = dict(HOVER, trajectory={"kind": "orbit", "radius": 30})
    with pytest.raises(ConfigError, match=r"trajectory\.orbit\.radius: unknown key"):
        load_scenario(write_scenario(tmp_path, typo, "typo.yaml"))
    species = dict(HOVER, herds=[{"species": "lion", "count": 2}])
    with pytest.raises(ConfigError, match=r"herds\.0\.species"):
        load_scenario(write_scenario(tmp_path, species, "lion.yaml"))


def test_missing_scenario_file_is_a_clean_error(tmp_path: Path, capsys):
    assert main(["sim", "render", str(tmp_path / "none.yaml"), "--out", str(tmp_path / "x")]) == 2
    assert "none.yaml: file not found" in capsys.readouterr().err


def test_shipped_scenarios_validate_and_match_their_briefs():
    names = {p.stem for p in SCENARIOS}
    assert {"herd_crossing", "mixed_species", "approach", "orbit"} <= names
    # The scenario along ../shared's autopilot log needs that log; the others must load anywhere.
    scenarios = {
        p.stem: load_scenario(p)
        for p in SCENARIOS
        if p.stem != "vtol-log" or (SHARED / "telemetry" / "vtol.tlog").is_file()
    }
    crossing = scenarios["herd_crossing"]
    assert sum(h.count for h in crossing.herds if h.species == "zebra") >= 15
    assert {h.species for h in scenarios["mixed_species"].herds} == {"zebra", "giraffe", "elephant"}
    assert scenarios["orbit"].trajectory.kind == "orbit"
    approach = scenarios["approach"]
    assert approach.trajectory.kind == "hover"
    assert all(
        (h.goal_east_m, h.goal_north_m) == (approach.trajectory.east_m, approach.trajectory.north_m)
        for h in approach.herds
    )
    oblique = scenarios["oblique_herd"]
    assert -45.0 <= oblique.trajectory.gimbal_pitch_deg <= -30.0 and 60.0 <= oblique.trajectory.alt_rel_m <= 90.0
    assert {h.species for h in oblique.herds} == {"zebra", "giraffe"}
    assert {h.behaviour for h in oblique.herds} >= {"walk", "graze"}
    walking = [h for h in oblique.herds if h.behaviour == "walk"]
    assert any(
        abs((a.heading_deg - b.heading_deg + 180.0) % 360.0 - 180.0) >= 90.0  # paths that cross
        for a in walking
        for b in walking
    )


def test_rendering_again_into_a_folder_leaves_no_stale_frames(tmp_path: Path):
    scenario = write_scenario(tmp_path, HOVER)
    render(tmp_path, scenario, "reused", "--frames", "3")
    out = render(tmp_path, scenario, "reused", "--frames", "2", "--format", "frames")
    assert sorted(p.name for p in (out / "masks").iterdir()) == ["000001.png", "000002.png"]
    assert not (out / "video.mp4").exists()
    assert {int(r[0]) for r in read_gt(out / "gt" / "gt.txt")} == {1, 2}
