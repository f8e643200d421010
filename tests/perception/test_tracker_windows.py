import math

import numpy as np
import pytest

from perception.tracker import TrackerConfig
from perception.tracker.windows import WindowScheduler, coverage, covering_track_window, grid_windows, track_window
from perception.types import Window
from perception.types import WindowKind
from tests.perception.tracker_scenes import Scene


@pytest.mark.parametrize("size,grid,border", [((3840, 2160), (6, 4), 16), ((1920, 1080), (3, 2), 6)])
def test_grid_is_evenly_spaced_and_touches_every_edge(size, grid, border):
    width, height = size
    windows = grid_windows(width, height, 640)
    assert len(windows) == grid[0] * grid[1]
    xs = sorted({w.x for w in windows})
    ys = sorted({w.y for w in windows})
    assert len(xs) == grid[0] and len(ys) == grid[1]
    assert xs[0] == 0 and xs[-1] + 640 == width and ys[0] == 0 and ys[-1] + 640 == height
    assert np.ptp(np.diff(xs)) <= 1 and (len(ys) < 3 or np.ptp(np.diff(ys)) <= 1)
    assert sum(w.kind is WindowKind.BORDER for w in windows) == border
    for w in windows:
        on_edge = w.x in (xs[0], xs[-1]) or w.y in (ys[0], ys[-1])
        assert (w.kind is WindowKind.BORDER) == on_edge


@pytest.mark.parametrize("size", [(3840, 2160), (1920, 1080)])
@pytest.mark.parametrize("per_frame", [0.5, 1, 2, 4, 8, 16])
def test_every_grid_window_is_visited_within_k_frames(size, per_frame):
    config = TrackerConfig(windows_per_frame=per_frame)
    scheduler = WindowScheduler(*size, config)
    k = scheduler.coverage_period
    grid = {(w.x, w.y) for w in scheduler.grid}
    # A track that is always there takes every track slot: the worst case for grid coverage.
    tracks = [(1, (100.0, 100.0, 150.0, 150.0), 1.0)]
    frames = [scheduler.plan(tracks) for _ in range(4 * k + 7)]
    if not scheduler.full_frame_each_frame:
        assert sum(len(plan) for plan in frames) == int(len(frames) * per_frame)
        assert all(len(plan) in {math.floor(per_frame), math.ceil(per_frame)} for plan in frames)
    if scheduler.full_frame_each_frame:
        assert k == 1 and all(p[0].kind is WindowKind.FULL for p in frames)
        return
    for start in range(len(frames) - k + 1):
        seen = {(w.x, w.y) for plan in frames[start : start + k] for w in plan if w.kind is not WindowKind.TRACK}
        assert grid <= seen, f"frames {start}..{start + k - 1} miss {grid - seen}"


def test_documented_period_at_4k_one_window():
    assert WindowScheduler(3840, 2160, TrackerConfig()).coverage_period == 40


@pytest.mark.parametrize("size,rate", [((3840, 2160), 1.0), ((4096, 2160), 1.0), ((1920, 1080), 0.5), ((2704, 1520), 0.5),
                                       ((1280, 720), 1.0), ((640, 480), 1.0)])  # fmt: skip
def test_the_default_rate_is_a_window_a_frame_except_from_hd_up_to_4k(size, rate):
    assert WindowScheduler(*size, TrackerConfig()).windows_per_frame == rate
    assert WindowScheduler(*size, TrackerConfig(windows_per_frame=2)).windows_per_frame == 2


def test_at_half_a_window_a_frame_every_other_plan_is_empty_and_the_period_doubles():
    half = WindowScheduler(1920, 1080, TrackerConfig())
    assert [len(half.plan([])) for _ in range(6)] == [0, 1, 0, 1, 0, 1]
    assert half.coverage_period == 2 * WindowScheduler(1920, 1080, TrackerConfig(windows_per_frame=1)).coverage_period
    assert half.coverage_period == 24


@pytest.mark.parametrize("rate", [0.5, 1, 3])
@pytest.mark.parametrize("span", [2, 3])
def test_a_plan_for_several_frames_carries_the_windows_of_each(rate, span):
    config = TrackerConfig(windows_per_frame=rate)
    # More animals, farther apart than a window, than a plan has track slots: every track slot finds one.
    tracks = [(i, (x, y, x + 50.0, y + 40.0), 1.0 + i) for i, (x, y) in enumerate(
        [(100, 100), (1500, 100), (3000, 100), (100, 1800), (1500, 1800), (3000, 1800)], start=1)]  # fmt: skip
    single, joint = WindowScheduler(3840, 2160, config), WindowScheduler(3840, 2160, config)
    frames = 12 * span
    each = [w for _ in range(frames) for w in single.plan(tracks) if w.kind is not WindowKind.TRACK]
    together = [joint.plan(tracks, span) for _ in range(frames // span)]
    assert sum(len(p) for p in together) == round(frames * rate)
    # The grid windows come in the same order: a job every other frame covers the frame as fast.
    assert [w for p in together for w in p if w.kind is not WindowKind.TRACK] == each


def test_schedule_is_deterministic_and_probes_tracks():
    config = TrackerConfig(windows_per_frame=2)
    tracks = [(1, (100.0, 100.0, 150.0, 150.0), 1.0), (2, (2000.0, 1000.0, 2050.0, 1060.0), 5.0)]
    a, b = WindowScheduler(3840, 2160, config), WindowScheduler(3840, 2160, config)
    plans_a = [a.plan(tracks) for _ in range(30)]
    plans_b = [b.plan(tracks) for _ in range(30)]
    assert plans_a == plans_b
    track_windows = [w for plan in plans_a for w in plan if w.kind is WindowKind.TRACK]
    assert track_windows, "track slots must produce track-centred windows"
    # The higher-priority track is probed first.
    assert coverage(tracks[1][1], track_windows[0]) == 1.0


def test_without_tracks_track_slots_go_to_border_windows():
    scheduler = WindowScheduler(3840, 2160, TrackerConfig(windows_per_frame=4))
    plan = scheduler.plan([])
    assert all(w.kind in (WindowKind.BORDER, WindowKind.INTERIOR) for w in plan)
    assert len({(w.x, w.y) for w in plan}) == 4


@pytest.mark.parametrize(
    "box",
    [
        (0.0, 0.0, 40.0, 30.0),
        (3800.0, 2130.0, 3840.0, 2160.0),
        (3790.0, 5.0, 3835.0, 45.0),
        (10.0, 2100.0, 60.0, 2150.0),
    ],
)
def test_track_window_is_clamped_inside_the_frame_and_holds_the_box(box):
    w = track_window(box, 3840, 2160, 640)
    assert (w.width, w.height) == (640, 640)
    assert 0 <= w.x <= 3840 - 640 and 0 <= w.y <= 2160 - 640
    assert coverage(box, w) == 1.0


def test_clamped_track_window_maps_detections_back_exactly():
    # A bright blob in a corner: find it in the window crop, map crop coordinates back with the window origin.
    scene = Scene(1280, 720, [(1250, 700, 20, 12, 0, 0), (40, 30, 18, 14, 0, 0)], seed=3)
    frame, masks = scene.render(1)
    for mask in masks:
        rows, cols = np.nonzero(mask)
        truth = (cols.min(), rows.min(), cols.max() + 1, rows.max() + 1)
        w = track_window(tuple(float(v) for v in truth), 1280, 720, 640)
        assert w.x in (0, 1280 - 640) and w.y in (0, 720 - 640)
        crop = frame[w.y : w.y + w.height, w.x : w.x + w.width, 0]
        near = np.zeros_like(crop, dtype=bool)
        near[truth[1] - w.y : truth[3] - w.y, truth[0] - w.x : truth[2] - w.x] = True
        r, c = np.nonzero((crop >= 130) & near)
        found = (c.min() + w.x, r.min() + w.y, c.max() + 1 + w.x, r.max() + 1 + w.y)
        assert found == truth


def test_a_track_window_slides_to_take_in_a_waiting_herd_beside_its_animal():
    zebra = (1000.0, 1000.0, 1015.0, 1006.0)
    # A herd 300 px east: a window centred on the zebra (x 688-1328) holds none of it whole.
    herd = [((1300.0 + 20 * k, 1000.0, 1315.0 + 20 * k, 1006.0), 1.0) for k in range(10)]
    w = covering_track_window(zebra, herd, 3840, 2160, 640)
    assert all(coverage(b, w) == 1.0 for b, _ in herd)
    # The zebra itself stays inside with its own length (15 px) to spare on the west.
    assert w.x <= zebra[0] - 15 and w.x + w.width >= zebra[2] + 15
    assert coverage(zebra, w) == 1.0


def test_of_two_groups_a_track_window_takes_in_the_one_waiting_longer():
    zebra = (1000.0, 1000.0, 1015.0, 1006.0)
    east = [((1500.0, 1000.0, 1515.0, 1006.0), 1.0), ((1520.0, 1000.0, 1535.0, 1006.0), 1.0)]
    west = [((500.0, 1000.0, 515.0, 1006.0), 3.0)]
    w = covering_track_window(zebra, east + west, 3840, 2160, 640)
    assert coverage(west[0][0], w) == 1.0 and coverage(east[0][0], w) == 0.0


def test_with_nobody_waiting_nearby_a_track_window_stays_centred():
    zebra = (1000.0, 1000.0, 1015.0, 1006.0)
    far = [((3000.0, 100.0, 3015.0, 106.0), 9.0)]
    assert covering_track_window(zebra, far, 3840, 2160, 640) == track_window(zebra, 3840, 2160, 640)
    assert covering_track_window(zebra, [], 3840, 2160, 640) == track_window(zebra, 3840, 2160, 640)


def test_an_animal_too_large_for_a_margin_gets_the_centred_window():
    elephant = (1000.0, 1000.0, 1300.0, 1200.0)  # 300 px: grown by 300 px each way it no longer fits in 640
    others = [((1600.0, 1000.0, 1615.0, 1006.0), 5.0)]
    assert covering_track_window(elephant, others, 3840, 2160, 640) == track_window(elephant, 3840, 2160, 640)


def test_a_track_window_for_an_animal_at_the_frame_edge_stays_in_the_frame():
    zebra = (-4.0, 2150.0, 11.0, 2160.0)
    others = [((200.0, 1700.0, 215.0, 1706.0), 1.0)]
    w = covering_track_window(zebra, others, 3840, 2160, 640)
    assert w == Window(0, 2160 - 640, 640, 640, WindowKind.TRACK)
    assert coverage(others[0][0], w) == 1.0


def test_the_scheduler_probes_a_small_herd_in_fewer_windows_than_one_per_animal():
    config = TrackerConfig()
    scheduler = WindowScheduler(3840, 2160, config)
    herd = [(k, (1000.0 + 40 * k, 1000.0 + 30 * (k % 3), 1015.0 + 40 * k, 1006.0 + 30 * (k % 3)), 10.0 + k)
            for k in range(12)]  # fmt: skip
    track_windows = [w for w in scheduler.plan(herd) if w.kind is WindowKind.TRACK]
    # The first track slot goes to the highest priority (id 11, at x 1440) and holds the whole herd (x 1000-1455).
    assert track_windows and all(coverage(box, track_windows[0]) == 1.0 for _, box, _ in herd)
