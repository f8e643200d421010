"""Standing animals of real appearance: the cut-out library, the view chosen, billboards, shadows and ground truth."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest

from perception.camera import CameraConfig
from perception.detector import load_detector
from sim.scenario import GroundConfig, HerdConfig, load_scenario
from sim.world import CameraPose, World
from sim.world import appearance
from sim.world.appearance import VIEW_TOLERANCE_DEG, AppearanceLibrary, CutOut, Cycle, default_library, view_distance
from sim.world.geometry import PinholeView
from sim.world.ground import sun_shadow_vector
from sim.world.renderer import SceneRenderer
from sim.world.species import SPECIES
from sim.world.sprites import make_sprite
from tests.helpers import REPO, shared_file

SEED = 4
SMALL = CameraConfig(width=640, height=360, hfov_deg=30.0)
HD = CameraConfig(width=1920, height=1080, hfov_deg=30.0)
# 40 m up, 35 deg down, looking north: the ray meets the ground 57 m north, about 70 m away.
OBLIQUE = CameraPose(0.0, 0.0, 40.0, gimbal_pitch_deg=-35.0, gimbal_yaw_deg=0.0)
AHEAD_M = 40.0 / math.tan(math.radians(35.0))


@pytest.fixture(scope="module")
def library() -> AppearanceLibrary:
    shared_file("models/yolov8n-seg-320-fp32.onnx")
    shared_file("data/wildlive-dji0117/frames")
    shared_file("data/kabr/miniscenes")
    built = appearance.ensure_library()
    if built is None:
        pytest.skip("the appearance library cannot be built from ../shared/data")
    return built


def single(
    species: str, east: float, north: float, heading: float, behaviour: str = "graze", speed: float | None = None
) -> HerdConfig:
    return HerdConfig(
        species=species,
        count=1,
        center_east_m=east,
        center_north_m=north,
        spread_m=0.01,
        heading_deg=heading,
        behaviour=behaviour,
        speed_m_s=speed,
    )


def test_library_has_masked_cutouts_with_views_for_zebras_and_giraffes(library):
    zebras = [c for c in library.cycles if c.species == "zebra"]
    giraffes = [c for c in library.cycles if c.species == "giraffe"]
    assert len(zebras) >= 5 and len(giraffes) >= 3
    assert any(len(c.frames) >= 4 and c.gait == "walk" for c in zebras)
    assert any(len(c.frames) >= 4 and c.gait in ("walk", "run") for c in giraffes)
    for cycle in library.cycles:
        assert 0.0 <= cycle.azimuth_deg < 360.0 and 20.0 <= cycle.depression_deg <= 70.0
        for cutout in cycle.frames:
            alpha = cutout.levels[0][..., 3]
            ys, xs = np.nonzero(alpha >= 128)
            assert len(xs) > 100
            # The ground point lies at the feet: the bottom of the mask, within its width.
            assert xs.min() <= cutout.anchor[0] <= xs.max() and abs(cutout.anchor[1] - ys.max()) <= 1.0
        # Metres per pixel from the species' size: the median mask spans the body's extent at that azimuth.
        extent = np.median([np.ptp(np.nonzero(f.levels[0][..., 3] >= 128)[1]) + 1 for f in cycle.frames])
        spec = SPECIES[cycle.species]
        assert spec.width_m * 0.9 <= extent * cycle.m_per_px <= spec.profile_length_m * 1.1


def synthetic_cycle(
    name: str, azimuth: float, depression: float, gait: str = "walk", frames: int = 1, head_known: bool = True
) -> Cycle:
    cutouts = []
    for k in range(frames):
        bgra = np.zeros((20, 40, 4), np.uint8)
        bgra[4:18, 5 + k : 30 + k] = (200, 200, 200, 255)
        cutouts.append(CutOut((bgra,), (17.0 + k, 17.0)))
    return Cycle(name, "zebra", "test", gait, azimuth, depression, head_known, 0.06, 0.1, tuple(cutouts))


def test_the_view_chosen_is_the_nearest_in_azimuth_and_depression():
    # Views 45 deg apart, more than the tolerance within which individuals choose among alike views.
    cycles = [synthetic_cycle(f"a{a:.0f}", a, 40.0) for a in (0.0, 45.0, 90.0, 135.0, 180.0)]
    cycles.append(synthetic_cycle("steep", 90.0, 65.0))
    library = AppearanceLibrary(cycles)
    rng = np.random.default_rng(1)
    for _ in range(200):
        azimuth, depression = rng.uniform(0.0, 360.0), rng.uniform(25.0, 70.0)
        choice = library.choose("zebra", azimuth, depression, moving=True, individual=int(rng.integers(100)))
        distances = [
            view_distance(v.azimuth_deg, v.cycle.depression_deg, azimuth, depression) for v in library.views("zebra")
        ]
        assert choice.distance_deg <= min(distances) + VIEW_TOLERANCE_DEG
        assert choice.distance_deg == pytest.approx(
            view_distance(choice.azimuth_deg, choice.cycle.depression_deg, azimuth, depression)
        )
    assert library.choose("zebra", 92.0, 64.0, True, 0).cycle.name == "steep"
    assert library.choose("zebra", 92.0, 38.0, True, 0).cycle.name == "a90"
    assert library.choose("giraffe", 92.0, 38.0, True, 0) is None


def test_a_mirrored_view_serves_the_opposite_side_and_an_unknown_head_serves_both_ends():
    library = AppearanceLibrary([synthetic_cycle("right", 90.0, 40.0)])
    seen_from_left = library.choose("zebra", 270.0, 40.0, True, 0)
    assert seen_from_left.cycle.name == "right" and seen_from_left.mirrored and seen_from_left.distance_deg == 0.0
    assert not library.choose("zebra", 90.0, 40.0, True, 0).mirrored
    known = AppearanceLibrary([synthetic_cycle("front", 10.0, 40.0)])
    assert sorted((v.azimuth_deg, v.mirrored) for v in known.views("zebra")) == [(10.0, False), (350.0, True)]
    unknown = AppearanceLibrary([synthetic_cycle("front?", 10.0, 40.0, head_known=False)])
    assert sorted((v.azimuth_deg, v.mirrored) for v in unknown.views("zebra")) == [
        (10.0, False),
        (170.0, True),
        (190.0, False),
        (350.0, True),
    ]


def test_gait_picks_moving_or_standing_cycles():
    library = AppearanceLibrary(
        [synthetic_cycle("walk", 90.0, 40.0, "walk"), synthetic_cycle("graze", 90.0, 40.0, "graze")]
    )
    assert all(library.choose("zebra", 90.0, 40.0, True, i).cycle.name == "walk" for i in range(20))
    assert all(library.choose("zebra", 90.0, 40.0, False, i).cycle.name == "graze" for i in range(20))


def test_a_cycle_steps_forwards_then_back_with_distance_walked():
    cycle = synthetic_cycle("walk", 90.0, 40.0, frames=4)
    frames = [cycle.frame_at(k * cycle.metres_per_frame + 1e-6) for k in range(10)]
    assert frames == [0, 1, 2, 3, 2, 1, 0, 1, 2, 3]


def test_opposite_headings_draw_mirror_images(library):
    east = World([single("zebra", 0.0, AHEAD_M, 90.0, "walk", 1.3)], seed=SEED).render(OBLIQUE, SMALL)
    west = World([single("zebra", 0.0, AHEAD_M, 270.0, "walk", 1.3)], seed=SEED).render(OBLIQUE, SMALL)
    assert east.appearance[1].kind == west.appearance[1].kind == "cutout"
    assert east.appearance[1].cycle == west.appearance[1].cycle
    assert east.appearance[1].mirrored != west.appearance[1].mirrored
    a, b = east.id_map == 1, west.id_map == 1
    # Mirrored about the animal's ground point, which lies on the image's centre column.
    centre = int(round(PinholeView(OBLIQUE, SMALL).project([[0.0, AHEAD_M, 0.0]])[0, 0]))
    half = min(centre, SMALL.width - centre - 1)
    a, b = a[:, centre - half : centre + half + 1], b[:, centre - half : centre + half + 1]
    overlap = np.count_nonzero(a & b[:, ::-1]) / np.count_nonzero(a | b[:, ::-1])
    assert overlap > 0.85, overlap


def test_standing_boxes_are_their_visible_pixels_and_the_nearer_animal_hides_the_farther(library):
    near, far = single("zebra", 0.0, AHEAD_M, 90.0), single("zebra", 0.3, AHEAD_M + 1.5, 90.0)
    frame = World([near, far], seed=SEED).render(OBLIQUE, SMALL)
    assert {a.kind for a in frame.appearance.values()} == {"cutout"}
    assert {b.animal_id for b in frame.boxes} == set(np.unique(frame.id_map)) - {0} == {1, 2}
    for box in frame.boxes:
        ys, xs = np.nonzero(frame.id_map == box.animal_id)
        assert (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1) == (box.x, box.y, box.x + box.w, box.y + box.h)
    boxes = {b.animal_id: b for b in frame.boxes}
    assert boxes[1].visibility == 1.0 and 0.0 < boxes[2].visibility < 0.9
    # The same far zebra (id 2, so the same individual) with the near one moved out of view.
    alone = World([single("zebra", 0.0, AHEAD_M + 300.0, 90.0), far], seed=SEED).render(OBLIQUE, SMALL)
    assert np.count_nonzero(frame.id_map == 2) == pytest.approx(
        boxes[2].visibility * np.count_nonzero(alone.id_map == 2), rel=0.02
    )
    # Standing, the zebra rises above its ground point: the box's bottom is at its feet.
    foot = PinholeView(OBLIQUE, SMALL).project([[0.0, AHEAD_M, 0.0]])[0]
    assert abs(boxes[1].y + boxes[1].h - 1 - foot[1]) <= 2.0
    assert boxes[1].h > 15


class _FlatGround:
    """An even grey ground, so that any darkening is a shadow."""

    def render(self, view: PinholeView) -> np.ndarray:
        return np.full((view.camera.height, view.camera.width, 3), 150, np.uint8)


@pytest.mark.parametrize("sun_azimuth", [45.0, 135.0, 225.0, 315.0])
def test_shadows_fall_away_from_the_sun(library, sun_azimuth):
    world = World([single("zebra", 0.0, AHEAD_M, 90.0)], seed=SEED)
    animal = world.animals[0]
    shadow = sun_shadow_vector(GroundConfig(sun_azimuth_deg=sun_azimuth, sun_elevation_deg=40.0))
    renderer = SceneRenderer(_FlatGround(), shadow, lambda: library)
    view = PinholeView(OBLIQUE, SMALL)
    frame = renderer.render(view, [animal], {1: make_sprite("zebra", np.random.default_rng(0))}, {1: 1.1})
    assert frame.appearance[1].kind == "cutout"
    shaded = (frame.id_map == 0) & (frame.image[..., 0] < 140)
    assert np.count_nonzero(shaded) > 30
    ys, xs = np.nonzero(shaded)
    ground = np.column_stack([xs, ys, np.ones(len(xs))]) @ np.linalg.inv(view.plane_homography(0.0)).T
    offsets = ground[:, :2] / ground[:, 2:3] - [animal.east_m, animal.north_m]
    # The visible shadow lies on the side away from the sun (the body hides some of it, so not its middle).
    away = np.count_nonzero(offsets @ shadow > 0) / len(offsets)
    assert away > 0.85, away


def test_a_walking_animal_steps_through_its_cycle(library):
    world = World([single("zebra", 0.0, AHEAD_M, 90.0, "walk", 1.3)], seed=SEED)
    seen = []
    masks = []
    for _ in range(12):
        frame = world.render(OBLIQUE, SMALL)
        drawn = frame.appearance[1]
        assert drawn.kind == "cutout"
        seen.append((drawn.cycle, drawn.frame))
        masks.append(np.count_nonzero(frame.id_map == 1))
        world.step(0.1)
    assert len({cycle for cycle, _ in seen}) == 1
    assert len({index for _, index in seen}) >= 3
    assert len(set(masks)) >= 3


def test_straight_down_and_elephants_stay_sprites(library):
    world = World([single("zebra", 0.0, 0.0, 90.0), single("elephant", 8.0, 0.0, 0.0)], seed=SEED)
    nadir = world.render(CameraPose(0.0, 0.0, 40.0, gimbal_pitch_deg=-90.0), SMALL)
    assert {a.kind for a in nadir.appearance.values()} == {"sprite"}
    oblique = World([single("zebra", 0.0, AHEAD_M, 90.0), single("elephant", 6.0, AHEAD_M, 0.0)], seed=SEED).render(
        OBLIQUE, SMALL
    )
    assert oblique.appearance[1].kind == "cutout" and oblique.appearance[2].kind == "sprite"
    assert oblique.appearance_counts == {"cutout": 1, "sprite": 1}


def test_without_shared_data_animals_are_sprites_and_a_warning_says_why(tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("WILDLIVE_SHARED", str(tmp_path))
    monkeypatch.setenv("WILDLIVE_CACHE", str(tmp_path / "cache"))
    appearance.default_library.cache_clear()
    try:
        with caplog.at_level(logging.WARNING, logger="sim.world.appearance"):
            frame = World([single("zebra", 0.0, AHEAD_M, 90.0)], seed=SEED).render(OBLIQUE, SMALL)
        assert frame.appearance[1].kind == "sprite"
        assert any("absent" in r.message and "sprites" in r.message for r in caplog.records)
        assert not (tmp_path / "cache").exists()
    finally:
        appearance.default_library.cache_clear()


def test_a_real_model_detects_standing_zebras_it_misses_as_sprites(library):
    detector = load_detector(shared_file("models/yolov8n-seg-320-fp32.onnx"), threads=2)
    herd = [
        HerdConfig(
            species="zebra",
            count=5,
            center_east_m=0.0,
            center_north_m=AHEAD_M,
            spread_m=6.0,
            heading_deg=90.0,
            behaviour="walk",
            speed_m_s=1.3,
        )
    ]
    found = {}
    for kind in ("real", "sprites"):
        frame = World(herd, seed=SEED, appearance=kind).render(OBLIQUE, HD)
        detections = [d for d in detector.detect_sliced(frame.image) if d.class_id == 22]
        boxes = [b for b in frame.boxes if b.visibility >= 0.5]
        assert len(boxes) >= 4
        found[kind] = sum(
            any(_iou(d.box, (b.x, b.y, b.x + b.w, b.y + b.h)) >= 0.5 for d in detections) for b in boxes
        ) / len(boxes)
    assert found["sprites"] == 0.0
    assert found["real"] >= 0.6, found


def _iou(a, b) -> float:
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - ix * iy
    return ix * iy / union if union > 0 else 0.0


def test_an_animal_keeps_its_cycle_while_the_view_allows_and_through_a_stop():
    # Views 20 deg apart: without memory an animal turning past the camera would change coat at each.
    library = AppearanceLibrary(
        [synthetic_cycle(f"w{a}", a, 40.0) for a in range(0, 360, 20)]
        + [synthetic_cycle("graze", 90.0, 40.0, gait="graze")]
    )
    drawn = library.choose("zebra", 90.0, 40.0, True, individual=3)
    keep = drawn.cycle.name
    for azimuth in range(90, 90 + 41, 5):
        choice = library.choose("zebra", float(azimuth), 40.0, True, individual=3, keep=keep)
        assert choice.cycle.name == keep, azimuth
    # Stopping keeps a walking cycle (frozen); walking again from a standing cycle chooses a walking one.
    assert library.choose("zebra", 90.0, 40.0, False, individual=3, keep=keep).cycle.name == keep
    assert library.choose("zebra", 90.0, 40.0, True, individual=3, keep="graze").cycle.gait == "walk"
    # Far from its view it changes, to the nearest alike.
    far = library.choose("zebra", 270.0, 10.0, True, individual=3, keep="w0")
    assert (
        far.distance_deg
        <= min(v.distance_deg for v in [library.choose("zebra", 270.0, 10.0, True, i) for i in range(30)])
        + VIEW_TOLERANCE_DEG
    )


def test_a_world_keeps_each_animals_cut_out_from_frame_to_frame():
    if default_library() is None:
        pytest.skip("the appearance library needs ../shared's imagery")
    scenario = load_scenario(REPO / "configs" / "scenarios" / "oblique_herd.yaml")
    world = World.from_scenario(scenario)
    camera = CameraConfig(width=960, height=540, hfov_deg=scenario.camera.hfov_deg)
    pose = CameraPose(-6.0, 0.0, 70.0, gimbal_pitch_deg=-35.0)  # the scenario's start
    changes = drawn = 0
    last: dict[int, tuple[str, bool]] = {}
    for _ in range(15):
        moving = {a.animal_id: a.behaviour in ("walk", "run") for a in world.animals}
        frame = world.render(pose, camera)
        for animal, how in frame.appearance.items():
            if how.cycle is None:
                continue
            drawn += 1
            if animal in last and last[animal][0] != how.cycle:
                # A grazer that starts to walk takes a walking cycle: that change is the gait's, not the view's
                changes += not (moving[animal] and not last[animal][1])
            last[animal] = (how.cycle, moving[animal])
        world.step(1.0)
    # Measured: 3 such changes in 315 draws; without the memory, 16 (25 changes in all).
    assert drawn > 100 and changes <= 0.02 * drawn, (changes, drawn)
