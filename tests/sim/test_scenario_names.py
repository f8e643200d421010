"""A scenario is given as a file, or by the name of one shipped in the package, from any working folder."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from autonomy.cli import main
from perception.configuration import ConfigError
from sim.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "configs" / "scenarios"
NAMES = sorted(path.stem for path in SCENARIOS.glob("*.yaml"))


@pytest.fixture
def elsewhere(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    folder = tmp_path / "elsewhere"
    folder.mkdir()
    monkeypatch.chdir(folder)
    return folder


@pytest.mark.parametrize("name", [n for n in NAMES if n != "vtol-log"])  # vtol-log flies a log from ../shared
def test_a_shipped_name_loads_its_file(name: str, elsewhere: Path):
    assert load_scenario(name) == load_scenario(SCENARIOS / f"{name}.yaml")


def test_a_file_is_loaded_even_where_its_name_is_a_shipped_one(elsewhere: Path):
    data = yaml.safe_load((SCENARIOS / "herd_crossing.yaml").read_text())
    data["seed"] += 1
    own = elsewhere / "herd_crossing.yaml"
    own.write_text(yaml.safe_dump(data))
    assert load_scenario(own).seed == load_scenario("herd_crossing").seed + 1
    assert load_scenario("herd_crossing.yaml").seed == data["seed"]


def test_an_unknown_name_lists_the_shipped_ones(elsewhere: Path):
    with pytest.raises(ConfigError) as raised:
        load_scenario("herd_crosing")
    message = str(raised.value)
    assert message.startswith("herd_crosing:")
    assert all(name in message for name in NAMES)


def test_a_missing_file_is_still_reported_as_that_file(elsewhere: Path):
    with pytest.raises(ConfigError, match=r"^configs/scenarios/absent\.yaml: file not found$"):
        load_scenario("configs/scenarios/absent.yaml")


def test_sim_render_takes_a_name(elsewhere: Path, capsys: pytest.CaptureFixture):
    assert main(["sim", "render", "herd_crossing", "--out", "scene", "--resolution", "hd", "--frames", "1"]) == 0
    assert yaml.safe_load((elsewhere / "scene" / "scenario.yaml").read_text())["name"] == "herd_crossing"
    assert "rendered herd_crossing: 1 frames 1920x1080" in capsys.readouterr().out
