"""``wildlive config show|defaults``."""

from __future__ import annotations

import argparse

import yaml

from perception.configuration import defaults_yaml

from autonomy.config import AppConfig, load_config


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("config", help="inspect the configuration")
    sub = parser.add_subparsers(dest="config_command", required=True, metavar="ACTION")
    show = sub.add_parser("show", help="print the resolved configuration")
    show.add_argument("file", nargs="?", help="YAML file (default: built-in defaults)")
    show.set_defaults(func=_show)
    defaults = sub.add_parser("defaults", help="print every default as commented YAML")
    defaults.set_defaults(func=_defaults)


def _show(args: argparse.Namespace) -> int:
    config = load_config(args.file)
    print(yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False), end="")
    return 0


def _defaults(args: argparse.Namespace) -> int:
    print(defaults_yaml(AppConfig))
    return 0
