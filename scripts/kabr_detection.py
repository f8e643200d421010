"""Zebra recall and precision of the default detector on two KABR drone stills that no constant is tuned to.

The stills are ``../shared/data/kabr/mixed_herd.png`` (four zebras in file beside a group of impalas) and
``im_mini-scenes.jpg`` (four grazing zebras; the four inset enlargements are left out: a detection with its
centre in one is neither found nor false). Their zebras were annotated for this project
(``tests/data/kabr/zebras.json``, see ``tests/data/README.md``). The detector is ``detector.model`` with the
default slicing, as ``wildlive detect IMAGE`` runs it; a zebra is found when a detection of any kept class
matches it one to one at IoU 0.5, and every other detection outside the insets is false (the impalas too).

    .venv/bin/python scripts/kabr_detection.py --json kabr.json
    .venv/bin/python scripts/kabr_detection.py --models ../shared/models/*.onnx   # every model, for context
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from autonomy.config import load_config
from perception.detector import load_detector, read_image
from perception.detector.config import DetectorConfig
from perception.evaluation.frames import box_iou

REPO = Path(__file__).resolve().parents[1]
STILLS = REPO.parent / "shared" / "data" / "kabr"
TRUTH = REPO / "tests" / "data" / "kabr" / "zebras.json"


def score_image(zebras: np.ndarray, ignore: np.ndarray, boxes: np.ndarray) -> tuple[int, int]:
    """(zebras found, false detections) for x1, y1, x2, y2 boxes."""
    if len(ignore) and len(boxes):
        cx, cy = (boxes[:, 0] + boxes[:, 2]) / 2, (boxes[:, 1] + boxes[:, 3]) / 2
        inset = (
            (cx[:, None] >= ignore[:, 0])
            & (cx[:, None] <= ignore[:, 2])
            & (cy[:, None] >= ignore[:, 1])
            & (cy[:, None] <= ignore[:, 3])
        ).any(axis=1)
        boxes = boxes[~inset]
    if not len(boxes):
        return 0, 0
    overlap = box_iou(_xywh(zebras), _xywh(boxes))
    rows, cols = linear_sum_assignment(-overlap)
    found = sum(overlap[r, c] >= 0.5 for r, c in zip(rows, cols))
    return int(found), len(boxes) - int(found)


def _xywh(boxes: np.ndarray) -> np.ndarray:
    return np.column_stack([boxes[:, :2], boxes[:, 2:] - boxes[:, :2]])


def measure(model: str | None) -> dict:
    config = load_config(None).detector
    if model is not None:
        config = DetectorConfig.model_validate({**config.model_dump(), "model": model})
    detector = load_detector(config)
    truth = json.loads(TRUTH.read_text())
    images = {}
    for name, entry in truth.items():
        image = read_image(STILLS / name)
        found = detector.detect_sliced(image)
        boxes = np.array([d.box for d in found], dtype=np.float64).reshape(-1, 4)
        zebras = np.array(entry["zebras"], dtype=np.float64)
        ignore = np.array(entry["ignore"], dtype=np.float64).reshape(-1, 4)
        hits, false = score_image(zebras, ignore, boxes)
        images[name] = {"zebras": len(zebras), "found": hits, "false": false}
    zebras = sum(v["zebras"] for v in images.values())
    hits = sum(v["found"] for v in images.values())
    false = sum(v["false"] for v in images.values())
    return {
        "model": Path(detector.path).name,
        "images": images,
        "recall": hits / zebras,
        "precision": hits / max(hits + false, 1),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", nargs="+", help="ONNX models (default: detector.model)")
    parser.add_argument("--json", type=Path, help="write the figures here")
    args = parser.parse_args(argv)
    if not STILLS.is_dir():
        parser.error(f"the KABR stills are absent: {STILLS}")
    results = [measure(m) for m in (args.models or [None])]
    names = list(json.loads(TRUTH.read_text()))
    print("| model | " + " | ".join(f"{n}: found (false)" for n in names) + " | recall | precision |")
    print("|---|" + "---|" * (len(names) + 2))
    for r in results:
        cells = [f"{r['images'][n]['found']}/{r['images'][n]['zebras']} ({r['images'][n]['false']})" for n in names]
        print(f"| {r['model']} | " + " | ".join(cells) + f" | {r['recall']:.3f} | {r['precision']:.3f} |")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
