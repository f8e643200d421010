"""Synthetic acceptance: herd_crossing at 4K, 300 frames, sim-gt with 10% misses, 2% false positives, 3 px jitter.

Slow (renders 300 4K frames, then tracks them twice): run with ``pytest -m slow``.
"""

import json
from pathlib import Path

import pytest

from autonomy.cli import main
from perception.evaluation import evaluate_files

REPO = Path(__file__).resolve().parents[2]
NOISE = "miss_rate=0.1&false_positive_rate=0.02&box_jitter_px=3"


@pytest.fixture(scope="module")
def herd_crossing(tmp_path_factory) -> Path:
    scene = tmp_path_factory.mktemp("herd_crossing") / "scene_4k"
    scenario = REPO / "configs" / "scenarios" / "herd_crossing.yaml"
    assert main(["sim", "render", str(scenario), "--out", str(scene), "--resolution", "4k", "--frames", "300"]) == 0
    return scene


def run(scene: Path, out: Path, windows: int):
    args = ["track", str(scene / "video.mp4"), "--model", f"sim-gt:{scene}?{NOISE}", "--windows", str(windows)]
    assert main([*args, "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["sim_gt"] is True and summary["frames"] == 300
    return evaluate_files(scene / "gt" / "gt.txt", out / "tracks.txt", iou_threshold=0.5)


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_herd_crossing_one_window_and_full_frame(herd_crossing, tmp_path):
    one = run(herd_crossing, tmp_path / "w1", 1)
    assert one.mota >= 0.80 and one.idf1 >= 0.80, f"1 window: MOTA {one.mota:.3f} IDF1 {one.idf1:.3f}"
    full = run(herd_crossing, tmp_path / "w24", 24)
    assert full.mota >= one.mota and full.idf1 >= one.idf1, f"24 windows: MOTA {full.mota:.3f} IDF1 {full.idf1:.3f}"
