"""The EarthRanger bearer token goes to the configured site only, from an owner-only file, and is never printed or logged."""

import json
import logging
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest

from autonomy.cli import main
from autonomy.config import AppConfig
from autonomy.export.live import LiveExporter
from autonomy.export.queue import FileQueue
from autonomy.outputs.logs import attach_json_log
from tests.autonomy.test_earthranger_upload import PATH, PROVIDER, ids
from tests.autonomy.test_export_formats import ORIGIN, fix, make_run
from tests.helpers import REPO

TOKEN = "s3cretT0ken-4f9a"
# A token file whose first line is followed by a header of the reader's choosing: header injection if sent.
INJECTING = "tok3nHead\r\nX-Evil: injected\n"
INJECTING_PARTS = ("tok3nHead", "X-Evil", "injected")


@dataclass(frozen=True)
class Seen:
    method: str
    path: str
    authorization: str | None
    evil: str | None


class Site:
    """A loopback HTTP server that records every request, of any method, and answers ``answer(seen)``.

    ``answer`` returns (status, reason phrase, extra headers); the default is a plain 201.
    """

    def __init__(self, answer=None) -> None:
        self.requests: list[Seen] = []
        self._answer = answer or (lambda seen: (201, "Created", {}))
        site = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):
                pass

            def _handle(self):
                length = int(self.headers.get("Content-Length") or 0)
                self.rfile.read(length)
                seen = Seen(self.command, self.path, self.headers.get("Authorization"), self.headers.get("X-Evil"))
                site.requests.append(seen)
                status, reason, headers = site._answer(seen)
                self.send_response(status, reason)
                for name, value in headers.items():
                    self.send_header(name, value)
                self.send_header("Content-Length", "0")
                self.end_headers()

            do_GET = do_POST = do_PUT = do_HEAD = _handle

        self._server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self._server.server_address[1]}"

    def __enter__(self) -> "Site":
        threading.Thread(target=self._server.serve_forever, args=(0.05,), daemon=True).start()
        return self

    def __exit__(self, *exc) -> None:
        self._server.shutdown()
        self._server.server_close()


def token_file(tmp_path: Path, content: str, mode: int = 0o600) -> Path:
    path = tmp_path / "er-token"
    path.write_text(content, newline="")
    path.chmod(mode)
    return path


def export_config(tmp_path: Path, token: Path | None, **earthranger) -> Path:
    settings = {
        "provider_key": PROVIDER,
        "queue_dir": str(tmp_path / "queue"),
        "token_file": str(token) if token else "",
        "retry_initial_s": 0.02,
        "retry_max_s": 0.05,
        **earthranger,
    }
    path = tmp_path / "er.yaml"
    path.write_text(json.dumps({"export": {"earthranger": settings}}))  # JSON is YAML
    return path


def export_args(tmp_path: Path, token: Path, url: str) -> list[str]:
    run_dir = make_run(tmp_path)
    config = export_config(tmp_path, token)
    return [
        "export",
        str(run_dir),
        "--to",
        "earthranger",
        "--config",
        str(config),
        "--url",
        url,
        "--upload-timeout",
        "0.3",
    ]


def wildlive(args: list[str]) -> subprocess.CompletedProcess:
    """The real command in its own process, debug logging on: its stderr is everything a user would see."""
    command = [sys.executable, "-c", "from autonomy.cli import main; raise SystemExit(main())", "-v", *args]
    return subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("status", [301, 302, 303, 307, 308])
def test_a_redirect_is_not_followed_the_token_stays_home_and_the_batch_stays_queued(tmp_path: Path, capsys, status):
    token = token_file(tmp_path, TOKEN + "\n")
    with Site() as elsewhere, Site(lambda seen: (status, "Moved", {"Location": elsewhere.url + PATH})) as site:
        code = main(export_args(tmp_path, token, site.url))
    assert code == 1
    assert elsewhere.requests == [], "the request, and with it the bearer token, followed the redirect"
    assert site.requests and {(r.method, r.path, r.authorization) for r in site.requests} == {
        ("POST", PATH, f"Bearer {TOKEN}")
    }
    pending = FileQueue(tmp_path / "queue").pending()
    assert [ids(list(b.observations)) for b in pending] == [["field-1-1", "field-1-2"]], "the batch must stay queued"
    err = capsys.readouterr().err
    assert f"HTTP {status}" in err and "redirect" in err


@pytest.mark.parametrize("mode", [0o640, 0o604, 0o620, 0o602, 0o644], ids=oct)
def test_a_token_file_that_group_or_others_can_access_is_refused_with_one_line(tmp_path: Path, capsys, mode):
    token = token_file(tmp_path, TOKEN + "\n", mode)
    with Site() as site:
        code = main(export_args(tmp_path, token, site.url))
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "permissions" in err and "chmod 600" in err and str(token) in err
    assert TOKEN not in err
    assert site.requests == [], "the token was sent from a file others can read"
    assert FileQueue(tmp_path / "queue").pending() == [], "a refused export must leave nothing queued"


def test_a_token_with_cr_lf_is_refused_and_never_printed(tmp_path: Path):
    token = token_file(tmp_path, INJECTING)
    with Site() as site:
        result = wildlive(export_args(tmp_path, token, site.url))
    assert result.returncode == 2
    assert "Traceback" not in result.stderr and result.stderr.count("\n") == 1, result.stderr
    assert str(token) in result.stderr
    assert not [part for part in INJECTING_PARTS if part in result.stderr], result.stderr
    assert site.requests == []


def test_a_token_the_server_echoes_back_is_never_printed(tmp_path: Path):
    """A server may put the Authorization header in its reason phrase or a Location: neither reaches stderr."""
    token = token_file(tmp_path, TOKEN + "\n")

    def echo(seen: Seen):
        if len(site.requests) % 2:
            return 503, f"unavailable for {seen.authorization}", {}
        return 302, f"see {seen.authorization}", {"Location": f"http://127.0.0.1:9/?t={TOKEN}"}

    with Site(echo) as site:
        result = wildlive(export_args(tmp_path, token, site.url))
    assert TOKEN not in result.stderr, result.stderr
    assert result.returncode == 1, result.stderr
    assert len(site.requests) >= 2, "both answers should have been seen"
    assert "HTTP 503" in result.stderr and "HTTP 302" in result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize("kind", ["cr-lf token", "echoed token"])
def test_live_upload_never_writes_the_token_to_the_runs_log(tmp_path: Path, caplog, kind):
    content, secrets = (INJECTING, INJECTING_PARTS) if kind == "cr-lf token" else (TOKEN + "\n", (TOKEN,))
    token = token_file(tmp_path, content)
    run_dir = tmp_path / "run"
    caplog.set_level(logging.DEBUG)
    handler = attach_json_log(run_dir / "log.jsonl", AppConfig().outputs, level=logging.DEBUG)
    try:
        with Site(lambda seen: (503, f"unavailable for {seen.authorization}", {})) as site:
            settings = json.loads(export_config(tmp_path, token, live=True, url=site.url).read_text())
            live = LiveExporter(AppConfig.model_validate(settings), "mission-3", ORIGIN)
            try:
                live.publish(0.0, 1, [fix(1, "zebra", True, 0.02, 36.9, 0.0)])
                deadline = time.monotonic() + 10
                while time.monotonic() < deadline and not any(
                    r.name.startswith("autonomy.export") and r.levelno >= logging.WARNING for r in caplog.records
                ):
                    time.sleep(0.02)
            finally:
                live.close()
    finally:
        logging.getLogger().removeHandler(handler)
        handler.close()
    complaints = [r for r in caplog.records if r.name.startswith("autonomy.export") and r.levelno >= logging.WARNING]
    assert complaints, "the live uploader reported nothing"
    logged = (run_dir / "log.jsonl").read_text() + "".join(
        r.getMessage() + (logging.Formatter().formatException(r.exc_info) if r.exc_info else "") for r in caplog.records
    )
    assert not [secret for secret in secrets if secret in logged], logged
    assert not any(r.evil for r in site.requests), "a header was injected"
