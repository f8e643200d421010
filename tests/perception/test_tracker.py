import numpy as np
import pytest

from perception.tracker import TrackerConfig, WildLiveTracker
from perception.tracker.association import intersection_over_smaller
from perception.types import Detection, Window, WindowKind
from tests.perception.tracker_scenes import Scene


def inside(window: Window, dets: list[Detection]) -> list[Detection]:
    x1, y1, x2, y2 = window.box
    return [d for d in dets if d.box[0] >= x1 and d.box[1] >= y1 and d.box[2] <= x2 and d.box[3] <= y2]


def run(scene: Scene, tracker: WildLiveTracker, frames, score=0.9, skip=()):
    history = []
    for index in frames:
        frame, masks = scene.render(index)
        dets = [d for k, d in enumerate(scene.detections(masks, score)) if k not in skip]
        windows = tracker.plan_windows(index)
        history.append((index, tracker.update(frame, [(w, inside(w, dets)) for w in windows])))
    return history


def test_frame_one_asks_for_a_full_frame_scan():
    tracker = WildLiveTracker((1280, 720))
    (window,) = tracker.plan_windows(1)
    assert window.kind is WindowKind.FULL and (window.x, window.y, window.width, window.height) == (0, 0, 1280, 720)


def test_tracks_follow_moving_animals_and_keep_their_ids():
    scene = Scene(1280, 720, [(200, 200, 30, 20, 3, 1), (600, 400, 25, 25, -2, 2), (1000, 300, 40, 20, -4, 0)], seed=1)
    tracker = WildLiveTracker((1280, 720))
    history = run(scene, tracker, range(1, 41))
    first = _ids_by_animal(scene, 1, history[0][1])
    assert sorted(first) == [1, 2, 3]
    for index, tracks in history:
        assert _ids_by_animal(scene, index, tracks) == first, f"frame {index}: an id moved to another animal"
    last_frame, tracks = history[-1]
    _, masks = scene.render(last_frame)
    truth = [d.box for d in scene.detections(masks)]
    assert sorted(t.track_id for t in tracks) == [1, 2, 3]
    for t in tracks:
        assert t.confident and t.age == 39
        assert min(np.abs(np.subtract(t.box, b)).max() for b in truth) < 3.0


def test_accumulator_confirms_decays_and_ends():
    config = TrackerConfig()
    scene = Scene(640, 480, [(320, 240, 30, 20, 0, 0)], seed=4)
    tracker = WildLiveTracker((640, 480), config)
    weak = config.min_detection_score + config.confirm_score / 2  # half of what one sighting needs
    ((_, [t1]),) = run(scene, tracker, [1], score=weak)
    assert not t1.confident and t1.score == pytest.approx(weak - config.min_detection_score)
    ((_, [t2]),) = run(scene, tracker, [2], score=weak)
    assert t2.confident and t2.track_id == t1.track_id
    assert t2.score == pytest.approx(2 * (weak - config.min_detection_score))
    # From now on the animal is never re-detected: every probe of its region costs the penalty.
    score, frame, ended = t2.score, 3, False
    while frame < 60:
        ((_, tracks),) = run(scene, tracker, [frame], skip={0})
        frame += 1
        if not tracks:
            ended = True
            break
        (t,) = tracks
        assert t.confident, "a confirmed tracklet stays confident until it ends"
        assert t.score <= score
        score = t.score
    assert ended and score - config.probe_penalty < config.end_score


def test_only_a_tracklet_ended_with_a_single_sighting_is_reported_spurious():
    config = TrackerConfig()
    # left: confirmed over two sightings; middle: confirmed on one strong sighting; right: seen once, weakly
    scene = Scene(960, 480, [(160, 240, 30, 20, 0, 0), (480, 240, 30, 20, 0, 0), (800, 240, 30, 20, 0, 0)], seed=4)
    tracker = WildLiveTracker((960, 480), config)
    weak = config.min_detection_score + config.confirm_score / 2
    strong = config.min_detection_score + config.confirm_score * 1.5
    ((_, first),) = run(scene, tracker, [1], score=weak, skip={1})
    ((_, second),) = run(scene, tracker, [2], score=weak, skip={1, 2})
    ((_, third),) = run(scene, tracker, [3], score=strong, skip={0, 2})
    ids = {round(t.box[0], -2) // 320: t.track_id for t in third}
    assert {t.track_id: t.confident for t in third} == {ids[0]: True, ids[1]: True, ids[2]: False}
    assert tracker.take_spurious() == []
    ended: list[int] = []
    for frame in range(4, 80):
        run(scene, tracker, [frame], skip={0, 1, 2})  # from now on none is detected again
        ended += tracker.take_spurious()
    assert not tracker.tracks(), "every tracklet ends once it is no longer detected"
    assert sorted(ended) == sorted([ids[1], ids[2]]), (
        "the animal seen twice was lost, not spurious; the single sightings, confirmed or not, were spurious"
    )
    assert tracker.take_spurious() == [], "each id is reported once"


@pytest.mark.parametrize("sightings, spurious", [(1, True), (2, False)])
def test_a_tracklet_that_leaves_the_frame_is_spurious_only_after_a_single_sighting(sightings, spurious):
    # A patch of ground the detector took for an animal as the drone climbed away from it: it leaves the
    # frame after one sighting (an animal seen twice and then lost at the edge is still remembered).
    scene = Scene(640, 480, [(560, 240, 30, 20, 12, 0)], seed=4)
    tracker = WildLiveTracker((640, 480))
    run(scene, tracker, range(1, 1 + sightings))
    ended: list[int] = []
    for frame in range(1 + sightings, 20):
        run(scene, tracker, [frame], skip={0})
        ended += tracker.take_spurious()
    assert not tracker.tracks(), "the tracklet left the frame"
    assert (ended == [1]) is spurious


def test_score_is_capped_so_lost_animals_end_in_bounded_time():
    config = TrackerConfig(windows_per_frame=24, score_cap=1.1)
    scene = Scene(640, 480, [(320, 240, 30, 20, 0, 0)], seed=4)
    tracker = WildLiveTracker((640, 480), config)
    run(scene, tracker, range(1, 30))
    history = run(scene, tracker, range(30, 60), skip={0})
    alive = [i for i, tracks in history if tracks]
    # Full-frame probes every frame: it survives while cap - k * penalty >= end.
    assert len(alive) == int((config.score_cap - config.end_score) / config.probe_penalty)


@pytest.mark.parametrize("velocity", [(-9, 0), (9, 0), (0, -9), (0, 9)], ids=["left", "right", "top", "bottom"])
def test_points_leaving_any_edge_are_removed_and_the_track_ends(velocity):
    scene = Scene(480, 360, [(240, 180, 25, 20, *velocity)], seed=6)
    tracker = WildLiveTracker((480, 360), TrackerConfig(probe_penalty=0.0))
    seen_points = False
    for index, tracks in run(scene, tracker, [1]) + run(scene, tracker, range(2, 40), skip={0}):
        for t in tracks:
            seen_points = True
            assert ((t.points >= 0) & (t.points < (480, 360))).all()
    assert seen_points and tracks == []


def test_window_clipped_detection_is_evidence_only():
    config = TrackerConfig()
    scene = Scene(640, 480, [(320, 240, 30, 20, 0, 0)], seed=4)
    tracker = WildLiveTracker((640, 480), config)
    ((_, [t1]),) = run(scene, tracker, [1])
    frame, masks = scene.render(2)
    (full,) = scene.detections(masks)
    x1, y1, x2, y2 = full.box
    window = Window(0, 0, int((x1 + x2) / 2), 480, WindowKind.BORDER)
    clipped = Detection(
        (x1, y1, window.width, y2),
        0.9,
        22,
        "zebra",
        full.mask[:, : window.width - int(x1)],
        full.mask_offset,
        at_window_edge=True,
    )
    (t2,) = tracker.update(frame, [(window, [clipped])])
    assert t2.track_id == t1.track_id
    assert t2.score == pytest.approx(t1.score + 0.9 - config.min_detection_score)
    assert np.allclose(t2.box, t1.box, atol=0.5), "a clipped box must not reset the anchor"


def test_new_tracklet_rules():
    config = TrackerConfig()
    scene = Scene(640, 480, [(100, 100, 30, 20, 0, 0), (400, 300, 30, 20, 0, 0), (600, 200, 1, 1, 0, 0)], seed=8)
    frame, masks = scene.render(1)
    big, other, tiny = scene.detections(masks)
    weak = Detection(other.box, 0.15, 22, "zebra", other.mask, other.mask_offset)
    overlapping = Detection((big.box[0] + 5, big.box[1] + 5, big.box[2] - 5, big.box[3] - 5), 0.8, 22, "zebra")
    full = Window(0, 0, 640, 480, WindowKind.FULL)
    tracks = WildLiveTracker((640, 480), config).update(frame, {full: [big, weak, tiny, overlapping]})
    assert tiny.area < config.new_track_min_area
    assert [t.box for t in tracks] == [big.box]


def test_an_animal_cut_by_the_frame_edge_starts_a_tracklet_and_is_confirmed():
    scene = Scene(640, 480, [(5, 240, 30, 20, 0, 0)], seed=9)
    tracker = WildLiveTracker((640, 480))
    ((_, tracks),) = run(scene, tracker, [1])
    assert len(tracks) == 1 and tracks[0].box[0] == 0.0 and tracks[0].confident


def test_point_upkeep_drops_points_in_another_animals_mask_and_tops_up():
    config = TrackerConfig(windows_per_frame=24)
    scene = Scene(640, 480, [(200, 240, 30, 20, 0, 0), (400, 240, 30, 20, 0, 0)], seed=10)
    tracker = WildLiveTracker((640, 480), config)
    ((_, tracks),) = run(scene, tracker, [1])
    assert [len(t.points) for t in tracks] == [5, 5]
    frame, masks = scene.render(2)
    dets = scene.detections(masks)
    # Move one of animal 1's points onto animal 2.
    tracklet = tracker._tracklets[0]
    tracklet.points[0] = (400, 240)
    tracklet.anchor_points[0] = (400, 240)
    full = Window(0, 0, 640, 480, WindowKind.FULL)
    tracks = tracker.update(frame, {full: dets})
    t1 = next(t for t in tracks if t.track_id == 1)
    assert len(t1.points) == config.points_per_track
    assert dets[0].contains(t1.points).all()


def test_points_outside_their_mask_for_m_matches_are_dropped():
    config = TrackerConfig(windows_per_frame=24, point_outside_probes=2)
    scene = Scene(640, 480, [(300, 240, 30, 20, 0, 0)], seed=11)
    tracker = WildLiveTracker((640, 480), config)
    run(scene, tracker, [1])
    tracklet = tracker._tracklets[0]
    stray = np.array([340.0, 240.0], np.float32)  # just right of the animal, on the background
    tracklet.points[0] = stray
    tracklet.anchor_points[0] = stray
    run(scene, tracker, [2])
    assert any(np.allclose(p, stray, atol=1.0) for p in tracker._tracklets[0].points), "kept after one miss"
    run(scene, tracker, [3])
    assert not any(np.allclose(p, stray, atol=1.0) for p in tracker._tracklets[0].points), "dropped after M"


def test_black_and_frozen_frames_do_not_break_tracking():
    scene = Scene(640, 480, [(300, 240, 30, 20, 2, 0)], seed=12)
    tracker = WildLiveTracker((640, 480))
    run(scene, tracker, [1, 2])
    black = np.zeros((480, 640, 3), np.uint8)
    for index in (3, 4):
        tracks = tracker.update(black, [(w, []) for w in tracker.plan_windows(index)])
        assert [t.track_id for t in tracks] == [1]
    frozen, _ = scene.render(2)
    for index in (5, 6):
        tracker.update(frozen, [(w, []) for w in tracker.plan_windows(index)])
    ((_, tracks),) = run(scene, tracker, [7])
    assert [t.track_id for t in tracks] == [1]


def test_wrong_frame_size_is_rejected():
    tracker = WildLiveTracker((640, 480))
    with pytest.raises(ValueError, match="640x480"):
        tracker.update(np.zeros((100, 100, 3), np.uint8), [])


def _scramble(tracker: WildLiveTracker, scene: Scene, index: int, seed: int) -> list:
    """Feed a frame of unrelated texture (a burst of glare or blur): LK loses every point on it."""
    rng = np.random.default_rng(seed)
    noise = rng.uniform(0, 255, (scene.height, scene.width, 3)).astype(np.uint8)
    return tracker.update(noise, [(w, []) for w in tracker.plan_windows(index)])


@pytest.mark.parametrize(
    "coast_frames, reid_frames, same_id",
    [(20, 0, True), (0, 0, False), (0, 25, True)],
    ids=["coasts", "ends", "ends-and-is-found-again"],
)
def test_a_tracklet_whose_points_are_all_lost_coasts_until_it_is_redetected(coast_frames, reid_frames, same_id):
    scene = Scene(640, 480, [(200, 240, 30, 20, 4, 1)], seed=14)
    tracker = WildLiveTracker((640, 480), TrackerConfig(max_coast_frames=coast_frames, reid_frames=reid_frames))
    ((_, [before]),) = run(scene, tracker, range(1, 11))[-1:]
    assert _scramble(tracker, scene, 11, seed=3) == [], "a coasting prediction is not reported as a sighting"
    ((_, [after]),) = run(scene, tracker, [12])
    assert (after.track_id == before.track_id) is same_id
    _, masks = scene.render(12)
    (truth,) = scene.detections(masks)
    assert np.abs(np.subtract(after.box, truth.box)).max() < 3.0


def test_a_coasting_tracklet_ends_after_max_coast_frames():
    config = TrackerConfig(max_coast_frames=3, probe_penalty=0.0, reid_frames=0)
    scene = Scene(640, 480, [(200, 240, 30, 20, 4, 1)], seed=14)
    tracker = WildLiveTracker((640, 480), config)
    ((_, [before]),) = run(scene, tracker, range(1, 11))[-1:]
    _scramble(tracker, scene, 11, seed=3)
    for index, tracks in run(scene, tracker, range(12, 12 + config.max_coast_frames), skip={0}):
        assert tracks == []
    ((_, [after]),) = run(scene, tracker, [12 + config.max_coast_frames])
    assert after.track_id != before.track_id


@pytest.mark.parametrize(
    "slid_min_iou, slid_max_distance, slid_min_inside, back_on",
    # IoU alone (about 0.5); the distance alone (the centres 0.41 of the box's mean side apart); the detection
    # lying inside the track's box (0.67 of it) alone; and none of them (PoA, as in the paper)
    [
        (0.3, 0.0, 1.0, True),
        (1.0, 0.5, 1.0, True),
        (1.0, 0.35, 1.0, False),
        (1.0, 0.0, 0.6, True),
        (1.0, 0.0, 0.7, False),
        (1.0, 0.0, 1.0, False),
    ],
)
def test_a_track_whose_points_slid_off_its_animal_is_put_back_by_the_next_detection(
    slid_min_iou, slid_max_distance, slid_min_inside, back_on
):
    config = TrackerConfig(
        windows_per_frame=24,
        slid_min_iou=slid_min_iou,
        slid_max_distance=slid_max_distance,
        slid_min_inside=slid_min_inside,
    )
    scene = Scene(640, 480, [(300, 240, 30, 20, 2, 0)], seed=11)
    tracker = WildLiveTracker((640, 480), config)
    run(scene, tracker, range(1, 4))
    tracklet = tracker._tracklets[0]
    # The points slid 45 px behind the animal, onto the ground, and took the box 20 px back with them:
    # none lies in the animal's next box (PoA 0) while the boxes still overlap (IoU about 0.5).
    tracklet.points = tracklet.points - np.float32([45.0, 0.0])
    tracklet.anchor_points = tracklet.anchor_points - np.float32([25.0, 0.0])
    for index in (4, 5):
        ((_, [track]),) = run(scene, tracker, [index])
    _, masks = scene.render(5)
    (truth,) = scene.detections(masks)
    assert track.track_id == 1
    assert bool(np.abs(np.subtract(track.box, truth.box)).max() < 3.0) is back_on


@pytest.mark.parametrize("slid_min_inside, kept", [(0.5, True), (1.0, False)])
def test_a_small_animal_that_turned_under_its_track_keeps_it(slid_min_inside, kept):
    # A 17 x 11 px animal turns to 5 x 17 px where it stands, while its track's points hold to the ground at its
    # old ends: its next box has none of them (PoA 0), overlaps the track's by IoU 0.25, has under half its area,
    # and lies inside it by 0.65, so it may not start a track either.
    config = TrackerConfig(windows_per_frame=24, slid_min_inside=slid_min_inside)
    lying = Scene(640, 480, [(300, 240, 8, 5, 0, 0)], seed=5)
    turned = Scene(640, 480, [(300, 240, 2, 8, 0, 0)], seed=5)
    tracker = WildLiveTracker((640, 480), config)
    run(lying, tracker, range(1, 6))
    tracklet = tracker._tracklets[0]
    ends = np.float32([[293, 238], [294, 242], [306, 238], [307, 242], [293, 240]])
    tracklet.keep(np.zeros(len(tracklet.points), bool))
    tracklet.add_points(ends, ends)
    _, masks = turned.render(6)
    (truth,) = turned.detections(masks)
    for index, tracks in run(turned, tracker, range(6, 12)):
        if kept:
            assert [t.track_id for t in tracks] == [1], index
            assert np.abs(np.subtract(tracks[0].box, truth.box)).max() < 1.0, index
        else:
            assert tracks == [], index


@pytest.mark.parametrize(
    "decay, slid_max_distance, same_track",
    # Without the decay the prediction walks on 36 px, about 0.7 of the box's mean side: only the distance finds it again.
    [(0.8, 0.0, True), (1.0, 0.0, False), (1.0, 1.0, True)],
)
def test_a_coasting_track_of_an_animal_that_stopped_waits_for_it(decay, slid_max_distance, same_track):
    # The animal walks 4 px a frame, LK loses it on a burst of glare, and it stops to graze.
    config = TrackerConfig(
        coast_velocity_decay=decay,
        slid_max_distance=slid_max_distance,
        slid_min_inside=1.0,
        probe_penalty=0.0,
        reid_frames=0,
    )
    walking = Scene(640, 480, [(200, 240, 30, 20, 4, 0)], seed=14)
    grazing = Scene(640, 480, [(200 + 4 * 10, 240, 30, 20, 0, 0)], seed=14)
    tracker = WildLiveTracker((640, 480), config)
    run(walking, tracker, range(1, 11))
    _scramble(tracker, walking, 11, seed=3)
    run(grazing, tracker, range(12, 21), skip={0})
    ((_, tracks),) = run(grazing, tracker, [21])
    assert ([t.track_id for t in tracks] == [1]) is same_track


def _ids_by_animal(scene: Scene, index: int, tracks) -> list[int]:
    """The track id over each of the scene's animals on frame ``index``, in the scene's order."""
    _, masks = scene.render(index)
    truth = [d.box for d in scene.detections(masks)]
    return [min(tracks, key=lambda t: np.abs(np.subtract(t.box, box)).max()).track_id for box in truth]


@pytest.mark.parametrize("missed_frames", [10, 40])
def test_animals_the_detector_misses_until_their_tracks_end_take_their_own_ids_back(missed_frames):
    # Two animals walking side by side; the detector misses both until the accumulator ends their tracks.
    config = TrackerConfig(windows_per_frame=24, reid_frames=25)
    scene = Scene(640, 480, [(150, 200, 30, 20, 3, 0), (150, 260, 30, 20, 3, 0)], seed=21)
    tracker = WildLiveTracker((640, 480), config)
    ((_, tracks),) = run(scene, tracker, range(1, 6))[-1:]
    before = _ids_by_animal(scene, 5, tracks)
    ended = run(scene, tracker, range(6, 6 + missed_frames), skip={0, 1})
    assert ended[-1][1] == [], "the accumulator ended both tracks"
    found = 6 + missed_frames
    ((_, tracks),) = run(scene, tracker, [found])
    after = _ids_by_animal(scene, found, tracks)
    if missed_frames < config.reid_frames:
        assert after == before
    else:
        assert not set(after) & set(before), "an animal lost for longer than reid_frames is a new id"


@pytest.mark.parametrize("no_refresh", [True, False])
def test_one_box_over_two_neighbours_does_not_become_either_tracks_box(no_refresh):
    # Two animals side by side; from frame 4 the detector sees them as one box every other frame (a tight
    # file, as yolox-nano does: 54 of its 303 boxes on the demo's herd covered two or more zebras).
    scene = Scene(640, 480, [(250, 240, 30, 20, 0, 0), (320, 240, 30, 20, 0, 0)], seed=5)
    tracker = WildLiveTracker((640, 480), TrackerConfig(shared_detection_no_refresh=no_refresh))
    run(scene, tracker, range(1, 4))
    tracks = []
    for index in range(4, 12):
        frame, masks = scene.render(index)
        a, b = scene.detections(masks, 0.9)
        merged = Detection(
            box=(min(a.box[0], b.box[0]), min(a.box[1], b.box[1]), max(a.box[2], b.box[2]), max(a.box[3], b.box[3])),
            score=0.9,
            class_id=a.class_id,
            class_name=a.class_name,
        )
        seen = [merged] if index % 2 else [a, b]
        tracks = tracker.update(frame, [(w, inside(w, seen)) for w in tracker.plan_windows(index)])
    _, masks = scene.render(11)
    truth = [d.box for d in scene.detections(masks)]
    widths = sorted(t.box[2] - t.box[0] for t in tracks)
    true_width = truth[0][2] - truth[0][0]
    if no_refresh:
        assert [t.track_id for t in sorted(tracks, key=lambda t: t.box[0])] == [1, 2]
        assert max(widths) < 1.3 * true_width, widths
    else:  # what the option prevents: the matched track takes the box of both
        assert max(widths) > 1.8 * true_width, widths


def cut_by(window: Window, dets: list[Detection]) -> list[Detection]:
    """What a detector run on ``window`` returns: animals inside it whole, and those it cuts clipped and flagged."""
    x1, y1, x2, y2 = window.box
    out = []
    for d in dets:
        box = (max(d.box[0], x1), max(d.box[1], y1), min(d.box[2], x2), min(d.box[3], y2))
        if box[2] <= box[0] or box[3] <= box[1]:
            continue
        out.append(Detection(box, d.score, d.class_id, d.class_name, at_window_edge=box != d.box))
    return out


@pytest.mark.parametrize("follow_up", [True, False])
def test_an_animal_every_grid_window_cuts_gets_a_window_of_its_own(follow_up):
    # The right animal straddles x = 640, a boundary of the 640 px window grid; it is missed by the frame-1 scan.
    scene = Scene(1280, 720, [(200, 600, 30, 20, 0, 0), (640, 360, 30, 20, 0, 0)], seed=6)
    tracker = WildLiveTracker((1280, 720), TrackerConfig(windows_per_frame=1, cut_sighting_windows=follow_up))
    tracks = []
    for index in range(1, 21):
        frame, masks = scene.render(index)
        dets = scene.detections(masks, 0.9)
        if index == 1:
            dets = dets[:1]
        tracks = tracker.update(frame, [(w, cut_by(w, dets)) for w in tracker.plan_windows(index)])
    straddling = [t for t in tracks if t.box[0] < 640 < t.box[2]]
    assert bool(straddling) is follow_up, [t.box for t in tracks]


@pytest.mark.parametrize(
    "case, own_detection, starts",
    [
        ("neighbour's loose box", True, True),  # over 50% of the tracked box, but mostly outside it
        ("part of the tracked animal", True, False),  # mostly inside the tracked box
        ("loose box over it and the ground", True, False),  # takes in the whole tracked box
        ("loose box while the track has no detection", False, False),  # nothing says it is another animal
    ],
)
def test_a_neighbour_whose_box_overlaps_a_tracked_animal_starts_its_own_track(case, own_detection, starts):
    # Animals in tight file: yolox-nano's box of the far zebras on the real clip held 54 % of the near zebra's
    # box, and a start test on overlap with the smaller box left them untracked.
    scene = Scene(640, 480, [(300, 240, 30, 20, 0, 0), (400, 240, 30, 20, 0, 0)], seed=3)
    tracker = WildLiveTracker((640, 480))
    frame, masks = scene.render(1)
    tracked, neighbour = scene.detections(masks)
    (full,) = tracker.plan_windows(1)
    (first,) = tracker.update(frame, [(full, [tracked])])
    x1, y1, x2, y2 = tracked.box
    if case == "part of the tracked animal":
        extra = Detection((x1 + 2, y1 + 2, (x1 + x2) / 2, y2 - 2), 0.9, 22, "zebra")
    elif case == "loose box over it and the ground":
        extra = Detection((x1 - 1.5 * (x2 - x1), y1 - 3, x2 + 2, y2 + 3), 0.9, 22, "zebra")
    else:
        extra = Detection((x1 + 0.4 * (x2 - x1), y1 - 5, neighbour.box[2], y2 + 5), 0.9, 22, "zebra")
        assert intersection_over_smaller(extra.box, tracked.box) > TrackerConfig().new_track_max_overlap
    frame, masks = scene.render(2)
    tracked, _ = scene.detections(masks)
    (window,) = tracker.plan_windows(2)
    tracks = tracker.update(frame, [(window, [tracked, extra] if own_detection else [extra])])
    new = [t for t in tracks if t.track_id != first.track_id]
    assert [t.track_id for t in tracks if t.track_id == first.track_id] == [first.track_id]
    assert len(new) == starts, case
    if starts:
        assert np.allclose(new[0].box, extra.box, atol=0.01)


def test_one_box_over_two_tracked_neighbours_starts_no_third_track():
    # Each of the two holds under half of the box, but together they hold most of it (yolox-nano's boxes over
    # two zebras of the demo's herd, seen beside each zebra's own box).
    scene = Scene(640, 480, [(280, 240, 30, 20, 0, 0), (345, 240, 30, 20, 0, 0)], seed=7)
    tracker = WildLiveTracker((640, 480))
    frame, masks = scene.render(1)
    first = tracker.update(frame, [(w, scene.detections(masks)) for w in tracker.plan_windows(1)])
    assert len(first) == 2
    frame, masks = scene.render(2)
    a, b = scene.detections(masks)
    both = Detection((a.box[0], a.box[1] - 4, b.box[2], b.box[3] + 4), 0.9, 22, "zebra")
    # Each alone holds under half of the box; only the union test stops it.
    (window,) = tracker.plan_windows(2)
    tracks = tracker.update(frame, [(window, [a, b, both])])
    assert sorted(t.track_id for t in tracks) == sorted(t.track_id for t in first)
