"""The console log: the MAVSDK core's own lines go to the run's log file, and to the console only with -v."""

from __future__ import annotations

import json
import logging
import os
import subprocess
import sys

import pytest

from autonomy.cli.console import MAVSDK_LOGGER, quiet_mavsdk
from tests.helpers import REPO

# A MAVSDK instance logs its version line from the C++ core as soon as it is made.
SCRIPT = """
import asyncio, sys
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from autonomy.cli.console import configure_console, mavsdk_core_log
from autonomy.outputs.config import OutputsConfig
from autonomy.outputs.logs import attach_json_log

configure_console(verbose=sys.argv[2] == "verbose")
attach_json_log(sys.argv[1], OutputsConfig())

async def connect():
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER))
    await mavsdk.add_any_connection("udpin://127.0.0.1:14981")
    mavsdk.destroy()

with mavsdk_core_log():
    asyncio.run(connect())
"""


@pytest.mark.parametrize("verbose", [False, True])
def test_the_mavsdk_core_logs_into_the_run_log_and_the_console_only_with_verbose(tmp_path, verbose):
    log = tmp_path / "log.jsonl"
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(log), "verbose" if verbose else "quiet"],
        check=False,
        capture_output=True,
        text=True,
        cwd=REPO,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    records = [json.loads(line) for line in log.read_text().splitlines()]
    core = [r for r in records if r["logger"] == MAVSDK_LOGGER and "MAVSDK version" in r["message"]]
    assert core and core[0]["mavsdk_level"] == "INFO", records
    assert "[Info" not in done.stderr + done.stdout, "the core printed nothing itself"
    assert done.stdout == ""
    assert ("MAVSDK version" in done.stderr) is verbose


@pytest.mark.parametrize("name, level, shown", [
    (MAVSDK_LOGGER, logging.INFO, False),
    (MAVSDK_LOGGER, logging.DEBUG, False),
    (MAVSDK_LOGGER, logging.WARNING, True),
    ("autonomy.app.app", logging.INFO, True),
])  # fmt: skip
def test_the_console_shows_only_the_mavsdk_core_warnings(name, level, shown):
    record = logging.LogRecord(name, level, __file__, 1, "a line", None, None)
    assert quiet_mavsdk(record) is shown
