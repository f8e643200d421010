"""`wildlive run`: the real service, on a video file with a real ONNX model, against the simulated PX4."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from autonomy.cli import main
from autonomy.cli.errors import ExitCode
from perception.frames import VideoWriter
from sim.vehicle import SimVehicle
from tests.autonomy.fault_harness import first_event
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
            frame[y : y + 20, x : x + 40] = (30, 30, 30)
        writer.write(frame)
    writer.close()


def test_run_needs_a_model(tmp_path, capsys):
    config = tmp_path / "onboard.yaml"
    config.write_text(yaml.safe_dump({"detector": {"model": ""}}))
    assert main(["run", "--config", str(config)]) == 2
    assert "no detector model" in capsys.readouterr().err


def onboard_config(folder: Path, port: int, model: Path | str | None = None, **sections: dict) -> Path:
    """An onboard.yaml for ``wildlive run`` on a generated clip against the simulated PX4 on ``port``."""
    clip = folder / "flight.mp4"
    if not clip.exists():
        write_clip(clip)
    settings = {
        "camera": {"width": 640, "height": 360, "hfov_deg": 70.0, "fps": 10.0},
        "detector": {
            "model": str(model or shared_file("models/yolov8n-seg-320-fp32.onnx")),
            "providers": ["CPUExecutionProvider"],
        },
        "app": {
            "source": str(clip),
            "mavlink_url": f"udpin://127.0.0.1:{port}",
            "auto_arm": True,
            "profile": "configs/missions/follow_herd.yaml",
            "command_timeout_s": 2.0,
            "run_dir": str(folder / "runs"),
        },
        "preflight": {"connect_timeout_s": 5.0, "telemetry_timeout_s": 3.0},
    }
    for name, values in sections.items():
        settings.setdefault(name, {}).update(values)
    path = folder / "onboard.yaml"
    path.write_text(yaml.safe_dump(settings))
    return path


def start_run(config: Path, out: Path, *flags: str) -> subprocess.Popen:
    return subprocess.Popen(
        [
            sys.executable,
            "-c",
            "from autonomy.cli import main; raise SystemExit(main())",
            "run",
            "--config",
            str(config),
            "--out",
            str(out),
            *flags,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def wait_offboard(process: subprocess.Popen, vehicle: SimVehicle, agl_m: float = 3.0, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not (vehicle.truth().mode == "OFFBOARD" and vehicle.truth().alt_agl > agl_m):
        assert process.poll() is None, process.stdout.read()
        assert time.monotonic() < deadline, "the service never flew offboard"
        time.sleep(0.1)


@pytest.mark.timeout(120)
def test_run_service_flies_and_sigint_stops_offboard_and_exits_0(tmp_path):
    model = shared_file("models/yolov8n-seg-320-fp32.onnx")
    port = free_udp_port()
    config = onboard_config(tmp_path, port, model)
    out = tmp_path / "run"
    vehicle = SimVehicle(flavour="px4", target=f"udp://127.0.0.1:{port}", gimbal=True).start()
    process = start_run(config, out)
    try:
        wait_offboard(process, vehicle)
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
    assert first_event(out, "preflight_forced") is None


@pytest.mark.timeout(60)
def test_run_refuses_to_arm_when_preflight_fails(tmp_path, capsys):
    port = free_udp_port()
    config = onboard_config(tmp_path, port, model=tmp_path / "missing.onnx")
    vehicle = SimVehicle(flavour="px4", target=f"udp://127.0.0.1:{port}", gimbal=True, speedup=2.0).start()
    try:
        code = main(["run", "--config", str(config), "--out", str(tmp_path / "run")])
        time.sleep(0.5)  # an arm command, had one been sent, would have landed by now
        truth = vehicle.truth()
    finally:
        vehicle.stop()
    err = capsys.readouterr().err
    assert code == ExitCode.CHECK_FAILED
    assert "preflight failed: model; fix it or pass --force" in err
    assert re.search(r"^model\s+FAIL\s+cannot load the model", err, re.MULTILINE), err
    assert re.search(r"^heartbeat\s+PASS", err, re.MULTILINE), "the rest of the table is printed too"
    assert not truth.armed and truth.mode != "OFFBOARD"
    assert first_event(tmp_path / "run", "mode_change") is None, "the app started although preflight failed"


@pytest.mark.timeout(120)
def test_forced_run_flies_and_records_the_failed_checks(tmp_path):
    port = free_udp_port()
    # no disk holds 10 GB/s for a day: the disk check FAILs, everything else passes
    config = onboard_config(tmp_path, port, preflight={"planned_mission_s": 86400.0, "output_mb_per_s": 10000.0})
    out = tmp_path / "run"
    vehicle = SimVehicle(flavour="px4", target=f"udp://127.0.0.1:{port}", gimbal=True, speedup=2.0).start()
    process = start_run(config, out, "--force")
    try:
        wait_offboard(process, vehicle, agl_m=1.0)
        process.send_signal(signal.SIGINT)
        output, _ = process.communicate(timeout=30.0)
    finally:
        if process.poll() is None:
            process.kill()
        vehicle.stop()
    assert process.returncode == 0, output
    assert re.search(r"^disk\s+FAIL\s+too little disk", output, re.MULTILINE), output
    assert "--force was given, arming anyway (disk: too little disk" in output
    forced = first_event(out, "preflight_forced")
    assert forced is not None and forced["checks"] == ["disk"]
    assert forced["reasons"]["disk"].startswith("too little disk")
    started = first_event(out, "mode_change", to="started")
    assert started is not None and forced["time_s"] >= started["time_s"]
    warnings = [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines()]
    assert any(r["level"] == "WARNING" and "--force" in r["message"] for r in warnings)
