"""The EarthRanger uploader against a real HTTP server on loopback that stands in for EarthRanger."""

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from datetime import datetime
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest

from autonomy.cli import main
from autonomy.export.config import EarthRangerConfig
from autonomy.export.earthranger import observation
from autonomy.export.queue import FileQueue, QueueBusyError
from autonomy.export.uploader import EarthRangerUploader
from autonomy.types import GeoTrack
from tests.autonomy.test_export_formats import ORIGIN, make_run
from tests.helpers import REPO

PROVIDER = "wildlive-test"
PATH = f"/api/v1.0/sensors/generic/{PROVIDER}/status"


class FakeEarthRanger:
    """Records every request; ``accepted`` keeps each Idempotency-Key once, as a deduplicating server would."""

    def __init__(self, port: int = 0) -> None:
        self.requests: list[dict] = []
        self.accepted: list[dict] = []
        self.drop_answer_to: set[int] = set()  # request numbers processed but never answered
        self.refuse_containing: str | None = None  # answer 400 to a batch with this manufacturer_id
        self.on_request = None
        self._keys: set[str] = set()
        self._lock = threading.Lock()
        self._server: ThreadingHTTPServer | None = None
        self.port = port

    def start(self) -> "FakeEarthRanger":
        fake = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):
                pass

            def do_POST(self):
                body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
                key = self.headers.get("Idempotency-Key")
                with fake._lock:
                    fake.requests.append(
                        {
                            "path": self.path,
                            "key": key,
                            "observations": body,
                            "authorization": self.headers.get("Authorization"),
                        }
                    )
                    number = len(fake.requests)
                    refused = self.path != PATH or any(o["manufacturer_id"] == fake.refuse_containing for o in body)
                    if not refused and key not in fake._keys:
                        fake._keys.add(key)
                        fake.accepted.extend(body)
                if fake.on_request:
                    fake.on_request(number)
                if number in fake.drop_answer_to:
                    self.close_connection = True
                    self.connection.shutdown(socket.SHUT_RDWR)
                    return
                self.send_response(400 if refused else 201)
                self.send_header("Content-Length", "0")
                self.end_headers()

        self._server = ThreadingHTTPServer(("127.0.0.1", self.port), Handler)
        self.port = self._server.server_address[1]
        threading.Thread(target=self._server.serve_forever, daemon=True).start()
        return self

    def stop(self) -> None:
        if self._server is not None:
            self._server.shutdown()
            self._server.server_close()
            self._server = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def sent_ids(self) -> list[str]:
        return [o["manufacturer_id"] for r in self.requests for o in r["observations"]]


@pytest.fixture
def server():
    fake = FakeEarthRanger().start()
    yield fake
    fake.stop()


def settings(tmp_path: Path, **overrides) -> EarthRangerConfig:
    values = dict(
        provider_key=PROVIDER, queue_dir=str(tmp_path / "queue"), retry_initial_s=0.02, retry_max_s=0.1, timeout_s=2.0
    )
    values.update(overrides)
    return EarthRangerConfig(**values)


def observations(count: int, start: int = 0) -> list[dict]:
    result = []
    for n in range(start, start + count):
        track = GeoTrack(n, "zebra", True, 0.02 + n * 1e-5, 36.9, 1780.0, 3.0, 0.0, 0.0, 0.0, 1.0)
        result.append(observation("run", track, ORIGIN, source_frame=n + 1))
    return result


def ids(items: list[dict]) -> list[str]:
    return [o["manufacturer_id"] for o in items]


def test_observations_have_the_earthranger_fields_and_go_at_most_100_per_request(tmp_path: Path, server):
    config = settings(tmp_path)
    queue = FileQueue(config.queue_dir)
    queue.enqueue(observations(250), config.batch_size)
    report = EarthRangerUploader(config, queue, url=server.url).drain(deadline_s=10)
    assert report.sent_observations == 250 and report.pending_batches == 0
    assert [len(r["observations"]) for r in server.requests] == [100, 100, 50]
    assert all(r["path"] == PATH for r in server.requests)
    first = server.requests[0]["observations"][0]
    assert first["location"] == {"lat": 0.02, "lon": 36.9}
    assert datetime.fromisoformat(first["recorded_at"]).tzinfo is not None
    assert first["subject_type"] == "wildlife" and first["subject_subtype"] == "zebra"
    assert first["manufacturer_id"] == "run-0" and first["subject_name"]
    assert {"track_id", "confidence", "error_m", "source_frame"} <= set(first["additional"])


def test_every_observation_arrives_once_in_order_across_an_outage_and_an_uploader_restart(tmp_path: Path):
    config = settings(tmp_path, batch_size=10)
    with socket.socket() as probe:  # a port that nobody listens on yet: the site is offline
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    queue = FileQueue(config.queue_dir)
    queue.enqueue(observations(45), config.batch_size)

    offline = EarthRangerUploader(config, queue, url=f"http://127.0.0.1:{port}").drain(deadline_s=0.3)
    assert offline.sent_batches == 0 and offline.pending_batches == 5 and "refused" in offline.last_error.lower()
    assert offline.failed_attempts >= 2, "no retry with backoff"

    server = FakeEarthRanger(port)
    stop = threading.Event()
    server.on_request = lambda number: stop.set() if number == 2 else None
    uploader = EarthRangerUploader(config, FileQueue(config.queue_dir), url=f"http://127.0.0.1:{port}")
    starting_later = threading.Timer(0.3, server.start)
    starting_later.start()
    try:
        first_run = uploader.drain(stop=stop, deadline_s=10)  # stopped after two batches, as by a shutdown
        assert first_run.sent_batches == 2 and first_run.pending_batches == 3

        restarted = FileQueue(config.queue_dir)  # a new process: only the queue folder carries over
        restarted.enqueue(observations(7, start=45), config.batch_size)
        server.stop()
        outage = threading.Timer(0.3, server.start)
        outage.start()
        server.on_request = None
        second_run = EarthRangerUploader(config, restarted, url=f"http://127.0.0.1:{port}").drain(deadline_s=10)
        outage.join()
        assert second_run.pending_batches == 0 and second_run.sent_observations == 32
        assert second_run.failed_attempts >= 1, "the outage was not seen"
    finally:
        starting_later.join()
        server.stop()
    expected = ids(observations(52))
    assert server.sent_ids() == expected, "an observation was lost, repeated or reordered"
    assert ids(server.accepted) == expected


def test_a_batch_whose_answer_was_lost_is_resent_with_the_same_idempotency_key(tmp_path: Path, server):
    config = settings(tmp_path, batch_size=5)
    queue = FileQueue(config.queue_dir)
    queue.enqueue(observations(15), config.batch_size)
    server.drop_answer_to = {2}
    report = EarthRangerUploader(config, queue, url=server.url).drain(deadline_s=10)
    assert report.pending_batches == 0
    keys = [r["key"] for r in server.requests]
    assert len(keys) == 4 and keys[1] == keys[2], "the unanswered batch must be retried under its own key"
    assert server.requests[1]["observations"] == server.requests[2]["observations"]
    assert len(set(keys)) == 3
    assert ids(server.accepted) == ids(observations(15))


def test_a_malformed_batch_is_set_aside_without_blocking_the_rest(tmp_path: Path, server):
    config = settings(tmp_path, batch_size=3)
    queue = FileQueue(config.queue_dir)
    queue.enqueue(observations(9), config.batch_size)
    server.refuse_containing = "run-4"
    report = EarthRangerUploader(config, queue, url=server.url).drain(deadline_s=10)
    assert report.rejected_batches == 1 and report.pending_batches == 0
    assert ids(server.accepted) == ["run-0", "run-1", "run-2", "run-6", "run-7", "run-8"]
    rejected = json.loads(next((Path(config.queue_dir) / "rejected").glob("*.json")).read_text())
    assert ids(rejected["observations"]) == ["run-3", "run-4", "run-5"] and "400" in rejected["reason"]


def test_the_bearer_token_comes_from_the_token_file(tmp_path: Path, server):
    token = tmp_path / "token"
    token.write_text("s3cret\n")
    token.chmod(0o600)
    config = settings(tmp_path, token_file=str(token))
    queue = FileQueue(config.queue_dir)
    queue.enqueue(observations(1), config.batch_size)
    EarthRangerUploader(config, queue, url=server.url).drain(deadline_s=10)
    assert server.requests[0]["authorization"] == "Bearer s3cret"


def test_only_one_uploader_drains_a_queue_at_a_time(tmp_path: Path, server):
    config = settings(tmp_path)
    queue = FileQueue(config.queue_dir)
    with queue.uploader_lock():
        with pytest.raises(QueueBusyError):
            EarthRangerUploader(config, FileQueue(config.queue_dir), url=server.url).drain()


def _write_config(tmp_path: Path) -> Path:
    path = tmp_path / "er.yaml"
    path.write_text(
        "export:\n  earthranger:\n"
        f"    provider_key: {PROVIDER}\n    queue_dir: {tmp_path / 'cli-queue'}\n"
        "    retry_initial_s: 0.02\n    retry_max_s: 0.05\n"
    )
    return path


def test_export_command_queues_offline_and_sends_once_when_the_link_returns(tmp_path: Path, capsys):
    run_dir = make_run(tmp_path)
    config = _write_config(tmp_path)
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    url = f"http://127.0.0.1:{port}"
    args = ["export", str(run_dir), "--to", "earthranger", "--config", str(config), "--url", url]
    assert main([*args, "--upload-timeout", "0.2"]) == 1
    err = capsys.readouterr().err
    assert "queued requests left: 1" in err and "upload incomplete" in err
    server = FakeEarthRanger(port).start()
    try:
        assert main(args) == 0
        assert main(args) == 0  # exporting the same run again adds nothing
    finally:
        server.stop()
    assert ids(server.accepted) == ["field-1-1", "field-1-2"]
    assert server.sent_ids() == ["field-1-1", "field-1-2"]
    giraffe = server.accepted[1]
    assert giraffe["subject_subtype"] == "giraffe"
    assert giraffe["additional"]["source_frame"] == 91 and giraffe["additional"]["error_m"] == 7.25
    assert giraffe["recorded_at"] == "2026-03-01T06:30:03.000+00:00"


def test_export_command_without_a_url_only_writes_the_payload(tmp_path: Path):
    run_dir = make_run(tmp_path)
    out = tmp_path / "observations.json"
    assert (
        main(
            ["export", str(run_dir), "--to", "earthranger", "--config", str(_write_config(tmp_path)), "--out", str(out)]
        )
        == 0
    )
    assert ids(json.loads(out.read_text())) == ["field-1-1", "field-1-2"]
    assert main(["export", str(run_dir), "--to", "earthranger", "--config", str(_write_config(tmp_path))]) == 2


def test_a_site_that_answers_garbage_is_a_failed_attempt_and_the_batch_stays_queued(tmp_path: Path, capsys):
    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen()
        stop = threading.Event()

        def answer_garbage() -> None:
            listener.settimeout(0.05)
            while not stop.is_set():
                try:
                    connection, _ = listener.accept()
                except TimeoutError:
                    continue
                with connection:
                    connection.recv(65_536)
                    connection.sendall(b"SSH-2.0-not-http\r\n\r\n")

        answering = threading.Thread(target=answer_garbage, daemon=True)
        answering.start()
        url = f"http://127.0.0.1:{listener.getsockname()[1]}"
        try:
            code = main(
                [
                    "export",
                    str(make_run(tmp_path)),
                    "--to",
                    "earthranger",
                    "--config",
                    str(_write_config(tmp_path)),
                    "--url",
                    url,
                    "--upload-timeout",
                    "0.2",
                ]
            )
        finally:
            stop.set()
            answering.join()
    assert code == 1
    assert "upload incomplete" in capsys.readouterr().err
    assert [ids(list(b.observations)) for b in FileQueue(tmp_path / "cli-queue").pending()] == [
        ["field-1-1", "field-1-2"]
    ]


_UPLOADER_PROCESS = """
import sys
from autonomy.export.config import EarthRangerConfig
from autonomy.export.queue import FileQueue
from autonomy.export.uploader import EarthRangerUploader

config = EarthRangerConfig(provider_key=sys.argv[3], queue_dir=sys.argv[1], retry_initial_s=0.02, retry_max_s=0.1)
EarthRangerUploader(config, FileQueue(config.queue_dir), url=sys.argv[2]).drain(deadline_s=20)
"""


def test_an_uploader_killed_mid_request_resumes_without_losing_or_doubling(tmp_path: Path, server):
    config = settings(tmp_path, batch_size=5)
    FileQueue(config.queue_dir).enqueue(observations(40), config.batch_size)
    in_flight = threading.Event()

    def hold_fifth_answer(number: int) -> None:
        if number == 5:
            in_flight.set()
            time.sleep(1.0)  # the server has stored batch 5; the client is killed before it hears back

    server.on_request = hold_fifth_answer
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    command = [sys.executable, "-c", _UPLOADER_PROCESS, config.queue_dir, server.url, PROVIDER]
    child = subprocess.Popen(command, env=env, cwd=REPO)
    try:
        assert in_flight.wait(20), "the uploader never reached the fifth batch"
        child.send_signal(signal.SIGKILL)
    finally:
        child.wait(timeout=10)
    server.on_request = None
    assert FileQueue(config.queue_dir).acked_seq == 4

    restarted = subprocess.run(command, env=env, cwd=REPO, timeout=60)
    assert restarted.returncode == 0
    assert ids(server.accepted) == ids(observations(40)), "lost, repeated or reordered after the kill"
    keys = [r["key"] for r in server.requests]
    assert len(keys) == 9 and keys[4] == keys[5], "only the unanswered batch is sent again, under its own key"
    assert FileQueue(config.queue_dir).pending() == []
