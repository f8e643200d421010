"""Synthetic acceptance: the striped herd of herd_crossing at 4K, sim-gt with 10% misses, 2% false positives and
3 px jitter, scored against the rendered ground truth.

The default suite tracks 30 frames (15-20 s here, most of it rendering); the 300-frame run, which renders 300
4K frames and tracks them twice, is slow: run it with ``pytest -m slow``.
"""

import json
from pathlib import Path

import pytest

from autonomy.cli import main
from perception.evaluation import evaluate_files
from perception.motio import read_mot
from tests.helpers import animals_kept_by_one_id, animals_of_each_track, truth_ids_of_tracks

REPO = Path(__file__).resolve().parents[2]
NOISE = "miss_rate=0.1&false_positive_rate=0.02&box_jitter_px=3"


def render(tmp_path_factory, frames: int) -> Path:
    scene = tmp_path_factory.mktemp("herd_crossing") / "scene_4k"
    scenario = REPO / "configs" / "scenarios" / "herd_crossing.yaml"
    assert (
        main(["sim", "render", str(scenario), "--out", str(scene), "--resolution", "4k", "--frames", str(frames)]) == 0
    )
    return scene


@pytest.fixture(scope="module")
def herd_crossing(tmp_path_factory) -> Path:
    return render(tmp_path_factory, 300)


def run(scene: Path, out: Path, windows: int, frames: int = 300):
    args = ["track", str(scene / "video.mp4"), "--model", f"sim-gt:{scene}?{NOISE}", "--windows", str(windows)]
    assert main([*args, "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["sim_gt"] is True and summary["frames"] == frames
    return evaluate_files(scene / "gt" / "gt.txt", out / "tracks.txt", iou_threshold=0.5)


def test_thirty_frames_of_the_striped_herd_at_4k_keep_each_zebra_under_one_id(tmp_path_factory, tmp_path):
    scene = render(tmp_path_factory, 30)
    scores = run(scene, tmp_path, 1, frames=30)
    assert scores.mota >= 0.85 and scores.idf1 >= 0.85, f"MOTA {scores.mota:.3f} IDF1 {scores.idf1:.3f}"
    paired = truth_ids_of_tracks(read_mot(scene / "gt" / "gt.txt"), read_mot(tmp_path / "tracks.txt"))
    on_two = {track: zebras for track, zebras in animals_of_each_track(paired).items() if len(zebras) > 1}
    assert on_two == {}, "a track id moved from one zebra to another"
    # 18 zebras, 10% of each one's detections missed: most are still followed by one id from frame 5 on.
    assert len(animals_kept_by_one_id(paired, range(5, 31))) >= 12


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_herd_crossing_one_window_and_full_frame(herd_crossing, tmp_path):
    one = run(herd_crossing, tmp_path / "w1", 1)
    assert one.mota >= 0.80 and one.idf1 >= 0.80, f"1 window: MOTA {one.mota:.3f} IDF1 {one.idf1:.3f}"
    full = run(herd_crossing, tmp_path / "w24", 24)
    assert full.mota >= one.mota and full.idf1 >= one.idf1, f"24 windows: MOTA {full.mota:.3f} IDF1 {full.idf1:.3f}"
