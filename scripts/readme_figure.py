"""The README's side-by-side picture: a real 4K drone frame and a rendered oblique_herd frame, with their detections.

Both are detected by the default model (``detector.model``) with sliced inference, as
``wildlive detect`` does, and drawn with its annotation; each half is a crop around the
herd, shrunk to --width / 2. Needs ../shared (the real frame, the model, and the
appearance library the render draws its animals from).

    .venv/bin/python scripts/readme_figure.py --out docs/real_vs_rendered.jpg
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import cv2
import numpy as np

from autonomy.cli import main as wildlive
from autonomy.cli.detect_cmd import annotated_detections
from autonomy.cli.detector_choice import configured_model
from autonomy.config import load_config
from perception.detector import load_detector, read_image
from perception.frames import open_source

REPO = Path(__file__).resolve().parent.parent
REAL_FRAME = REPO.parent / "shared" / "data" / "wildlive-dji0117" / "frames" / "000011.jpg"
SCENARIO = "oblique_herd"  # a shipped scenario
ANIMALS = (20, 22, 23)


def _crop_around(image: np.ndarray, boxes: list[tuple[float, ...]], aspect: float) -> np.ndarray:
    """The part of ``image`` around ``boxes`` (with a margin), widened to ``aspect`` (width / height)."""
    if not boxes:
        return image
    x1, y1 = min(b[0] for b in boxes), min(b[1] for b in boxes)
    x2, y2 = max(b[2] for b in boxes), max(b[3] for b in boxes)
    w, h = (x2 - x1) * 1.15 + 40, (y2 - y1) * 1.15 + 40
    w, h = max(w, h * aspect), max(h, w / aspect)
    cx, cy = (x1 + x2) / 2, (y1 + y2) / 2
    left = int(np.clip(cx - w / 2, 0, max(image.shape[1] - w, 0)))
    top = int(np.clip(cy - h / 2, 0, max(image.shape[0] - h, 0)))
    return image[top : top + int(h), left : left + int(w)]


def _panel(image: np.ndarray, detector, width: int, title: str) -> np.ndarray:
    detections = [d for d in detector.detect_sliced(image) if d.class_id in ANIMALS]
    drawn = _crop_around(annotated_detections(image, detections), [d.box for d in detections], 1.6)
    panel = cv2.resize(drawn, (width, round(width / 1.6)), interpolation=cv2.INTER_AREA)
    cv2.rectangle(panel, (0, 0), (width, 30), (0, 0, 0), -1)
    cv2.putText(
        panel,
        f"{title}: {len(detections)} detections",
        (8, 21),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.6,
        (255, 255, 255),
        1,
        cv2.LINE_AA,
    )
    return panel


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "real_vs_rendered.jpg")
    parser.add_argument("--width", type=int, default=1200, help="width of the picture in pixels")
    args = parser.parse_args(argv)
    config = load_config(None).detector
    model = configured_model(config)
    if model is None or not model.is_file() or not REAL_FRAME.is_file():
        raise SystemExit(f"needs ../shared: the model {model} and the frame {REAL_FRAME}")
    detector = load_detector(config, model=str(model))
    with tempfile.TemporaryDirectory() as scene:
        if wildlive(["sim", "render", SCENARIO, "--out", scene, "--frames", "1"]) != 0:
            raise SystemExit("rendering oblique_herd failed")
        with open_source(Path(scene) / "video.mp4") as frames:
            _, _, rendered = next(iter(frames))
    half = args.width // 2
    picture = np.hstack(
        [
            _panel(read_image(REAL_FRAME), detector, half, f"real 4K frame ({model.stem})"),
            _panel(rendered, detector, half, f"rendered oblique_herd 4K ({model.stem})"),
        ]
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(args.out), picture, [cv2.IMWRITE_JPEG_QUALITY, 85]):
        raise SystemExit(f"{args.out}: cannot write")
    print(f"wrote {args.out} ({picture.shape[1]}x{picture.shape[0]})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
