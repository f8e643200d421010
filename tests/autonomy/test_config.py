from pathlib import Path

import pytest

from autonomy.cli import main
from autonomy.config import DEFAULT_CONFIG_PATH, AppConfig, load_config, override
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


def test_an_override_is_applied_and_validated():
    config = override(AppConfig(), {"app.control_rate_hz": 20, "detector.model": "m.onnx"})
    assert config.app.control_rate_hz == 20.0 and config.detector.model == "m.onnx"
    assert config.camera == AppConfig().camera, "the rest is kept"


@pytest.mark.parametrize("updates, named", [
    ({"app.control_rate_hz": -5}, "app.control_rate_hz"),
    ({"app.control_rate_hz": "fast"}, "app.control_rate_hz"),
    ({"app.no_such_key": 1}, "app.no_such_key: unknown key"),
    ({"no_section.key": 1}, "no_section.key: unknown key"),
    ({"app.control_rate_hz.deeper": 1}, "app.control_rate_hz.deeper: unknown key"),
    # The whole configuration is validated again, its cross-section rules included.
    ({"app.max_animal_speed_mps": 40.0}, "app.max_animal_speed_mps"),
])  # fmt: skip
def test_a_bad_override_is_refused_naming_the_key(updates, named):
    with pytest.raises(ConfigError) as refused:
        override(AppConfig(), updates, source="--flag")
    assert str(refused.value).startswith("--flag: ") and named in str(refused.value)


def test_an_override_takes_a_whole_section():
    camera = override(AppConfig().camera, {"hfov_deg": 60.0})
    assert override(AppConfig(), {"camera": camera}).camera.hfov_deg == 60.0


def test_an_override_leaves_what_the_file_did_not_set_unset(tmp_path: Path):
    path = tmp_path / "c.yaml"
    path.write_text("camera:\n  hfov_deg: 70\n")
    config = override(load_config(path), {"app.control_rate_hz": 20})
    assert config.camera.model_fields_set == {"hfov_deg"}, "the camera size is still the frames' to give"
    assert config.app.model_fields_set == {"control_rate_hz"}
