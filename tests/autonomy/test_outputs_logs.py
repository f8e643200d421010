import json
import logging
from pathlib import Path

from autonomy.outputs.config import OutputsConfig
from autonomy.outputs.logs import attach_json_log


def test_json_log_lines_carry_extra_fields_and_exceptions(tmp_path: Path):
    logger = logging.getLogger("wildlive.test.fields")
    logger.propagate = False
    logger.setLevel(logging.INFO)
    handler = attach_json_log(tmp_path / "log.jsonl", OutputsConfig(), logger=logger)
    try:
        logger.info("mode %s", "OBSERVE", extra={"track_id": 4, "clearance_m": float("nan")})
        try:
            raise RuntimeError("model vanished")
        except RuntimeError:
            logger.exception("perception worker failed")
    finally:
        logger.removeHandler(handler)
        handler.close()
    first, second = [json.loads(line) for line in (tmp_path / "log.jsonl").read_text().splitlines()]
    assert first["message"] == "mode OBSERVE" and first["level"] == "INFO"
    assert first["logger"] == "wildlive.test.fields"
    assert first["track_id"] == 4 and first["clearance_m"] is None
    assert first["time_utc"].endswith("+00:00")
    assert second["level"] == "ERROR" and "RuntimeError: model vanished" in second["exception"]


def test_json_log_rotates_by_size_and_keeps_the_configured_backups(tmp_path: Path):
    settings = OutputsConfig(log_max_bytes=10_000, log_backup_count=3)
    logger = logging.getLogger("wildlive.test.rotation")
    logger.propagate = False
    logger.setLevel(logging.INFO)
    path = tmp_path / "log.jsonl"
    handler = attach_json_log(path, settings, logger=logger)
    try:
        for number in range(1000):
            logger.info("record", extra={"n": number, "padding": "x" * 40})
    finally:
        logger.removeHandler(handler)
        handler.close()
    files = sorted(tmp_path.glob("log.jsonl*"))
    assert [f.name for f in files] == ["log.jsonl", "log.jsonl.1", "log.jsonl.2", "log.jsonl.3"]
    numbers = []
    for name in ("log.jsonl.3", "log.jsonl.2", "log.jsonl.1", "log.jsonl"):
        file = tmp_path / name
        assert file.stat().st_size <= settings.log_max_bytes
        numbers += [json.loads(line)["n"] for line in file.read_text().splitlines()]
    assert numbers[-1] == 999
    assert numbers == list(range(numbers[0], 1000)), "records out of order or lost between the kept files"
