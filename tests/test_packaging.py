"""A wheel built from the checkout, installed into a fresh virtual environment and run from another folder, works.

The fresh environment sees the dependencies already installed for these tests (a ``.pth`` line adding their
site-packages folder, which does not run that folder's own ``.pth`` files, so an editable install of the checkout
stays out of it) but not the checkout: what it runs is what the wheel holds.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import tomllib
from dataclasses import dataclass
from pathlib import Path

import av
import pytest
import yaml

from autonomy.config import AppConfig
from autonomy.mission import load_profile

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("autonomy", "configs", "perception", "sim")
NOT_SOURCE = (".git", ".venv", "build", "*.egg-info", "__pycache__", ".pytest_cache", "runs", "out")


@dataclass(frozen=True)
class Installed:
    python: Path
    wildlive: Path
    site_packages: Path
    cwd: Path
    env: dict[str, str]

    def run(self, *args: str | Path, program: Path | None = None) -> subprocess.CompletedProcess:
        return subprocess.run(
            [str(program or self.wildlive), *map(str, args)],
            cwd=self.cwd,
            env=self.env,
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )

    def python_prints(self, code: str) -> str:
        done = self.run("-c", code, program=self.python)
        assert done.returncode == 0, done.stderr
        return done.stdout.strip()


def _check(command: list[str | Path]) -> None:
    done = subprocess.run([str(part) for part in command], capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, f"{' '.join(map(str, command))}\n{done.stdout}\n{done.stderr}"


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Installed:
    pytest.importorskip("pip", reason="building the wheel needs pip in the test environment")
    root = tmp_path_factory.mktemp("packaging")
    # A copy of the sources, so that neither a stale build/ folder nor the build's own outputs touch the checkout.
    source = root / "source"
    shutil.copytree(REPO, source, ignore=shutil.ignore_patterns(*NOT_SOURCE))
    _check([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--wheel-dir", root / "wheels", source])
    (wheel,) = (root / "wheels").glob("wildlive-*.whl")

    fresh = root / "venv"
    _check([sys.executable, "-m", "venv", "--without-pip", fresh])
    python = fresh / "bin" / "python"
    env = {key: value for key, value in os.environ.items() if key not in ("PYTHONPATH", "PYTHONHOME")}
    site_packages = Path(
        subprocess.run(
            [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            env=env,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    )
    dependencies = dict.fromkeys(sysconfig.get_paths()[key] for key in ("purelib", "platlib"))
    (site_packages / "test_dependencies.pth").write_text("".join(f"{folder}\n" for folder in dependencies))
    _check([sys.executable, "-m", "pip", "--python", python, "install", "--quiet", "--no-deps", wheel])

    cwd = root / "elsewhere"
    cwd.mkdir()
    return Installed(python, fresh / "bin" / "wildlive", site_packages.resolve(), cwd, env)


def test_the_fresh_environment_runs_the_wheel_not_the_checkout(installed: Installed):
    code = (
        "import importlib, sys; from configs import shipped; "
        f"print('\\n'.join([*(importlib.import_module(p).__file__ for p in {PACKAGES!r}), "
        "str(shipped('default.yaml'))]))"
    )
    for file in map(Path, installed.python_prints(code).splitlines()):
        assert file.resolve().is_relative_to(installed.site_packages), file
        assert file.is_file()


def test_config_show_prints_the_defaults(installed: Installed):
    done = installed.run("config", "show")
    assert done.returncode == 0, done.stderr
    assert yaml.safe_load(done.stdout) == AppConfig().model_dump(mode="json")


def test_the_default_mission_profile_is_found_in_the_package(installed: Installed):
    name = installed.python_prints(
        "from autonomy.config import AppConfig; from autonomy.mission import "
        "load_profile; print(load_profile(AppConfig().app.profile).name)"
    )
    assert name == load_profile(REPO / AppConfig().app.profile).name


def test_sim_render_takes_a_shipped_scenario_by_name(installed: Installed):
    out = installed.cwd / "render"
    done = installed.run("sim", "render", "herd_crossing", "--out", out, "--resolution", "hd", "--frames", "2")
    assert done.returncode == 0, done.stderr
    with av.open(str(out / "video.mp4")) as container:
        frames = list(container.decode(video=0))
    assert [(frame.width, frame.height) for frame in frames] == [(1920, 1080)] * 2
    assert yaml.safe_load((out / "scenario.yaml").read_text())["name"] == "herd_crossing"
    assert (out / "gt" / "gt.txt").read_text().strip()


def test_demo_help(installed: Installed):
    done = installed.run("demo", "--help")
    assert done.returncode == 0, done.stderr
    assert "--world" in done.stdout and "--profile" in done.stdout


def test_version(installed: Installed):
    if "--version" not in installed.run("--help").stdout:
        pytest.skip("this wildlive has no --version flag")
    done = installed.run("--version")
    assert done.returncode == 0, done.stderr
    with open(REPO / "pyproject.toml", "rb") as handle:
        version = tomllib.load(handle)["project"]["version"]
    assert version in done.stdout
