"""Acceptance on the 21 real 4K WildLive frames with the YOLOv8n-seg model at one window per frame, scored
against the project's ground truth of their 13 zebras (tests/data/wildlive-dji0117)."""

from autonomy.cli import main
from perception.motio import read_mot
from tests.helpers import REPO, animals_kept_by_one_id, animals_of_each_track, shared_file, truth_ids_of_tracks

TRUTH = REPO / "tests" / "data" / "wildlive-dji0117" / "gt.txt"
ZEBRA = 22


def zebra_truth():
    truth = read_mot(TRUTH)
    return truth[truth[:, 7] == ZEBRA]


def test_real_zebras_are_confirmed_early_and_each_id_stays_on_its_zebra(tmp_path):
    frames = shared_file("data/wildlive-dji0117/frames")
    model = shared_file("models/yolov8n-seg-320-fp32.onnx")
    # The synchronous pipeline: every frame's window is detected and applied on that frame.
    assert main(["track", str(frames), "--model", str(model), "--windows", "1", "--sync", "--out", str(tmp_path)]) == 0
    paired = truth_ids_of_tracks(zebra_truth(), read_mot(tmp_path / "tracks.txt"))
    assert len(paired[3]) >= 11, "zebras under a track by frame 3"
    on_two = {track: zebras for track, zebras in animals_of_each_track(paired).items() if len(zebras) > 1}
    assert on_two == {}, "a track id moved from one zebra to another"
    assert len(animals_kept_by_one_id(paired, range(3, 22))) >= 10
