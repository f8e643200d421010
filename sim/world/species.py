"""Body sizes, gaits and COCO classes of the simulated species (``zebra`` is the plains zebra)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SpeciesSpec:
    name: str
    coco_class: int
    length_m: float  # nose (or trunk) to tail tip, seen from above
    back_height_m: float  # height of the drawn top-down silhouette above the ground
    shadow_height_m: float  # effective height of the body for its cast shadow
    graze_speed_m_s: float
    walk_speed_m_s: float
    run_speed_m_s: float
    turn_rate_deg_s: float
    spacing_m: float  # preferred distance to the nearest herd mate
    profile_length_m: float  # nose to rump of the standing animal seen side-on (the tail hangs)
    width_m: float  # across the body, legs and ears included, seen head-on


SPECIES: dict[str, SpeciesSpec] = {
    "zebra": SpeciesSpec("zebra", 22, 2.4, 1.3, 1.1, 0.12, 1.3, 5.5, 70.0, 2.2, 2.3, 0.6),
    "giraffe": SpeciesSpec("giraffe", 23, 4.5, 3.0, 2.6, 0.08, 1.1, 4.5, 40.0, 4.5, 3.4, 0.9),
    "elephant": SpeciesSpec("elephant", 20, 6.0, 3.0, 2.4, 0.08, 1.4, 3.5, 30.0, 6.5, 4.5, 1.8),
    # Larger than the plains zebra above, with narrow stripes; only its real cut-outs exist so far, kept
    # apart because COCO detectors, trained on plains zebras, find it far less often (see sim/world/cutouts.py).
    "grevys_zebra": SpeciesSpec("grevys_zebra", 22, 2.8, 1.45, 1.2, 0.12, 1.3, 6.0, 60.0, 3.0, 2.6, 0.65),
}
