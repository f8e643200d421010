"""MOT rows: built from tracks or tracker boxes, written as text, read back."""

import io

import numpy as np

from perception.motio import format_mot_row, mot_rows, read_mot, track_rows, write_mot
from perception.types import Track


def _track(track_id: int, box, score: float) -> Track:
    return Track(track_id=track_id, box=box, class_id=22, class_name="zebra", points=np.zeros((0, 2)),
                 score=score, confident=True, age=0)  # fmt: skip


def test_written_rows_read_back_to_the_tracks_boxes_within_their_rounding(tmp_path):
    tracks = [_track(3, (10.123, 20.5, 50.0, 61.25), 0.87654), _track(7, (100.0, 5.0, 140.5, 35.0), 1.0)]
    path = tmp_path / "rows.txt"
    with path.open("w") as handle:
        write_mot(handle, track_rows(4, tracks))
    rows = read_mot(path)
    assert rows[:, :2].tolist() == [[4, 3], [4, 7]]
    expected = [[10.123, 20.5, 39.877, 40.75, 0.87654], [100.0, 5.0, 40.5, 30.0, 1.0]]
    np.testing.assert_allclose(rows[:, 2:7], expected, atol=0.006)
    assert (rows[:, 7:] == -1).all()


def test_one_line_format_for_a_row_and_for_a_track():
    handle = io.StringIO()
    write_mot(handle, mot_rows(2, np.array([[1.5, 2.25, 11.5, 22.25, 9, 0.5]])))
    assert handle.getvalue() == format_mot_row(2, 9, (1.5, 2.25, 11.5, 22.25), 0.5) + "\n"
    assert handle.getvalue() == "2,9,1.50,2.25,10.00,20.00,0.5000,-1,-1,-1\n"


def test_no_tracks_make_no_rows():
    assert track_rows(1, []).shape == (0, 10)
    handle = io.StringIO()
    write_mot(handle, track_rows(1, []))
    assert handle.getvalue() == ""
