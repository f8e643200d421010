"""Bad input on the command line: one line naming the problem, a non-zero exit, never a traceback."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from autonomy.cli import main
from tests.helpers import shared_file
from tests.perception.tracker_scenes import Scene, write_scene

LOG_LINE = re.compile(r"^(DEBUG|INFO|WARNING|ERROR|CRITICAL) \S+: ")
# A Latin-1 "é" in a comment, and bytes that are no text at all (0xff never occurs in UTF-8).
BAD_TEXT = {
    "latin-1": "tracker:\n  windows_per_frame: 4  # réglé\n".encode("latin-1"),
    "binary": bytes(np.random.default_rng(7).integers(0, 256, 600, dtype=np.uint8)) + b"\xff",
}
ONE_BOX = "1,1,10,10,20,20,1,-1,-1,-1\n2,1,11,10,20,20,1,-1,-1,-1\n"


def error_line(err: str) -> str:
    """The one error line of a command's stderr; every other line must be a log record."""
    assert "Traceback" not in err, err
    errors = [line for line in err.splitlines() if line.startswith("wildlive: error: ")]
    assert len(errors) == 1, err
    others = [line for line in err.splitlines() if line not in errors and line.strip()]
    assert all(LOG_LINE.match(line) for line in others), err
    return errors[0]


def run_cli(capsys, *argv) -> tuple[int, str]:
    code = main([str(a) for a in argv])
    return code, capsys.readouterr().err


def config_commands(config: Path, tmp_path: Path) -> dict[str, list]:
    detections = tmp_path / "det.txt"
    detections.write_text(ONE_BOX)
    return {
        "config show": ["config", "show", config],
        "track": [
            "track",
            "--config",
            config,
            "--detections",
            detections,
            "--tracker",
            "sort",
            "--out",
            tmp_path / "t",
        ],
        "run": ["run", "--config", config],
        "sim render": ["sim", "render", config, "--out", tmp_path / "r"],
        "demo": ["demo", "--profile", config, "--out", tmp_path / "d"],
    }


@pytest.mark.parametrize("encoding", sorted(BAD_TEXT))
@pytest.mark.parametrize("command", ["config show", "track", "run", "sim render", "demo"])
def test_a_config_file_that_is_not_utf8_is_one_line_naming_it(tmp_path, capsys, encoding, command):
    config = tmp_path / "bad.yaml"
    config.write_bytes(BAD_TEXT[encoding])
    code, err = run_cli(capsys, *config_commands(config, tmp_path)[command])
    assert code == 2
    line = error_line(err)
    assert str(config) in line and "UTF-8" in line
    assert err.strip() == line, "nothing but the error is printed"


def test_preflight_reports_a_binary_config_as_one_failed_check(tmp_path, capsys):
    config = tmp_path / "bad.yaml"
    config.write_bytes(BAD_TEXT["binary"])
    code, captured = main(["preflight", "--config", str(config)]), capsys.readouterr()
    assert code == 1
    assert "Traceback" not in captured.out + captured.err
    rows = [line for line in captured.out.splitlines() if line.startswith("config")]
    assert len(rows) == 1 and "FAIL" in rows[0] and str(config) in rows[0] and "UTF-8" in rows[0]


def test_invalid_yaml_is_one_line_with_its_line_and_column(tmp_path, capsys):
    config = tmp_path / "unclosed.yaml"
    config.write_text("tracker:\n  windows_per_frame: [4, 8\n")
    code, err = run_cli(capsys, "config", "show", config)
    assert code == 2
    assert err.strip() == error_line(err)
    assert re.search(rf"{re.escape(str(config))}:3:\d+: invalid YAML", err), err


@pytest.mark.parametrize("which", ["gt", "pred"])
def test_eval_of_a_binary_mot_file_names_it(tmp_path, capsys, which):
    files = {"gt": tmp_path / "gt.txt", "pred": tmp_path / "pred.txt"}
    files["gt"].write_text(ONE_BOX)
    files["pred"].write_text(ONE_BOX)
    files[which].write_bytes(BAD_TEXT["binary"])
    code, err = run_cli(capsys, "eval", "--gt", files["gt"], "--pred", files["pred"])
    assert code == 2
    assert f"{files[which]}:1: not UTF-8 text" in error_line(err)


@pytest.mark.parametrize("content", ["", "1,1,10,10,20,20,0,-1,-1,-1\n"], ids=["empty", "all-ignored"])
def test_eval_with_no_ground_truth_boxes_is_an_error_not_minus_infinity(tmp_path, capsys, content):
    gt, pred = tmp_path / "gt.txt", tmp_path / "pred.txt"
    gt.write_text(content)
    pred.write_text(ONE_BOX)
    code, err = run_cli(capsys, "eval", "--gt", gt, "--pred", pred)
    assert code == 2
    assert f"{gt}: no ground-truth boxes" in error_line(err)
    assert "inf" not in capsys.readouterr().out


def test_track_with_a_binary_detection_file_names_it(tmp_path, capsys):
    detections = tmp_path / "det.txt"
    detections.write_bytes(BAD_TEXT["binary"])
    code, err = run_cli(capsys, "track", "--detections", detections, "--tracker", "sort", "--out", tmp_path / "out")
    assert code == 2
    assert f"{detections}:1: not UTF-8 text" in error_line(err)


def test_track_of_a_folder_of_undecodable_images_fails_naming_it(tmp_path, capsys):
    scene = tmp_path / "scene"
    write_scene(Scene(160, 120, [(60, 50, 12, 8, 1, 0)], seed=3), scene, 3)
    frames = tmp_path / "frames"
    frames.mkdir()
    for number in range(1, 4):
        (frames / f"{number:06d}.png").write_bytes(b"not a png " * number)
    code, err = run_cli(capsys, "track", frames, "--model", f"sim-gt:{scene}", "--sync", "--out", tmp_path / "out")
    assert code == 2
    line = error_line(err)
    assert f"{frames}: no frame could be decoded (3 skipped as undecodable)" in line


def _existing_file(tmp_path: Path) -> Path:
    taken = tmp_path / "taken"
    taken.write_text("not a folder\n")
    return taken


def test_track_out_naming_an_existing_file(tmp_path, capsys):
    detections, taken = tmp_path / "det.txt", _existing_file(tmp_path)
    detections.write_text(ONE_BOX)
    code, err = run_cli(capsys, "track", "--detections", detections, "--tracker", "sort", "--out", taken)
    assert code == 2
    assert f"--out {taken}: exists and is not a folder" in error_line(err)
    code, err = run_cli(capsys, "track", "--detections", detections, "--tracker", "sort", "--out", taken / "sub")
    assert code == 2
    assert f"--out {taken / 'sub'}: cannot create the folder" in error_line(err)
    assert taken.read_text() == "not a folder\n"


def test_run_out_naming_an_existing_file(tmp_path, capsys):
    config, taken = tmp_path / "onboard.yaml", _existing_file(tmp_path)
    config.write_text(f"detector:\n  model: {tmp_path / 'model.onnx'}\n")
    code, err = run_cli(capsys, "run", "--config", config, "--out", taken)
    assert code == 2
    assert f"--out {taken}: exists and is not a folder" in error_line(err)


def test_demo_out_naming_an_existing_file(tmp_path, capsys):
    taken = _existing_file(tmp_path)
    code, err = run_cli(capsys, "demo", "--out", taken)
    assert code == 2
    assert f"--out {taken}: exists and is not a folder" in error_line(err)


BINARY_INPUTS = (
    "export recorded config",
    "export --config",
    "eval --pred",
    "detect --model",
    "replay --config",
    "replay --telemetry jsonl",
    "replay --telemetry tlog",
    "dataset convert",
    "sim vehicle --playback",
    "demo --world",
)


def binary_input_commands(tmp_path: Path) -> dict[str, tuple[list, Path]]:
    """Each command with a binary file (no text, no image, no model) where it reads one, and that file."""

    def binary(name: str) -> Path:
        path = tmp_path / name
        path.parent.mkdir(exist_ok=True)
        path.write_bytes(BAD_TEXT["binary"])
        return path

    mot = tmp_path / "mot.txt"
    mot.write_text(ONE_BOX)
    synthetic = "synthetic:lat=-1.5,lon=35.1,alt=1600,heading=0,pitch=-90"
    recorded = binary("run/config.json")
    return {
        "export recorded config": (["export", recorded.parent, "--to", "geojson"], recorded),
        "export --config": (
            ["export", recorded.parent, "--to", "geojson", "--config", binary("x.yaml")],
            tmp_path / "x.yaml",
        ),
        "eval --pred": (["eval", "--gt", mot, "--pred", binary("pred.txt")], tmp_path / "pred.txt"),
        "detect --model": (["detect", mot, "--model", binary("m.onnx"), "--out", tmp_path / "d"], tmp_path / "m.onnx"),
        "replay --config": (
            ["replay", mot, "--telemetry", synthetic, "--config", binary("r.yaml")],
            tmp_path / "r.yaml",
        ),
        "replay --telemetry jsonl": (
            ["replay", mot, "--telemetry", binary("telemetry.jsonl")],
            tmp_path / "telemetry.jsonl",
        ),
        "replay --telemetry tlog": (["replay", mot, "--telemetry", binary("f.tlog")], tmp_path / "f.tlog"),
        "dataset convert": (
            ["dataset", "convert", binary("labelme/000001.json").parent, "--out", tmp_path / "gt.txt"],
            tmp_path / "labelme" / "000001.json",
        ),
        "sim vehicle --playback": (["sim", "vehicle", "--playback", binary("f.ulg")], tmp_path / "f.ulg"),
        "demo --world": (["demo", "--world", binary("w.yaml"), "--out", tmp_path / "demo"], tmp_path / "w.yaml"),
    }


def test_every_binary_input_case_is_run(tmp_path):
    assert sorted(binary_input_commands(tmp_path)) == sorted(BINARY_INPUTS)


@pytest.mark.parametrize("command", BINARY_INPUTS)
def test_a_binary_input_file_is_one_line_naming_it_and_exit_2(tmp_path, capsys, command):
    argv, binary = binary_input_commands(tmp_path)[command]
    code, err = run_cli(capsys, *argv)
    assert code == 2
    assert str(binary) in error_line(err)


def test_detect_of_a_file_that_is_no_image_is_one_line(tmp_path, capsys):
    model = shared_file("models/yolox-nano-416.onnx")
    image = tmp_path / "photo.png"
    image.write_bytes(BAD_TEXT["binary"])
    code, err = run_cli(capsys, "detect", image, "--model", model, "--out", tmp_path / "d")
    assert code == 2
    assert f"{image}: cannot decode the file as an image" in error_line(err)


@pytest.mark.parametrize("encoding", sorted(BAD_TEXT))
def test_a_run_whose_recorded_config_is_not_utf8_exports_nothing(tmp_path, capsys, encoding):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "config.json").write_bytes(BAD_TEXT[encoding])
    code, err = run_cli(capsys, "export", run_dir, "--to", "geojson")
    assert code == 2
    assert f"{run_dir / 'config.json'}: not UTF-8 text" in error_line(err)


def test_render_at_an_unknown_resolution_names_the_choices(tmp_path, capsys):
    scenario = Path(__file__).resolve().parents[2] / "configs" / "scenarios" / "herd_crossing.yaml"
    code, err = run_cli(capsys, "sim", "render", scenario, "--out", tmp_path / "r", "--resolution", "8k")
    assert code == 2
    assert "resolution must be one of 4k, hd, got '8k'" in error_line(err)
    assert not (tmp_path / "r").exists(), "nothing rendered"
