"""What a running ``wildlive run`` exposes: only the configured MAVLink endpoint; anything else on loopback.

The service flies a signing simulated PX4, so the signing relay's sockets and
MAVSDK's own (behind the relay) are part of what is listed, from preflight to
shutdown.
"""

from __future__ import annotations

import os
import signal
import threading

import pytest

from autonomy.security import write_signing_key
from tests.socket_inspection import ListeningSocket, listening_sockets
from sim.vehicle import SimVehicle
from tests.autonomy.test_app_run import onboard_config, start_run, wait_offboard
from tests.sim.test_vehicle_mavsdk import free_udp_port


class SocketWatch:
    """Lists a process's listening sockets every few milliseconds, from its own thread, until it exits."""

    def __init__(self, pid: int) -> None:
        self.pid = pid
        self.seen: set[ListeningSocket] = set()
        self.samples = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self.seen |= listening_sockets(self.pid)
            except OSError:
                return  # the process is gone
            self.samples += 1
            self._stop.wait(0.01)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)


@pytest.mark.timeout(120)
def test_running_service_listens_only_on_the_configured_mavlink_endpoint(tmp_path):
    key = os.urandom(32)
    key_file = write_signing_key(tmp_path / "mavlink.key", key)
    port = free_udp_port()
    config = onboard_config(
        tmp_path,
        port,
        app={"mavlink_url": f"udpin://0.0.0.0:{port}"},
        security={"signing": True, "key_file": str(key_file)},
    )
    vehicle = SimVehicle(
        flavour="px4", target=f"udp://127.0.0.1:{port}", gimbal=True, speedup=2.0, signing_key=key
    ).start()
    process = start_run(config, tmp_path / "run")
    watch = SocketWatch(process.pid)
    try:
        wait_offboard(process, vehicle, agl_m=1.0)
        flying = listening_sockets(process.pid)
        process.send_signal(signal.SIGINT)
        output, _ = process.communicate(timeout=30.0)
    finally:
        watch.stop()
        if process.poll() is None:
            process.kill()
        vehicle.stop()
    assert process.returncode == 0, output
    assert watch.samples > 10
    endpoint = ListeningSocket("udp", "0.0.0.0", port)
    assert endpoint in flying, f"the flying app does not hold the MAVLink endpoint: {sorted(map(str, flying))}"
    exposed = {s for s in watch.seen if not s.loopback_only}
    assert exposed == {endpoint}, f"listening beyond the MAVLink endpoint: {sorted(map(str, exposed - {endpoint}))}"
    assert not any(s.protocol == "tcp" for s in watch.seen), f"TCP listeners: {sorted(map(str, watch.seen))}"
    assert any(s.loopback_only for s in watch.seen), "MAVSDK behind the signing relay listens on loopback"
