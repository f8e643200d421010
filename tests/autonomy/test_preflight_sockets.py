"""What a running ``wildlive preflight`` exposes: only the configured MAVLink endpoint, anything else on loopback."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from autonomy.security import write_signing_key
from tests.socket_inspection import ListeningSocket, listening_sockets
from sim.vehicle import SimVehicle
from tests.helpers import REPO, shared_file

WILDLIVE = Path(sys.executable).with_name("wildlive")


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_listening_sockets_parses_this_process():
    udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    udp.bind(("127.0.0.1", 0))
    tcp = socket.socket(socket.AF_INET6, socket.SOCK_STREAM)
    tcp.bind(("::1", 0))
    tcp.listen()
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    client.connect(("127.0.0.1", udp.getsockname()[1]))
    try:
        found = listening_sockets(os.getpid())
        assert ListeningSocket("udp", "127.0.0.1", udp.getsockname()[1]) in found
        assert ListeningSocket("tcp", "::1", tcp.getsockname()[1]) in found
        assert all(s.port != client.getsockname()[1] for s in found), "a connected UDP client is not listening"
    finally:
        for sock in (udp, tcp, client):
            sock.close()


def sockets_of_preflight(tmp_path, port: int, security: dict) -> tuple[set[ListeningSocket], int, str]:
    config = {
        "detector": {"model": str(shared_file("models/yolov8n-seg-320-fp32.onnx"))},
        "app": {
            "source": str(shared_file("data/wildlive-dji0117/frames")),
            "mavlink_url": f"udpin://0.0.0.0:{port}",
            "profile": str(REPO / "configs" / "missions" / "follow_herd.yaml"),
            "run_dir": str(tmp_path / "runs"),
        },
        "preflight": {"connect_timeout_s": 5.0, "telemetry_timeout_s": 3.0},
        "security": security,
    }
    path = tmp_path / "onboard.yaml"
    path.write_text(yaml.safe_dump(config))
    process = subprocess.Popen(
        [str(WILDLIVE), "preflight", "--config", str(path)],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    seen: set[ListeningSocket] = set()
    deadline = time.monotonic() + 60.0
    while process.poll() is None and time.monotonic() < deadline:
        try:
            seen |= listening_sockets(process.pid)
        except OSError:
            break  # the process ended between two reads
        time.sleep(0.01)
    output, _ = process.communicate(timeout=30)
    return seen, process.returncode, output


@pytest.mark.parametrize("signing", [False, True], ids=["unsigned", "signed"])
def test_preflight_listens_only_on_the_configured_mavlink_endpoint(tmp_path, signing):
    key = os.urandom(32)
    # Bound to every interface on purpose, to see that nothing else is; unsigned that needs the explicit opt-in.
    security = {"allow_unsigned_remote": True}
    if signing:
        security = {"signing": True, "key_file": str(write_signing_key(tmp_path / "mavlink.key", key))}
    port = free_udp_port()
    vehicle = SimVehicle(
        target=f"udp://127.0.0.1:{port}", gimbal=True, speedup=2.0, signing_key=key if signing else None
    ).start()
    try:
        seen, returncode, output = sockets_of_preflight(tmp_path, port, security)
    finally:
        vehicle.stop()
    assert returncode == 0, output
    endpoint = ListeningSocket("udp", "0.0.0.0", port)
    assert endpoint in seen, f"the MAVLink endpoint was never seen bound: {sorted(map(str, seen))}"
    exposed = {s for s in seen if not s.loopback_only}
    assert exposed == {endpoint}, f"listening beyond the MAVLink endpoint: {sorted(map(str, exposed - {endpoint}))}"
    assert not any(s.protocol == "tcp" for s in seen), f"TCP listeners: {sorted(map(str, seen))}"
