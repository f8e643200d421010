"""``wildlive sim render|vehicle``: the simulated world and vehicle."""

from __future__ import annotations

import argparse

from autonomy.cli import sim_render, sim_vehicle


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("sim", help="synthetic world and simulated vehicle")
    sub = parser.add_subparsers(dest="sim_command", required=True, metavar="ACTION")
    sim_render.register(sub)
    sim_vehicle.register(sub)
