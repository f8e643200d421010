"""``wildlive demo``: the single end-to-end entry point (for now: a short synthetic render)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from sim.scenario import load_scenario
from sim.world.recording import render_sequence, resolve_scenario

from autonomy.cli.errors import CliError
from autonomy.cli.sim_render import describe

_SCENARIO = Path(__file__).resolve().parents[2] / "configs" / "scenarios" / "mixed_species.yaml"
_DEMO_FRAMES = 90  # three seconds at 30 fps: quick on two cores, long enough to see the herds move


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("demo", help="render a short HD synthetic scenario and summarise it")
    parser.add_argument("--out", type=Path, metavar="DIR", help="output folder (default runs/demo-<timestamp>/)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not _SCENARIO.is_file():
        raise CliError(f"demo scenario missing: {_SCENARIO}")
    out = args.out or Path("runs") / time.strftime("demo-%Y%m%d-%H%M%S")
    scenario = resolve_scenario(load_scenario(_SCENARIO), "hd", _DEMO_FRAMES)
    summary = render_sequence(scenario, out)
    print(describe(summary, scenario.name))
    print("  (later issues grow this demo into the closed-loop mission)")
    return 0
