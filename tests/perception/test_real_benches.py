"""The real-footage reports: scripts/bench_real_clip.py (issue 17's table) and scripts/kabr_detection.py."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys

import numpy as np
import pytest

from perception.types import Detection, Window, WindowKind
from tests.helpers import REPO, shared_file

KABR_TRUTH = json.loads((REPO / "tests/data/kabr/zebras.json").read_text())


def _script(name: str):
    spec = importlib.util.spec_from_file_location(name, REPO / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_kabr_truth_lies_in_each_scene_and_outside_its_insets():
    for name, entry in KABR_TRUTH.items():
        width, height = entry["size"]
        for x1, y1, x2, y2 in entry["zebras"]:
            assert 0 <= x1 < x2 <= width and 0 <= y1 < y2 <= height, (name, (x1, y1, x2, y2))
            for ix1, iy1, ix2, iy2 in entry["ignore"]:
                assert x2 <= ix1 or x1 >= ix2 or y2 <= iy1 or y1 >= iy2, (name, "zebra inside an inset")


def test_kabr_scoring_leaves_insets_out_and_matches_one_to_one():
    kabr = _script("kabr_detection")
    entry = KABR_TRUTH["im_mini-scenes.jpg"]
    zebras = np.array(entry["zebras"], float)
    ignore = np.array(entry["ignore"], float)
    inset = ignore[0] + np.array([50, 50, -250, -150])  # an enlarged zebra in the first inset
    shifted = zebras[0] + [40, 0, 40, 0]  # a box over zebra 0 that misses it at IoU 0.5
    boxes = np.vstack([zebras[1:], zebras[1], shifted, inset])
    assert kabr.score_image(zebras, ignore, boxes) == (3, 2)  # zebra 1 twice: one match, one false


def test_kabr_report_runs_the_default_detector_on_both_stills(tmp_path):
    shared_file("data/kabr/mixed_herd.png")
    out = tmp_path / "kabr.json"
    run = subprocess.run(
        [sys.executable, str(REPO / "scripts/kabr_detection.py"), "--json", str(out)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert run.returncode == 0, run.stderr
    (result,) = json.loads(out.read_text())
    images = result["images"]
    assert set(images) == set(KABR_TRUTH)
    found = sum(v["found"] for v in images.values())
    false = sum(v["false"] for v in images.values())
    assert all(
        v["zebras"] == len(KABR_TRUTH[k]["zebras"]) and 0 <= v["found"] <= v["zebras"] for k, v in images.items()
    )
    assert result["recall"] == found / 8 and result["precision"] == found / max(found + false, 1)
    assert "| " + result["model"] in run.stdout


def test_greedy_nmm_fuses_neighbours_that_the_project_merge_keeps_apart():
    bench = _script("bench_real_clip")
    from perception.detector.slicing import merge_detections

    left, right = Window(0, 0, 640, 640, WindowKind.BORDER), Window(512, 0, 640, 640, WindowKind.BORDER)
    # Two zebras in file, both whole in the left slice; the right slice sees the second one whole too.
    a, b = (400, 300, 520, 360), (440, 305, 570, 365)  # IoU 0.42, intersection over the smaller 0.61
    views = [
        (left, [Detection(a, 0.9, 22, "zebra"), Detection(b, 0.8, 22, "zebra")]),
        (right, [Detection(b, 0.85, 22, "zebra")]),
    ]
    assert len(merge_detections(views)) == 2
    (fused,) = bench.greedy_nmm(views)
    assert fused.box == (400, 300, 570, 365)


@pytest.mark.slow  # 15 s; the default suite runs the same tracking in test_real_accuracy
def test_real_clip_bench_scores_a_model_against_the_verified_truth(tmp_path):
    shared_file("data/wildlive-dji0117/frames")
    model = shared_file("models/yolox-nano-416.onnx")
    out = tmp_path / "real.json"
    run = subprocess.run(
        [
            sys.executable,
            str(REPO / "scripts/bench_real_clip.py"),
            "--models",
            model.name,
            "--frames",
            "11",
            "--windows",
            "1",
            "--json",
            str(out),
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=400,
    )
    assert run.returncode == 0, run.stderr
    result = json.loads(out.read_text())
    rows = {(r["slice"], r["merge"]): r for r in result["detection"]}
    assert set(rows) == {(640, "wildlive"), (640, "sahi_greedy_nmm"), (416, "wildlive"), (416, "sahi_greedy_nmm")}
    for r in rows.values():
        assert 0 <= r["found_frame_11"] <= 13 and 0.0 <= r["recall"] <= 1.0
        assert r["recall"] == r["found_frame_11"] / 13
    assert {(r["windows"], r["pipeline"]) for r in result["tracking"]} == {(1, "threaded"), (1, "sync")}
    # The same run as test_real_accuracy's --sync one, so its score agrees with that test's figure.
    sync = next(r for r in result["tracking"] if r["pipeline"] == "sync")
    assert sync["mota"] >= 0.85 and sync["idf1"] >= 0.9 and sync["idsw"] == 0, sync
