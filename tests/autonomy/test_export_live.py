import socket
import time
import xml.etree.ElementTree as ET
from pathlib import Path

from autonomy.config import AppConfig
from autonomy.export.live import LiveExporter
from autonomy.export.queue import FileQueue
from tests.autonomy.test_earthranger_upload import PROVIDER, FakeEarthRanger
from tests.autonomy.test_export_formats import ORIGIN, fix


def test_live_exporter_sends_cot_and_uploads_rate_limited_observations(tmp_path: Path):
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    receiver.settimeout(2.0)
    server = FakeEarthRanger().start()
    config = AppConfig.model_validate(
        {
            "export": {
                "cot": {"live": True, "udp_port": receiver.getsockname()[1], "live_interval_s": 0.1},
                "earthranger": {
                    "live": True,
                    "url": server.url,
                    "provider_key": PROVIDER,
                    "live_interval_s": 10,
                    "queue_dir": str(tmp_path / "queue"),
                    "retry_initial_s": 0.02,
                    "retry_max_s": 0.1,
                },
            }
        }
    )
    live = LiveExporter(config, "mission-7", ORIGIN)
    try:
        frames = [(0.0, 1), (1.0, 31), (11.0, 331)]
        for time_s, frame in frames:
            live.publish(
                time_s,
                frame,
                [
                    fix(1, "zebra", True, 0.02, 36.9, time_s),
                    fix(2, "elephant", True, 0.021, 36.9, time_s),
                    fix(3, "zebra", False, 0.03, 36.9, time_s),
                ],
            )
            time.sleep(0.15)
        deadline = time.monotonic() + 5
        while len(server.accepted) < 4 and time.monotonic() < deadline:
            time.sleep(0.05)
        uids = [ET.fromstring(receiver.recv(65_535)).get("uid") for _ in range(6)]
    finally:
        live.close()
        server.stop()
        receiver.close()
    assert sorted(set(uids)) == ["wildlive-mission-7-1", "wildlive-mission-7-2"]
    observed = [(o["manufacturer_id"], o["additional"]["source_frame"]) for o in server.accepted]
    assert observed == [("mission-7-1", 1), ("mission-7-2", 1), ("mission-7-1", 331), ("mission-7-2", 331)]
    assert FileQueue(tmp_path / "queue").pending() == []
