"""``wildlive replay``: recorded frames and telemetry through the whole app: recorded real frames, a real autopilot log and a rendered scene.

Scenes are rendered by the test; the real footage, models and autopilot log come from ../shared.
Truth is always the scene's (or, for the real footage, the animals' own slow walk): never the
replay's own detector output.
"""

from __future__ import annotations

import collections
import csv
import json
from pathlib import Path

import av
import numpy as np
import pymap3d
import pytest

from autonomy.cli import main
from autonomy.report import read_run
from autonomy.cli.demo_score import match_tracks, mot_boxes
from tests.helpers import REPO, shared_file

DJI_4K_HFOV_DEG = 73.7  # DJI Mavic 3 Enterprise wide camera: 24 mm equivalent over a 36 mm wide 16:9 frame
VTOL_CAMERA = {"hfov_deg": 40.0, "mount": "fixed", "mount_pitch_deg": -70.0, "mount_yaw_deg": 115.0}
VTOL_OFFSET_S = 56.0  # configs/scenarios/vtol-log.yaml: its start_s in the tlog


def _render(scenario: Path, out: Path, *extra: str) -> Path:
    assert main(["sim", "render", str(scenario), "--out", str(out), *extra]) == 0
    return out


def _config(folder: Path, camera: dict | None = None) -> Path:
    path = folder / "replay.yaml"
    path.write_text(json.dumps({"camera": camera}) if camera else "{}\n")
    return path


def _replay(source: Path, telemetry: str, out: Path, *extra: str, report: bool = False) -> dict:
    """A replay; its post-flight report (written by default) only where the test looks at it."""
    flags = [] if report else ["--no-report"]
    assert main(["replay", str(source), "--telemetry", telemetry, "--out", str(out), "--sync", *extra, *flags]) == 0
    return json.loads((out / "summary.json").read_text())


def _commands(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "commands.jsonl").read_text().splitlines()]


@pytest.fixture
def scene(oblique_herd_scene) -> Path:
    """A drone's HD video of a herd with its telemetry and truth (sprites where ../shared is absent)."""
    return oblique_herd_scene


@pytest.fixture(scope="module")
def vtol_scene(tmp_path_factory) -> Path:
    """A scene rendered along 12 s of a real autopilot log (the camera fixed to the airframe)."""
    shared_file("telemetry/vtol.tlog")
    return _render(REPO / "configs" / "scenarios" / "vtol-log.yaml", tmp_path_factory.mktemp("vtol"))


def test_the_same_inputs_give_the_same_outputs(scene, tmp_path):
    model = ["--model", f"sim-gt:{scene}?miss_rate=0.2&false_positive_rate=0.5"]
    for name in ("a", "b"):
        _replay(scene / "video.mp4", str(scene), tmp_path / name, *model)
    for output in ("tracks.txt", "tracks_geo.csv", "commands.jsonl"):
        first, second = ((tmp_path / name / output).read_bytes() for name in ("a", "b"))
        assert first and first == second, f"{output} differs between two replays"


@pytest.fixture(scope="module")
def oblique_herd(oblique_herd_scene) -> Path:
    """Zebras and giraffes standing in real appearance (needs ../shared's imagery), seen obliquely at HD."""
    shared_file("data/wildlive-dji0117/frames")
    return oblique_herd_scene


def test_a_real_model_replays_a_rendered_scene_with_exact_geotags(oblique_herd, tmp_path):
    model = shared_file("models/yolox-nano-416.onnx")
    summary = _replay(
        oblique_herd / "video.mp4", str(oblique_herd / "telemetry.jsonl"), tmp_path / "out", "--model", str(model)
    )
    print(
        {
            k: summary[k]
            for k in (
                "animals_in_scene",
                "animals_confirmed",
                "geotags",
                "geotags_scored",
                "commands",
                "geotag_error_rel_median",
                "geotag_error_rel_p90",
            )
        }
    )
    assert summary["frames"] == summary["frames_processed"] == 20
    assert summary["model"] == str(model) and summary["sim_gt"] is False
    assert summary["animals_confirmed"] >= 0.6 * summary["animals_in_scene"], "the real model sees the animals"
    assert summary["geotags_scored"] > 100 and summary["geotag_error_rel_median"] <= 0.01
    kinds = collections.Counter(command["kind"] for command in _commands(tmp_path / "out"))
    assert kinds["setpoint"] > 0 and kinds["gimbal"] > 0


def _identities(out: Path, scene: Path) -> tuple[dict, dict, float]:
    """Track ids per true animal, true animals per track, and the share of confident boxes on an animal."""
    track_boxes = mot_boxes(out / "tracks.txt")
    track_animal = match_tracks(track_boxes, mot_boxes(scene / "gt" / "gt.txt"))
    tracks_of, animals_of = collections.defaultdict(set), collections.defaultdict(set)
    for (_, track), animal in track_animal.items():
        tracks_of[animal].add(track)
        animals_of[track].add(animal)
    on_animals = len(track_animal) / max(sum(len(boxes) for boxes in track_boxes.values()), 1)
    return tracks_of, animals_of, on_animals


def test_a_rendered_scene_replays_with_exact_geotags_and_tracks_on_its_animals(oblique_herd, tmp_path):
    summary = _replay(
        oblique_herd / "video.mp4",
        str(oblique_herd),
        tmp_path / "out",
        "--model",
        f"sim-gt:{oblique_herd}",
        report=True,
    )
    print(
        {
            k: summary[k]
            for k in (
                "frames",
                "animals_in_scene",
                "animals_confirmed",
                "geotags",
                "commands",
                "geotag_error_rel_median",
                "geotag_error_rel_p90",
            )
        }
    )
    # The replay's post-flight report, its video drawn on the recording it read.
    assert ">Confirmed animals</h2>" in (tmp_path / "out" / "report.html").read_text()
    assert (tmp_path / "out" / "map.png").stat().st_size > 0
    with av.open(str(tmp_path / "out" / "annotated.mp4")) as annotated:
        assert sum(1 for _ in annotated.decode(video=0)) == 20
    # The map draws the scene's truth beside what the app made of it.
    record = read_run(tmp_path / "out")
    assert len(record.truth_animals) == 21 and len(record.truth_vehicle) == 20
    assert summary["replay"] is True and summary["telemetry"] == "scene"
    assert summary["frames"] == summary["frames_processed"] == 20
    assert summary["geotag_error_rel_median"] <= 0.01
    # Against the scene's truth: every animal confirmed, and the confident boxes lie on animals, not beside them.
    assert summary["animals_confirmed"] == summary["animals_in_scene"] == 21
    _, _, on_animals = _identities(tmp_path / "out", oblique_herd)
    assert on_animals >= 0.95


@pytest.mark.xfail(
    strict=True,
    reason="three of the 21 animals get a second id within 5 frames (two on frame 2): "
    "LK loses every point of their first tracks when the renderer steps their walk cycle to its next "
    "cut-out, and a tracklet seen once cannot coast (its first motion, matched across that step, is "
    "wrong)",
)
def test_each_animal_of_a_rendered_scene_keeps_one_track(oblique_herd, tmp_path):
    _replay(oblique_herd / "video.mp4", str(oblique_herd), tmp_path / "out", "--model", f"sim-gt:{oblique_herd}")
    tracks_of, animals_of, _ = _identities(tmp_path / "out", oblique_herd)
    assert all(len(tracks) == 1 for tracks in tracks_of.values()), dict(tracks_of)
    assert all(len(animals) == 1 for animals in animals_of.values()), "a track jumped between animals"


def test_real_4k_footage_with_synthetic_telemetry_geotags_every_confident_zebra_steadily(tmp_path):
    frames = shared_file("data/wildlive-dji0117/frames")
    model = shared_file("models/yolov8n-640-fp32.onnx")
    spec = f"synthetic:lat=0.02,lon=36.95,alt=60,heading=0,pitch=-45,hfov={DJI_4K_HFOV_DEG}"
    summary = _replay(frames, spec, tmp_path / "out", "--model", str(model))
    out = tmp_path / "out"
    assert summary["telemetry"] == "synthetic" and summary["frames"] == summary["frames_processed"] == 21
    confident = {int(line.split(",")[1]) for line in (out / "tracks.txt").read_text().splitlines()}
    with (out / "tracks_geo.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    geotags = collections.defaultdict(list)
    for row in rows:
        geotags[int(row["track_id"])].append((float(row["lat"]), float(row["lon"])))
    spread = {}
    for track, points in geotags.items():
        points = np.array(points)
        lat, lon = np.median(points, axis=0)
        east, north, _ = pymap3d.geodetic2enu(points[:, 0], points[:, 1], 0.0, lat, lon, 0.0)
        spread[track] = round(float(np.max(np.hypot(east, north))), 2)
    print(f"{len(confident)} confident zebras; geotag spread about each one's median (m): {spread}")
    assert len(confident) >= 10, "the real model and tracker confirm most of the 13 zebras"
    assert confident <= set(geotags), "every confident zebra is geotagged"
    assert all(row["species"] == "zebra" for row in rows)
    assert max(spread.values()) <= 5.0, "the zebras walk slowly: their geotags stay within 5 m"
    commands = _commands(out)
    setpoints = [c for c in commands if c["kind"] == "setpoint"]
    assert setpoints and all(c["governed"]["frame"] == "velocity_ned" for c in setpoints)
    assert all(set(c) >= {"time_s", "kind", "proposed", "governed", "action", "reasons"} for c in commands)
    assert any(c["kind"] == "gimbal" for c in commands)
    assert summary["commands"] == len(commands)


@pytest.mark.parametrize("offset_s", [VTOL_OFFSET_S, VTOL_OFFSET_S + 3.0], ids=["aligned", "3s-late"])
def test_a_scene_along_a_real_autopilot_log_replays_with_the_log_as_telemetry(vtol_scene, tmp_path, offset_s):
    tlog = shared_file("telemetry/vtol.tlog")
    summary = _replay(
        vtol_scene / "video.mp4",
        str(tlog),
        tmp_path / "out",
        "--model",
        f"sim-gt:{vtol_scene}",
        "--config",
        str(_config(tmp_path, VTOL_CAMERA)),
        "--offset",
        str(offset_s),
        "--truth",
        str(vtol_scene),
    )
    error = summary["geotag_error_rel_median"]
    print(
        f"offset {offset_s} s: {summary['frames']} frames, geotag error median {error}, "
        f"p90 {summary['geotag_error_rel_p90']}, {summary['geotags_scored']} geotags scored"
    )
    assert summary["telemetry"] == "tlog" and summary["frames"] == summary["frames_processed"]
    assert summary["geotags_scored"] > 50
    if offset_s == VTOL_OFFSET_S:
        assert error <= 0.01
    else:
        assert error > 0.1, "a wrong time alignment must show as a larger geotag error"


@pytest.mark.parametrize(
    "spec, message",
    [
        ("synthetic:lat=0.02,lon=36.95,alt=60,heading=0", "pitch"),
        ("/nonexistent/flight.tlog", "/nonexistent/flight.tlog"),
        ("flight.csv", "flight.csv"),
    ],
)
def test_a_bad_telemetry_spec_is_one_line_naming_it(scene, tmp_path, capsys, spec, message):
    code = main(
        [
            "replay",
            str(scene / "video.mp4"),
            "--telemetry",
            spec,
            "--model",
            f"sim-gt:{scene}",
            "--out",
            str(tmp_path / "out"),
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and message in err[0], err


def test_configured_camera_size_that_contradicts_the_frames_is_an_error_naming_both(scene, tmp_path, capsys):
    config = _config(tmp_path, {"width": 3840, "height": 2160})
    code = main(
        [
            "replay",
            str(scene / "video.mp4"),
            "--telemetry",
            str(scene),
            "--model",
            f"sim-gt:{scene}",
            "--config",
            str(config),
            "--out",
            str(tmp_path / "out"),
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "3840x2160" in err[0] and "1920x1080" in err[0], err


def test_a_replay_refuses_to_write_over_another_run(scene, tmp_path, capsys):
    _replay(scene / "video.mp4", str(scene), tmp_path / "out", "--model", f"sim-gt:{scene}")
    before = (tmp_path / "out" / "tracks.txt").read_bytes()
    code = main(
        [
            "replay",
            str(scene / "video.mp4"),
            "--telemetry",
            str(scene),
            "--model",
            f"sim-gt:{scene}",
            "--out",
            str(tmp_path / "out"),
        ]
    )
    assert code == 2 and "already holds a run" in capsys.readouterr().err
    assert (tmp_path / "out" / "tracks.txt").read_bytes() == before
