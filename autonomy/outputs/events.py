"""Typed records of ``events.jsonl``: mode changes, governor interventions, failsafes."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum
from types import MappingProxyType

from autonomy.outputs.jsonable import to_jsonable

_KIND_PATTERN = re.compile(r"^[a-z][a-z0-9_]*$")
_RESERVED = frozenset({"time_s", "kind"})


class EventKind(str, Enum):
    MODE_CHANGE = "mode_change"
    GOVERNOR_INTERVENTION = "governor_intervention"
    FAILSAFE = "failsafe"
    FAILSAFE_CLEARED = "failsafe_cleared"
    LINK_LOST = "link_lost"
    LINK_RESTORED = "link_restored"
    PERCEPTION_ERROR = "perception_error"
    PERCEPTION_RESTARTED = "perception_restarted"
    CAMERA_ENDED = "camera_ended"
    FORCED = "forced"
    PREFLIGHT_FORCED = "preflight_forced"  # armed although preflight failed (--force)
    SHUTDOWN = "shutdown"


@dataclass(frozen=True)
class RunEvent:
    """One line of ``events.jsonl``: ``{"time_s": ..., "kind": ..., **fields}``.

    ``kind`` is an :class:`EventKind` or another snake_case word, so a layer
    can log a kind this module does not know yet.
    """

    time_s: float
    kind: EventKind | str
    fields: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not math.isfinite(self.time_s):
            raise ValueError(f"event time_s must be finite, got {self.time_s}")
        kind = self.kind.value if isinstance(self.kind, EventKind) else str(self.kind)
        if not _KIND_PATTERN.match(kind):
            raise ValueError(f"event kind must be a snake_case word, got {self.kind!r}")
        clash = _RESERVED.intersection(self.fields)
        if clash:
            raise ValueError(f"event fields may not be named {sorted(clash)}")
        object.__setattr__(self, "fields", MappingProxyType(dict(self.fields)))

    @property
    def kind_name(self) -> str:
        return self.kind.value if isinstance(self.kind, EventKind) else str(self.kind)

    def to_json_line(self) -> str:
        record = {"time_s": self.time_s, "kind": self.kind_name, **to_jsonable(dict(self.fields))}
        return json.dumps(record, allow_nan=False, separators=(",", ":"))


def describe_event(kind: EventKind | str, fields: Mapping[str, object]) -> str:
    """An event as one line for people: its kind, then each field as key=value (quoted when it has spaces)."""
    name = kind.value if isinstance(kind, EventKind) else str(kind)
    return " ".join([name, *(f"{key}={_plain(value)}" for key, value in fields.items() if value is not None)])


def _plain(value: object) -> str:
    value = to_jsonable(value)
    if isinstance(value, str) and value and not any(c.isspace() or c in '="' for c in value):
        return value
    return json.dumps(value, ensure_ascii=False, separators=(",", ":"))
