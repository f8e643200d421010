"""``wildlive sim vehicle`` runs standalone and sends to its --target."""

from __future__ import annotations

import socket
import threading

import pytest
from pymavlink.dialects.v20 import common as mavlink

from autonomy.cli import main


def test_cli_vehicle_sends_heartbeats_and_home_to_the_target(capsys):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as station:
        station.bind(("127.0.0.1", 0))
        station.settimeout(3.0)
        port = station.getsockname()[1]
        argv = [
            "sim",
            "vehicle",
            "--autopilot",
            "ardupilot",
            "--target",
            f"udp://127.0.0.1:{port}",
            "--home=-1.5,35.2,1650",
            "--gimbal",
            "--duration",
            "1.5",
        ]
        result: list[int] = []
        runner = threading.Thread(target=lambda: result.append(main(argv)))
        runner.start()
        parser = mavlink.MAVLink(None)
        heartbeat = position = None
        while heartbeat is None or position is None:
            for message in parser.parse_buffer(station.recv(65535)) or []:
                if message.get_type() == "HEARTBEAT" and message.get_srcComponent() == 1:
                    heartbeat = message
                elif message.get_type() == "GLOBAL_POSITION_INT":
                    position = message
        runner.join(timeout=10.0)
    assert result == [0]
    assert heartbeat.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert (position.lat / 1e7, position.lon / 1e7, position.alt / 1e3) == pytest.approx((-1.5, 35.2, 1650.0), abs=1e-3)
    assert "with gimbal and camera" in capsys.readouterr().out


def test_cli_vehicle_rejects_a_malformed_home(capsys):
    with pytest.raises(SystemExit) as exited:
        main(["sim", "vehicle", "--home", "1,2"])
    assert exited.value.code == 2
    assert "--home must be LAT,LON,ALT" in capsys.readouterr().err


@pytest.mark.parametrize(
    "flag, value, named", [("--target", "tcp://127.0.0.1:1", "udp://"), ("--speedup", "500", "speedup")]
)
def test_cli_vehicle_reports_bad_values_in_one_line(flag, value, named, capsys):
    assert main(["sim", "vehicle", "--duration", "0.1", flag, value]) == 2
    err = capsys.readouterr().err
    assert err.startswith("wildlive: error:") and named in err and err.count("\n") == 1
