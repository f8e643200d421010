import json
import socket
import xml.etree.ElementTree as ET
from datetime import datetime, timedelta, timezone
from pathlib import Path

import geojson
import pytest

from autonomy.cli import main
from autonomy.config import AppConfig
from autonomy.export.config import CotConfig
from autonomy.export.cot import CotPublisher
from autonomy.outputs.writer import RunWriter
from autonomy.types import GeoTrack

ORIGIN = datetime(2026, 3, 1, 6, 30, 0, tzinfo=timezone.utc)
KML = "{http://www.opengis.net/kml/2.2}"


def fix(track_id, species, confident, lat, lon, t, alt=1781.0, error=4.0):
    return GeoTrack(track_id, species, confident, lat, lon, alt, error, 1.0, 90.0, 0.0, t)


def make_run(tmp_path: Path, name: str = "field-1", config: AppConfig | None = None) -> Path:
    """Three animals: 1 confident throughout, 2 confirmed late, 3 never confirmed."""
    run_dir = tmp_path / name
    with RunWriter(run_dir, config or AppConfig(), time_origin=ORIGIN) as writer:
        writer.write_geotags(
            1.0, 31, [fix(1, "zebra", True, 0.0200, 36.9000, 1.0), fix(2, "giraffe", False, 0.0210, 36.9010, 1.0)]
        )
        writer.write_geotags(
            2.0, 61, [fix(1, "zebra", True, 0.0201, 36.9002, 2.0, error=5.5), fix(3, "zebra", False, 0.03, 36.8, 2.0)]
        )
        writer.write_geotags(3.0, 91, [fix(2, "giraffe", True, 0.0212, 36.9013, 3.0, alt=1779.5, error=7.25)])
        writer.write_geotags(4.0, 121, [fix(2, "giraffe", False, 0.0299, 36.9999, 4.0)])
    return run_dir


def export(run_dir: Path, fmt: str, out: Path, *extra: str) -> None:
    assert main(["export", str(run_dir), "--to", fmt, "--out", str(out), *extra]) == 0


def test_geojson_export_is_valid_and_holds_the_latest_confident_fix_per_animal(tmp_path: Path):
    run_dir = make_run(tmp_path)
    out = tmp_path / "animals.geojson"
    export(run_dir, "geojson", out)
    document = geojson.loads(out.read_text())
    assert document.is_valid, document.errors()
    assert document["type"] == "FeatureCollection"
    features = {f["properties"]["track_id"]: f for f in document["features"]}
    assert sorted(features) == [1, 2]
    geoid = AppConfig().outputs.geoid_separation_m
    assert features[1]["geometry"]["coordinates"] == pytest.approx([36.9002, 0.0201, 1781.0 + geoid])
    # Track 2's last row is not confident: its latest confident fix is the one at t=3.
    assert features[2]["geometry"]["coordinates"] == pytest.approx([36.9013, 0.0212, 1779.5 + geoid])
    assert features[2]["properties"]["species"] == "giraffe"
    assert features[2]["properties"]["error_m"] == 7.25
    assert features[2]["properties"]["first_seen_s"] == 1.0
    assert features[2]["properties"]["recorded_at"] == "2026-03-01T06:30:03.000+00:00"
    assert document["altitude_datum"] == "WGS84 ellipsoid"


def test_kml_export_is_well_formed_with_one_placemark_per_animal(tmp_path: Path):
    out = tmp_path / "animals.kml"
    export(make_run(tmp_path), "kml", out)
    root = ET.parse(out).getroot()
    assert root.tag == f"{KML}kml"
    placemarks = root.findall(f"{KML}Document/{KML}Placemark")
    assert [p.findtext(f"{KML}name") for p in placemarks] == ["zebra 1", "giraffe 2"]
    lon, lat, alt = (float(v) for v in placemarks[1].findtext(f"{KML}Point/{KML}coordinates").split(","))
    assert (lon, lat, alt) == pytest.approx((36.9013, 0.0212, 1779.5))
    assert placemarks[1].findtext(f"{KML}TimeStamp/{KML}when") == "2026-03-01T06:30:03.000+00:00"
    data = {d.get("name"): d.findtext(f"{KML}value") for d in placemarks[0].iter(f"{KML}Data")}
    assert data["source_frame"] == "61" and data["species"] == "zebra"


def _parse_cot_time(text: str) -> datetime:
    assert text.endswith("Z")
    return datetime.fromisoformat(text[:-1] + "+00:00")


def test_cot_export_has_one_event_per_animal_with_the_required_attributes(tmp_path: Path):
    settings = tmp_path / "cot.yaml"
    settings.write_text("export:\n  cot:\n    type: a-n-G\n    stale_s: 120\noutputs:\n  geoid_separation_m: -14.0\n")
    run_dir = make_run(tmp_path)
    out = tmp_path / "animals.cot"
    export(run_dir, "cot", out, "--config", str(settings))
    events = [ET.fromstring(line) for line in out.read_text().splitlines()]
    assert len(events) == 2
    first, second = events
    for event in events:
        assert event.tag == "event" and event.get("version") == "2.0"
        assert event.get("type") == "a-n-G" and event.get("how") == "m-p"
        generated = _parse_cot_time(event.get("time"))
        assert _parse_cot_time(event.get("stale")) - generated == timedelta(seconds=120)
    assert _parse_cot_time(second.get("start")) == ORIGIN + timedelta(seconds=3)
    point = second.find("point")
    assert float(point.get("lat")) == pytest.approx(0.0212) and float(point.get("lon")) == pytest.approx(36.9013)
    assert float(point.get("hae")) == pytest.approx(1779.5 - 14.0)
    assert float(point.get("ce")) == pytest.approx(7.25)
    assert float(point.get("le")) > 0
    assert first.get("uid") != second.get("uid")
    again = tmp_path / "again.cot"
    export(run_dir, "cot", again)
    assert [ET.fromstring(line).get("uid") for line in again.read_text().splitlines()] == [
        first.get("uid"),
        second.get("uid"),
    ], "uids must be stable per animal"


@pytest.fixture
def udp_listener():
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    receiver.settimeout(2.0)
    yield receiver
    receiver.close()


def test_live_cot_publisher_sends_confident_animals_over_udp_at_the_configured_rate(udp_listener):
    port = udp_listener.getsockname()[1]
    now = [0.0]
    publisher = CotPublisher(
        CotConfig(udp_port=port, live_interval_s=1.0), geoid_separation_m=-15.0, run_id="live", clock=lambda: now[0]
    )
    try:
        tracks = [fix(5, "elephant", True, 0.05, 36.95, 1.0), fix(6, "zebra", False, 0.05, 36.96, 1.0)]
        assert publisher.publish(tracks, ORIGIN) == 1
        event = ET.fromstring(udp_listener.recv(65_535))
        assert event.get("uid") == "wildlive-live-5" and event.find("detail/contact").get("callsign") == "elephant 5"
        assert float(event.find("point").get("hae")) == pytest.approx(1781.0 - 15.0)
        now[0] = 0.5
        assert publisher.publish(tracks, ORIGIN) == 0
        now[0] = 1.2
        assert publisher.publish(tracks, ORIGIN) == 1
        assert ET.fromstring(udp_listener.recv(65_535)).get("uid") == "wildlive-live-5"
    finally:
        publisher.close()


def test_live_cot_default_target_is_loopback():
    assert CotConfig().udp_host == "127.0.0.1"


def test_cot_export_can_send_to_a_udp_address(tmp_path: Path, udp_listener):
    port = udp_listener.getsockname()[1]
    export(make_run(tmp_path), "cot", tmp_path / "x.cot", "--udp", f"127.0.0.1:{port}")
    uids = {ET.fromstring(udp_listener.recv(65_535)).get("uid") for _ in range(2)}
    assert uids == {"wildlive-field-1-1", "wildlive-field-1-2"}


def test_export_ignores_a_row_torn_by_a_crash(tmp_path: Path):
    run_dir = make_run(tmp_path)
    with open(run_dir / "tracks_geo.csv", "a") as handle:
        handle.write("5.000,9,zebra,0.0")
    out = tmp_path / "animals.geojson"
    export(run_dir, "geojson", out)
    assert sorted(f["id"] for f in json.loads(out.read_text())["features"]) == [1, 2]


def test_export_of_a_folder_that_is_not_a_run_is_a_one_line_error(tmp_path: Path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["export", str(tmp_path / "empty"), "--to", "kml"]) == 2
    assert "tracks_geo.csv: no geotag file" in capsys.readouterr().err
