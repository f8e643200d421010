"""LabelMe annotation folders (the WildLive dataset's format) to MOT ground truth."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from autonomy.cli import main
from perception.datasets import LabelmeError, read_labelme_dir, write_mot_gt
from perception.motio import read_mot


def shape(label: str, group_id, points, shape_type: str = "polygon") -> dict:
    return {"label": label, "points": points, "group_id": group_id, "shape_type": shape_type, "flags": {}}


def write_frame(folder: Path, name: str, shapes: list[dict], image: str | None = None) -> Path:
    path = folder / name
    document = {
        "version": "5.4.1",
        "flags": {},
        "shapes": shapes,
        "imagePath": image or name.replace(".json", ".jpg"),
        "imageData": None,
        "imageHeight": 2160,
        "imageWidth": 3840,
    }
    path.write_text(json.dumps(document))
    return path


@pytest.fixture
def herd(tmp_path: Path) -> Path:
    """Three frames: a zebra outlined by polygons, a giraffe by rectangles, a point track."""
    folder = tmp_path / "DJI_0117"
    folder.mkdir()
    write_frame(folder, "DJI_0117_000001.json", [
        shape("zebra", 7, [[100, 200], [140, 190], [160, 260], [110, 280]]),
        shape("giraffe", 2, [[500.5, 80], [420, 300]], "rectangle"),
        shape("track_point", None, [[130, 230]], "point"),
    ])  # fmt: skip
    write_frame(folder, "DJI_0117_000002.json", [
        shape("zebra", 7, [[104, 201], [144, 191], [164, 261], [114, 281]]),
    ])  # fmt: skip
    write_frame(folder, "DJI_0117_000010.json", [
        shape("giraffe", 2, [[430, 90], [510, 310]], "rectangle"),
        shape("zebra", 7, [[120, 205], [150, 210], [135, 290]]),
    ])  # fmt: skip
    return folder


def test_polygons_and_rectangles_become_boxes_with_track_ids(herd):
    sequence = read_labelme_dir(herd)
    expected = np.array([
        # frame, id, x, y, w, h: polygons give their bounding box, rectangle corners in any order
        [1, 2, 420, 80, 80.5, 220],
        [1, 7, 100, 190, 60, 90],
        [2, 7, 104, 191, 60, 90],
        [10, 2, 430, 90, 80, 220],
        [10, 7, 120, 205, 30, 85],
    ])  # fmt: skip
    np.testing.assert_allclose(sequence.rows[:, :6], expected)
    assert np.all(sequence.rows[:, 6] == 1)
    assert sequence.species == {2: "giraffe", 7: "zebra"}
    assert (sequence.num_files, sequence.num_frames, sequence.num_tracks) == (3, 3, 2)


def test_written_file_reads_back_as_mot_ground_truth(herd, tmp_path):
    sequence = read_labelme_dir(herd)
    out = tmp_path / "gt" / "gt.txt"
    write_mot_gt(sequence, out)
    rows = read_mot(out)
    np.testing.assert_allclose(rows[:, :7], sequence.rows[:, :7], atol=0.005)


def test_frame_number_comes_from_image_path_when_the_file_name_has_none(tmp_path):
    write_frame(tmp_path, "annotation.json", [shape("zebra", 1, [[0, 0], [10, 20]], "rectangle")], "frames/000042.jpg")
    assert read_labelme_dir(tmp_path).rows[:, 0].tolist() == [42]


def test_frame_offset_shifts_zero_based_files(tmp_path):
    write_frame(tmp_path, "frame_00000.json", [shape("zebra", 1, [[0, 0], [10, 20]], "rectangle")])
    with pytest.raises(LabelmeError, match="frame_00000.json: frame 0 < 1"):
        read_labelme_dir(tmp_path)
    assert read_labelme_dir(tmp_path, frame_offset=1).rows[:, 0].tolist() == [1]


@pytest.mark.parametrize(
    ("bad_shape", "message"),
    [
        (shape("zebra", None, [[0, 0], [10, 20]], "rectangle"), r"shape 0 \(zebra\): group_id must be the track id"),
        (shape("zebra", "7", [[0, 0], [10, 20]], "rectangle"), "group_id must be the track id"),
        (shape("zebra", 1, [[0, 0], [10, 20]]), "a polygon needs at least 3 points"),
        (shape("zebra", 1, [[0, 0], [10, 20], [30, 5]], "rectangle"), "a rectangle needs 2 corner points"),
        (shape("zebra", 1, [[0, 0], [0, 20]], "rectangle"), "enclose no area"),
        (shape("zebra", 1, [[0, 0, 1], [10, 20, 1]], "rectangle"), r"list of \[x, y\] pairs"),
        (shape("zebra", 1, [[0, 0], [10, 20]], "ellipse"), "unsupported shape_type 'ellipse'"),
        (shape("", 1, [[0, 0], [10, 20]], "rectangle"), "missing label"),
    ],
)
def test_malformed_shapes_name_the_file(tmp_path, bad_shape, message):
    good = shape("giraffe", 3, [[50, 50], [90, 120]], "rectangle")
    write_frame(tmp_path, "000001.json", [good])
    write_frame(tmp_path, "000002.json", [bad_shape, good])
    with pytest.raises(LabelmeError, match=message) as caught:
        read_labelme_dir(tmp_path)
    assert str(caught.value).startswith(str(tmp_path / "000002.json"))


def test_broken_json_and_non_labelme_files_name_the_file(tmp_path):
    (tmp_path / "000001.json").write_text("{not json")
    with pytest.raises(LabelmeError, match=r"000001\.json: not valid JSON"):
        read_labelme_dir(tmp_path)
    (tmp_path / "000001.json").write_text(json.dumps({"imagePath": "000001.jpg"}))
    with pytest.raises(LabelmeError, match=r"000001\.json: not a LabelMe file"):
        read_labelme_dir(tmp_path)


def test_duplicate_ids_and_frames_are_refused(tmp_path):
    rect = [[0, 0], [10, 20]]
    write_frame(tmp_path, "000001.json", [shape("zebra", 4, rect, "rectangle"), shape("zebra", 4, rect, "rectangle")])
    with pytest.raises(LabelmeError, match=r"000001\.json: group_id 4 is used by two shapes"):
        read_labelme_dir(tmp_path)
    write_frame(tmp_path, "000001.json", [shape("zebra", 4, rect, "rectangle")])
    write_frame(tmp_path, "copy_of_000001.json", [shape("zebra", 4, rect, "rectangle")])
    with pytest.raises(LabelmeError, match="frame 1 is also"):
        read_labelme_dir(tmp_path)


def test_missing_or_empty_folder(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such LabelMe directory"):
        read_labelme_dir(tmp_path / "absent")
    with pytest.raises(LabelmeError, match="no LabelMe .json files"):
        read_labelme_dir(tmp_path)


def test_cli_converts_a_folder(herd, tmp_path, capsys):
    out = tmp_path / "gt.txt"
    assert main(["dataset", "convert", str(herd), "--out", str(out)]) == 0
    assert "wrote 5 boxes of 2 tracks over 3 frames" in capsys.readouterr().out
    rows = read_mot(out)
    assert rows[:, 0].tolist() == [1, 1, 2, 10, 10]
    assert rows[:, 1].tolist() == [2, 7, 7, 2, 7]


def test_cli_reports_a_bad_file_in_one_line(tmp_path, capsys):
    write_frame(tmp_path, "000003.json", [shape("zebra", None, [[0, 0], [10, 20]], "rectangle")])
    assert main(["dataset", "convert", str(tmp_path), "--out", str(tmp_path / "gt.txt")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("wildlive: error: ") and "000003.json: shape 0 (zebra)" in err
    assert err.count("\n") == 1
