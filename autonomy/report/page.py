"""``report.html``: one self-contained page, its images embedded, readable offline on a field laptop."""

from __future__ import annotations

import base64
import html
import json

from autonomy.report.animals import AnimalRow

STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 1100px; color: #222; }
h1 { font-size: 1.4em; } h2 { font-size: 1.15em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; font-size: 0.9em; } td, th { padding: 0.2em 0.7em; border-bottom: 1px solid #eee; }
th { text-align: left; background: #f4f4f4; } td.n { text-align: right; font-variant-numeric: tabular-nums; }
img { max-width: 100%; } .note { color: #666; font-size: 0.9em; }
"""


def image_tag(png: bytes, alt: str) -> str:
    data = base64.b64encode(png).decode("ascii")
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'


def summary_table(summary: dict[str, object]) -> str:
    rows = "".join(
        f"<tr><th>{html.escape(str(key))}</th><td>{html.escape(_value(value))}</td></tr>"
        for key, value in summary.items()
    )
    return f"<table>{rows}</table>"


def animals_table(animals: list[AnimalRow]) -> str:
    if not animals:
        return '<p class="note">No animal was confirmed in this run.</p>'
    head = (
        "id",
        "species",
        "first seen (s)",
        "last seen (s)",
        "last position",
        "north (m)",
        "east (m)",
        "error (m)",
        "geotags",
    )
    body = []
    for a in animals:
        where = "" if a.last_lat_lon is None else f"{a.last_lat_lon[0]:.6f}, {a.last_lat_lon[1]:.6f}"
        cells = (
            str(a.track_id),
            a.species,
            f"{a.first_seen_s:.1f}",
            f"{a.last_seen_s:.1f}",
            where,
            f"{a.last_north_m:.1f}",
            f"{a.last_east_m:.1f}",
            f"{a.last_error_m:.1f}",
            str(a.geotags),
        )
        body.append("<tr>" + "".join(f'<td class="n">{html.escape(c)}</td>' for c in cells) + "</tr>")
    return "<table><tr>" + "".join(f"<th>{h}</th>" for h in head) + "</tr>" + "".join(body) + "</table>"


def page(title: str, sections: list[tuple[str, str]], notes: tuple[str, ...]) -> str:
    """The whole document: ``sections`` are (heading, HTML body) in order."""
    parts = [f"<h1>{html.escape(title)}</h1>"]
    parts += [f'<p class="note">{html.escape(n)}</p>' for n in notes]
    for heading, body in sections:
        parts.append(f'<h2 id="{_anchor(heading)}">{html.escape(heading)}</h2>\n{body}')
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{html.escape(title)}</title><style>{STYLE}</style></head><body>\n"
        + "\n".join(parts)
        + "\n</body></html>\n"
    )


def _anchor(heading: str) -> str:
    return "".join(c if c.isalnum() else "-" for c in heading.lower())


def _value(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (dict, list)):
        return json.dumps(value)
    return str(value)
