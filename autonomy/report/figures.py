"""matplotlib, drawn off-screen: the report's one plotting tool (OpenCV stays the in-loop drawing tool)."""

from __future__ import annotations

import io

from autonomy.mission.machine import MissionPhase


class ReportError(RuntimeError):
    """The report cannot be built here (matplotlib missing, a run folder it cannot read)."""


PHASE_COLOURS = {
    MissionPhase.PREFLIGHT.value: "0.6",
    MissionPhase.TAKEOFF.value: "tab:olive",
    MissionPhase.TRANSIT.value: "tab:blue",
    MissionPhase.SEARCH.value: "tab:cyan",
    MissionPhase.OBSERVE.value: "tab:green",
    MissionPhase.FOLLOW.value: "tab:green",
    MissionPhase.ORBIT.value: "tab:green",
    MissionPhase.RTL.value: "tab:purple",
    MissionPhase.LAND.value: "tab:brown",
}


def pyplot():
    """matplotlib.pyplot on the Agg backend; ReportError naming the extra to install when it is absent."""
    try:
        import matplotlib
    except ImportError:
        raise ReportError("the report needs matplotlib: pip install 'wildlive[report]'") from None
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def figure(size_in: tuple[float, float], rows: int = 1, dpi: int = 110, **kwargs):
    """A new figure and its axes at ``dpi``, the resolution it is saved at."""
    fig, axes = pyplot().subplots(rows, 1, figsize=size_in, dpi=dpi, **kwargs)
    return fig, axes


def png_bytes(fig) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=fig.dpi)
    pyplot().close(fig)
    return buffer.getvalue()
