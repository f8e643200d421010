"""End-to-end pipeline benchmark: WildLive (decode, detect, LK, associate, output) against decode alone and SAHI+ByteTrack.

One run, one process, every figure side by side (other work on the machine
slows all of them alike, so read the ratios):

- decode-only fps of the real clip (PyAV to the Y plane, no colour
  conversion; the faster of 2 and 3 decoder frame threads);
- WildLive end-to-end fps at 4K and HD on the real clip with a real ONNX model,
  in the default threaded pipeline (the product: decoding to the Y plane
  in the tracking thread with three decoder frame threads, detection in its
  own thread with one onnxruntime thread, a job as often as the window
  rate fills one, applied on its own frame with LK beside it, BGR only
  for the detection windows), the same applied 1 frame late ("late"), a
  job every 2 frames carrying both frames' windows ("every2", the default
  before 2026-12-18), the free-running one (a job whenever the detector is
  free, at most every 2 frames, applied when back: "free"), the same
  detecting every frame and waiting once 1 frame old ("free1"), and the
  synchronous one. fps is steady state, from the moment the frame-1 full
  scan is applied (a flight sees that scan once); the figure with it
  included is reported beside. Per-stage ms, steady-state frame-to-tracks
  latency p50/p99 (the frames waiting for the full scan are reported apart
  as start-up), the detection cadence reached;
- the baseline in the same synchronous pipeline: decode, the whole frame to
  BGR, sliced full-frame detection (SAHI-style 640 px tiles, 20% overlap)
  every frame + ByteTrack, with the same model,
  given the faster of two onnxruntime set-ups for both cores (intra-op
  threads, or two single-thread runs at once);
- MOTA / IDF1 at IoU 0.5 on the synthetic herd_crossing scene at 4K and HD,
  averaged over several seeds of it (per seed in the JSON).
  COCO models barely see the synthetic sprites, so accuracy uses the sim-gt
  detector (10% misses, 2% false positives, 3 px jitter): WildLive
  synchronous, the default threaded pipeline (the headline: it is
  deterministic, so a free sim-gt detector scores what the real model's run
  would), the same applied 1 frame late ("late"), free1, every2 and the
  baseline;
- MOTA / IDF1 on ``oblique_herd``, whose animals stand in real appearance,
  with the sim-gt detector and with the real model side by side (synchronous
  and the default threaded pipeline): the real
  model's rows are the accuracy a flight would see, the sim-gt ones the
  tracker's alone;
- peak RSS of the whole process.

The real clip is the 21 WildLive 4K frames played back and forth (ping-pong)
and encoded to H.264 at 50 Mbit/s (HD: scaled, 40 Mbit/s) with PyAV; it and
the synthetic scenes are made once into --cache.

    .venv/bin/python scripts/bench_pipeline.py --quick --json bench_pipeline.json
    .venv/bin/python scripts/bench_pipeline.py --frames 300 --json bench_pipeline.json
"""

from __future__ import annotations

import argparse
import json
import logging
import platform
import resource
import sys
import time
from fractions import Fraction
from pathlib import Path

import av
import cv2
import numpy as np

from autonomy.config import load_config
from perception.benchmark import TrackerSpec, run_pipeline
from perception.detector import load_detector
from perception.evaluation import evaluate_arrays
from perception.frames import VideoFileSource
from perception.motio import read_mot
from perception.pipeline import PipelineConfig, TrackingPipeline, TrackingRun
from perception.tracker import TrackerConfig
from sim.benchmark import cached_scene, sim_gt_detector

REPO = Path(__file__).resolve().parent.parent

SHARED = REPO.parent / "shared"
REAL_FRAMES = SHARED / "data" / "wildlive-dji0117" / "frames"
# The pipeline as a user runs it: the configured detector.model (relative paths from the project root).
DEFAULT_MODEL = REPO / load_config(None).detector.model
SCENARIO = REPO / "configs" / "scenarios" / "herd_crossing.yaml"
# Animals drawn in real appearance, which the real model detects: its accuracy is scored with both detectors.
REAL_LOOK_SCENARIO = REPO / "configs" / "scenarios" / "oblique_herd.yaml"
REAL_LOOK_RUNS = ("sync", "default")
SIZES = {"4k": (3840, 2160), "hd": (1920, 1080)}
BITRATES = {"4k": 50_000_000, "hd": 40_000_000}
DECODER_THREADS = (2, 3)
TARGETS = {"fps_4k": 15.0, "decode_share_4k": 0.6, "fps_hd": 30.0, "speedup_4k": 20.0, "rss_peak_mb": 2048.0,
           "latency_p99_ms_hd": 100.0}  # fmt: skip

log = logging.getLogger("bench_pipeline")


def main(argv: list[str] | None = None) -> int:
    args = _parse(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    frames = args.frames or (100 if args.quick else 300)
    scene_frames = args.scene_frames or (100 if args.quick else 150)
    seeds = args.seeds or ((11, 21) if args.quick else (11, 21, 31, 41))
    baseline_frames = args.baseline_frames or (6 if args.quick else 20)
    rounds = args.rounds or (2 if args.quick else 3)
    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    # WildLive's detector runs one window at a time on one core; its start-up scan spreads over both.
    detector = load_detector(args.model, threads=1, concurrent_runs=2)
    # The baseline gets whichever of its two ways of using both cores is faster here. It is SAHI's sliced
    # inference as published: without this project's native-scale second look, which would slow it by a third.
    baselines = {
        f"intra_op_{args.baseline_threads}": load_detector(
            args.model, threads=args.baseline_threads, concurrent_runs=1, refine_native=False
        ),
        "concurrent_2x1": load_detector(args.model, threads=1, concurrent_runs=2, refine_native=False),
    }
    result: dict = {"model": Path(args.model).name, "frames_real": frames, "frames_synthetic": scene_frames,
                    "scene_seeds": list(seeds),
                    "baseline_frames": baseline_frames, "baseline_threads": args.baseline_threads,
                    "rounds": rounds}  # fmt: skip
    runs: dict = {}
    for res in ("4k", "hd"):
        video = _real_clip(cache, res, frames)
        scenes = [cached_scene(SCENARIO, res, scene_frames, cache, seed, progress=sys.stderr) for seed in seeds]
        # Rounds interleave every speed run, and each keeps its fastest round: load from other work on the
        # machine comes and goes within minutes, and would otherwise favour whichever ran in a quiet spell.
        for round_number in range(1, rounds + 1):
            _say(f"{res}: round {round_number}/{rounds}: decode only")
            _keep_fastest(runs, f"decode_{res}", _decode_only(video), "fps_gray")
            for mode, cfg in _modes().items():
                _say(f"{res}: round {round_number}/{rounds}: WildLive {mode} on the real clip ({args.model.name})")
                _keep_fastest(runs, f"wildlive_{mode}_{res}", _wildlive_speed(detector, video, cfg), "fps")
            for name, baseline_detector in baselines.items():
                _say(f"{res}: round {round_number}/{rounds}: baseline SAHI+ByteTrack ({name}) on the real clip, "
                     f"{baseline_frames} frames")  # fmt: skip
                run = {**_baseline_speed(baseline_detector, video, baseline_frames), "onnxruntime": name}
                _keep_fastest(runs, f"baseline_{name}_{res}", run, "fps")
        runs[f"baseline_{res}"] = max((runs[f"baseline_{name}_{res}"] for name in baselines), key=lambda r: r["fps"])
        modes = _modes()
        accuracy = {
            "sync": modes["sync"],
            "default": modes["default"],
            "late": modes["late"],
            "free1": modes["free1"],
            "every2": modes["every2"],
        }
        for name, cfg in accuracy.items():
            _say(f"{res}: accuracy, WildLive {name} on the synthetic scenes (sim-gt, seeds {list(seeds)})")
            runs[f"accuracy_{name}_{res}"] = {**_over_seeds(seeds, scenes, _wildlive_accuracy, cfg), **cfg.model_dump()}
        _say(f"{res}: accuracy, baseline on the synthetic scenes (sim-gt)")
        runs[f"accuracy_baseline_{res}"] = _over_seeds(seeds, scenes, _baseline_accuracy)
        oblique = cached_scene(REAL_LOOK_SCENARIO, res, scene_frames, cache, progress=sys.stderr)
        for name in REAL_LOOK_RUNS:
            _say(f"{res}: accuracy, WildLive {name} on {REAL_LOOK_SCENARIO.stem} (sim-gt, then {args.model.name})")
            runs[f"oblique_simgt_{name}_{res}"] = _wildlive_accuracy(oblique, accuracy[name])
            runs[f"oblique_model_{name}_{res}"] = _wildlive_accuracy(oblique, accuracy[name], detector)
    result.update(_headline(runs))
    result["rss_peak_mb"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1)
    result["targets"] = _targets(result)
    result["runs"] = runs
    result["machine"] = {"platform": platform.platform(), "cpus": _cpus(), "python": platform.python_version()}
    result["seconds"] = round(time.perf_counter() - started, 1)
    markdown = _markdown(result)
    print(markdown)
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return 0


def _keep_fastest(runs: dict, key: str, run: dict, figure: str) -> None:
    fps = [*runs.get(key, {}).get("round_fps", []), run[figure]]
    if key not in runs or run[figure] > runs[key][figure]:
        runs[key] = run
    runs[key]["round_fps"] = fps


def _modes() -> dict[str, PipelineConfig]:
    return {
        "default": PipelineConfig(),
        "late": PipelineConfig(detection_lag_frames=1),
        "free": PipelineConfig(deterministic=False),
        "free1": PipelineConfig(deterministic=False, max_frames_per_detection=1, min_frames_per_detection=1),
        "every2": PipelineConfig(detect_every_frames=2),
        "sync": PipelineConfig(threaded=False),
    }


def _real_clip(cache: Path, res: str, frames: int) -> Path:
    """The real frames played back and forth to ``frames`` frames, H.264 at BITRATES[res]; made once."""
    path = cache / f"wildlive-dji0117-pingpong-{res}-{frames}f.mp4"
    if path.is_file():
        return path
    _say(f"encoding the real frames to {path.name}")
    images = [cv2.imread(str(p)) for p in sorted(REAL_FRAMES.glob("*.jpg"))]
    if not images or any(i is None for i in images):
        raise SystemExit(f"{REAL_FRAMES}: the 21 real frames are missing or unreadable")
    width, height = SIZES[res]
    if images[0].shape[:2] != (height, width):
        images = [cv2.resize(i, (width, height), interpolation=cv2.INTER_AREA) for i in images]
    bounce = list(range(len(images))) + list(range(len(images) - 2, 0, -1))
    partial = path.with_suffix(".part.mp4")
    container = av.open(str(partial), mode="w")
    stream = container.add_stream("libx264", rate=Fraction(30))
    stream.width, stream.height, stream.pix_fmt = width, height, "yuv420p"
    rate = BITRATES[res]
    stream.bit_rate = rate
    # CABAC and deblocking stay on (unlike ultrafast), so decoding costs what a camera's stream would.
    stream.options = {"preset": "superfast", "minrate": str(rate), "maxrate": str(rate), "bufsize": str(rate // 2),
                      "x264-params": "nal-hrd=cbr"}  # fmt: skip
    for n in range(frames):
        for packet in stream.encode(av.VideoFrame.from_ndarray(images[bounce[n % len(bounce)]], format="bgr24")):
            container.mux(packet)
    for packet in stream.encode():
        container.mux(packet)
    container.close()
    partial.rename(path)
    return path


def _decode_only(video: Path) -> dict:
    """Decode to the Y plane (what the pipeline's tracker reads) with 2 and 3 frame threads, the faster kept; BGR for comparison."""
    out = {}
    for threads in DECODER_THREADS:
        with VideoFileSource(video, threads) as source:
            started = time.perf_counter()
            count = sum(1 for _ in source.planar())
            out[f"fps_gray_{threads}_threads"] = round(count / (time.perf_counter() - started), 2)
    out["fps_gray"] = max(out[f"fps_gray_{threads}_threads"] for threads in DECODER_THREADS)
    with VideoFileSource(video, max(DECODER_THREADS)) as source:
        started = time.perf_counter()
        count = sum(1 for _ in source)
        out["fps_bgr"] = round(count / (time.perf_counter() - started), 2)
    out["bitrate_mbps"] = round(video.stat().st_size * 8 / (count / 30.0) / 1e6, 1)
    return out


def _wildlive_speed(detector, video: Path, config: PipelineConfig) -> dict:
    pipeline = TrackingPipeline(detector, TrackerConfig(), config)
    with pipeline.open(video) as source:
        confirmed = pipeline.track(source).confirmed
    stats = pipeline.stats
    lags = stats.applied_lags[1:] or [0]
    return {
        "fps": round(stats.steady_fps, 2),
        "fps_with_startup": round(stats.fps, 2),
        "frames": stats.frames,
        "stage_ms": {k: round(v, 2) for k, v in stats.stage_ms_per_frame().items()},
        "latency_p50_ms": round(stats.latency_ms(50), 1),
        "latency_p99_ms": round(stats.latency_ms(99), 1),
        "startup_ms": round(stats.startup_ms, 1),
        "startup_frames": len(stats.startup_latencies_s),
        "detection_jobs": stats.detection_jobs,
        "frames_per_detection": round(stats.frames / max(stats.detection_jobs, 1), 2),
        "mean_lag_frames": round(float(np.mean(lags)), 2),
        "tracks_confirmed": len(confirmed),
    }


def _baseline_speed(detector, video: Path, frames: int) -> dict:
    """Decode, sliced detection on the full frame (BGR conversion included), ByteTrack; timed per stage."""
    with VideoFileSource(video) as source:
        run = run_pipeline(source, detector, TrackerSpec("bytetrack"), max_frames=frames)
    stages = {"decode": run.decode_s, "detect": run.detect_s, "track": run.track_s}
    return {"fps": round(run.fps, 3), "frames": run.frames,
            "stage_ms": {k: round(1000 * v / run.frames, 1) for k, v in stages.items()}}  # fmt: skip


def _over_seeds(seeds, scenes: list[Path], score, *args) -> dict:
    """Mean MOTA / IDF1 over the scene's seeds, and each seed's.

    One seed is not enough to compare trackers: a small change that moves one point early in a clip can swap
    an identity hundreds of frames later, which moves one 300-frame scene's IDF1 by several hundredths.
    """
    per_seed = {str(seed): score(scene, *args) for seed, scene in zip(seeds, scenes)}
    means = {key: round(float(np.mean([m[key] for m in per_seed.values()])), 4) for key in ("mota", "idf1")}
    return {**means, "per_seed": per_seed}


def _wildlive_accuracy(scene: Path, config: PipelineConfig, detector=None) -> dict:
    """MOTA / IDF1 of WildLive on ``scene``: with ``detector`` (a real model), or the sim-gt detector."""
    pipeline = TrackingPipeline(detector or sim_gt_detector(scene), TrackerConfig(), config)
    with VideoFileSource(scene / "video.mp4") as source:
        run = pipeline.track(source, TrackingRun(keep_rows=True))
    return _scores(scene, run.rows)


def _baseline_accuracy(scene: Path) -> dict:
    with VideoFileSource(scene / "video.mp4") as source:
        return _scores(scene, run_pipeline(source, sim_gt_detector(scene), TrackerSpec("bytetrack")).rows)


def _scores(scene: Path, rows: np.ndarray) -> dict:
    metrics = evaluate_arrays(read_mot(scene / "gt" / "gt.txt"), rows)
    return {"mota": round(float(metrics.mota), 4), "idf1": round(float(metrics.idf1), 4)}


def _headline(runs: dict) -> dict:
    out = {}
    for res in ("4k", "hd"):
        out[f"fps_{res}"] = runs[f"wildlive_default_{res}"]["fps"]
        out[f"fps_with_startup_{res}"] = runs[f"wildlive_default_{res}"]["fps_with_startup"]
        out[f"decode_fps_{res}"] = runs[f"decode_{res}"]["fps_gray"]
        out[f"baseline_fps_{res}"] = runs[f"baseline_{res}"]["fps"]
        out[f"speedup_{res}"] = round(out[f"fps_{res}"] / max(out[f"baseline_fps_{res}"], 1e-9), 1)
        out[f"speedup_with_startup_{res}"] = round(
            out[f"fps_with_startup_{res}"] / max(out[f"baseline_fps_{res}"], 1e-9), 1
        )
        out[f"baseline_onnxruntime_{res}"] = runs[f"baseline_{res}"]["onnxruntime"]
        out[f"decode_share_{res}"] = round(out[f"fps_{res}"] / max(out[f"decode_fps_{res}"], 1e-9), 3)
        # What the speedup target asks of the pipeline on this machine: decoding alone sets a ceiling on it.
        out[f"fps_needed_for_speedup_{res}"] = round(TARGETS["speedup_4k"] * out[f"baseline_fps_{res}"], 2)
        out[f"decode_share_needed_for_speedup_{res}"] = round(
            out[f"fps_needed_for_speedup_{res}"] / max(out[f"decode_fps_{res}"], 1e-9), 3
        )
        out[f"mota_{res}"] = runs[f"accuracy_default_{res}"]["mota"]
        out[f"idf1_{res}"] = runs[f"accuracy_default_{res}"]["idf1"]
        out[f"sync_mota_{res}"] = runs[f"accuracy_sync_{res}"]["mota"]
        out[f"sync_idf1_{res}"] = runs[f"accuracy_sync_{res}"]["idf1"]
        out[f"late_mota_{res}"] = runs[f"accuracy_late_{res}"]["mota"]
        out[f"late_idf1_{res}"] = runs[f"accuracy_late_{res}"]["idf1"]
        out[f"baseline_mota_{res}"] = runs[f"accuracy_baseline_{res}"]["mota"]
        out[f"baseline_idf1_{res}"] = runs[f"accuracy_baseline_{res}"]["idf1"]
        out[f"latency_p50_ms_{res}"] = runs[f"wildlive_default_{res}"]["latency_p50_ms"]
        out[f"latency_p99_ms_{res}"] = runs[f"wildlive_default_{res}"]["latency_p99_ms"]
    return out


def _targets(r: dict) -> dict:
    met = {
        "fps_4k": r["fps_4k"] >= TARGETS["fps_4k"],
        "decode_share_4k": r["decode_share_4k"] >= TARGETS["decode_share_4k"],
        "fps_hd": r["fps_hd"] >= TARGETS["fps_hd"],
        "speedup_4k": r["speedup_4k"] >= TARGETS["speedup_4k"],
        "accuracy_vs_baseline_4k": r["mota_4k"] >= r["baseline_mota_4k"] and r["idf1_4k"] >= r["baseline_idf1_4k"],
        "accuracy_vs_sync_4k": abs(r["mota_4k"] - r["sync_mota_4k"]) <= 0.01
        and abs(r["idf1_4k"] - r["sync_idf1_4k"]) <= 0.01,
        "rss_peak_mb": r["rss_peak_mb"] < TARGETS["rss_peak_mb"],
        "latency_p99_ms_hd": r["latency_p99_ms_hd"] < TARGETS["latency_p99_ms_hd"],
    }
    return {k: bool(v) for k, v in met.items()}


def _markdown(r: dict) -> str:
    runs = r["runs"]
    lines = [
        f"## Pipeline benchmark ({r['model']}, real clip {r['frames_real']} frames; accuracy: sim-gt on synthetic "
        f"herd_crossing, {r['frames_synthetic']} frames, mean of seeds {r['scene_seeds']})",
        "",
        f"All figures from one process; speed runs interleaved over {r['rounds']} rounds, each keeping its fastest "
        "(per-round fps in the JSON), because other work on the machine comes and goes.",
        "",
        "| figure | 4K | HD | target | met |",
        "|---|---|---|---|---|",
    ]
    t = r["targets"]

    def row(name, key, target="", met=""):
        lines.append(f"| {name} | {r.get(key + '_4k', '')} | {r.get(key + '_hd', '')} | {target} | {met} |")

    row("decode-only fps (Y plane)", "decode_fps")
    row("WildLive end-to-end fps, steady state (real model, threaded)", "fps", "4K >= 15, HD >= 30",
        f"4K {_yes(t['fps_4k'])}, HD {_yes(t['fps_hd'])}")  # fmt: skip
    row("WildLive end-to-end fps, first full scan included", "fps_with_startup")
    row("WildLive / decode-only", "decode_share", "4K >= 0.6", _yes(t["decode_share_4k"]))
    row("baseline fps (SAHI sliced + ByteTrack, real model)", "baseline_fps")
    row("speedup WildLive / baseline", "speedup", "4K >= 20", _yes(t["speedup_4k"]))
    row("speedup, first full scan included", "speedup_with_startup")
    row("fps the 20x speedup needs", "fps_needed_for_speedup")
    row("... as a share of decode-only fps (decoding alone leaves the rest)", "decode_share_needed_for_speedup")
    row("MOTA WildLive threaded (sim-gt, the default pipeline)", "mota", ">= baseline, sync +- 0.01",
        f"{_yes(t['accuracy_vs_baseline_4k'])} / {_yes(t['accuracy_vs_sync_4k'])}")  # fmt: skip
    row("IDF1 WildLive threaded (sim-gt)", "idf1")
    row("MOTA WildLive synchronous (sim-gt)", "sync_mota")
    row("IDF1 WildLive synchronous (sim-gt)", "sync_idf1")
    row("MOTA threaded, each job applied 1 frame late (sim-gt)", "late_mota")
    row("IDF1 threaded, each job applied 1 frame late (sim-gt)", "late_idf1")
    row("MOTA baseline (sim-gt)", "baseline_mota")
    row("IDF1 baseline (sim-gt)", "baseline_idf1")
    row("latency p50 ms (decoded -> tracks, steady state)", "latency_p50_ms")
    row("latency p99 ms", "latency_p99_ms", "HD < 100", _yes(t["latency_p99_ms_hd"]))
    lines.append(
        f"| start-up ms (frames waiting for the frame-1 full scan) | {runs['wildlive_default_4k']['startup_ms']} | "
        f"{runs['wildlive_default_hd']['startup_ms']} | | |"
    )
    lines.append(f"| peak RSS MB (whole process) | {r['rss_peak_mb']} | | < 2048 | {_yes(t['rss_peak_mb'])} |")
    lines += ["", "### WildLive modes on the real clip (real model)", "",
              "| run | fps | frames/detection | mean lag | latency p50/p99 ms | " + " | ".join(
                  f"{s} ms" for s in runs["wildlive_default_4k"]["stage_ms"]) + " |",
              "|---" * (5 + len(runs["wildlive_default_4k"]["stage_ms"])) + "|"]  # fmt: skip
    for res in ("4k", "hd"):
        for mode in _modes():
            run = runs[f"wildlive_{mode}_{res}"]
            stages = " | ".join(f"{v}" for v in run["stage_ms"].values())
            lines.append(f"| {mode} {res} | {run['fps']} | {run['frames_per_detection']} | {run['mean_lag_frames']} | "
                         f"{run['latency_p50_ms']}/{run['latency_p99_ms']} | {stages} |")  # fmt: skip
    lines += ["", "Stage ms are per frame, summed per thread (decode and detect run beside tracking when threaded).",
              "", f"### Accuracy on the synthetic scene (sim-gt detector, IoU 0.5, mean of seeds {r['scene_seeds']})", "",
              "| run | 4K MOTA | 4K IDF1 | HD MOTA | HD IDF1 |", "|---|---|---|---|---|"]  # fmt: skip
    for name in ("sync", "default", "late", "free1", "every2", "baseline"):
        a4, ah = runs[f"accuracy_{name}_4k"], runs[f"accuracy_{name}_hd"]
        lines.append(f"| {name} | {a4['mota']} | {a4['idf1']} | {ah['mota']} | {ah['idf1']} |")
    lines += [
        "",
        f"### Accuracy on {REAL_LOOK_SCENARIO.stem} (real appearance, {r['frames_synthetic']} frames, scenario "
        f"seed): sim-gt beside the real model ({r['model']}), IoU 0.5",
        "",
        "| run | detector | 4K MOTA | 4K IDF1 | HD MOTA | HD IDF1 |",
        "|---|---|---|---|---|---|",
    ]
    for name in REAL_LOOK_RUNS:
        for detector, label in (("simgt", "sim-gt"), ("model", r["model"])):
            a4, ah = runs[f"oblique_{detector}_{name}_4k"], runs[f"oblique_{detector}_{name}_hd"]
            lines.append(f"| {name} | {label} | {a4['mota']} | {a4['idf1']} | {ah['mota']} | {ah['idf1']} |")
    for res in ("4k", "hd"):
        b = runs[f"baseline_{res}"]
        lines.append(f"\nBaseline {res}: {b['frames']} frames, stage ms {b['stage_ms']}, "
                     f"onnxruntime {b['onnxruntime']} (the faster of intra-op {r['baseline_threads']} threads "
                     "and 2 concurrent single-thread runs).")  # fmt: skip
    return "\n".join(lines)


def _yes(flag: bool) -> str:
    return "yes" if flag else "no"


def _cpus() -> int:
    import os

    return len(os.sched_getaffinity(0))


def _say(message: str) -> None:
    sys.stderr.write(f"[bench_pipeline] {message}\n")
    sys.stderr.flush()


def _parse(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "--quick",
        action="store_true",
        help="fewer frames (100 real, 100 synthetic in 2 seeds, 6 baseline) and 2 rounds; inputs made once in --cache",
    )
    parser.add_argument("--frames", type=int, help="frames of the real ping-pong clip (default 300)")
    parser.add_argument("--scene-frames", type=int, help="frames of each synthetic scene (default 150; quick 100)")
    parser.add_argument(
        "--seeds",
        type=_seeds,
        help="comma-separated seeds of the synthetic scene, accuracy averaged over them "
        "(default 11,21,31,41; quick 11,21)",
    )
    parser.add_argument("--baseline-frames", type=int, help="frames the baseline is timed on (default 20)")
    parser.add_argument("--rounds", type=int, help="interleaved rounds of the speed runs, fastest kept (default 3)")
    parser.add_argument(
        "--baseline-threads", type=int, default=2, help="onnxruntime threads for the baseline (default 2)"
    )
    parser.add_argument("--model", type=Path, default=DEFAULT_MODEL, help="ONNX model (default: detector.model)")
    parser.add_argument("--cache", default=str(REPO / "runs" / "bench_pipeline"), help="where inputs are made once")
    parser.add_argument("--json", help="write the results here as JSON")
    args = parser.parse_args(argv)
    if not args.model.is_file():
        parser.error(f"--model {args.model}: no such file")
    return args


def _seeds(text: str) -> tuple[int, ...]:
    try:
        seeds = tuple(int(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None
    if not seeds or len(set(seeds)) != len(seeds):
        raise argparse.ArgumentTypeError(f"expected distinct seeds, got {text!r}")
    return seeds


if __name__ == "__main__":
    raise SystemExit(main())
