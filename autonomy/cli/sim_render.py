"""``wildlive sim render SCENARIO.yaml --out DIR``: render a scenario with exact ground truth."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from configs import shipped_names

from autonomy.cli.errors import CliError
from autonomy.cli.progress import bar

if TYPE_CHECKING:
    from sim.world.recording import RenderSummary


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "render", help="render a scenario to video or frames with MOT ground truth, masks and telemetry"
    )
    parser.add_argument(
        "scenario",
        metavar="SCENARIO",
        help=f"scenario YAML file, or the name of a shipped scenario ({', '.join(shipped_names('scenarios'))})",
    )
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder (created)")
    parser.add_argument(
        "--resolution",
        metavar="4k|hd",
        help="4k (3840x2160) or hd (1920x1080); the scenario's camera size when omitted",
    )
    parser.add_argument(
        "--frames", type=int, metavar="N", help="number of frames; the scenario's duration when omitted"
    )
    parser.add_argument("--seed", type=int, metavar="N", help="random seed; the scenario's seed when omitted")
    parser.add_argument(
        "--format", choices=("video", "frames"), default="video", help="H.264 video.mp4 (default) or frames/NNNNNN.png"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # The renderer loads the whole simulated world: only when this command runs, not for `wildlive run`.
    from sim.scenario import load_scenario
    from sim.world.recording import render_sequence, resolve_scenario

    if args.frames is not None and args.frames < 1:
        raise CliError(f"--frames must be at least 1, got {args.frames}")
    if args.seed is not None and not 0 <= args.seed < 2**31:
        raise CliError(f"--seed must be in [0, 2**31), got {args.seed}")
    scenario = load_scenario(args.scenario)
    try:
        scenario = resolve_scenario(scenario, args.resolution, args.frames, args.seed)
    except ValueError as exc:  # e.g. a --resolution that is neither 4k nor hd
        raise CliError(str(exc)) from None
    if args.out.exists() and not args.out.is_dir():
        raise CliError(f"--out {args.out}: exists and is not a folder")
    with bar(scenario.frame_count, "sim render") as progress:
        try:
            summary = render_sequence(scenario, args.out, args.format, lambda done: progress.update(done - progress.n))
        except ValueError as exc:  # a valid scenario the camera cannot render, e.g. one that shows the horizon
            raise CliError(f"{args.scenario}: {exc}") from None
    print(describe(summary, scenario.name))
    return 0


def describe(summary: RenderSummary, name: str) -> str:
    media = "video.mp4" if "video.mp4" in summary.files else "frames/"
    return (
        f"rendered {name}: {summary.frames} frames {summary.width}x{summary.height} at {summary.fps:g} fps, "
        f"{summary.animals} animals, {summary.gt_rows} GT boxes ({summary.drawn_as['cutout']} real cut-outs, "
        f"{summary.drawn_as['sprite']} sprites) in {summary.seconds:.1f} s "
        f"({summary.render_fps:.1f} frames/s)\n"
        f"  {summary.out_dir}/{media}\n"
        f"  {summary.out_dir}/gt/gt.txt  masks/  animals.csv  telemetry.jsonl  scenario.yaml"
    )
