"""The layering rules of DEVELOPERS.md, checked over the source of every module.

* perception imports none of autonomy, sim, asyncio, mavsdk or pymavlink;
* autonomy imports sim only in autonomy/cli/;
* sim imports no autonomy.

Every import counts: ``import x.y``, ``from x import y``, relative imports,
imports inside functions or under ``TYPE_CHECKING``, and
``importlib.import_module("x")`` with a literal name.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("perception", "autonomy", "sim")
FORBIDDEN = {
    "perception": ("autonomy", "sim", "asyncio", "mavsdk", "pymavlink"),
    "autonomy": ("sim",),
    "sim": ("autonomy",),
}
ALLOWED_IN = {("autonomy", "sim"): "autonomy.cli"}  # (layer, import) -> the one package that may


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_modules(source: str, module: str, is_package: bool) -> set[str]:
    """Absolute names of every module ``source`` (the code of ``module``) imports, wherever the import is."""
    package = module if is_package else module.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - (node.level - 1)]
                base = ".".join(part for part in (*anchor, base) if part)
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names if alias.name != "*")
        elif isinstance(node, ast.Call) and _is_dynamic_import(node.func) and node.args:
            name = node.args[0]
            if isinstance(name, ast.Constant) and isinstance(name.value, str):
                found.add(name.value)
    return found


def _is_dynamic_import(func: ast.expr) -> bool:
    if isinstance(func, ast.Name):
        return func.id in ("__import__", "import_module")
    return isinstance(func, ast.Attribute) and func.attr == "import_module"


def violations(source: str, module: str, is_package: bool = False) -> list[str]:
    """``module imports name`` for each import that breaks a layering rule."""
    layer = module.split(".")[0]
    broken = []
    for name in sorted(imported_modules(source, module, is_package)):
        for forbidden in FORBIDDEN.get(layer, ()):
            if name != forbidden and not name.startswith(forbidden + "."):
                continue
            allowed = ALLOWED_IN.get((layer, forbidden))
            if allowed and (module == allowed or module.startswith(allowed + ".")):
                continue
            broken.append(f"{module} imports {name}")
    return broken


def source_files() -> list[Path]:
    return sorted(path for package in PACKAGES for path in (ROOT / package).rglob("*.py"))


def test_every_package_is_checked():
    modules = {module_name(path) for path in source_files()}
    assert {"perception", "autonomy", "autonomy.cli", "sim"} <= modules
    assert len(modules) > 100, "the walk found the source tree"


def test_the_layers_import_only_downwards():
    broken = [
        line
        for path in source_files()
        for line in violations(path.read_text(encoding="utf-8"), module_name(path), path.name == "__init__.py")
    ]
    assert broken == []


@pytest.mark.parametrize("module, source", [
    ("perception.tracker.tracker", "import autonomy\n"),
    ("perception.tracker.tracker", "import sim.world.renderer as r\n"),
    ("perception.tracker.tracker", "from autonomy.config import AppConfig\n"),
    ("perception.pipeline.pipeline", "def run():\n    import asyncio\n"),
    ("perception.frames", "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from mavsdk import System\n"),
    ("perception.frames", "from pymavlink import mavutil\n"),
    ("perception.frames", "import importlib\nimportlib.import_module('sim.vehicle')\n"),
    ("autonomy.app.app", "from sim.vehicle import SimVehicle\n"),
    ("autonomy.app.app", "def f():\n    from sim import closed_loop\n"),
    ("autonomy", "from sim import *\n"),
    ("sim.world.world", "from autonomy.outputs import layout\n"),
])  # fmt: skip
def test_the_checker_flags_a_forbidden_import(module, source):
    assert violations(source, module) != []


@pytest.mark.parametrize("module, source", [
    ("autonomy.cli.demo_cmd", "from sim.vehicle import SimVehicle\n"),
    ("autonomy.cli", "def f():\n    import sim.world\n"),
    ("perception.tracker.tracker", "from . import association\nfrom ..types import Track\n"),
    ("perception.tracker.tracker", "import simplejson\nimport asyncio_extra\n"),
    ("sim.world.world", "from perception.camera import CameraConfig\n"),
    ("autonomy.app.app", "import asyncio\nfrom mavsdk import System\n"),
])  # fmt: skip
def test_the_checker_lets_an_allowed_import_through(module, source):
    assert violations(source, module) == []


def test_relative_imports_resolve_against_the_module_package():
    assert imported_modules("from ..types import Track\n", "perception.tracker.tracker", False) >= {"perception.types"}
    assert imported_modules("from .config import X\n", "perception.tracker", True) >= {"perception.tracker.config"}
