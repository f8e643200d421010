"""The post-flight report of a run folder: ``report.html``, ``map.png`` and, where frames were kept, ``annotated.mp4``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from autonomy.outputs.atomic import atomic_write_text
from autonomy.report.animals import confirmed_animals
from autonomy.report.figures import ReportError, png_bytes
from autonomy.report.page import animals_table, image_tag, page, summary_table
from autonomy.report.plan_map import MAP_DPI, draw_map
from autonomy.report.run_record import RunFolderError, RunRecord, read_run
from autonomy.report.time_plots import PANELS
from autonomy.report.video import kept_video, write_annotated

REPORT_HTML = "report.html"
MAP_PNG = "map.png"

SECTION_SUMMARY = "Summary"
SECTION_MAP = "Map"
SECTION_ANIMALS = "Confirmed animals"


@dataclass(frozen=True)
class ReportFiles:
    html: Path
    map_png: Path
    video: Path | None


def write_report(
    run_dir: Path | str, html_path: Path | str | None = None, video: bool | None = None, progress=None
) -> ReportFiles:
    """Build ``report.html`` (default in the run folder) and ``map.png`` for the run folder ``run_dir``.

    ``video``: True writes ``annotated.mp4`` (an error where the run kept no video), False does not, None (the
    default) does where the run kept its video. ``progress(frame)`` is called once per annotated frame.
    """
    record = read_run(run_dir)
    annotated = None
    if video or (video is None and kept_video(record.folder, record.summary) is not None):
        annotated = write_annotated(record.folder, record.summary, progress)
    html_path = Path(html_path) if html_path is not None else record.folder / REPORT_HTML
    map_path = record.folder / MAP_PNG
    map_png = png_bytes(draw_map(record))
    map_path.write_bytes(map_png)
    sections = [
        (SECTION_SUMMARY, summary_table(record.summary)),
        (SECTION_MAP, image_tag(map_png, "plan view of the run")),
    ]
    for title, panel in PANELS:
        sections.append((title, image_tag(png_bytes(panel(record, title)), title)))
    sections.append((SECTION_ANIMALS, animals_table(confirmed_animals(record))))
    html_path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(html_path, page(f"Run {record.folder.name}", sections, record.notes))
    return ReportFiles(html_path, map_path, annotated)


__all__ = ["MAP_DPI", "ReportError", "ReportFiles", "RunFolderError", "RunRecord", "read_run", "write_report"]
