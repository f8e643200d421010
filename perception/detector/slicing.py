"""SAHI-style slicing of a frame into overlapping windows and merging across them."""

from __future__ import annotations

import numpy as np

from perception.detector.masks import union_masks
from perception.detector.nms import greedy_nmm
from perception.types import Detection, Window, WindowKind


def _starts(length: int, size: int, step: int) -> list[int]:
    if length <= size:
        return [0]
    starts = list(range(0, length - size, step))
    # The last slice is pulled back inside the frame, as SAHI does, rather than padded.
    starts.append(length - size)
    return starts


def sliced_windows(frame_width: int, frame_height: int, slice_size: int = 640, overlap: float = 0.2) -> list[Window]:
    """Overlapping ``slice_size`` windows covering the frame, row by row.

    Neighbouring windows overlap by ``overlap`` of the slice size; windows on
    the frame's edge are BORDER, the rest INTERIOR. A frame smaller than a
    slice gives one window of the frame's size on that axis.
    """
    if frame_width <= 0 or frame_height <= 0:
        raise ValueError(f"frame size must be positive, got {frame_width}x{frame_height}")
    if slice_size <= 0 or not 0.0 <= overlap < 1.0:
        raise ValueError(f"need slice_size > 0 and 0 <= overlap < 1, got {slice_size}, {overlap}")
    step = max(1, int(round(slice_size * (1.0 - overlap))))
    xs = _starts(frame_width, slice_size, step)
    ys = _starts(frame_height, slice_size, step)
    windows = []
    for row, y in enumerate(ys):
        for col, x in enumerate(xs):
            border = row in (0, len(ys) - 1) or col in (0, len(xs) - 1)
            windows.append(
                Window(
                    x=x,
                    y=y,
                    width=min(slice_size, frame_width),
                    height=min(slice_size, frame_height),
                    kind=WindowKind.BORDER if border else WindowKind.INTERIOR,
                )
            )
    return windows


def merge_detections(detections: list[Detection], ios_threshold: float = 0.5) -> list[Detection]:
    """SAHI's GREEDYNMM over detections from overlapping windows.

    A merged detection takes the highest score and the union of the boxes and
    masks of its parts, with one refinement over SAHI: where a group holds a
    view that no window side cut, the views cut by a slice border
    (``at_window_edge``) count as evidence but do not widen the extent, since
    a truncated or low-quality partial box would otherwise grow a complete
    one over its neighbours. The merged detection is at a window edge only if
    every part was.
    """
    if not detections:
        return []
    boxes = np.array([d.box for d in detections], dtype=np.float64)
    scores = np.array([d.score for d in detections], dtype=np.float64)
    class_ids = np.array([d.class_id for d in detections], dtype=np.int64)
    merged = []
    for keep, absorbed in greedy_nmm(boxes, scores, class_ids, ios_threshold):
        if not absorbed:
            merged.append(detections[keep])
            continue
        group = [detections[i] for i in [keep, *absorbed]]
        extent = [d for d in group if not d.at_window_edge] or group
        members = np.array([d.box for d in extent])
        box = (*members[:, :2].min(axis=0), *members[:, 2:].max(axis=0))
        masked = [(d.mask, d.mask_offset) for d in extent if d.mask is not None]
        mask, offset = union_masks(masked) if masked else (None, (0, 0))
        merged.append(
            Detection(
                box=box,
                score=detections[keep].score,
                class_id=detections[keep].class_id,
                class_name=detections[keep].class_name,
                mask=mask,
                mask_offset=offset,
                at_window_edge=all(d.at_window_edge for d in group),
            )
        )
    return merged
