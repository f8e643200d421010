"""wildlive preflight --config FILE: a PASS/WARN/FAIL table; exit status 1 when any check FAILs."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from autonomy.cli.errors import CliError, ExitCode
from autonomy.preflight.runner import run_preflight

STDOUT = "-"


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "preflight",
        help="check config, link security, model, camera, disk, vehicle, RTL altitude, mission plan and clock before take-off",
    )
    parser.add_argument("--config", required=True, help="the configuration the mission will fly with")
    parser.add_argument(
        "--json",
        nargs="?",
        const=STDOUT,
        metavar="FILE",
        help="print the results as JSON on standard output, the table going to standard error; "
        "--json FILE writes the JSON to FILE instead, the table staying on standard output",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not Path(args.config).is_file():
        raise CliError(f"{args.config}: no such configuration file")
    report = run_preflight(args.config)
    results = json.dumps(report.as_dict(), indent=2) + "\n"
    print(report.table(), file=sys.stderr if args.json == STDOUT else sys.stdout, flush=True)
    if args.json == STDOUT:
        sys.stdout.write(results)
    elif args.json:
        Path(args.json).write_text(results)
    return ExitCode.OK if report.ok else ExitCode.CHECK_FAILED
