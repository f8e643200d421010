"""The standoff section: limits of 0 need an explicit allow_unsafe_limits, top speeds."""

from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import ValidationError

from autonomy.cli import main
from autonomy.config import load_config
from autonomy.standoff import StandoffConfig, TopSpeeds
from perception.configuration import ConfigError


@pytest.mark.parametrize("key", ["min_distance_m", "min_agl_m", "approach_zone_m"])
def test_a_limit_of_zero_is_refused_naming_it(key):
    with pytest.raises(ValidationError, match=f"{key} = 0 .*allow_unsafe_limits"):
        StandoffConfig(**{key: 0.0})


@pytest.mark.parametrize("key", ["min_distance_m", "min_agl_m", "approach_zone_m"])
def test_a_limit_of_zero_is_taken_with_allow_unsafe_limits(key):
    assert getattr(StandoffConfig(**{key: 0.0}, allow_unsafe_limits=True), key) == 0.0


def test_a_config_file_with_a_zero_standoff_is_a_one_line_error(tmp_path: Path, capsys):
    bad = tmp_path / "zero.yaml"
    bad.write_text("standoff:\n  min_distance_m: 0\n")
    with pytest.raises(ConfigError, match=rf"{bad}: standoff: .*min_distance_m = 0"):
        load_config(bad)
    assert main(["config", "show", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "min_distance_m = 0" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_a_config_file_may_switch_a_limit_off_explicitly(tmp_path: Path):
    ok = tmp_path / "off.yaml"
    ok.write_text("standoff:\n  approach_zone_m: 0\n  allow_unsafe_limits: true\n")
    assert load_config(ok).standoff.approach_zone_m == 0.0


def test_top_speed_by_species_with_a_default_for_any_other():
    speeds = TopSpeeds()
    assert speeds.of("Zebra") == speeds.zebra and speeds.of("elephant") == speeds.elephant
    assert speeds.of("buffalo") == speeds.unknown >= max(speeds.zebra, speeds.giraffe, speeds.elephant)


def test_the_app_may_not_believe_in_animals_faster_than_the_governor_can_fly(tmp_path: Path):
    bad = tmp_path / "slow.yaml"
    bad.write_text("standoff:\n  cruise_speed_mps: 6\n")
    with pytest.raises(ConfigError, match=r"app\.max_animal_speed_mps \(8\) is above standoff\.cruise_speed_mps \(6\)"):
        load_config(bad)
    ok = tmp_path / "matched.yaml"
    ok.write_text("standoff:\n  cruise_speed_mps: 6\napp:\n  max_animal_speed_mps: 6\n")
    assert load_config(ok).app.max_animal_speed_mps == 6.0
