"""Scenes that several autonomy test modules replay, rendered once per session."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from autonomy.cli import main
from tests.helpers import REPO, built_once


@pytest.fixture(scope="session")
def oblique_herd_scene(tmp_path_factory) -> Path:
    """20 HD frames of ``oblique_herd``: animals standing in real appearance (sprites where ../shared is absent).

    Replays write their outputs elsewhere, so the scene stays as rendered for every test that reads it.
    """

    def render(folder: Path) -> None:
        scenario = REPO / "configs" / "scenarios" / "oblique_herd.yaml"
        assert main(["sim", "render", str(scenario), "--out", str(folder), "--resolution", "hd", "--frames", "20"]) == 0

    return built_once(tmp_path_factory, "oblique_herd_scene", render)


@pytest.fixture(scope="session")
def short_demo_run(tmp_path_factory) -> tuple[Path, dict]:
    """One shortened closed-loop demo (fast climb, 12 s follow) with its video kept: (run folder, summary).

    The demo's own limits and the post-flight report are both checked on it, so it flies once per session
    (the summary as ClosedLoop.run returned it, kept beside the folder for the other workers).
    """
    from autonomy.cli.demo_cmd import ClosedLoop
    from tests.autonomy.test_app_closed_loop import FAST_CLIMB, fast_config, fast_profile

    def fly(folder: Path) -> None:
        loop = ClosedLoop(
            folder,
            profile=fast_profile(follow_s=12.0),
            config=fast_config(1920, 1080),
            vehicle_params=FAST_CLIMB,
            keep_video=True,
        )
        returned = loop.run(time_limit_s=120.0)
        folder.with_suffix(".returned.json").write_text(json.dumps(returned))

    out = built_once(tmp_path_factory, "short_demo", fly)
    return out, json.loads(out.with_suffix(".returned.json").read_text())
