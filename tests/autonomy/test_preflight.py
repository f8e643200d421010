"""``wildlive preflight`` against the simulated vehicle: passes when ready, fails each broken thing with its reason."""

from __future__ import annotations

import json
import os
import socket
import time

import pytest
import yaml

from autonomy.cli import main
from autonomy.preflight import CheckStatus, arming_allowed
from autonomy.config import AppConfig
from autonomy.preflight.local import check_camera, check_clock, check_model
from autonomy.preflight.runner import run_preflight
from autonomy.security import write_signing_key
from sim.vehicle import SimVehicle
from tests.helpers import REPO, shared_file

FAST = {"connect_timeout_s": 5.0, "telemetry_timeout_s": 3.0}


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def write_config(folder, port: int, preflight: dict | None = None, **sections) -> str:
    settings = {
        "detector": {"model": str(shared_file("models/yolov8n-seg-320-fp32.onnx")), "slice_size": 640},
        "app": {
            "source": str(shared_file("data/wildlive-dji0117/frames")),
            "mavlink_url": f"udpin://127.0.0.1:{port}",
            "profile": str(REPO / "configs" / "missions" / "follow_herd.yaml"),
            "run_dir": str(folder / "runs"),
        },
        "preflight": {**FAST, **(preflight or {})},
    }
    for name, values in sections.items():
        settings.setdefault(name, {}).update(values)
    path = folder / "onboard.yaml"
    path.write_text(yaml.safe_dump(settings))
    return str(path)


@pytest.fixture
def vehicle_port():
    port = free_udp_port()
    vehicle = SimVehicle(target=f"udp://127.0.0.1:{port}", gimbal=True, speedup=2.0).start()
    yield port, vehicle
    vehicle.stop()


def statuses(report) -> dict[str, CheckStatus]:
    return {r.name: r.status for r in report.results}


def test_ready_vehicle_passes_every_check(tmp_path, vehicle_port):
    port, _ = vehicle_port
    report = run_preflight(write_config(tmp_path, port))
    assert report.ok, report.table()
    found = statuses(report)
    assert list(found) == [
        "config",
        "signing",
        "model",
        "camera",
        "frame_size",
        "disk",
        "heartbeat",
        "gps",
        "home",
        "battery",
        "gimbal",
        "rtl",
        "plan",
        "clock",
    ]
    assert all(found[name] is CheckStatus.PASS for name in found if name != "signing"), report.table()
    assert found["signing"] is CheckStatus.WARN  # off in this configuration, and the table says so
    assert "CPUExecutionProvider" in report.result("model").reason
    assert "3840x2160" in report.result("camera").reason
    assert "3D" in report.result("gps").reason and "16 satellites" in report.result("gps").reason
    assert "0.020000, 36.900000" in report.result("home").reason
    assert "from GPS time" in report.result("clock").reason


def test_broken_model_path_fails_the_model_check(tmp_path, vehicle_port):
    port, _ = vehicle_port
    missing = tmp_path / "gone.onnx"
    report = run_preflight(write_config(tmp_path, port, detector={"model": str(missing)}))
    assert not report.ok
    assert [r.name for r in report.failures] == ["model"]
    assert "gone.onnx" in report.result("model").reason


def test_no_gps_fix_fails_the_gps_check(tmp_path):
    port = free_udp_port()
    vehicle = SimVehicle(target=f"udp://127.0.0.1:{port}", gimbal=True, speedup=2.0, gps_fix=False).start()
    try:
        report = run_preflight(write_config(tmp_path, port))
    finally:
        vehicle.stop()
    assert [r.name for r in report.failures] == ["gps"]
    assert "no 3D fix" in report.result("gps").reason and "NO_FIX" in report.result("gps").reason
    assert report.result("clock").status is CheckStatus.WARN  # without a fix there is no GPS time


def test_too_little_disk_for_the_planned_mission_fails_the_disk_check(tmp_path, vehicle_port):
    port, _ = vehicle_port
    free = os.statvfs(tmp_path).f_bavail * os.statvfs(tmp_path).f_frsize
    # a 2 h mission writing twice the free space per hour: the planned size cannot fit
    rate_mb_per_s = 2 * free / 3600 / 1e6
    path = write_config(tmp_path, port, {"planned_mission_s": 7200.0, "output_mb_per_s": rate_mb_per_s})
    report = run_preflight(path)
    assert [r.name for r in report.failures] == ["disk"]
    assert report.result("disk").reason.startswith("too little disk")
    assert "7200 s" in report.result("disk").reason


def test_silent_link_fails_heartbeat_and_every_vehicle_check(tmp_path):
    report = run_preflight(write_config(tmp_path, free_udp_port(), {"connect_timeout_s": 1.0}))
    found = statuses(report)
    assert all(found[name] is CheckStatus.FAIL for name in ("heartbeat", "gps", "home", "battery", "gimbal", "rtl"))
    assert "no autopilot heartbeat" in report.result("heartbeat").reason


def test_invalid_config_stops_at_the_config_row(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("preflight:\n  min_battery_pct: 150\n")
    report = run_preflight(path)
    assert [(r.name, r.status) for r in report.results] == [("config", CheckStatus.FAIL)]
    assert "preflight.min_battery_pct" in report.results[0].reason


def test_signing_on_passes_against_a_signing_vehicle(tmp_path):
    key = os.urandom(32)
    key_file = write_signing_key(tmp_path / "mavlink.key", key)
    port = free_udp_port()
    vehicle = SimVehicle(target=f"udp://127.0.0.1:{port}", gimbal=True, speedup=2.0, signing_key=key).start()
    try:
        report = run_preflight(write_config(tmp_path, port, security={"signing": True, "key_file": str(key_file)}))
    finally:
        vehicle.stop()
    assert report.ok, report.table()
    assert report.result("signing").status is CheckStatus.PASS


def test_open_key_file_fails_the_signing_check(tmp_path, vehicle_port):
    port, _ = vehicle_port
    key_file = write_signing_key(tmp_path / "mavlink.key", os.urandom(32))
    key_file.chmod(0o644)
    report = run_preflight(write_config(tmp_path, port, security={"signing": True, "key_file": str(key_file)}))
    assert report.result("signing").status is CheckStatus.FAIL and "chmod 600" in report.result("signing").reason


def test_corrupt_model_and_missing_camera_fail_with_reasons(tmp_path):
    corrupt = tmp_path / "corrupt.onnx"
    corrupt.write_bytes(b"not a protobuf")
    result = check_model(AppConfig.model_validate({"detector": {"model": str(corrupt)}}))
    assert result.status is CheckStatus.FAIL and "corrupt.onnx" in result.reason
    unset = AppConfig.model_validate({"detector": {"model": ""}})
    assert check_model(unset).reason == "no model configured (detector.model is empty)"
    camera = check_camera(AppConfig.model_validate({"app": {"source": str(tmp_path / "no-camera.mp4")}}))
    assert camera.status is CheckStatus.FAIL and "no-camera.mp4" in camera.reason


def test_clock_before_the_build_date_fails():
    result = check_clock(None, 2.0, build_time_s=time.time() + 86400 * 365)
    assert result.status is CheckStatus.FAIL and "before this software's build" in result.reason
    skewed = check_clock(time.time() - 30.0, 2.0)
    assert skewed.status is CheckStatus.FAIL and "+30" in skewed.reason


def test_cli_prints_the_table_and_exits_non_zero_on_a_fail(tmp_path, vehicle_port, capsys):
    port, _ = vehicle_port
    good = write_config(tmp_path, port)
    assert main(["preflight", "--config", good, "--json", str(tmp_path / "ok.json")]) == 0
    table = capsys.readouterr().out
    assert "READY" in table and "FAIL" not in table.replace("0 fail", "")
    assert json.loads((tmp_path / "ok.json").read_text())["ok"] is True
    broken = write_config(tmp_path, port, detector={"model": str(tmp_path / "none.onnx")})
    assert main(["preflight", "--config", broken]) == 1
    out = capsys.readouterr().out
    assert "NOT READY" in out and any(line.startswith("model") and "FAIL" in line for line in out.splitlines())


def test_arming_gate_refuses_a_fail_unless_forced(tmp_path, caplog):
    report = run_preflight(tmp_path / "missing.yaml")
    assert not report.ok
    assert not arming_allowed(report, force=False)
    with caplog.at_level("WARNING"):
        assert arming_allowed(report, force=True)
    assert "--force" in caplog.text and "config" in caplog.text
