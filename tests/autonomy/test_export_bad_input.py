"""``wildlive export`` on bad input: one line on stderr, a non-zero exit, no traceback, nothing sent."""

import socket
from pathlib import Path

import pytest

from autonomy.cli import main
from autonomy.outputs import layout
from tests.autonomy.test_export_formats import make_run
from tests.autonomy.test_export_token_safety import Site, export_config

BINARY = bytes(range(256)) * 4
# Past the csv module's field size limit, after the header each file must have.
HUGE_GEOTAG_FIELD = ",".join(layout.GEOTAG_COLUMNS).encode() + b'\n"' + b"x" * 200_000 + b"\n"
HUGE_FRAME_FIELD = b'frame,time_s\n"' + b"x" * 200_000 + b"\n"


def one_line_error(capsys, code: int) -> str:
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err and err.count("\n") == 1 and err.startswith("wildlive: error: "), err
    return err


@pytest.mark.parametrize(
    "name, content",
    [
        ("tracks_geo.csv", BINARY),
        ("tracks_geo.csv", HUGE_GEOTAG_FIELD),
        ("frames.csv", BINARY),
        ("frames.csv", HUGE_FRAME_FIELD),
        ("config.json", BINARY),
        ("manifest.json", BINARY),
    ],
    ids=[
        "binary-geotags",
        "huge-field-geotags",
        "binary-frames",
        "huge-field-frames",
        "binary-config",
        "binary-manifest",
    ],
)
def test_a_binary_or_malformed_run_file_is_a_one_line_error_naming_it(tmp_path: Path, capsys, name, content):
    run_dir = make_run(tmp_path)
    (run_dir / name).write_bytes(content)
    err = one_line_error(
        capsys, main(["export", str(run_dir), "--to", "geojson", "--out", str(tmp_path / "x.geojson")])
    )
    assert name in err


@pytest.mark.parametrize(
    "target",
    [
        "nosuchhost.invalid:6969",
        "a..b:6969",
        "127.0.0.1:99999",
        "127.0.0.1:65536",
        "127.0.0.1:0",
        "127.0.0.1:abc",
        "127.0.0.1:",
        "127.0.0.1:-1",
        "127.0.0.1:６９６９",
        "6969",
        "[::1:6969",
    ],
)
def test_a_bad_udp_target_is_a_one_line_error(tmp_path: Path, capsys, target):
    run_dir = make_run(tmp_path)
    code = main(["export", str(run_dir), "--to", "cot", "--out", str(tmp_path / "x.cot"), f"--udp={target}"])
    assert target in one_line_error(capsys, code)


def test_udp_port_99999_sends_nothing_to_its_16_bit_wraparound(tmp_path: Path, capsys):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as wrapped:
        try:
            wrapped.bind(("127.0.0.1", 99999 - 65536))
        except OSError:
            pytest.skip("port 34463 is in use")
        wrapped.settimeout(0.3)
        code = main(
            [
                "export",
                str(make_run(tmp_path)),
                "--to",
                "cot",
                "--out",
                str(tmp_path / "x.cot"),
                "--udp",
                "127.0.0.1:99999",
            ]
        )
        one_line_error(capsys, code)
        with pytest.raises(TimeoutError):
            wrapped.recv(65_535)


def test_a_bracketed_ipv6_udp_target_is_accepted(tmp_path: Path, capsys):
    try:
        receiver = socket.socket(socket.AF_INET6, socket.SOCK_DGRAM)
        receiver.bind(("::1", 0))
    except OSError:
        pytest.skip("no IPv6 loopback")
    with receiver:
        receiver.settimeout(2.0)
        target = f"[::1]:{receiver.getsockname()[1]}"
        assert (
            main(["export", str(make_run(tmp_path)), "--to", "cot", "--out", str(tmp_path / "x.cot"), "--udp", target])
            == 0
        )
        assert b"<event" in receiver.recv(65_535)


def _earthranger_args(tmp_path: Path, *flags: str) -> list[str]:
    config = export_config(tmp_path, None)
    return [
        "export",
        str(make_run(tmp_path)),
        "--to",
        "earthranger",
        "--config",
        str(config),
        "--upload-timeout",
        "1",
        *flags,
    ]


@pytest.mark.timeout(30)
@pytest.mark.parametrize(
    "url",
    [
        "ftp://127.0.0.1/",
        "file:///etc/passwd",
        "http://",
        "http:///api",
        "127.0.0.1:8000",
        "http://:80/",
        "http://127.0.0.1:99999",
        "http://127.0.0.1:0",
        "http://127.0.0.1:port",
        "http://[::1",
        "http://user:pw@127.0.0.1",
        "http://127.0.0.1/?key=1",
        "http://127.0.0.1/#top",
        "http://127.0.0.1/a b",
        "http://127.0.0.1/\r\nX-Evil: 1",
    ],
)
def test_a_bad_url_flag_is_a_one_line_error_before_anything_is_sent(tmp_path: Path, capsys, url):
    err = one_line_error(capsys, main(_earthranger_args(tmp_path, f"--url={url}")))
    assert "--url" in err


@pytest.mark.timeout(30)
@pytest.mark.parametrize("key", ["../../admin", "..", ".", "a/b", "a b", "a%2f..", "-x", "", "a\nb", "é"])
def test_a_bad_provider_key_flag_never_reaches_the_request_path(tmp_path: Path, capsys, key):
    with Site() as site:
        code = main(_earthranger_args(tmp_path, "--url", site.url, f"--provider-key={key}"))
    assert "--provider-key" in one_line_error(capsys, code)
    assert site.requests == []


def test_a_good_provider_key_flag_is_used(tmp_path: Path, capsys):
    with Site() as site:
        assert main(_earthranger_args(tmp_path, "--url", site.url, "--provider-key", "Camp_2.north-1")) == 0
    assert {r.path for r in site.requests} == {"/api/v1.0/sensors/generic/Camp_2.north-1/status"}


@pytest.mark.timeout(30)
@pytest.mark.parametrize("seconds", ["-1", "nan", "inf"])
def test_a_bad_upload_timeout_is_a_one_line_error(tmp_path: Path, capsys, seconds):
    with Site() as site:
        code = main(_earthranger_args(tmp_path, "--url", site.url, f"--upload-timeout={seconds}"))
    assert "--upload-timeout" in one_line_error(capsys, code)


@pytest.mark.parametrize(
    "key, value",
    [
        ("url", "http://:80/"),
        ("url", "https://site.example?x=1"),
        ("url", "ftp://site.example"),
        ("provider_key", ".."),
        ("provider_key", "../x"),
    ],
)
def test_a_bad_earthranger_setting_in_the_config_file_names_its_key(tmp_path: Path, capsys, key, value):
    config = export_config(tmp_path, None, **{key: value})
    code = main(
        ["export", str(make_run(tmp_path)), "--to", "earthranger", "--config", str(config), "--upload-timeout", "1"]
    )
    assert f"export.earthranger.{key}" in one_line_error(capsys, code)


def test_a_token_file_that_is_missing_or_a_folder_is_a_one_line_error(tmp_path: Path, capsys):
    with Site() as site:
        for path in (tmp_path / "absent", tmp_path):
            config = export_config(tmp_path, path)
            code = main(
                [
                    "export",
                    str(make_run(tmp_path, name=f"run-{path.name}")),
                    "--to",
                    "earthranger",
                    "--config",
                    str(config),
                    "--url",
                    site.url,
                    "--upload-timeout",
                    "1",
                ]
            )
            assert str(path) in one_line_error(capsys, code)
    assert site.requests == []
