"""Per-species recall of the shared COCO detectors on rendered synthetic frames.

Renders frames of a scenario in memory (no files), runs sliced inference with
each model and counts a ground-truth animal as found when a detection of its
species overlaps it at IoU >= --iou. Only animals with visibility >= 0.5 count,
since a sliver at the frame edge is not a fair test of the sprite.

    .venv/bin/python scripts/coco_recall.py --frames 5 --json recall.json
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from perception.detector import load_detector  # noqa: E402
from perception.detector.config import DetectorConfig  # noqa: E402
from sim.scenario import load_scenario  # noqa: E402
from sim.world import World, sample_trajectory  # noqa: E402
from sim.world.recording import resolve_scenario  # noqa: E402

SPECIES = {20: "elephant", 22: "zebra", 23: "giraffe"}
DEFAULT_MODELS = ("yolov8n-seg-320-fp32.onnx", "yolov8n-640-fp32.onnx", "yolo11n-320-fp32.onnx", "yolox-nano-416.onnx")


def box_iou(a, b) -> float:
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def render_frames(scenario_path: Path, resolution: str, frames: int, stride_s: float):
    scenario = resolve_scenario(load_scenario(scenario_path), resolution=resolution)
    world = World.from_scenario(scenario)
    for index in range(frames):
        time_s = index * stride_s
        yield world.render(sample_trajectory(scenario.trajectory, time_s).pose, scenario.camera)
        world.step(stride_s)


def recall_for(detector, rendered, iou: float) -> dict[str, tuple[int, int]]:
    found: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    for frame in rendered:
        detections = detector.detect_sliced(frame.image)
        for gt in frame.boxes:
            if gt.visibility < 0.5 or gt.coco_class not in SPECIES:
                continue
            species = SPECIES[gt.coco_class]
            gt_box = (gt.x, gt.y, gt.x + gt.w, gt.y + gt.h)
            hit = any(d.class_id == gt.coco_class and box_iou(d.box, gt_box) >= iou for d in detections)
            found[species][0] += int(hit)
            found[species][1] += 1
    return {species: (hits, total) for species, (hits, total) in found.items()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", type=Path, default=REPO / "configs/scenarios/mixed_species.yaml")
    parser.add_argument("--resolution", choices=["4k", "hd"], default="4k")
    parser.add_argument("--frames", type=int, default=5, help="frames rendered, --stride-s apart")
    parser.add_argument("--stride-s", type=float, default=2.0)
    parser.add_argument("--iou", type=float, default=0.3)
    parser.add_argument("--models-dir", type=Path, default=REPO.parent / "shared" / "models")
    parser.add_argument("--models", nargs="+", default=list(DEFAULT_MODELS))
    parser.add_argument("--json", type=Path, metavar="FILE")
    args = parser.parse_args()

    print(f"rendering {args.frames} {args.resolution} frames of {args.scenario.name}", file=sys.stderr)
    rendered = list(render_frames(args.scenario, args.resolution, args.frames, args.stride_s))
    results = {}
    for name in args.models:
        path = args.models_dir / name
        if not path.is_file():
            print(f"skipping {name}: {path} not found", file=sys.stderr)
            continue
        print(f"detecting with {name}", file=sys.stderr)
        detector = load_detector(DetectorConfig(model=str(path)))
        results[name] = recall_for(detector, rendered, args.iou)

    print(f"\nRecall at IoU >= {args.iou}, {args.frames} frames of {args.scenario.stem} at {args.resolution}\n")
    print("| model | " + " | ".join(SPECIES.values()) + " |")
    print("|---|" + "---|" * len(SPECIES))
    for name, per_species in results.items():
        cells = []
        for species in SPECIES.values():
            hits, total = per_species.get(species, (0, 0))
            cells.append(f"{hits / total:.2f} ({hits}/{total})" if total else "n/a")
        print(f"| {name} | " + " | ".join(cells) + " |")
    if args.json:
        payload = {
            "scenario": args.scenario.stem, "resolution": args.resolution, "frames": args.frames, "iou": args.iou,
            "recall": {m: {s: {"found": h, "total": t, "recall": h / t if t else None} for s, (h, t) in r.items()}
                       for m, r in results.items()},
        }
        args.json.write_text(json.dumps(payload, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
