"""Tracker benchmark: WildLive at 1-24 windows/frame against SORT, ByteTrack and OC-SORT (the paper's Table 1).

For every sequence of the suite (the synthetic scenarios at each resolution,
rendered on demand into --cache with each scenario's fixed seed; any
MOT-format --dataset folder; the real WildLive frames) and every --models
entry, each tracker runs end to end: decode, detect, track, timed side by side
in one process. WildLive detects only in its planned windows; the baselines
get sliced full-frame detections every frame.

Models: ``sim-gt`` (the simulated detector: 10% misses, 2% false positives,
3 px jitter; synthetic scenes only; it costs almost nothing, so its fps says
nothing) and ONNX paths. Scores: MOTA, IDF1, HOTA at IoU 0.5 and MOTA, IDF1 at
IoU 0.1 against ground truth. The real frames are scored against the project's
verified ground truth of their zebras (tests/data/wildlive-dji0117, see its
README), in a table of their own; without it, against the authors' tracker
output, an agreement figure, not accuracy. ``oblique_herd`` (animals standing in
real appearance, which real models detect) gets a table of every model side by
side, so the sim-gt figures stand beside a real detector's.

Writes to --out: results.json (also --json FILE), table.md, fps_idf1.png and
tracks/*.txt; prints the markdown to stdout and progress to stderr.

    .venv/bin/python scripts/bench_trackers.py --frames 60 --json bench_trackers.json
    .venv/bin/python scripts/bench_trackers.py --quick
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from autonomy.cli.progress import bar
from perception.baselines import BASELINES
from perception.benchmark import (
    BenchRow,
    PipelineRun,
    TrackerSpec,
    draw_fps_idf1_plot,
    markdown_table,
    run_pipeline,
)
from perception.benchmark.report import detail_table, summarise
from perception.detector import load_detector
from perception.evaluation import evaluate_arrays
from perception.frames import open_source
from perception.motio import read_mot, write_mot
from perception.types import Window
from sim.benchmark import cached_scene, sim_gt_detector
from sim.gt_detector import SimGtConfig

REPO = Path(__file__).resolve().parent.parent

SHARED = REPO.parent / "shared"
SCENARIOS = REPO / "configs" / "scenarios"
DEFAULT_SCENARIOS = ("herd_crossing", "mixed_species", "orbit", "oblique_herd")
REAL_LOOK_SCENARIO = "oblique_herd"  # drawn in real appearance: its table compares every model
DEFAULT_RESOLUTIONS = ("4k", "hd")
DEFAULT_WINDOWS = (1, 2, 4, 8, 16, 24)
SIM_GT = "sim-gt"
DEFAULT_MODELS = (
    SIM_GT,
    str(SHARED / "models" / "yolo11n-320-fp32.onnx"),
    str(SHARED / "models" / "yolox-nano-416.onnx"),
)
REAL_FRAMES = SHARED / "data" / "wildlive-dji0117" / "frames"
REAL_REFERENCE = SHARED / "data" / "wildlive-dji0117" / "reference-tracker-output.txt"
REAL_TRUTH = REPO / "tests" / "data" / "wildlive-dji0117" / "gt.txt"
ZEBRA = 22
QUICK_FRAMES = 8
CLAIM_SPEEDUP = 10.0

log = logging.getLogger("bench_trackers")


@dataclass(frozen=True)
class Sequence:
    """One benchmark input: frames to decode and, if any, what to score against."""

    name: str
    resolution: str
    source: Path
    truth: Path | None = None
    reference: Path | None = None
    scene_dir: Path | None = None
    truth_class: int | None = None  # score only the truth of this class (the real clip: its zebras)


def main(argv: list[str] | None = None) -> int:
    args = _parse(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    frames = args.frames or (QUICK_FRAMES if args.quick else 60)
    speed_frames = args.speed_frames or frames
    resolutions = ["hd"] if args.quick else args.resolutions
    specs = [TrackerSpec("wildlive", n) for n in args.windows] + [TrackerSpec(name) for name in args.baselines]
    onnx_models = [m for m in args.models if m != SIM_GT]
    speed_model = _model_name(args.speed_model or (onnx_models[0] if onnx_models else SIM_GT))
    accuracy_model = _model_name(args.accuracy_model or (SIM_GT if SIM_GT in args.models else args.models[0]))
    names = {_model_name(m) for m in args.models}
    for flag, name in (("--speed-model", speed_model), ("--accuracy-model", accuracy_model)):
        if name not in names:
            raise SystemExit(f"{flag} {name}: not one of --models")
    for model in onnx_models:
        if not Path(model).is_file():
            raise SystemExit(f"--models: {model}: no such ONNX file")
    out = Path(args.out)
    (out / "tracks").mkdir(parents=True, exist_ok=True)

    started = time.perf_counter()
    suite = _suite(args, max(frames, speed_frames), resolutions)
    limits = {SIM_GT: frames}
    rows = _run_suite(suite, args.models, specs, lambda model: limits.get(_model_name(model), speed_frames), out)
    synthetic = [r for r, s in rows if s.scene_dir is not None]
    all_rows = [r for r, _ in rows]

    labels = [s.label for s in specs]
    cells = summarise(synthetic, speed_model, accuracy_model, labels, resolutions)
    claim = _claim(cells, resolutions)
    markdown = _markdown(
        markdown_table(synthetic, speed_model, accuracy_model, labels, resolutions), all_rows,
        (speed_model, limits.get(speed_model, speed_frames)), (accuracy_model, limits.get(accuracy_model, speed_frames)),
        claim, args.scenarios,
    )  # fmt: skip
    print(markdown)
    (out / "table.md").write_text(markdown + "\n")
    plot_points = {
        tracker: {res: (cell.fps, cell.idf1) for res, cell in by_res.items()} for tracker, by_res in cells.items()
    }
    try:
        draw_fps_idf1_plot(plot_points, out / "fps_idf1.png", f"fps ({speed_model}) vs IDF1 ({accuracy_model})")
    except ValueError as exc:
        _say(f"no plot: {exc}")
    result = {
        "frames": frames,
        "speed_frames": speed_frames,
        "resolutions": resolutions,
        "scenarios": list(args.scenarios),
        "trackers": labels,
        "models": sorted(names),
        "speed_model": speed_model,
        "accuracy_model": accuracy_model,
        "sim_gt_noise": SimGtConfig().model_dump(),
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor(),
            "python": platform.python_version(),
        },
        "seconds": round(time.perf_counter() - started, 1),
        "table": {
            tracker: {res: {k: _finite(v) for k, v in vars(cell).items()} for res, cell in by_res.items()}
            for tracker, by_res in cells.items()
        },
        "claim": claim,
        "runs": [r.to_dict() for r in all_rows],
    }
    text = json.dumps(result, indent=2) + "\n"
    (out / "results.json").write_text(text)
    if args.json:
        Path(args.json).write_text(text)
    _say(f"wrote {out}/results.json, table.md, fps_idf1.png in {result['seconds']} s")
    return 0


def _run_suite(suite: list[Sequence], models: list[str], specs: list[TrackerSpec], frames_for, out: Path):
    """Every (sequence, model, tracker) run, in that nesting, so one sequence's trackers run side by side."""
    rows: list[tuple[BenchRow, Sequence]] = []
    total = sum(len(specs) * len(_models_for(s, models)) for s in suite)
    for sequence in suite:
        for model in _models_for(sequence, models):
            detector = _detector(model, sequence)
            for spec in specs:
                _say(
                    f"[{len(rows) + 1}/{total}] {sequence.name} {sequence.resolution} {_model_name(model)} {spec.label}"
                )
                with open_source(sequence.source) as source:
                    run = _run(source, detector, spec, frames_for(model))
                row = _score(sequence, _model_name(model), run)
                _write_tracks(out / "tracks" / f"{sequence.name}-{sequence.resolution}-{row.model}-{row.tracker}.txt",
                              run.rows)  # fmt: skip
                _say(f"    {run.frames} frames, {run.fps:.2f} fps (decode {run.decode_s:.1f} s, "
                     f"detect {run.detect_s:.1f} s, track {run.track_s:.1f} s){_scores_text(row)}")  # fmt: skip
                rows.append((row, sequence))
    return rows


def _parse(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, help="frames per sequence (default 60; 8 with --quick)")
    parser.add_argument(
        "--speed-frames",
        type=int,
        help="frames per sequence for the ONNX-model runs, which are slow on a CPU (default --frames)",
    )
    parser.add_argument(
        "--quick", action="store_true", help=f"smoke run: {QUICK_FRAMES} frames, HD only, no real frames"
    )
    parser.add_argument(
        "--scenarios",
        type=_names,
        default=list(DEFAULT_SCENARIOS),
        help=f"comma-separated scenario names from configs/scenarios (default {','.join(DEFAULT_SCENARIOS)})",
    )
    parser.add_argument("--resolutions", type=_names, default=list(DEFAULT_RESOLUTIONS), help="comma-separated: 4k,hd")
    parser.add_argument(
        "--models",
        type=_names,
        default=list(DEFAULT_MODELS),
        help="comma-separated: sim-gt and/or ONNX paths (default sim-gt and yolo11n-320-fp32)",
    )
    parser.add_argument("--speed-model", help="model whose runs give the table's fps (default: the first ONNX model)")
    parser.add_argument("--accuracy-model", help="model whose runs give the table's MOTA/IDF1 (default: sim-gt)")
    parser.add_argument("--windows", type=_counts, default=list(DEFAULT_WINDOWS), help="WildLive windows per frame")
    parser.add_argument("--baselines", type=_names, default=list(BASELINES), help="comma-separated baseline trackers")
    parser.add_argument(
        "--dataset",
        action="append",
        default=[],
        type=Path,
        metavar="DIR",
        help="MOT-format sequence folder (img1/ or frames/ or video.mp4, gt/gt.txt optional); repeatable",
    )
    parser.add_argument(
        "--real", type=Path, default=REAL_FRAMES, help="real 4K frames folder (default the shared DJI clip)"
    )
    parser.add_argument(
        "--real-reference",
        type=Path,
        default=REAL_REFERENCE,
        help="reference tracker output for the real frames (agreement, not truth)",
    )
    parser.add_argument(
        "--real-truth",
        type=Path,
        default=REAL_TRUTH,
        help="verified ground truth of the real frames (default tests/data/wildlive-dji0117/gt.txt)",
    )
    parser.add_argument("--no-real", action="store_true", help="skip the real frames")
    parser.add_argument("--seed", type=int, help="render seed (default: each scenario's own)")
    parser.add_argument("--cache", type=Path, default=REPO / "runs" / "bench_cache", help="rendered scene cache")
    parser.add_argument("--out", default=str(REPO / "runs" / "bench_trackers"), help="output folder")
    parser.add_argument("--json", help="also write the JSON results here")
    args = parser.parse_args(argv)
    if args.frames is not None and args.frames < 1:
        parser.error(f"--frames must be >= 1, got {args.frames}")
    if args.speed_frames is not None and args.speed_frames < 1:
        parser.error(f"--speed-frames must be >= 1, got {args.speed_frames}")
    for resolution in args.resolutions:
        if resolution not in DEFAULT_RESOLUTIONS:
            parser.error(f"--resolutions: unknown {resolution!r}; choose from {','.join(DEFAULT_RESOLUTIONS)}")
    for scenario in args.scenarios:
        if not (SCENARIOS / f"{scenario}.yaml").is_file():
            parser.error(f"--scenarios: no {SCENARIOS / scenario}.yaml")
    for name in args.baselines:
        if name not in BASELINES:
            parser.error(f"--baselines: unknown {name!r}; choose from {','.join(BASELINES)}")
    return args


def _names(text: str) -> list[str]:
    return [part.strip() for part in text.split(",") if part.strip()]


def _counts(text: str) -> list[int]:
    try:
        counts = [int(part) for part in _names(text)]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated window counts, got {text!r}") from None
    if not counts or min(counts) < 1:
        raise argparse.ArgumentTypeError(f"window counts must be >= 1, got {text!r}")
    return counts


def _suite(args: argparse.Namespace, frames: int, resolutions: list[str]) -> list[Sequence]:
    suite = []
    for name in args.scenarios:
        for resolution in resolutions:
            scene = cached_scene(SCENARIOS / f"{name}.yaml", resolution, frames, args.cache, args.seed)
            suite.append(
                Sequence(name, resolution, scene / "video.mp4", truth=scene / "gt" / "gt.txt", scene_dir=scene)
            )
    for folder in args.dataset:
        suite.append(_dataset(folder))
    if not (args.quick or args.no_real):
        if args.real.is_dir():
            truth = args.real_truth if args.real_truth.is_file() else None
            reference = args.real_reference if truth is None and args.real_reference.is_file() else None
            suite.append(
                Sequence(
                    args.real.parent.name,
                    "4k",
                    args.real,
                    truth=truth,
                    reference=reference,
                    truth_class=ZEBRA if truth is not None else None,
                )
            )
        else:
            _say(f"real frames {args.real} not found; skipped")
    return suite


def _dataset(folder: Path) -> Sequence:
    if not folder.is_dir():
        raise SystemExit(f"--dataset {folder}: not a folder")
    for candidate in (folder / "img1", folder / "frames", folder / "video.mp4"):
        if candidate.exists():
            source = candidate
            break
    else:
        raise SystemExit(f"--dataset {folder}: no img1/, frames/ or video.mp4")
    truth = folder / "gt" / "gt.txt"
    with open_source(source) as frames:
        first = next(iter(frames), None)
    if first is None:
        raise SystemExit(f"--dataset {folder}: {source} has no frames")
    height, width = first[2].shape[:2]
    resolution = {(3840, 2160): "4k", (1920, 1080): "hd"}.get((width, height), f"{width}x{height}")
    return Sequence(folder.name, resolution, source, truth=truth if truth.is_file() else None)


def _models_for(sequence: Sequence, models: list[str]) -> list[str]:
    """sim-gt answers from a rendered scene's truth, so it only runs on synthetic scenes."""
    return [m for m in models if m != SIM_GT or sequence.scene_dir is not None]


def _model_name(model: str) -> str:
    return SIM_GT if model == SIM_GT else Path(model).stem


def _detector(model: str, sequence: Sequence):
    """The detector; ONNX sessions are warmed up outside the timing."""
    if model == SIM_GT:
        return sim_gt_detector(sequence.scene_dir)
    detector = load_detector(model)
    warmup = np.zeros((640, 640, 3), np.uint8)
    for _ in range(2):
        detector.detect_windows(warmup, [Window(0, 0, 640, 640)])
    return detector


def _run(source, detector, spec: TrackerSpec, frames: int) -> PipelineRun:
    with bar(min(frames, source.frame_count or frames), f"    {spec.label}") as progress:
        return run_pipeline(source, detector, spec, max_frames=frames, on_frame=lambda _: progress.update())


def _score(sequence: Sequence, model: str, run: PipelineRun) -> BenchRow:
    timing = dict(
        sequence=sequence.name, resolution=sequence.resolution, model=model, tracker=run.spec.label,
        frames=run.frames, fps=run.fps, decode_s=run.decode_s, detect_s=run.detect_s, track_s=run.track_s,
        windows_per_frame=run.windows_per_frame, full_scans=run.full_scans,
    )  # fmt: skip
    if sequence.truth is not None:
        target, kind = read_mot(sequence.truth), "truth"
        if sequence.truth_class is not None:
            target = target[target[:, 7] == sequence.truth_class]
    elif sequence.reference is not None:
        target, kind = read_mot(sequence.reference), "reference"
        target[:, 6] = 1.0  # the reference's 7th column is its score; as "truth" every box must count
    else:
        return BenchRow(**timing)
    last = min(run.frames, int(target[:, 0].max())) if len(target) else run.frames
    target = target[target[:, 0] <= last]
    predicted = run.rows[run.rows[:, 0] <= last]
    strict, lenient = evaluate_arrays(target, predicted, 0.5), evaluate_arrays(target, predicted, 0.1)
    return BenchRow(
        **timing, scored_against=kind, mota=strict.mota, idf1=strict.idf1, hota=strict.hota,
        mota_iou01=lenient.mota, idf1_iou01=lenient.idf1,
    )  # fmt: skip


def _claim(cells, resolutions: list[str]) -> dict:
    """The paper's claim at 4K: WildLive-1w >= 10x every baseline's fps, MOTA and IDF1 no lower than the best."""
    if "4k" not in resolutions or "wildlive-1w" not in cells or "4k" not in cells["wildlive-1w"]:
        return {"checked": False, "reason": "needs wildlive-1w at 4k"}
    ours = cells["wildlive-1w"]["4k"]
    baselines = {name: cells[name]["4k"] for name in BASELINES if name in cells and "4k" in cells[name]}
    if not baselines:
        return {"checked": False, "reason": "needs at least one baseline at 4k"}
    fastest = max(baselines.items(), key=lambda kv: kv[1].fps)
    best_mota = max(c.mota for c in baselines.values())
    best_idf1 = max(c.idf1 for c in baselines.values())
    speedup = ours.fps / fastest[1].fps
    return {
        "checked": True,
        "speedup_vs_fastest_baseline": _finite(speedup),
        "fastest_baseline": fastest[0],
        "wildlive_1w": {"fps": _finite(ours.fps), "mota": _finite(ours.mota), "idf1": _finite(ours.idf1)},
        "best_baseline_mota": _finite(best_mota),
        "best_baseline_idf1": _finite(best_idf1),
        "fps_10x": bool(speedup >= CLAIM_SPEEDUP),
        "mota_not_lower": bool(ours.mota >= best_mota),
        "idf1_not_lower": bool(ours.idf1 >= best_idf1),
    }


def _markdown(table: str, rows: list[BenchRow], speed: tuple[str, int], accuracy: tuple[str, int], claim: dict,
              scenarios: list[str]) -> str:  # fmt: skip
    (speed_model, speed_frames), (accuracy_model, accuracy_frames) = speed, accuracy
    lines = [
        f"## Trackers on the synthetic suite ({', '.join(scenarios)})",
        "",
        f"fps: end to end (decode + detect + track) with {speed_model} over the first {speed_frames} frames, "
        f"pooled over scenarios. MOTA / IDF1 (%, IoU 0.5): {accuracy_model} over {accuracy_frames} frames, "
        "mean over scenarios.",
        "",
        table,
        "",
    ]
    if claim.get("checked"):
        lines += [
            f"WildLive-1w vs the fastest baseline ({claim['fastest_baseline']}) at 4K: "
            f"{claim['speedup_vs_fastest_baseline']:.1f}x fps (claim: >= {CLAIM_SPEEDUP:g}x: "
            f"{'met' if claim['fps_10x'] else 'NOT met'}); MOTA {_pct(claim['wildlive_1w']['mota'])} vs best "
            f"{_pct(claim['best_baseline_mota'])} ({'not lower' if claim['mota_not_lower'] else 'LOWER'}); IDF1 "
            f"{_pct(claim['wildlive_1w']['idf1'])} vs best {_pct(claim['best_baseline_idf1'])} "
            f"({'not lower' if claim['idf1_not_lower'] else 'LOWER'}).",
            "",
        ]
    real = [r for r in rows if r.sequence == REAL_FRAMES.parent.name and r.scored_against == "truth"]
    if real:
        lines += [
            "## The real 4K clip against its verified ground truth (zebras)",
            "",
            "MOTA / IDF1 in %, at IoU 0.5 and at IoU 0.1.",
            "",
            score_table(real),
            "",
        ]
    looks = [r for r in rows if r.sequence == REAL_LOOK_SCENARIO and r.scored_against == "truth"]
    if looks:
        lines += [
            f"## {REAL_LOOK_SCENARIO}: every model side by side",
            "",
            "Animals standing in real appearance, which the shared COCO models detect: the sim-gt rows "
            "beside a real detector's on the same frames. MOTA / IDF1 in %.",
            "",
            score_table(looks),
            "",
        ]
    lines += ["## Every run", "", detail_table(rows)]
    return "\n".join(lines)


def score_table(rows: list[BenchRow]) -> str:
    """Sequence, resolution, model and tracker rows with MOTA and IDF1 at IoU 0.5 and 0.1 (in %)."""
    lines = [
        "| Sequence | Res | Model | Tracker | MOTA | IDF1 | MOTA@0.1 | IDF1@0.1 |",
        "|---|---|---|---|---:|---:|---:|---:|",
    ]
    for r in rows:
        cells = [r.sequence, r.resolution, r.model, r.tracker] + [
            _pct(_finite(v)) for v in (r.mota, r.idf1, r.mota_iou01, r.idf1_iou01)
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _pct(value) -> str:
    return "–" if value is None else f"{100 * value:.2f}"


def _finite(value: float):
    return None if isinstance(value, float) and not math.isfinite(value) else value


def _scores_text(row: BenchRow) -> str:
    if row.scored_against == "none":
        return ""
    return f"; vs {row.scored_against}: MOTA {100 * row.mota:.1f} IDF1 {100 * row.idf1:.1f} HOTA {100 * row.hota:.1f}"


def _write_tracks(path: Path, rows: np.ndarray) -> None:
    with path.open("w") as handle:
        write_mot(handle, rows)


def _say(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


if __name__ == "__main__":
    sys.exit(main())
