"""The ``wildlive`` command: composes perception, autonomy and the simulator."""

from __future__ import annotations

import argparse
import logging
import sys

from perception.configuration import ConfigError

from autonomy.cli import config_cmd, dataset_cmd, demo_cmd, detect_cmd, eval_cmd, export_cmd, sim_cmd, track_cmd
from autonomy.cli import preflight_cmd
from autonomy.cli import replay_cmd, report_cmd, run_cmd
from autonomy.cli.errors import CliError, os_error_line


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="wildlive", description=__doc__)
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in (config_cmd, sim_cmd, demo_cmd, eval_cmd, detect_cmd, track_cmd, dataset_cmd, export_cmd, preflight_cmd, run_cmd, replay_cmd, report_cmd):
        module.register(commands)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format="%(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )
    try:
        return int(args.func(args) or 0)
    except (CliError, ConfigError) as exc:
        print(f"wildlive: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        # An unreadable input or an unwritable output named on the command line, not a bug.
        print(f"wildlive: error: {os_error_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("wildlive: interrupted", file=sys.stderr)
        return 130
