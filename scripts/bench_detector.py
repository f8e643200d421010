"""Detector speed on the shared models: per 640 window, batch effect, sliced full frames.

Prints markdown tables and, with --json FILE, writes every measurement.
Each number is the median wall time over --repeats runs after two warm-up
runs, measured side by side in one process on the real 4K drone frame.

    .venv/bin/python scripts/bench_detector.py [--repeats 10] [--json bench.json]
"""

from __future__ import annotations

import argparse
import json
import logging
import statistics
import sys
import time
from pathlib import Path

import cv2

from perception.detector import load_detector, read_image, sliced_windows
from perception.types import Window

SHARED = Path(__file__).resolve().parents[2] / "shared"
FRAME = SHARED / "data/wildlive-dji0117/frames/000001.jpg"
PAIRS = (
    ("yolov8n-seg-320", ("int8", "fp32")),
    ("yolov8n-640", ("int8", "fp32")),
    ("yolo11n-320", ("int8", "fp32")),
    ("yolox-nano-416", ("",)),
)
WARMUP = 2


def _model_path(stem: str, precision: str) -> Path:
    return SHARED / "models" / (f"{stem}-{precision}.onnx" if precision else f"{stem}.onnx")


def _median_ms(run, repeats: int) -> float:
    for _ in range(WARMUP):
        run()
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        run()
        times.append(time.perf_counter() - started)
    return 1000 * statistics.median(times)


def bench_windows(frame, repeats: int, thread_counts: list[int]) -> list[dict]:
    """ms for one 640x640 window (letterboxed into each model's input)."""
    window = [Window(1024, 512, 640, 640)]
    rows = []
    for stem, precisions in PAIRS:
        for precision in precisions:
            for threads in thread_counts:
                detector = load_detector(_model_path(stem, precision), threads=threads)
                ms = _median_ms(lambda: detector.detect_windows(frame, window), repeats)
                rows.append({"model": stem, "precision": precision or "fp32", "threads": threads, "ms_per_window": ms})
                print(f"  window {stem} {precision or 'fp32'} {threads} thread(s): {ms:.1f} ms", file=sys.stderr)
    return rows


def bench_batch(frame, repeats: int, sizes: list[int]) -> list[dict]:
    """ms per window when a call carries 1, 4 or 8 windows."""
    windows = sliced_windows(frame.shape[1], frame.shape[0])
    rows = []
    for stem, precision in (("yolov8n-seg-320", "fp32"), ("yolo11n-320", "fp32")):
        detector = load_detector(_model_path(stem, precision), threads=1, concurrent_runs=1)
        for size in sizes:
            ms = _median_ms(lambda: detector.detect_windows(frame, windows[:size]), repeats)
            rows.append(
                {"model": f"{stem}-{precision}", "windows_per_call": size, "dynamic_batch": detector.dynamic_batch,
                 "ms_per_window": ms / size}
            )  # fmt: skip
            print(f"  batch {stem} x{size}: {ms / size:.1f} ms/window", file=sys.stderr)
    return rows


def bench_sliced(frame, repeats: int, threads: int) -> list[dict]:
    """Seconds for sliced full-frame detection at 4K and at HD."""
    frames = {"4K": frame, "HD": cv2.resize(frame, (1920, 1080), interpolation=cv2.INTER_AREA)}
    rows = []
    for stem, precision in (("yolov8n-seg-320", "fp32"), ("yolov8n-seg-320", "int8"), ("yolo11n-320", "fp32"),
                            ("yolov8n-640", "fp32"), ("yolox-nano-416", "")):  # fmt: skip
        # One call at a time, so the figure is what `threads` intra-op threads give.
        detector = load_detector(_model_path(stem, precision), threads=threads, concurrent_runs=1)
        for name, image in frames.items():
            tiles = len(sliced_windows(image.shape[1], image.shape[0]))
            ms = _median_ms(lambda: detector.detect_sliced(image), repeats)
            found = len(detector.detect_sliced(image))
            rows.append(
                {"model": f"{stem}-{precision}" if precision else stem, "frame": name, "tiles": tiles,
                 "threads": threads, "ms": ms, "detections": found}
            )  # fmt: skip
            print(f"  sliced {stem} {precision} {name}: {ms:.0f} ms ({tiles} tiles)", file=sys.stderr)
    return rows


def _markdown(windows: list[dict], batch: list[dict], sliced: list[dict], thread_counts: list[int]) -> str:
    lines = ["### ms per 640x640 window", ""]
    head = [f"{p} {t}T" for p in ("int8", "fp32") for t in thread_counts]
    lines += ["| model | " + " | ".join(head) + " |", "|---" * (len(head) + 1) + "|"]
    for stem, _ in PAIRS:
        cells = []
        for precision in ("int8", "fp32"):
            for t in thread_counts:
                hit = [r for r in windows if r["model"] == stem and r["precision"] == precision and r["threads"] == t]
                cells.append(f"{hit[0]['ms_per_window']:.1f}" if hit else "—")
        lines.append(f"| {stem} | " + " | ".join(cells) + " |")
    lines += ["", "### batch effect (1 thread): ms per window by windows per call", ""]
    lines += ["| model | dynamic batch | windows/call | ms/window |", "|---|---|---|---|"]
    lines += [
        f"| {r['model']} | {r['dynamic_batch']} | {r['windows_per_call']} | {r['ms_per_window']:.1f} |" for r in batch
    ]
    lines += ["", "### sliced full frame (640 slices, overlap 0.2)", ""]
    lines += ["| model | frame | tiles | threads | ms | detections |", "|---|---|---|---|---|---|"]
    lines += [
        f"| {r['model']} | {r['frame']} | {r['tiles']} | {r['threads']} | {r['ms']:.0f} | {r['detections']} |"
        for r in sliced
    ]
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10, help="timed runs per measurement (median)")
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2], help="intra-op thread counts")
    parser.add_argument("--sliced-threads", type=int, default=2, help="threads for the sliced full-frame runs")
    parser.add_argument("--json", type=Path, help="write the measurements here")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    frame = read_image(FRAME)
    windows = bench_windows(frame, args.repeats, args.threads)
    batch = bench_batch(frame, args.repeats, [1, 4, 8])
    sliced = bench_sliced(frame, max(3, args.repeats // 3), args.sliced_threads)
    print(_markdown(windows, batch, sliced, args.threads))
    if args.json:
        args.json.write_text(json.dumps({"windows": windows, "batch": batch, "sliced": sliced}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
