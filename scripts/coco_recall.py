"""Recall of the shared COCO detectors on rendered frames, beside their recall on the real 4K frames.

Renders frames of a scenario (default ``oblique_herd``) in memory at each
resolution, runs sliced inference with each model and counts a true animal as
found when a detection of its species overlaps it at IoU >= --iou. Only
animals at least half visible count: a sliver at the frame edge is no test of
the renderer. The same models run on the real WildLive 4K frames against the
project's verified truth (``tests/data/wildlive-dji0117/gt.txt``, all 13
zebras, the one cut by the left edge and the tight group included; the
authors' tracker output covers about 9 of them and is not truth). The goal is a rendered zebra recall of at least
0.8 x the real one for yolov8n-seg-320 and yolox-nano-416, at every resolution.

    .venv/bin/python scripts/coco_recall.py --json recall.json
    .venv/bin/python scripts/coco_recall.py --frames 2 --models yolov8n-seg-320-fp32.onnx   # a quick look
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from configs import shipped
from perception.configuration import ConfigError
from perception.detector import DetectorError, ImageError, load_detector, read_image
from perception.detector.config import DetectorConfig
from perception.evaluation.frames import box_iou
from perception.motio import MotFormatError, read_mot
from sim.scenario import load_scenario
from sim.world import World, sample_trajectory
from sim.world.recording import RESOLUTIONS, resolve_scenario

REPO = Path(__file__).resolve().parents[1]
SPECIES = {20: "elephant", 22: "zebra", 23: "giraffe"}
ZEBRA = 22
SHARED = REPO.parent / "shared"
REAL = SHARED / "data" / "wildlive-dji0117"
# The project's verified truth of the 21 real frames (tests/data/wildlive-dji0117/README.md): every zebra.
REAL_WIDTH = 3840
REAL_TRUTH = REPO / "tests" / "data" / "wildlive-dji0117" / "gt.txt"
DEFAULT_MODELS = ("yolov8n-seg-320-fp32.onnx", "yolov8n-640-fp32.onnx", "yolo11n-320-fp32.onnx", "yolox-nano-416.onnx")
GOAL_MODELS = ("yolov8n-seg-320", "yolox-nano-416")
GOAL_RATIO = 0.8
MIN_VISIBILITY = 0.5


@dataclass(frozen=True)
class Truth:
    """One frame's image and its true boxes (x, y, w, h) with their COCO classes."""

    image: np.ndarray
    boxes: np.ndarray
    classes: np.ndarray


def rendered_frames(scenario_path: Path, resolution: str, frames: int, stride_s: float) -> list[Truth]:
    scenario = resolve_scenario(load_scenario(scenario_path), resolution=resolution)
    world = World.from_scenario(scenario)
    out = []
    for index in range(frames):
        frame = world.render(sample_trajectory(scenario.trajectory, index * stride_s).pose, scenario.camera)
        kept = [b for b in frame.boxes if b.visibility >= MIN_VISIBILITY and b.coco_class in SPECIES]
        out.append(
            Truth(
                frame.image,
                np.array([(b.x, b.y, b.w, b.h) for b in kept], float).reshape(-1, 4),
                np.array([b.coco_class for b in kept], int),
            )
        )
        world.step(stride_s)
    return out


def real_frames(numbers: list[int]) -> list[Truth]:
    rows = read_mot(REAL_TRUTH)
    rows = rows[rows[:, 7] == ZEBRA]
    out = []
    for number in numbers:
        boxes = rows[rows[:, 0] == number][:, 2:6]
        if not len(boxes):
            raise ValueError(f"{REAL_TRUTH} has no zebras in frame {number}")
        out.append(Truth(read_image(REAL / "frames" / f"{number:06d}.jpg"), boxes, np.full(len(boxes), ZEBRA)))
    return out


def recall(detector, frames: list[Truth], iou: float) -> tuple[dict[str, tuple[int, int]], float]:
    """Per species (found, total), and the mean seconds of one sliced frame."""
    counts: dict[str, list[int]] = defaultdict(lambda: [0, 0])
    seconds = 0.0
    for truth in frames:
        started = time.perf_counter()
        detections = detector.detect_sliced(truth.image)
        seconds += time.perf_counter() - started
        found = np.array(
            [(d.box[0], d.box[1], d.box[2] - d.box[0], d.box[3] - d.box[1]) for d in detections], float
        ).reshape(-1, 4)
        found_classes = np.array([d.class_id for d in detections], int)
        overlap = box_iou(truth.boxes, found)
        for row, coco_class in enumerate(truth.classes):
            hit = bool(np.any((overlap[row] >= iou) & (found_classes == coco_class)))
            counts[SPECIES[coco_class]][0] += int(hit)
            counts[SPECIES[coco_class]][1] += 1
    return {species: (hits, total) for species, (hits, total) in counts.items()}, seconds / max(len(frames), 1)


def tile_size(slice_4k: int, width: int) -> int:
    """The slice for a frame ``width`` wide: ``slice_4k`` at 4K, shrunk with the frame, so that the model
    sees an animal at one size whatever the camera's resolution (an HD zebra is half a 4K one's pixels)."""
    return max(64, int(round(slice_4k * width / REAL_WIDTH)))


def entry(hits: int, total: int) -> dict:
    return {"found": hits, "total": total, "recall": round(hits / total, 3) if total else None}


def goal(results: dict, resolutions: list[str]) -> dict:
    """For each goal model measured: its real and rendered zebra recall, and whether every resolution meets it."""
    verdicts = {}
    for model, measured in results.items():
        if not any(model.startswith(name) for name in GOAL_MODELS):
            continue
        real = measured["real"]["zebra"]["recall"]
        rendered = {r: measured[r].get("zebra", {}).get("recall") for r in resolutions}
        need = None if real is None else round(GOAL_RATIO * real, 3)
        verdicts[model] = {
            "real_zebra_recall": real,
            "needed": need,
            "rendered_zebra_recall": rendered,
            "met": need is not None and all(v is not None and v >= need for v in rendered.values()),
        }
    return verdicts


def cell(measured: dict, species: str) -> str:
    value = measured.get(species)
    return f"{value['recall']:.3f} ({value['found']}/{value['total']})" if value else "n/a"


def print_table(payload: dict) -> None:
    resolutions = payload["resolutions"]
    present = {s for measured in payload["recall"].values() for r in resolutions for s in measured[r]}
    species = [s for s in SPECIES.values() if s in present]
    columns = [f"{s} {r}" for r in resolutions for s in species]
    tiles = ", ".join(f"{name} {size}" for name, size in payload["tiles_px"].items())
    print(
        f"\nRecall at IoU >= {payload['iou']}: {payload['frames']} rendered frames of {payload['scenario']} "
        f"({payload['stride_s']:g} s apart) and real frames {payload['real_frames']} (verified truth); "
        f"slices (px): {tiles}\n"
    )
    print("| model | zebra real 4k | " + " | ".join(columns) + " | s/frame " + " ".join(resolutions) + " |")
    print("|---|---|" + "---|" * len(columns) + "---|")
    for model, measured in payload["recall"].items():
        cells = [cell(measured["real"], "zebra")]
        cells += [cell(measured[r], s) for r in resolutions for s in species]
        timing = " ".join(f"{payload['seconds_per_frame'][model][r]:.2f}" for r in resolutions)
        print(f"| {model} | " + " | ".join(cells) + f" | {timing} |")
    print(f"\nGoal: rendered zebra recall >= {GOAL_RATIO:g} x real, at every resolution")
    for model, verdict in payload["goal"].items():
        rendered = ", ".join(f"{r} {v}" for r, v in verdict["rendered_zebra_recall"].items())
        print(
            f"  {model}: real {verdict['real_zebra_recall']}, needs {verdict['needed']}, rendered {rendered}: "
            f"{'MET' if verdict['met'] else 'NOT MET'}"
        )


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--scenario",
        type=Path,
        default=shipped("scenarios/oblique_herd.yaml"),
        help="scenario YAML file, or the name of a shipped scenario",
    )
    parser.add_argument("--resolutions", nargs="+", choices=sorted(RESOLUTIONS), default=["4k", "hd"])
    parser.add_argument("--frames", type=int, default=4, help="rendered frames per resolution, --stride-s apart")
    parser.add_argument("--stride-s", type=float, default=5.0, help="scene seconds between rendered frames")
    parser.add_argument(
        "--real-frames",
        type=int,
        nargs="+",
        default=[5, 11, 16, 20],
        help="real frame numbers scored against the verified truth",
    )
    parser.add_argument("--iou", type=float, default=0.5)
    parser.add_argument(
        "--slice",
        type=int,
        default=DetectorConfig().slice_size,
        help="sliced-inference tile at 4K, in pixels; lower resolutions slice smaller in proportion",
    )
    parser.add_argument("--models-dir", type=Path, default=SHARED / "models")
    parser.add_argument("--models", nargs="+", default=list(DEFAULT_MODELS))
    parser.add_argument("--threads", type=int, default=1, help="onnxruntime intra-op threads per inference call")
    parser.add_argument("--json", type=Path, metavar="FILE", help="write the figures as JSON")
    args = parser.parse_args()
    if args.frames < 1 or args.stride_s <= 0 or not 0 < args.iou <= 1:
        parser.error("--frames must be >= 1, --stride-s > 0 and --iou in (0, 1]")
    return args


def main() -> int:
    args = parse_args()
    paths = {Path(name).stem: args.models_dir / name for name in args.models}
    missing = [str(p) for p in paths.values() if not p.is_file()]
    if missing:
        print(f"error: model not found: {', '.join(missing)}", file=sys.stderr)
        return 2
    try:
        print(f"reading real frames {args.real_frames}", file=sys.stderr)
        sets = {"real": real_frames(args.real_frames)}
        for resolution in args.resolutions:
            print(f"rendering {args.frames} {resolution} frames of {args.scenario.name}", file=sys.stderr)
            sets[resolution] = rendered_frames(args.scenario, resolution, args.frames, args.stride_s)
    except (ConfigError, ImageError, MotFormatError, OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    tiles = {name: tile_size(args.slice, REAL_WIDTH if name == "real" else RESOLUTIONS[name][0]) for name in sets}
    results, timing = {}, {}
    for model, path in paths.items():
        results[model], timing[model] = {}, {}
        for name, frames in sets.items():
            try:
                detector = load_detector(DetectorConfig(model=str(path), threads=args.threads, slice_size=tiles[name]))
            except (DetectorError, OSError) as exc:
                print(f"error: {path}: {exc}", file=sys.stderr)
                return 2
            print(f"detecting with {model} on {name} ({tiles[name]} px tiles)", file=sys.stderr)
            counts, seconds = recall(detector, frames, args.iou)
            results[model][name] = {species: entry(*found) for species, found in counts.items()}
            timing[model][name] = round(seconds, 3)
    payload = {
        "scenario": args.scenario.stem,
        "resolutions": args.resolutions,
        "frames": args.frames,
        "stride_s": args.stride_s,
        "real_frames": args.real_frames,
        "iou": args.iou,
        "min_visibility": MIN_VISIBILITY,
        "reference": str(REAL_TRUTH.relative_to(REPO)),
        "tiles_px": tiles,
        "recall": results,
        "seconds_per_frame": timing,
        "goal": goal(results, args.resolutions),
    }
    print_table(payload)
    if args.json:
        args.json.write_text(json.dumps(payload, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
