"""Every shared model on the 21 real 4K frames, against the project's verified ground truth (issue 17).

Two tables, zebras only, at IoU 0.5:

- **Detection**: sliced full-frame detection on every frame, recall and precision over all frames and the
  zebras found on frames 11 and 20. Each model runs with this project's merge (only a view cut by a slice
  border merges with another slice's view; uncut views get class-aware NMS at IoU) and with SAHI's greedy
  NMM at IOS 0.5 (the merge it replaced), on 640 px slices that the model scales down and on slices of the
  model's native input size. A detection counts as false when it matches neither a zebra nor the antelope.
- **Tracking**: ``wildlive track`` with each model, threaded (the default pipeline) and ``--sync``, at 1 and 4
  re-detection windows per frame: MOTA, IDF1 and id switches.

The truth is ``tests/data/wildlive-dji0117/gt.txt`` (see its README); the frames are read from ``../shared``.
Writes markdown to stdout (and ``--md``), JSON to ``--json``, progress to stderr.

    .venv/bin/python scripts/bench_real_clip.py --json real_clip.json
    .venv/bin/python scripts/bench_real_clip.py --models yolox-nano-416.onnx --no-detection   # a quick look
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from autonomy.cli import main as wildlive
from perception.detector import load_detector, read_image
from perception.detector.config import DetectorConfig
from perception.detector.slicing import merge_detections, sliced_windows
from perception.evaluation import evaluate_arrays
from perception.evaluation.frames import box_iou
from perception.motio import read_mot
from perception.tracker.association import intersection_over_smaller
from perception.types import Detection, Window

REPO = Path(__file__).resolve().parents[1]

SHARED = REPO.parent / "shared"
FRAMES = SHARED / "data" / "wildlive-dji0117" / "frames"
TRUTH = REPO / "tests" / "data" / "wildlive-dji0117" / "gt.txt"
ZEBRA = 22
CHECK_FRAMES = (11, 20)


def greedy_nmm(per_window: list[tuple[Window, list[Detection]]], ios: float = 0.5) -> list[Detection]:
    """SAHI's GREEDYNMM: the best view absorbs every same-class view overlapping it by ``ios`` (of the smaller)."""
    views = sorted((d for _, found in per_window for d in found), key=lambda d: -d.score)
    merged, taken = [], [False] * len(views)
    for i, keep in enumerate(views):
        if taken[i]:
            continue
        box = list(keep.box)
        for j in range(i + 1, len(views)):
            other = views[j]
            if taken[j] or other.class_id != keep.class_id or intersection_over_smaller(keep.box, other.box) < ios:
                continue
            taken[j] = True
            box = [
                min(box[0], other.box[0]),
                min(box[1], other.box[1]),
                max(box[2], other.box[2]),
                max(box[3], other.box[3]),
            ]
        merged.append(Detection(tuple(box), keep.score, keep.class_id, keep.class_name))
    return merged


def truth_boxes(truth: np.ndarray, frame: int, zebras: bool) -> np.ndarray:
    """x, y, w, h of the frame's zebras, or of its other animals."""
    rows = truth[(truth[:, 0] == frame) & ((truth[:, 7] == ZEBRA) == zebras)]
    return rows[:, 2:6]


def score_frame(truth: np.ndarray, frame: int, boxes: np.ndarray) -> tuple[int, int, int]:
    """(zebras, zebras matched one to one at IoU 0.5, detections matching neither a zebra nor the antelope).

    ``boxes`` are x, y, w, h.
    """
    zebras, others = truth_boxes(truth, frame, True), truth_boxes(truth, frame, False)
    if not len(boxes):
        return len(zebras), 0, 0
    overlap = box_iou(zebras, boxes)
    rows, cols = linear_sum_assignment(-overlap)
    matched = {c for r, c in zip(rows, cols) if overlap[r, c] >= 0.5}
    spare = [j for j in range(len(boxes)) if j not in matched]
    near_other = (
        box_iou(boxes[spare], others).max(axis=1) >= 0.5 if len(others) and spare else np.zeros(len(spare), bool)
    )
    return len(zebras), len(matched), int((~near_other).sum())


def detection_rows(models: list[Path], truth: np.ndarray, frames: list[int]) -> list[dict]:
    images = {f: read_image(FRAMES / f"{f:06d}.jpg") for f in frames}
    rows = []
    for model in models:
        detector = load_detector(DetectorConfig(model=str(model)))
        native = max(detector.input_size)
        for slice_size in sorted({640, native}, reverse=True):
            started = time.perf_counter()
            per_frame = {}
            for f, image in images.items():
                windows = sliced_windows(image.shape[1], image.shape[0], slice_size, detector.config.slice_overlap)
                found = list(zip(windows, detector.detect_windows(image, windows)))
                per_frame[f] = {
                    "wildlive": merge_detections(found, detector.config.nms_iou, detector.config.merge_ios),
                    "sahi_greedy_nmm": greedy_nmm(found),
                }
            seconds = time.perf_counter() - started
            merges = ["wildlive", "sahi_greedy_nmm"]
            if slice_size > native:
                refine_started = time.perf_counter()
                for f, image in images.items():
                    per_frame[f]["wildlive_native_refine"] = detector.refine(image, per_frame[f]["wildlive"])
                refine_seconds = time.perf_counter() - refine_started
                merges.append("wildlive_native_refine")
            for merge in merges:
                counts = {f: score_frame(truth, f, _zebra_boxes(per_frame[f][merge])) for f in frames}
                total, matched, false = (sum(c[k] for c in counts.values()) for k in range(3))
                row = {
                    "model": model.name,
                    "slice": slice_size,
                    "native": slice_size == native,
                    "merge": merge,
                    "recall": matched / total,
                    "precision": matched / max(matched + false, 1),
                    "boxes_per_frame": sum(len(_zebra_boxes(per_frame[f][merge])) for f in frames) / len(frames),
                    "seconds_per_frame": (seconds + (refine_seconds if merge.endswith("refine") else 0)) / len(frames),
                }
                row.update({f"found_frame_{f}": counts[f][1] for f in CHECK_FRAMES if f in counts})
                row.update({f"false_frame_{f}": counts[f][2] for f in CHECK_FRAMES if f in counts})
                rows.append(row)
                print(
                    f"detect {model.name} slice {slice_size} {merge}: recall {row['recall']:.3f} "
                    f"precision {row['precision']:.3f}",
                    file=sys.stderr,
                )
    return rows


def _zebra_boxes(found: list[Detection]) -> np.ndarray:
    """x, y, w, h of the zebra detections."""
    boxes = np.array([d.box for d in found if d.class_id == ZEBRA], dtype=np.float64).reshape(-1, 4)
    return np.column_stack([boxes[:, :2], boxes[:, 2:] - boxes[:, :2]])


def tracking_rows(models: list[Path], truth: np.ndarray, windows: list[int]) -> list[dict]:
    zebras = truth[truth[:, 7] == ZEBRA]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for model in models:
            for n in windows:
                for mode in ("threaded", "sync"):
                    out = Path(tmp) / f"{model.stem}-{n}-{mode}"
                    flags = ["--sync"] if mode == "sync" else []
                    code = wildlive(
                        ["track", str(FRAMES), "--model", str(model), "--windows", f"{n:g}", "--out", str(out), *flags]
                    )
                    if code != 0:
                        raise SystemExit(f"wildlive track exited {code} for {model.name}, {n} windows, {mode}")
                    scores = evaluate_arrays(zebras, read_mot(out / "tracks.txt"), iou_threshold=0.5)
                    rows.append(
                        {
                            "model": model.name,
                            "windows": n,
                            "pipeline": mode,
                            "mota": scores.mota,
                            "idf1": scores.idf1,
                            "idsw": int(scores.idsw),
                        }
                    )
                    print(
                        f"track {model.name} {n} window(s) {mode}: MOTA {scores.mota:.3f} IDF1 {scores.idf1:.3f}",
                        file=sys.stderr,
                    )
    return rows


def markdown(detection: list[dict], tracking: list[dict]) -> str:
    lines = []
    if tracking:
        lines += ["| model | windows | pipeline | MOTA | IDF1 | id switches |", "|---|---|---|---|---|---|"]
        lines += [
            f"| {r['model']} | {r['windows']:g} | {r['pipeline']} | {r['mota']:.3f} | {r['idf1']:.3f} | {r['idsw']} |"
            for r in tracking
        ]
        lines.append("")
    if detection:
        checks = [f for f in CHECK_FRAMES if f"found_frame_{f}" in detection[0]]
        head = ["model", "slice px", "merge", "recall", "precision", "zebra boxes/frame", "s/frame"]
        head += [f"found on {f} (false)" for f in checks]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for r in detection:
            cells = [
                r["model"],
                f"{r['slice']}{' (native)' if r['native'] else ''}",
                r["merge"],
                f"{r['recall']:.3f}",
                f"{r['precision']:.3f}",
                f"{r['boxes_per_frame']:.1f}",
                f"{r['seconds_per_frame']:.2f}",
            ]
            cells += [f"{r[f'found_frame_{f}']}/13 ({r[f'false_frame_{f}']})" for f in checks]
            lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", nargs="+", help="model file names in ../shared/models (default: all)")
    parser.add_argument("--windows", type=float, nargs="+", default=[1, 4], help="re-detection windows per frame")
    parser.add_argument("--frames", type=int, nargs="+", help="frames for the detection table (default: all 21)")
    parser.add_argument("--no-detection", action="store_true", help="skip the detection table")
    parser.add_argument("--no-tracking", action="store_true", help="skip the tracking table")
    parser.add_argument("--json", type=Path, help="write the rows here")
    parser.add_argument("--md", type=Path, help="write the markdown tables here")
    args = parser.parse_args(argv)
    if not FRAMES.is_dir():
        parser.error(f"the real frames are absent: {FRAMES}")
    names = args.models or sorted(p.name for p in (SHARED / "models").glob("*.onnx"))
    models = [SHARED / "models" / name for name in names]
    missing = [str(m) for m in models if not m.is_file()]
    if missing:
        parser.error(f"no such model: {', '.join(missing)}")
    truth = read_mot(TRUTH)
    frames = args.frames or sorted(int(f) for f in np.unique(truth[:, 0]))
    detection = [] if args.no_detection else detection_rows(models, truth, frames)
    tracking = [] if args.no_tracking else tracking_rows(models, truth, args.windows)
    text = markdown(detection, tracking)
    print(text)
    if args.md:
        args.md.write_text(text)
    if args.json:
        args.json.write_text(
            json.dumps({"truth": str(TRUTH.relative_to(REPO)), "detection": detection, "tracking": tracking}, indent=2)
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
