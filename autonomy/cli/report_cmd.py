"""``wildlive report``: the post-flight report of a run folder."""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path

from autonomy.cli.errors import CliError
from autonomy.cli.progress import bar

log = logging.getLogger(__name__)


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "report",
        help="build the post-flight report of a run folder (report.html, map.png, annotated.mp4)",
        description="Build the post-flight report of a run folder made by wildlive run, demo or replay: "
        "report.html (one file, images embedded, opens offline) and map.png in the run folder, and with "
        "--video (or where the run kept its frames) annotated.mp4.",
    )
    parser.add_argument("run_dir", metavar="RUN_DIR", help="the run folder")
    parser.add_argument("--out", metavar="FILE.html", help="where to write the page (default RUN_DIR/report.html)")
    parser.add_argument("--video", action="store_true", help="also write annotated.mp4 from the run's video")
    parser.add_argument("--json", action="store_true", help="print the written paths as JSON")
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from autonomy.report import ReportError, RunFolderError, write_report

    started = time.perf_counter()
    try:
        with bar(None, "report video", say_empty=False) as stage:
            files = write_report(
                Path(args.run_dir), args.out, video=True if args.video else None, progress=lambda _: stage.update()
            )
    except (RunFolderError, ReportError) as exc:
        raise CliError(str(exc)) from None
    seconds = time.perf_counter() - started
    written = {
        "report": str(files.html),
        "map": str(files.map_png),
        "video": str(files.video) if files.video else None,
        "seconds": round(seconds, 2),
    }
    if args.json:
        print(json.dumps(written, indent=2))
    else:
        print(f"report: {files.html} ({seconds:.1f} s)")
    return 0


def report_after_run(out: Path) -> None:
    """The post-flight report that demo and replay write by default; a failure to draw it is logged, not the
    run's verdict."""
    from autonomy.report import ReportError, RunFolderError, write_report

    started = time.perf_counter()
    try:
        with bar(None, "report video", say_empty=False) as stage:
            files = write_report(out, progress=lambda _: stage.update())
    except (ReportError, RunFolderError, OSError) as exc:
        log.warning("no report: %s", exc)
        return
    print(f"report: {files.html} ({time.perf_counter() - started:.1f} s)")
