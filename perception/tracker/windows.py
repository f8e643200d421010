"""Re-detection windows and their deterministic round-robin schedule.

The grid has ``ceil(W/size)`` x ``ceil(H/size)`` windows, evenly spaced so the
first and last touch the frame edges (6x4 at 4K, 3x2 at HD). Windows on the
grid's edge are BORDER windows (where new animals enter), the rest INTERIOR.
Each cycle of the schedule is ``track_slots`` track-centred windows,
``border_slots`` border windows and ``interior_slots`` interior windows,
interleaved (T B I T B with the defaults); every category walks its own windows in order, so each grid
window is visited at least once every ``coverage_period`` frames (K). At 4K
with the defaults (2 border, 2 track, 1 interior per cycle) and one window per
frame K = 40; with 24 or more windows per frame the full frame is scanned
every frame (K = 1). The rate is windows per frame on average: a plan made
for several frames at once (a threaded detection job every other frame)
carries the windows of all of them, and at half a window per frame every
other plan is empty. A track slot with no track to probe goes to the next
border window, which only shortens the border gaps. A track window holds its
animal with a margin and slides to take in as many other waiting animals as
it can (by summed priority), so a herd of small animals is probed a dozen at
a time.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from perception.tracker.config import TrackerConfig
from perception.types import Box, Window, WindowKind


def grid_windows(width: int, height: int, size: int) -> list[Window]:
    """The evenly spaced grid, row by row, each window BORDER or INTERIOR."""
    nx, ny = math.ceil(width / size), math.ceil(height / size)
    win_w, win_h = min(size, width), min(size, height)
    xs = [round(i * (width - win_w) / (nx - 1)) if nx > 1 else 0 for i in range(nx)]
    ys = [round(j * (height - win_h) / (ny - 1)) if ny > 1 else 0 for j in range(ny)]
    windows = []
    for j, y in enumerate(ys):
        for i, x in enumerate(xs):
            border = i in (0, nx - 1) or j in (0, ny - 1)
            kind = WindowKind.BORDER if border else WindowKind.INTERIOR
            windows.append(Window(x, y, win_w, win_h, kind))
    return windows


def track_window(box: Box, width: int, height: int, size: int) -> Window:
    """A size x size window centred on ``box``, shifted (not shrunk) to lie inside the frame."""
    win_w, win_h = min(size, width), min(size, height)
    cx, cy = (box[0] + box[2]) / 2.0, (box[1] + box[3]) / 2.0
    x = min(max(round(cx - win_w / 2.0), 0), width - win_w)
    y = min(max(round(cy - win_h / 2.0), 0), height - win_h)
    return Window(int(x), int(y), win_w, win_h, WindowKind.TRACK)


def covering_track_window(box: Box, others: Sequence[tuple[Box, float]], width: int, height: int, size: int) -> Window:
    """A size x size window holding ``box`` with a margin, placed to probe the most other priority with it.

    ``others`` are (box, priority) of the tracks still waiting. Of the placements that hold ``box`` grown by
    its longer side each way (an animal that moves while the window waits stays inside it, and the model sees
    it with ground around it: with half that margin the real model scored 0.04 MOTA less on oblique_herd in HD), the window
    takes the one holding the largest summed priority of the others, grown alike: where animals are small and
    many (a herd seen from 400 m), one window probes a dozen of them, not only the one it is for. Ties go to
    the placement nearest the centred one; a box too large for that gets the centred one.
    """
    centred = track_window(box, width, height, size)
    win_w, win_h = centred.width, centred.height
    grown = _grown(np.asarray(box, dtype=np.float64).reshape(1, 4))[0]
    if grown[2] - grown[0] > win_w or grown[3] - grown[1] > win_h or not others:
        return centred
    boxes = _grown(np.array([b for b, _ in others], dtype=np.float64).reshape(-1, 4))
    weights = np.array([p for _, p in others], dtype=np.float64)
    # Only a box within one window of this one can share a window with it.
    near = (
        (boxes[:, 0] >= grown[2] - win_w)
        & (boxes[:, 2] <= grown[0] + win_w)
        & (boxes[:, 1] >= grown[3] - win_h)
        & (boxes[:, 3] <= grown[1] + win_h)
    )
    boxes, weights = boxes[near], weights[near]
    xs = _placements(grown[0], grown[2], boxes[:, 0], boxes[:, 2], win_w, width, centred.x)
    ys = _placements(grown[1], grown[3], boxes[:, 1], boxes[:, 3], win_h, height, centred.y)
    inside_x = (boxes[None, :, 0] >= xs[:, None]) & (boxes[None, :, 2] <= xs[:, None] + win_w)
    inside_y = (boxes[None, :, 1] >= ys[:, None]) & (boxes[None, :, 3] <= ys[:, None] + win_h)
    # gain[i, j]: the priority a window at (xs[i], ys[j]) holds whole.
    gain = (inside_x * weights[None, :]) @ inside_y.T.astype(np.float64)
    gx, gy = (axis.ravel() for axis in np.meshgrid(xs, ys, indexing="ij"))
    distance = np.abs(gx - centred.x) + np.abs(gy - centred.y)
    best = np.lexsort((distance, -gain.ravel()))[0]
    return Window(int(gx[best]), int(gy[best]), win_w, win_h, WindowKind.TRACK)


def _grown(boxes: np.ndarray) -> np.ndarray:
    length = np.maximum(boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1])[:, None]
    return boxes + np.concatenate([-length, -length, length, length], axis=1)


def _placements(lo: float, hi: float, starts: np.ndarray, ends: np.ndarray, size: int, length: int, centred: int):
    """Window origins along one axis that hold [lo, hi] (as far as it lies in the frame): the centred one, and
    those that put another box's near or far side on the window's edge."""
    first = max(0, math.ceil(min(hi, length) - size))
    last = min(int(math.floor(max(lo, 0))), length - size)
    candidates = np.concatenate([np.floor(starts), np.ceil(ends - size)])
    candidates = candidates[(candidates >= first) & (candidates <= last)]
    return np.unique(np.concatenate([[centred], candidates]).astype(np.int64))


def full_window(width: int, height: int) -> Window:
    return Window(0, 0, width, height, WindowKind.FULL)


def coverage(box: Box, window: Window) -> float:
    """Fraction of ``box``'s area inside ``window``."""
    wx1, wy1, wx2, wy2 = window.box
    iw = min(box[2], wx2) - max(box[0], wx1)
    ih = min(box[3], wy2) - max(box[1], wy1)
    area = (box[2] - box[0]) * (box[3] - box[1])
    if iw <= 0 or ih <= 0 or area <= 0:
        return 0.0
    return iw * ih / area


# The default rate spends what the camera-rate targets leave of two cores. Decoding and LK cost in proportion to
# the pixels, a window 20 core-ms. HD at 30 fps has 66 core-ms a frame: decoding takes 24, LK 14, so a window
# every frame ran at 25 fps, one every other frame at 33. 4K at 15 fps has 133 and smaller frames need little
# else: both get the paper's window every frame.
_HD_PIXELS = 1920 * 1080
_4K_PIXELS = 3840 * 2160


def default_windows_per_frame(width: int, height: int) -> float:
    """The re-detection windows per frame used when the configuration leaves them empty."""
    return 0.5 if _HD_PIXELS <= width * height < _4K_PIXELS else 1.0


class WindowScheduler:
    """Chooses the windows of each frame; stateful but deterministic given the same inputs."""

    def __init__(self, width: int, height: int, config: TrackerConfig) -> None:
        self.width, self.height = width, height
        self.config = config
        rate = config.windows_per_frame
        self.windows_per_frame = default_windows_per_frame(width, height) if rate is None else float(rate)
        self._credit = 0.0
        grid = grid_windows(width, height, config.window_size)
        self.border = [w for w in grid if w.kind is WindowKind.BORDER]
        self.interior = [w for w in grid if w.kind is WindowKind.INTERIOR]
        self.grid = grid
        self._pointers = {WindowKind.BORDER: 0, WindowKind.INTERIOR: 0}
        self._slot = 0
        self.cycle = self._cycle()

    @property
    def full_frame_each_frame(self) -> bool:
        return self.windows_per_frame >= len(self.grid)

    def _cycle(self) -> list[WindowKind]:
        """One cycle of slot kinds, categories spread evenly (e.g. T B I T B)."""
        # Track slots lead, so the frame after a full scan already probes the unconfirmed tracklets.
        counts = {
            WindowKind.TRACK: self.config.track_slots,
            WindowKind.BORDER: self.config.border_slots if self.border else 0,
            WindowKind.INTERIOR: self.config.interior_slots if self.interior else 0,
        }
        if counts[WindowKind.BORDER] == 0 and counts[WindowKind.INTERIOR] == 0:
            counts[WindowKind.BORDER if self.border else WindowKind.INTERIOR] = 1
        placed: list[tuple[float, int, WindowKind]] = []
        for rank, (kind, n) in enumerate(counts.items()):
            placed += [((k + 0.5) / n, rank, kind) for k in range(n)]
        return [kind for _, _, kind in sorted(placed)]

    @property
    def coverage_period(self) -> int:
        """K: the longest gap, in frames, between two visits of any grid window."""
        if self.full_frame_each_frame:
            return 1
        rate = self.windows_per_frame
        pools = {WindowKind.BORDER: len(self.border), WindowKind.INTERIOR: len(self.interior)}
        horizon = 2 * len(self.cycle) * max(pools.values()) + len(self.cycle)
        used = {kind: 0 for kind in pools}
        last_seen: dict[tuple[WindowKind, int], int] = {}
        worst = 0
        # Worst case: every track slot finds a track, so grid windows get only their own slots.
        for slot in range(math.ceil(horizon * max(rate, 1.0))):
            kind = self.cycle[slot % len(self.cycle)]
            if kind is WindowKind.TRACK:
                continue
            key = (kind, used[kind] % pools[kind])
            used[kind] += 1
            frame = math.ceil((slot + 1) / rate - 1e-9) - 1  # the first frame whose plans reach this slot
            if key in last_seen:
                worst = max(worst, frame - last_seen[key])
            last_seen[key] = frame
        return max(worst, 1)

    def plan(self, tracks: Sequence[tuple[int, Box, float]], frames: int = 1) -> list[Window]:
        """Windows for the next ``frames`` frames; ``tracks`` is (track id, box, priority), highest priority first."""
        if self.full_frame_each_frame:
            return [full_window(self.width, self.height)]
        if frames < 0:
            raise ValueError(f"frames must be >= 0, got {frames}")
        self._credit += frames * self.windows_per_frame
        count = math.floor(self._credit + 1e-9)
        self._credit -= count
        ranked = sorted(tracks, key=lambda t: (-t[2], t[0]))
        queue = [box for _, box, _ in ranked]
        windows: list[Window] = []
        for _ in range(count):
            kind = self.cycle[self._slot % len(self.cycle)]
            self._slot += 1
            if kind is WindowKind.TRACK:
                while queue:
                    box = queue.pop(0)
                    if all(coverage(box, w) < self.config.probe_min_coverage for w in windows):
                        break
                else:
                    box = None
                if box is not None:
                    waiting = [
                        (b, p)
                        for _, b, p in ranked
                        if b is not box and all(coverage(b, w) < self.config.probe_min_coverage for w in windows)
                    ]
                    windows.append(
                        covering_track_window(box, waiting, self.width, self.height, self.config.window_size)
                    )
                    continue
                kind = WindowKind.BORDER if self.border else WindowKind.INTERIOR
            windows.append(self._next_grid(kind))
        return windows

    def _next_grid(self, kind: WindowKind) -> Window:
        pool = self.border if kind is WindowKind.BORDER else self.interior
        index = self._pointers[kind]
        self._pointers[kind] = index + 1
        return pool[index % len(pool)]
