"""The annotator: labels on a herd in tight file at HD never overlap, and say id, species and score."""

from __future__ import annotations

import numpy as np

from perception.tracker.annotate import CONFIDENT, TENTATIVE, annotate, font_scale_for, label_layout
from perception.types import Track, Window, WindowKind

HD = (1080, 1920)


def _herd(n: int = 14) -> list[Track]:
    """Zebras 40x24 px walking in file, 6 px apart, every third one tentative."""
    return [
        Track(
            track_id=k + 1,
            box=(300 + 46 * k, 500 + 3 * k, 340 + 46 * k, 524 + 3 * k),
            class_id=22,
            class_name="zebra",
            points=np.zeros((0, 2)),
            score=0.5 + 0.03 * k,
            confident=k % 3 != 2,
            age=5,
        )
        for k in range(n)
    ]


def _overlap(a, b) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def test_labels_of_a_tight_herd_do_not_overlap_at_hd():
    layout = label_layout(_herd(), 1.0, HD, font_scale_for(HD))
    rects = [rect for _, rect, _ in layout]
    assert len(rects) == 14
    for i, a in enumerate(rects):
        assert 0 <= a[0] < a[2] <= HD[1] and 0 <= a[1] < a[3] <= HD[0]
        for b in rects[i + 1 :]:
            assert not _overlap(a, b), (a, b)
    texts = {track.track_id: text for track, _, text in layout}
    assert texts[1] == "1 zebra 0.50" and texts[3] == "3? zebra 0.56"


def test_confirmed_and_tentative_tracks_are_drawn_apart_with_a_legend():
    frame = np.zeros((*HD, 3), np.uint8)
    tracks = _herd(3)
    image = annotate(frame, tracks, [Window(0, 0, 640, 640, WindowKind.BORDER)], frame_number=7, time_s=1.4)
    confirmed, tentative = tracks[0], tracks[2]
    x1, y1, x2, y2 = (int(round(v)) for v in confirmed.box)
    assert tuple(image[(y1 + y2) // 2, x1]) == CONFIDENT
    x1, y1, x2, y2 = (int(round(v)) for v in tentative.box)
    assert tuple(image[(y1 + y2) // 2, x1]) == TENTATIVE
    assert image[:60, :200].any(), "the legend is drawn in the corner"
    assert not annotate(frame, [], [])[400:, 400:].any(), "nothing is drawn outside the legend without tracks"
