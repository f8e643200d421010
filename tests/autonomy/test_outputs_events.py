"""Event kinds, and how an event reads on the console."""

from __future__ import annotations

import ast

import pytest

from autonomy.outputs.events import EventKind, describe_event
from tests.helpers import REPO

EMITTERS = ("_event", "log_event", "RunEvent")  # the calls that name an event kind


def emitted_kinds(source: str) -> list[ast.expr]:
    """The kind argument of every call in ``source`` that emits an event."""
    kinds = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Call):
            continue
        name = node.func.attr if isinstance(node.func, ast.Attribute) else getattr(node.func, "id", None)
        if name == "_event" and node.args:
            kinds.append(node.args[0])
        elif name in ("log_event", "RunEvent") and len(node.args) > 1:
            kinds.append(node.args[1])
        kinds += [keyword.value for keyword in node.keywords if name in EMITTERS and keyword.arg == "kind"]
    return kinds


def kind_names(expression: ast.expr) -> list[str] | None:
    """The EventKind members an expression can be (``EventKind.X`` or a conditional of them); None for a literal."""
    if isinstance(expression, ast.Attribute) and isinstance(expression.value, ast.Name):
        return [expression.attr] if expression.value.id == "EventKind" else None
    if isinstance(expression, ast.IfExp):
        body, orelse = kind_names(expression.body), kind_names(expression.orelse)
        return None if body is None or orelse is None else body + orelse
    if isinstance(expression, ast.Name):
        return []  # a variable: its assignment is itself checked where it names the kind
    return None


def test_every_event_kind_the_app_logs_is_an_event_kind():
    sources = sorted((REPO / "autonomy").rglob("*.py"))
    checked = 0
    for path in sources:
        for kind in emitted_kinds(path.read_text(encoding="utf-8")):
            names = kind_names(kind)
            assert names is not None, f"{path.relative_to(REPO)}:{kind.lineno}: an event kind that is no EventKind"
            assert all(name in EventKind.__members__ for name in names), f"{path.relative_to(REPO)}:{kind.lineno}"
            checked += 1
    assert checked >= 15, "the app's events were found"


@pytest.mark.parametrize("source", [
    "self._event('camera_ended', detail='x')",
    "writer.log_event(now, 'heartbeat')",
    "RunEvent(0.0, kind='odd')",
    "self._event(EventKind.NO_SUCH_KIND)",
])  # fmt: skip
def test_the_check_flags_a_kind_named_by_a_string(source):
    kinds = emitted_kinds(source)
    assert kinds and any(kind_names(k) is None or not set(kind_names(k)) <= set(EventKind.__members__) for k in kinds)


def test_an_event_reads_with_its_fields():
    line = describe_event(
        EventKind.MODE_CHANGE,
        {
            "source": "mission",
            "mode_from": "search",
            "to": "follow",
            "reason": "herd found",
            "speed": 2.5,
            "none": None,
        },
    )
    assert line == 'mode_change source=mission mode_from=search to=follow reason="herd found" speed=2.5'
    assert describe_event(EventKind.SHUTDOWN, {}) == "shutdown"
    assert describe_event("failsafe", {"reasons": ["a", "b"]}) == 'failsafe reasons=["a","b"]'
