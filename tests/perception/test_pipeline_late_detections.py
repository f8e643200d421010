"""The tracker's half of the threaded pipeline: advance() by LK, apply_detections() for a past frame."""

import numpy as np
import pytest

from perception.tracker import TrackerConfig, WildLiveTracker
from perception.types import Detection, Window, WindowKind
from tests.perception.tracker_scenes import Scene

SIZE = (1280, 720)
WHOLE = Window(0, 0, *SIZE, WindowKind.FULL)
GRID = Window(0, 0, 640, 640, WindowKind.BORDER)


def scene() -> Scene:
    return Scene(*SIZE, [(200, 200, 30, 18, 6, 2), (420, 330, 26, 16, -5, 3)], seed=3)


def truth(s: Scene, index: int) -> list[Detection]:
    return s.detections(s.render(index)[1])


def frame(s: Scene, index: int) -> np.ndarray:
    return s.render(index)[0]


def nearest_error(box, boxes) -> float:
    return min(float(np.abs(np.subtract(box, b)).max()) for b in boxes)


def test_a_late_detection_starts_tracks_where_the_animals_are_now():
    s = scene()
    tracker = WildLiveTracker(SIZE)
    tracker.update(frame(s, 1), [(WHOLE, [])])
    numbers = [tracker.advance(frame(s, i)) for i in range(2, 8)]
    assert numbers == list(range(2, 8)) and tracker.tracks() == []
    # Found on frame 3, known at frame 7: the animals have moved about 4 x 6 px since.
    tracks = tracker.apply_detections(3, [(GRID, truth(s, 3))])
    assert len(tracks) == 2
    now = [d.box for d in truth(s, 7)]
    then = [d.box for d in truth(s, 3)]
    for t in tracks:
        assert nearest_error(t.box, now) < 3.0 < nearest_error(t.box, then)
        assert t.age == 4
    # The tracks go on by LK from there.
    for i in range(8, 14):
        tracks = tracker.advance(frame(s, i)) and tracker.tracks()
    assert all(nearest_error(t.box, [d.box for d in truth(s, 13)]) < 3.0 for t in tracks)


def test_a_late_trusted_detection_resets_the_box_as_it_was_on_its_frame_carried_to_now():
    s = scene()
    tracker = WildLiveTracker(SIZE)
    # Frame 1's boxes are 8 px too large on every side; a trusted re-detection must set the size right.
    wrong = [
        Detection((d.box[0] - 8, d.box[1] - 8, d.box[2] + 8, d.box[3] + 8), 0.9, 22, "zebra", d.mask, d.mask_offset)
        for d in truth(s, 1)
    ]
    tracker.update(frame(s, 1), [(WHOLE, wrong)])
    for i in range(2, 7):
        tracker.advance(frame(s, i))
    ids = sorted(t.track_id for t in tracker.tracks())
    tracks = tracker.apply_detections(4, [(GRID, truth(s, 4))])
    assert sorted(t.track_id for t in tracks) == ids
    now = [d.box for d in truth(s, 6)]
    assert all(nearest_error(t.box, now) < 3.0 for t in tracks)


def test_detections_apply_in_frame_order_and_only_within_the_stored_history():
    s = scene()
    tracker = WildLiveTracker(SIZE, TrackerConfig(max_detection_lag_frames=3))
    tracker.update(frame(s, 1), [(WHOLE, truth(s, 1))])
    for i in range(2, 8):
        tracker.advance(frame(s, i))
    with pytest.raises(ValueError, match="frame_number"):
        tracker.apply_detections(8, [])
    before = [t.box for t in tracker.tracks()]
    after = [t.box for t in tracker.apply_detections(2, [(GRID, truth(s, 2))])]
    assert tracker.dropped_detections == 1 and after == before
    tracker.apply_detections(5, [(GRID, truth(s, 5))])
    assert tracker.dropped_detections == 1


def test_update_is_advance_then_apply_on_the_same_frame():
    s = scene()
    one, two = WildLiveTracker(SIZE), WildLiveTracker(SIZE)
    for i in range(1, 12):
        windows = one.plan_windows(i)
        assert windows == two.plan_windows(i)
        found = [
            (w, [d for d in truth(s, i) if d.box[2] <= w.x + w.width and d.box[3] <= w.y + w.height]) for w in windows
        ]
        a = one.update(frame(s, i), found)
        b = two.apply_detections(two.advance(frame(s, i)), found)
        assert [(t.track_id, t.box, t.score) for t in a] == [(t.track_id, t.box, t.score) for t in b]
