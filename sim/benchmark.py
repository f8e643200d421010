"""Synthetic scenes for the tracker benchmark: rendered once per (scenario, resolution, frames, seed), then reused.

A scene is rendered into ``CACHE/NAME-RES-NNNf-seedS/`` and marked complete
only after the renderer returns, so an interrupted render is redone rather than
reused. A cached scene is reused only if its recorded ``scenario.yaml`` equals
the resolved scenario, so an edited scenario file is rendered again.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path
from typing import TextIO

from sim.gt_detector import SceneTruth, SimGtConfig, SimGtDetector
from sim.scenario import load_scenario
from sim.world.recording import render_sequence, resolve_scenario

COMPLETE_MARKER = ".complete"


def cached_scene(
    scenario_path: Path | str,
    resolution: str,
    frames: int,
    cache_dir: Path | str,
    seed: int | None = None,
    progress: TextIO | None = sys.stderr,
) -> Path:
    """The folder of ``scenario_path`` rendered at ``resolution`` for ``frames`` frames; renders it if needed.

    ``seed`` defaults to the scenario file's own seed, so the scene is the same on every run.
    """
    scenario = resolve_scenario(load_scenario(scenario_path), resolution, frames, seed)
    folder = Path(cache_dir) / f"{scenario.name}-{resolution}-{frames}f-seed{scenario.seed}"
    recorded = folder / "scenario.yaml"
    if (folder / COMPLETE_MARKER).is_file() and recorded.is_file() and recorded.read_text() == scenario.to_yaml():
        return folder
    if folder.exists():
        shutil.rmtree(folder)
    if progress is not None:
        progress.write(
            f"rendering {scenario.name} at {resolution}, {frames} frames, seed {scenario.seed} into {folder}\n"
        )
    render_sequence(scenario, folder, "video")
    (folder / COMPLETE_MARKER).write_text("")
    return folder


def sim_gt_detector(scene_dir: Path | str, config: SimGtConfig | None = None) -> SimGtDetector:
    """The simulated detector for a rendered scene; default noise: 10% misses, 2% false positives, 3 px jitter."""
    return SimGtDetector(SceneTruth(scene_dir), config or SimGtConfig())
