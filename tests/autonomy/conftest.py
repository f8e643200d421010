"""Scenes that several autonomy test modules replay, rendered once per session."""

from __future__ import annotations

from pathlib import Path

import pytest

from autonomy.cli import main
from tests.helpers import REPO


@pytest.fixture(scope="session")
def oblique_herd_scene(tmp_path_factory) -> Path:
    """20 HD frames of ``oblique_herd``: animals standing in real appearance (sprites where ../shared is absent).

    Replays write their outputs elsewhere, so the scene stays as rendered for every test that reads it.
    """
    out = tmp_path_factory.mktemp("oblique_herd") / "scene"
    assert (
        main(
            [
                "sim",
                "render",
                str(REPO / "configs" / "scenarios" / "oblique_herd.yaml"),
                "--out",
                str(out),
                "--resolution",
                "hd",
                "--frames",
                "20",
            ]
        )
        == 0
    )
    return out


@pytest.fixture(scope="session")
def short_demo_run(tmp_path_factory) -> tuple[Path, dict]:
    """One shortened closed-loop demo (fast climb, 12 s follow) with its video kept: (run folder, summary).

    The demo's own limits and the post-flight report are both checked on it, so it flies once per session.
    """
    from autonomy.cli.demo_cmd import ClosedLoop
    from tests.autonomy.test_app_closed_loop import FAST_CLIMB, fast_config, fast_profile

    out = tmp_path_factory.mktemp("short_demo")
    loop = ClosedLoop(
        out,
        profile=fast_profile(follow_s=12.0),
        config=fast_config(1920, 1080),
        vehicle_params=FAST_CLIMB,
        keep_video=True,
    )
    return out, loop.run(time_limit_s=120.0)
