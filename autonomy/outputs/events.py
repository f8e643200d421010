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
    FORCED = "forced"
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
