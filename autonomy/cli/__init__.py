"""Track wildlife from a drone: fly the onboard service, try it in simulation, and score the results.

Run `wildlive COMMAND --help` for one command's options. Exit status: 0 success,
1 the command ran and a check failed, 2 a usage, configuration or input error,
130 interrupted.
"""

from __future__ import annotations

import argparse
import sys

from perception.configuration import ConfigError

from autonomy.cli import config_cmd, dataset_cmd, demo_cmd, detect_cmd, eval_cmd, export_cmd, sim_cmd, track_cmd
from autonomy.cli import preflight_cmd
from autonomy.cli import replay_cmd, report_cmd, run_cmd
from autonomy.cli.console import configure_console, mavsdk_core_log
from autonomy.cli.errors import CheckFailed, CliError, ExitCode, os_error_line

COMMANDS = (
    config_cmd,
    sim_cmd,
    demo_cmd,
    eval_cmd,
    detect_cmd,
    track_cmd,
    dataset_cmd,
    export_cmd,
    preflight_cmd,
    run_cmd,
    replay_cmd,
    report_cmd,
)
VERBOSE_HELP = "debug logging, the MAVSDK core's own lines included"


class _CommandParser(argparse.ArgumentParser):
    """A subcommand's parser: takes ``-v`` after the command too (``wildlive demo -v``)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        # SUPPRESS: without -v here, the subcommand leaves the top-level -v as it was.
        self.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS, help=VERBOSE_HELP)


def version() -> str:
    """The installed distribution's version; the package's own when it runs from a source tree."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as installed_version

    try:
        return installed_version("wildlive")
    except PackageNotFoundError:
        import autonomy

        return autonomy.__version__


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wildlive", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("-v", "--verbose", action="store_true", help=VERBOSE_HELP)
    parser.add_argument("--version", action="version", version=f"wildlive {version()}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_CommandParser)
    for module in COMMANDS:
        module.register(commands)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    configure_console(args.verbose)
    try:
        with mavsdk_core_log():
            return int(args.func(args) or ExitCode.OK)
    except CheckFailed as exc:
        print(f"wildlive: {exc}", file=sys.stderr)
        return ExitCode.CHECK_FAILED
    except (CliError, ConfigError) as exc:
        print(f"wildlive: error: {exc}", file=sys.stderr)
        return ExitCode.USAGE
    except OSError as exc:
        # An unreadable input or an unwritable output named on the command line, not a bug.
        print(f"wildlive: error: {os_error_line(exc)}", file=sys.stderr)
        return ExitCode.USAGE
    except KeyboardInterrupt:
        print("wildlive: interrupted", file=sys.stderr)
        return ExitCode.INTERRUPTED
