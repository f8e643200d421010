"""Tracker benchmark pieces: the timed decode-detect-track loop, the Table 1 markdown and the fps/IDF1 plot."""

from perception.benchmark.pipeline import PipelineRun, TrackerSpec, parse_tracker_spec, run_pipeline
from perception.benchmark.plot import draw_fps_idf1_plot
from perception.benchmark.report import BenchRow, markdown_table

__all__ = [
    "BenchRow",
    "PipelineRun",
    "TrackerSpec",
    "draw_fps_idf1_plot",
    "markdown_table",
    "parse_tracker_spec",
    "run_pipeline",
]
