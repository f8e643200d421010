"""``wildlive report``: the post-flight report of a short closed-loop demo run.

The run folder is a real shortened demo (session fixture ``short_demo_run``): simulated PX4 through real MAVSDK,
the world rendered live, the full app. The map is checked against the simulator's own record of where the
vehicle was (``world/vehicle.jsonl``), which the app never reads.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from dataclasses import replace
from pathlib import Path

import av
import cv2
import numpy as np
import pytest
from matplotlib.colors import to_rgb

from autonomy.cli import main
from autonomy.mission.machine import MissionPhase
from autonomy.report import read_run
from autonomy.report.figures import PHASE_COLOURS, pyplot
from autonomy.report.plan_map import draw_map, to_pixels
from autonomy.report.time_plots import PANELS

CHROMIUM = next((p for p in (shutil.which("chromium"), shutil.which("chromium-browser")) if p), None)


@pytest.fixture(scope="module")
def report(short_demo_run, tmp_path_factory) -> Path:
    """A copy of the run folder with the report written into it by the command line."""
    folder = tmp_path_factory.mktemp("report") / "run"
    shutil.copytree(short_demo_run[0], folder)
    assert main(["report", str(folder)]) == 0
    return folder


def test_the_report_holds_every_section(report):
    folder = report
    page = (folder / "report.html").read_text()
    for heading in ("Summary", "Map", *(title for title, _ in PANELS), "Confirmed animals"):
        assert f">{heading}</h2>" in page, heading
    images = re.findall(r'<img alt="[^"]*" src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert len(images) == 1 + len(PANELS), "the map and every time plot are embedded"
    assert 'src="http' not in page and 'src="file' not in page, "the page needs no other file"
    summary = json.loads((folder / "summary.json").read_text())
    assert f"<th>tracks_confirmed</th><td>{summary['tracks_confirmed']}</td>" in page
    record = read_run(folder)
    confirmed = sorted({int(i) for i in record.geotags.track_id[record.geotags.confident]})
    assert confirmed, "the short demo confirms animals"
    rows = re.findall(r'<tr><td class="n">(\d+)</td><td class="n">(\w+)</td>', page)
    assert [int(r[0]) for r in rows] == confirmed
    assert {r[1] for r in rows} <= {"zebra", "giraffe", "elephant"}
    assert (folder / "map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_map_draws_the_flown_path_where_the_vehicle_truly_was(report):
    record = read_run(report)
    assert _drawn_fraction(record) >= 0.95
    # The same check on a map whose flown path has north and east swapped: the check can fail.
    vehicle = record.vehicle
    swapped = replace(record, vehicle=replace(vehicle, north_m=vehicle.east_m, east_m=vehicle.north_m))
    assert _drawn_fraction(swapped) < 0.5


def _drawn_fraction(record) -> float:
    """Of the true airborne positions, the share with the flown path (a phase colour) within 3 px on the map."""
    fig = draw_map(record)
    ax = fig.axes[0]
    truth = record.truth_vehicle
    flown = (truth.time_s >= record.vehicle.time_s[0]) & (truth.time_s <= record.vehicle.time_s[-1])
    airborne = (truth.height_m > 5.0) & flown
    pixels = to_pixels(fig, ax, truth.east_m[airborne], truth.north_m[airborne])
    # Home's marker covers the first and last metres of the flight.
    home = to_pixels(fig, ax, np.zeros(1), np.zeros(1))[0]
    pixels = pixels[np.hypot(*(pixels - home).T) > 12.0]
    assert len(pixels) > 50, "the vehicle flew away from home"
    image = np.asarray(fig.canvas.buffer_rgba())[:, :, :3].astype(int)
    pyplot().close(fig)
    airborne_colours = {c for phase, c in PHASE_COLOURS.items() if phase != MissionPhase.PREFLIGHT.value}
    phase_rgb = np.array([np.round(255 * np.array(to_rgb(c))) for c in airborne_colours])
    drawn = 0
    for col, row in np.round(pixels).astype(int):
        patch = image[max(row - 3, 0) : row + 4, max(col - 3, 0) : col + 4].reshape(-1, 3)
        distance = np.abs(patch[:, None, :] - phase_rgb[None, :, :]).sum(axis=2)
        drawn += bool((distance < 40).any())
    return drawn / len(pixels)


def test_the_annotated_video_has_every_kept_frame(report):
    folder = report
    with av.open(str(folder / "video.mp4")) as kept, av.open(str(folder / "annotated.mp4")) as annotated:
        kept_frames = sum(1 for _ in kept.decode(video=0))
        frames = list(annotated.decode(video=0))
    assert len(frames) == kept_frames > 0
    assert frames[0].width <= 1920


@pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium is not installed (Debian package chromium)")
def test_the_report_opens_in_a_browser_with_its_images_loaded(report, tmp_path):
    folder = report
    page = (folder / "report.html").read_text()
    probe = tmp_path / "probe.html"
    probe.write_text(
        page.replace(
            "</body>",
            "<script>window.addEventListener('load', () => "
            "document.body.setAttribute('data-sizes', Array.from(document.images)"
            ".map(i => i.naturalWidth + 'x' + i.naturalHeight).join(',')));</script></body>",
        )
    )
    common = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--hide-scrollbars",
        "--virtual-time-budget=5000",
    ]
    dom = subprocess.run([*common, "--dump-dom", probe.as_uri()], capture_output=True, text=True, timeout=120)
    sizes = re.search(r'data-sizes="([^"]*)"', dom.stdout)
    assert sizes, dom.stderr[-2000:]
    pairs = [tuple(map(int, s.split("x"))) for s in sizes.group(1).split(",")]
    assert len(pairs) == 1 + len(PANELS) and all(w > 0 and h > 0 for w, h in pairs), pairs
    shot = tmp_path / "shot.png"
    subprocess.run(
        [*common, f"--screenshot={shot}", "--window-size=1200,2400", (folder / "report.html").as_uri()],
        capture_output=True,
        timeout=120,
    )
    image = cv2.imread(str(shot))
    assert image is not None and image.std() > 10, "the screenshot shows the page"
