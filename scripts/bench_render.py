"""Benchmark the synthetic world renderer at 4K and HD.

For each scenario and resolution it measures two things on the same frames:
``render`` (World.render alone: ground, shadows, sprites, ground truth) and
``pipeline`` (``render_sequence``: rendering plus H.264 encoding, mask PNGs and
the ground-truth files). Prints a markdown table; ``--json FILE`` writes the
numbers too.

    .venv/bin/python scripts/bench_render.py --frames 30
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

from sim.scenario import load_scenario
from sim.world import World, sample_trajectory
from sim.world.recording import render_sequence, resolve_scenario

SCENARIOS = ("herd_crossing", "mixed_species", "approach", "orbit")


def bench_render(scenario, frames: int) -> float:
    """Seconds per frame of World.render alone (the texture build is excluded)."""
    world = World.from_scenario(scenario)
    camera = scenario.camera
    world.render(sample_trajectory(scenario.trajectory, 0.0).pose, camera)  # builds the textures
    elapsed = 0.0
    for index in range(frames):
        pose = sample_trajectory(scenario.trajectory, index / camera.fps).pose
        start = time.perf_counter()
        world.render(pose, camera)
        elapsed += time.perf_counter() - start
        world.step(1.0 / camera.fps)
    return elapsed / frames


def bench_pipeline(scenario, out: Path) -> tuple[float, int]:
    """Seconds per frame of the whole render_sequence (texture build included) and GT rows written."""
    summary = render_sequence(scenario, out, progress=None)
    return summary.seconds / summary.frames, summary.gt_rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=30, help="frames per scenario and resolution")
    parser.add_argument("--resolutions", nargs="+", default=["hd", "4k"], choices=["hd", "4k"])
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), choices=SCENARIOS)
    parser.add_argument("--keep", type=Path, help="keep the rendered outputs under this folder")
    parser.add_argument("--json", type=Path, metavar="FILE", help="also write the results as JSON")
    args = parser.parse_args()

    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        root = args.keep or Path(scratch)
        for resolution in args.resolutions:
            for name in args.scenarios:
                scenario = resolve_scenario(load_scenario(name), resolution, args.frames)
                render_s = bench_render(scenario, args.frames)
                pipeline_s, gt_rows = bench_pipeline(scenario, root / f"{name}-{resolution}")
                rows.append(
                    {
                        "scenario": name,
                        "resolution": resolution,
                        "width": scenario.camera.width,
                        "height": scenario.camera.height,
                        "frames": args.frames,
                        "render_ms_per_frame": round(render_s * 1000, 1),
                        "render_fps": round(1 / render_s, 2),
                        "pipeline_ms_per_frame": round(pipeline_s * 1000, 1),
                        "pipeline_fps": round(1 / pipeline_s, 2),
                        "gt_rows": gt_rows,
                    }
                )
                print(
                    f"{name} {resolution}: {rows[-1]['render_ms_per_frame']} ms render, "
                    f"{rows[-1]['pipeline_ms_per_frame']} ms pipeline",
                    file=sys.stderr,
                )

    print(
        f"Render benchmark ({args.frames} frames each; {os.cpu_count()} CPUs, {platform.processor() or platform.machine()})\n"
    )
    print("| scenario | resolution | render ms/frame | render fps | pipeline ms/frame | pipeline fps | GT boxes |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for r in rows:
        print(
            f"| {r['scenario']} | {r['width']}x{r['height']} | {r['render_ms_per_frame']} | {r['render_fps']} | "
            f"{r['pipeline_ms_per_frame']} | {r['pipeline_fps']} | {r['gt_rows']} |"
        )
    if args.json:
        args.json.write_text(
            json.dumps({"frames": args.frames, "cpus": os.cpu_count(), "results": rows}, indent=2) + "\n"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
