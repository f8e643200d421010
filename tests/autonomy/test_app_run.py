"""`wildlive run`: the real service, on a video file with a real ONNX model, against the simulated PX4."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from autonomy.cli import main
from perception.frames import VideoWriter
from sim.vehicle import SimVehicle
from tests.autonomy.test_app_closed_loop import events
from tests.helpers import shared_file
from tests.sim.test_vehicle_mavsdk import free_udp_port


def write_clip(path, frames: int = 300, fps: float = 10.0) -> None:
    """A textured clip with a few moving blobs: something for the tracker to look at."""
    writer = VideoWriter(path, fps)
    yy, xx = np.mgrid[0:360, 0:640]
    base = (96 + 40 * np.sin(xx / 23.0) * np.cos(yy / 17.0)).astype(np.uint8)
    for i in range(frames):
        frame = np.dstack([base, base, base]).copy()
        for k in range(4):
            x, y = (50 + 120 * k + 2 * i) % 600, 80 + 50 * k
            frame[y:y + 20, x:x + 40] = (30, 30, 30)
        writer.write(frame)
    writer.close()


def test_run_needs_a_model(tmp_path, capsys):
    config = tmp_path / "onboard.yaml"
    config.write_text(yaml.safe_dump({"detector": {"model": ""}}))
    assert main(["run", "--config", str(config)]) == 2
    assert "no detector model" in capsys.readouterr().err


@pytest.mark.timeout(120)
def test_run_service_flies_and_sigint_stops_offboard_and_exits_0(tmp_path):
    model = shared_file("models/yolov8n-seg-320-fp32.onnx")
    clip = tmp_path / "flight.mp4"
    write_clip(clip)
    port = free_udp_port()
    config = tmp_path / "onboard.yaml"
    config.write_text(yaml.safe_dump({
        "camera": {"width": 640, "height": 360, "hfov_deg": 70.0, "fps": 10.0},
        "detector": {"model": str(model), "providers": ["CPUExecutionProvider"]},
        "app": {"source": str(clip), "mavlink_url": f"udpin://127.0.0.1:{port}", "auto_arm": True,
                "profile": "configs/missions/follow_herd.yaml", "command_timeout_s": 2.0},
    }))
    out = tmp_path / "run"
    vehicle = SimVehicle(flavour="px4", target=f"udp://127.0.0.1:{port}", gimbal=True).start()
    process = subprocess.Popen(
        [sys.executable, "-c", "from autonomy.cli import main; raise SystemExit(main())",
         "run", "--config", str(config), "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    try:
        deadline = time.monotonic() + 60.0
        while not (vehicle.truth().mode == "OFFBOARD" and vehicle.truth().alt_agl > 3.0):
            assert process.poll() is None, process.stdout.read()
            assert time.monotonic() < deadline, "the service never flew offboard"
            time.sleep(0.1)
        process.send_signal(signal.SIGINT)
        output, _ = process.communicate(timeout=30.0)
        assert process.returncode == 0, output
        assert vehicle.truth().mode == "HOLD"
        texts = [a.text for a in vehicle.controller.announcements]
        assert not any("Offboard lost" in text for text in texts), texts
    finally:
        if process.poll() is None:
            process.kill()
        vehicle.stop()
    shutdown = [e for e in events(out) if e["kind"] == "shutdown"]
    assert shutdown and shutdown[0]["reason"] == "signal SIGINT" and shutdown[0]["offboard_stopped"]
    assert json.loads((out / "tracks.geojson").read_text())["type"] == "FeatureCollection"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["frames_processed"] > 0 and summary["model"] == str(model)
    log_lines = (out / "log.jsonl").read_text().splitlines()
    assert log_lines and all(json.loads(line)["level"] for line in log_lines)
