"""``wildlive detect IMAGE_OR_DIR [--model PATH]``: sliced detection on still images (default model: detector.model)."""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path

import cv2
import numpy as np
from pydantic import ValidationError

from perception.configuration import format_validation_error
from perception.detector import DetectorError, OnnxDetector, load_detector, read_image
from perception.detector.images import IMAGE_SUFFIXES
from perception.types import Detection

from autonomy.cli.detector_choice import model_or_default
from autonomy.cli.errors import CliError
from autonomy.cli.output_folder import output_folder
from autonomy.config import load_config

log = logging.getLogger(__name__)

# Distinct BGR colours per class so zebras and giraffes are told apart at a glance.
PALETTE = ((0, 0, 255), (0, 200, 0), (255, 128, 0), (0, 200, 255), (255, 0, 255), (255, 255, 0))


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("detect", help="sliced YOLO detection on an image or a folder of images")
    parser.add_argument("source", metavar="IMAGE_OR_DIR", help="an image file or a folder of images")
    parser.add_argument("--model", metavar="PATH", help="ONNX model (default: detector.model)")
    parser.add_argument("--slice", type=int, default=640, help="slice size in pixels (default 640)")
    parser.add_argument("--overlap", type=float, default=0.2, help="slice overlap ratio (default 0.2)")
    parser.add_argument("--full-frame", action="store_true", help="also run one pass on the whole frame")
    parser.add_argument("--out", default="detect-out", metavar="DIR", help="output folder (default detect-out)")
    parser.set_defaults(func=run)


def _images(source: Path) -> list[Path]:
    if source.is_dir():
        images = sorted(p for p in source.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not images:
            raise CliError(f"{source}: no images ({', '.join(IMAGE_SUFFIXES)}) in the folder")
        return images
    if source.is_file():
        return [source]
    raise CliError(f"{source}: no such image or folder")


def _outline(detection: Detection) -> list[list[int]]:
    """The mask's largest outer contour in frame pixels, empty without a mask."""
    if detection.mask is None or not detection.mask.any():
        return []
    contours, _ = cv2.findContours(detection.mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    largest = cv2.approxPolyDP(max(contours, key=cv2.contourArea), 1.0, True).reshape(-1, 2)
    return (largest + np.asarray(detection.mask_offset)).tolist()


def _record(detection: Detection) -> dict:
    return {
        "box": [round(v, 2) for v in detection.box],
        "score": round(detection.score, 4),
        "class_id": detection.class_id,
        "class_name": detection.class_name,
        "at_window_edge": detection.at_window_edge,
        "mask_area": None if detection.mask is None else int(detection.mask.sum()),
        "mask_outline": _outline(detection),
    }


def annotated_detections(image: np.ndarray, detections: list[Detection]) -> np.ndarray:
    """A copy of ``image`` with each detection's box, class, score and mask outline drawn."""
    return _annotate(image, detections, [_outline(d) for d in detections])


def _annotate(image: np.ndarray, detections: list[Detection], outlines: list[list[list[int]]]) -> np.ndarray:
    canvas = image.copy()
    thickness = max(2, round(max(image.shape[:2]) / 900))
    for detection, outline in zip(detections, outlines):
        colour = PALETTE[detection.class_id % len(PALETTE)]
        x1, y1, x2, y2 = (round(v) for v in detection.box)
        cv2.rectangle(canvas, (x1, y1), (x2, y2), colour, thickness)
        if outline:
            cv2.polylines(canvas, [np.asarray(outline, dtype=np.int32)], True, (255, 255, 255), thickness)
        label = f"{detection.class_name} {detection.score:.2f}"
        cv2.putText(
            canvas, label, (x1, max(12, y1 - 4)), cv2.FONT_HERSHEY_SIMPLEX, thickness / 3, colour, thickness
        )  # fmt: skip
    return canvas


def _detect_one(detector: OnnxDetector, path: Path, out: Path, settings: dict) -> int:
    image = read_image(path)
    started = time.perf_counter()
    detections = detector.detect_sliced(image)
    seconds = time.perf_counter() - started
    records = [_record(d) for d in detections]
    folder = out / path.stem
    folder.mkdir(parents=True, exist_ok=True)
    report = {
        "image": str(path),
        "width": image.shape[1],
        "height": image.shape[0],
        "model": str(detector.path),
        "family": detector.family,
        "provider": detector.provider,
        **settings,
        "seconds": round(seconds, 4),
        "detections": records,
    }
    (folder / "detections.json").write_text(json.dumps(report, indent=1) + "\n")
    annotated = _annotate(image, detections, [r["mask_outline"] for r in records])
    if not cv2.imwrite(str(folder / "annotated.png"), annotated):
        raise CliError(f"{folder / 'annotated.png'}: cannot write the annotated image")
    return len(detections)


def run(args: argparse.Namespace) -> int:
    images = _images(Path(args.source))
    settings = {"slice": args.slice, "overlap": args.overlap, "full_frame": args.full_frame}
    model = model_or_default(args.model, load_config(None).detector)
    try:
        detector = load_detector(
            model, slice_size=args.slice, slice_overlap=args.overlap, full_frame_pass=args.full_frame
        )
    except DetectorError as exc:
        raise CliError(str(exc)) from None
    except ValidationError as exc:
        raise CliError(format_validation_error("detect", exc).replace("\n", "; ")) from None
    out = output_folder(args.out)
    for number, path in enumerate(images, start=1):
        try:
            count = _detect_one(detector, path, out, settings)
        except DetectorError as exc:
            raise CliError(str(exc)) from None
        log.info("[%d/%d] %s: %d detections -> %s", number, len(images), path.name, count, out / path.stem)
    return 0
