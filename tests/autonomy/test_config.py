from pathlib import Path

import pytest

from autonomy.cli import main
from autonomy.config import DEFAULT_CONFIG_PATH, AppConfig, load_config
from perception.configuration import ConfigError, defaults_yaml


def test_default_yaml_lists_every_default_with_a_comment():
    text = DEFAULT_CONFIG_PATH.read_text()
    assert text.strip() == defaults_yaml(AppConfig).strip(), (
        "configs/default.yaml is out of date: regenerate it with `wildlive config defaults`"
    )
    for line in text.splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            assert "  # " in line, f"default without a comment: {line!r}"


def test_default_yaml_loads_to_the_schema_defaults():
    assert load_config(DEFAULT_CONFIG_PATH) == AppConfig()


def test_out_of_range_value_names_file_and_key(tmp_path: Path):
    bad = tmp_path / "x.yaml"
    bad.write_text("camera:\n  hfov_deg: 200\n")
    with pytest.raises(ConfigError) as err:
        load_config(bad)
    message = str(err.value)
    assert f"{bad}: camera.hfov_deg:" in message
    assert "200" in message


def test_unknown_key_is_an_error_naming_it(tmp_path: Path):
    bad = tmp_path / "typo.yaml"
    bad.write_text("tracker:\n  points_per_trak: 5\n")
    with pytest.raises(ConfigError, match=r"tracker\.points_per_trak: unknown key"):
        load_config(bad)


def test_wrong_type_is_an_error(tmp_path: Path):
    bad = tmp_path / "type.yaml"
    bad.write_text("camera:\n  width: wide\n")
    with pytest.raises(ConfigError, match=r"camera\.width"):
        load_config(bad)


def test_config_show_prints_resolved_values(tmp_path: Path, capsys):
    good = tmp_path / "good.yaml"
    good.write_text("camera:\n  width: 1920\n  height: 1080\n")
    assert main(["config", "show", str(good)]) == 0
    out = capsys.readouterr().out
    assert "width: 1920" in out and "hfov_deg: 70.0" in out


def test_config_show_reports_missing_file(tmp_path: Path, capsys):
    assert main(["config", "show", str(tmp_path / "absent.yaml")]) == 2
    assert "absent.yaml: file not found" in capsys.readouterr().err
