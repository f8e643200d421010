"""``wildlive preflight --config FILE``: a PASS/WARN/FAIL table; exit status 1 when any check FAILs."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from autonomy.cli.errors import CliError, ExitCode
from autonomy.preflight.runner import run_preflight


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "preflight",
        help="check config, link security, model, camera, disk, vehicle, RTL altitude, mission plan and clock before take-off",
    )
    parser.add_argument("--config", required=True, help="the configuration the mission will fly with")
    parser.add_argument("--json", metavar="FILE", help="also write the results as JSON to FILE")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not Path(args.config).is_file():
        raise CliError(f"{args.config}: no such configuration file")
    report = run_preflight(args.config)
    print(report.table(), flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(report.as_dict(), indent=2) + "\n")
    return ExitCode.OK if report.ok else ExitCode.CHECK_FAILED
