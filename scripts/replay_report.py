"""The four kinds of replay, measured: frames, fps, geotag error, per-animal spread, commands.

Renders the scenes it needs into --work (a scratch folder), replays each through
``wildlive replay`` and prints a table; ``--json`` writes the figures too.

    .venv/bin/python scripts/replay_report.py --work runs/replay-report --json replay_report.json
"""

from __future__ import annotations

import argparse
import collections
import csv
import json
import shutil
import time
from pathlib import Path

import numpy as np
import pymap3d

from autonomy.cli import main

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
MODEL = SHARED / "models" / "yolox-nano-416.onnx"  # detector.model's default
DJI_SPEC = "synthetic:lat=0.02,lon=36.95,alt=60,heading=0,pitch=-45,hfov=73.7"
VTOL_CAMERA = {"hfov_deg": 40.0, "mount": "fixed", "mount_pitch_deg": -70.0, "mount_yaw_deg": 115.0}


def replay(name: str, out: Path, source: Path, telemetry: str, *extra: str) -> dict:
    folder = out / name
    shutil.rmtree(folder, ignore_errors=True)
    started = time.perf_counter()
    code = main(["replay", str(source), "--telemetry", telemetry, "--out", str(folder), "--sync", *extra])
    wall_s = time.perf_counter() - started
    if code != 0:
        raise SystemExit(f"{name}: wildlive replay exited {code}")
    summary = json.loads((folder / "summary.json").read_text())
    commands = [json.loads(line) for line in (folder / "commands.jsonl").read_text().splitlines()]
    kinds = collections.Counter(c["kind"] for c in commands)
    setpoints = [c for c in commands if c["kind"] == "setpoint"]
    row = {
        "replay": name,
        "frames": summary["frames"],
        "frames_processed": summary["frames_processed"],
        "recorded_fps": round(summary["frames"] / max(summary["duration_s"], 1e-9), 2),
        "replay_fps": round(summary["frames"] / wall_s, 2),
        "geotags": summary["geotags"],
        "geotag_error_rel_median": summary.get("geotag_error_rel_median"),
        "geotag_error_rel_p90": summary.get("geotag_error_rel_p90"),
        "commands": len(commands),
        "setpoints": kinds["setpoint"],
        "gimbal": kinds["gimbal"],
        "mode": kinds["mode"],
        "setpoints_governed": sum(c["action"] != "pass" for c in setpoints),
    }
    if "vehicle_commands_received" in summary:
        row["vehicle_commands_received"] = summary["vehicle_commands_received"]
    row["spread_m"] = geotag_spread(folder)
    return row


def geotag_spread(folder: Path) -> dict[int, float]:
    """Each track's largest geotag distance from its median position (metres)."""
    points = collections.defaultdict(list)
    with (folder / "tracks_geo.csv").open() as handle:
        for row in csv.DictReader(handle):
            points[int(row["track_id"])].append((float(row["lat"]), float(row["lon"])))
    spread = {}
    for track, values in points.items():
        values = np.array(values)
        lat, lon = np.median(values, axis=0)
        east, north, _ = pymap3d.geodetic2enu(values[:, 0], values[:, 1], 0.0, lat, lon, 0.0)
        spread[track] = round(float(np.max(np.hypot(east, north))), 2)
    return spread


def render(scenario: str, out: Path, *extra: str) -> Path:
    if not (out / "telemetry.jsonl").is_file():
        if main(["sim", "render", scenario, "--out", str(out), *extra]) != 0:
            raise SystemExit(f"rendering {scenario} failed")
    return out


def main_report() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--work", type=Path, default=REPO / "runs" / "replay-report", help="scratch folder")
    parser.add_argument("--json", type=Path, help="write the figures here")
    args = parser.parse_args()
    for path in (MODEL, SHARED / "data" / "wildlive-dji0117" / "frames", SHARED / "telemetry" / "vtol.tlog"):
        if not path.exists():
            raise SystemExit(f"{path} is absent: the report needs ../shared")
    work = args.work
    work.mkdir(parents=True, exist_ok=True)
    oblique = render("oblique_herd", work / "scene-oblique", "--resolution", "hd", "--frames", "20")
    vtol = render("vtol-log", work / "scene-vtol")
    config = work / "vtol.json"
    config.write_text(json.dumps({"camera": VTOL_CAMERA}))
    video = oblique / "video.mp4"
    rows = [
        replay("1 oblique_herd, sim-gt", work, video, str(oblique), "--model", f"sim-gt:{oblique}"),
        replay("1 oblique_herd, yolox", work, video, str(oblique), "--model", str(MODEL)),
        replay(
            "2 real 4K, synthetic",
            work,
            SHARED / "data" / "wildlive-dji0117" / "frames",
            DJI_SPEC,
            "--model",
            str(MODEL),
        ),
        replay(
            "3 vtol.tlog, offset 56",
            work,
            vtol / "video.mp4",
            str(SHARED / "telemetry" / "vtol.tlog"),
            "--model",
            f"sim-gt:{vtol}",
            "--config",
            str(config),
            "--offset",
            "56",
            "--truth",
            str(vtol),
        ),
        replay(
            "3 vtol.tlog, offset 59",
            work,
            vtol / "video.mp4",
            str(SHARED / "telemetry" / "vtol.tlog"),
            "--model",
            f"sim-gt:{vtol}",
            "--config",
            str(config),
            "--offset",
            "59",
            "--truth",
            str(vtol),
        ),
        replay(
            "4 oblique_herd, --vehicle sim",
            work,
            video,
            str(oblique),
            "--model",
            f"sim-gt:{oblique}",
            "--vehicle",
            "sim",
        ),
    ]
    keys = (
        "frames",
        "frames_processed",
        "recorded_fps",
        "replay_fps",
        "geotags",
        "geotag_error_rel_median",
        "geotag_error_rel_p90",
        "commands",
        "setpoints",
        "setpoints_governed",
        "gimbal",
        "mode",
    )
    print("| replay | " + " | ".join(keys) + " |")
    print("|---" * (len(keys) + 1) + "|")
    for row in rows:
        print(f"| {row['replay']} | " + " | ".join(json.dumps(row[k]) for k in keys) + " |")
    for row in rows:
        spread = row["spread_m"]
        print(f"{row['replay']}: geotag spread per track (m): max {max(spread.values(), default=None)}, {spread}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main_report()
