"""Strict YAML-backed configuration models shared by every layer.

Every model forbids unknown keys, so a typo in a field config fails loudly
instead of silently falling back to a default.
"""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError

M = TypeVar("M", bound=BaseModel)


class ConfigError(ValueError):
    """A configuration file could not be read or does not fit its schema."""


class StrictModel(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


def format_validation_error(source: str, error: ValidationError) -> str:
    lines = []
    for item in error.errors():
        path = ".".join(str(part) for part in item["loc"]) or "<root>"
        message = item["msg"]
        if item["type"] == "extra_forbidden":
            message = "unknown key"
        elif "input" in item and item["type"] not in ("missing",):
            message = f"{message}, got {item['input']!r}"
        lines.append(f"{source}: {path}: {message}")
    return "\n".join(lines)


def read_yaml_mapping(path: Path) -> dict:
    try:
        text = Path(path).read_text()
    except FileNotFoundError as exc:
        raise ConfigError(f"{path}: file not found") from exc
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc.strerror}") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: invalid YAML: {exc}") from exc
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping, got {type(data).__name__}")
    return data


def validate_mapping(data: dict, model: type[M], source: str) -> M:
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(source, exc)) from None


def load_yaml(path: Path | str, model: type[M]) -> M:
    """Load ``path`` into ``model``; errors name the file and the key path."""
    path = Path(path)
    return validate_mapping(read_yaml_mapping(path), model, str(path))


def _yaml_scalar(value: object) -> str:
    if isinstance(value, Enum):
        value = value.value
    if isinstance(value, tuple):
        value = list(value)
    text = yaml.safe_dump(value, default_flow_style=True, width=10_000).strip()
    return text.removesuffix("\n...").removesuffix(" ...")


def defaults_yaml(model: type[BaseModel], indent: int = 0) -> str:
    """Every default of ``model`` as commented YAML, one line per key."""
    lines: list[str] = []
    pad = "  " * indent
    instance = model()
    for name, info in model.model_fields.items():
        value = getattr(instance, name)
        comment = f"  # {info.description}" if info.description else ""
        if isinstance(value, BaseModel):
            lines.append(f"{pad}{name}:{comment}")
            lines.append(defaults_yaml(type(value), indent + 1))
        else:
            lines.append(f"{pad}{name}: {_yaml_scalar(value)}{comment}")
    return "\n".join(lines)
