"""An unsigned MAVLink link other hosts can reach FAILs preflight; the shipped onboard config is loopback and signed."""

from __future__ import annotations

import os

import pytest

from autonomy.config import AppConfig, load_config
from autonomy.preflight import CheckStatus
from autonomy.preflight.local import check_config, check_signing
from autonomy.preflight.plan import check_plan
from autonomy.preflight.runner import run_preflight
from autonomy.security import write_signing_key
from tests.autonomy.test_preflight import vehicle_port, write_config  # noqa: F401  (the fixture)
from tests.helpers import REPO

ONBOARD = REPO / "configs" / "onboard.yaml"


def signing_result(url: str, **security):
    return check_signing(AppConfig.model_validate({"app": {"mavlink_url": url}, "security": security}))


@pytest.mark.parametrize(
    "url",
    [
        "udpin://0.0.0.0:14540",
        "udpin://192.168.1.20:14540",
        "udp://:14540",
        "udpin://[::]:14540",
        "tcpin://0.0.0.0:5760",
        "udpout://10.0.0.5:14550",
        "tcpout://autopilot.local:5760",
    ],
)
def test_unsigned_link_on_a_network_address_fails(url):
    result = signing_result(url)
    assert result.status is CheckStatus.FAIL
    assert url in result.reason and "security.allow_unsigned_remote" in result.reason


def test_unsigned_remote_link_is_a_warning_when_explicitly_allowed():
    result = signing_result("udpin://0.0.0.0:14540", allow_unsigned_remote=True)
    assert result.status is CheckStatus.WARN
    assert "security.allow_unsigned_remote" in result.reason


@pytest.mark.parametrize(
    "url",
    [
        "udpin://127.0.0.1:14540",
        "udpin://[::1]:14540",
        "udpout://127.0.0.1:14550",
        "tcpout://localhost:5760",
        "serial:///dev/ttyACM0:57600",
        "serial_flowcontrol:///dev/ttyAMA0:921600",
    ],
)
def test_unsigned_loopback_or_serial_link_passes_with_a_warning(url):
    result = signing_result(url)
    assert result.status is CheckStatus.WARN
    assert "signing is off" in result.reason


def test_signed_remote_link_passes(tmp_path):
    key_file = write_signing_key(tmp_path / "mavlink.key", os.urandom(32))
    result = signing_result("udpin://0.0.0.0:14540", signing=True, key_file=str(key_file))
    assert result.status is CheckStatus.PASS


def test_preflight_fails_only_the_exposed_unsigned_link(tmp_path, vehicle_port):
    port, _ = vehicle_port
    exposed = f"udpin://0.0.0.0:{port}"
    refused = run_preflight(write_config(tmp_path, port, app={"mavlink_url": exposed}))
    assert [r.name for r in refused.failures] == ["signing"], refused.table()
    allowed = run_preflight(
        write_config(tmp_path, port, app={"mavlink_url": exposed}, security={"allow_unsigned_remote": True})
    )
    assert allowed.ok, allowed.table()


def test_shipped_onboard_config_is_loopback_and_signed(tmp_path):
    config = load_config(ONBOARD)
    assert config.app.mavlink_url.startswith("udpin://127.0.0.1:")
    assert config.security.signing and config.security.key_file
    assert not config.security.allow_unsigned_remote
    loaded, loaded_config, profile = check_config(ONBOARD)
    assert loaded.status is CheckStatus.PASS, loaded.reason
    assert check_plan(profile, loaded_config.standoff, None).status is CheckStatus.PASS
    # With its key where the config says (here a generated one), the link check passes.
    key_file = write_signing_key(tmp_path / "mavlink.key", os.urandom(32))
    keyed = config.model_copy(update={"security": config.security.model_copy(update={"key_file": str(key_file)})})
    assert check_signing(keyed).status is CheckStatus.PASS
    unsigned = config.model_copy(update={"security": config.security.model_copy(update={"signing": False})})
    assert check_signing(unsigned).status is CheckStatus.WARN  # loopback: not exposed, still a warning
