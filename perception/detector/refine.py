"""A second look at each sliced detection at the model's own input scale.

A 640 px slice shrunk into a 416 px input loses a third of each animal's
pixels, and the model then tends to draw its box round the shadow or the
neighbour too: on frame 20 of the real clip one zebra's box took in its shadow
(IoU 0.41 with the truth) in the only slice that saw it whole, while a 416 px
window centred on it, unscaled, gave IoU 0.7 whichever way it was shifted. A
native-scale view is trusted only where it tightens the box: in the tight group
of three the native view drew one box round all three, larger than the
slice's.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from perception.types import Detection, Window, WindowKind, box_area, box_iou

# A box wider or taller than this share of the window would touch its sides once the centring is off by a
# few pixels: the native view would cut it.
FIT = 0.9


def refinement_windows(
    detections: Sequence[Detection], input_size: tuple[int, int], frame_size: tuple[int, int]
) -> list[Window | None]:
    """For each detection, a window of the model's input size centred on it (inside the frame), or None where
    the detection would not fit in one."""
    (width, height), (frame_width, frame_height) = input_size, frame_size
    windows: list[Window | None] = []
    for d in detections:
        x1, y1, x2, y2 = d.box
        if x2 - x1 > FIT * width or y2 - y1 > FIT * height:
            windows.append(None)
            continue
        x = _placed((x1 + x2) / 2 - width / 2, frame_width - width)
        y = _placed((y1 + y2) / 2 - height / 2, frame_height - height)
        windows.append(Window(x, y, width, height, WindowKind.TRACK))
    return windows


def _placed(start: float, last: int) -> int:
    return int(max(0, min(round(start), last)))


def refined(detection: Detection, views: Sequence[Detection], min_iou: float) -> Detection | None:
    """``detection`` with the box (and mask) of its best native-scale view, or None where no view tightens it.

    The view must be uncut, of the same class, overlap the detection by at least ``min_iou`` and be no larger.
    """
    candidates = [
        v
        for v in views
        if not v.at_window_edge and v.class_id == detection.class_id and box_area(v.box) <= box_area(detection.box)
    ]
    if not candidates:
        return None
    best = max(candidates, key=lambda v: box_iou(v.box, detection.box))
    if box_iou(best.box, detection.box) < min_iou:
        return None
    # Like the slice merge, the animal takes the best score of its views.
    return replace(
        detection,
        box=best.box,
        score=max(detection.score, best.score),
        mask=best.mask,
        mask_offset=best.mask_offset,
        at_window_edge=False,
    )


def refine_detections(
    detections: Sequence[Detection], views: Sequence[Sequence[Detection] | None], min_iou: float, nms_iou: float
) -> list[Detection]:
    """Each detection replaced by its refined box where one tightens it (``views`` per detection, None where no
    window was run); a refined box that now duplicates another detection (IoU at least ``nms_iou``) goes,
    the higher score staying. The others keep the separations the slice merge settled."""
    out: list[Detection] = []
    changed: list[bool] = []
    for d, seen in zip(detections, views):
        better = refined(d, seen, min_iou) if seen is not None else None
        out.append(better or d)
        changed.append(better is not None)
    order = sorted(range(len(out)), key=lambda i: -out[i].score)
    kept: list[int] = []
    for i in order:
        duplicate = any(
            (changed[i] or changed[j])
            and out[j].class_id == out[i].class_id
            and box_iou(out[i].box, out[j].box) >= nms_iou
            for j in kept
        )
        if not duplicate:
            kept.append(i)
    return [out[i] for i in sorted(kept)]
