"""Synthetic aerial world: a flat savanna with herds, rendered with exact ground truth.

Closed-loop use (a vehicle simulator or the mission demo)::

    from sim.world import World, CameraPose
    from sim.scenario import load_scenario

    scenario = load_scenario("herd_crossing")            # a shipped scenario; or the path of a scenario YAML
    world = World.from_scenario(scenario, seed=3)
    pose = CameraPose.from_geodetic(world.frame, lat, lon, alt_amsl_m,
                                    yaw_deg=90.0, gimbal_pitch_deg=-90.0, gimbal_yaw_deg=90.0)
    frame = world.render(pose, scenario.camera)   # RenderedFrame; ValueError if the view shows the horizon
    frame.image      # H x W x 3 BGR uint8
    frame.id_map     # H x W uint16, 0 = ground, else the animal id
    frame.boxes      # GroundTruthBox(animal_id, coco_class, x, y, w, h, visibility), visible animals only
    frame.appearance_counts                       # {"cutout": n, "sprite": m} over the animals in view
    world.step(1 / 30)                            # animals move
    world.animals    # AnimalState(animal_id, species, east_m, north_m, up_m, lat_deg, lon_deg, alt_amsl_m, ...)

Frames and conventions: the world is local ENU metres with the ground at
up = 0 and the origin at ``world.frame`` (a :class:`GeodeticFrame`; default
0.02 N, 36.90 E, ground 1780 m AMSL). Angles are degrees, NED style: yaw 0 is
north, clockwise positive; gimbal pitch -90 looks straight down. A
:class:`CameraPose` holds the vehicle position (ENU, or geodetic via
``from_geodetic``), its roll/pitch/yaw, and the gimbal angles in the ``"earth"``
(stabilised) or ``"body"`` frame. An animal's position is the centre of its
body at its back height ``up_m`` (``alt_amsl_m`` = ground + ``up_m``). Seen
from above (rays steeper than 70 deg) and for elephants an animal is a
top-down sprite whose box centre falls within 4 cm (zebra), 6 cm (elephant)
or 9 cm (giraffe) of that point at any heading. Seen obliquely, zebras and
giraffes stand up as real cut-outs (``sim.world.appearance``, built from
``../shared/data`` on first need): feet on the ground under that point, so the
box centre lies about mid-body. ``frame.appearance`` says which each animal
was. Instance masks are exact: a pixel belongs to an animal where its sprite's
or cut-out's alpha is at least one half, after occlusion by nearer animals.

:func:`sample_trajectory` gives the scenario's hover, linear or orbit pose at a
time, and :func:`render_sequence` writes a whole scenario to disk (video or
frames, MOT ground truth, masks, animals.csv, telemetry.jsonl).
"""

from sim.world.geometry import CameraPose, GeodeticFrame, PinholeView
from sim.world.herds import AnimalState
from sim.world.recording import RenderSummary, render_sequence
from sim.world.renderer import GroundTruthBox, RenderedFrame
from sim.world.trajectory import TrajectorySample, sample_trajectory
from sim.world.world import World

__all__ = [
    "AnimalState",
    "CameraPose",
    "GeodeticFrame",
    "GroundTruthBox",
    "PinholeView",
    "RenderSummary",
    "RenderedFrame",
    "TrajectorySample",
    "World",
    "render_sequence",
    "sample_trajectory",
]
