"""The report's time plots, one panel each, on the run clock (seconds since the run started)."""

from __future__ import annotations

import numpy as np

from autonomy.report.figures import PHASE_COLOURS, figure, pyplot
from autonomy.report.run_record import RunRecord

PANEL_SIZE_IN = (10.0, 2.6)


def animals_panel(record: RunRecord, title: str):
    """Animals in view (geotagged in a frame, tentative included) and confirmed so far."""
    tags = record.geotags
    fig, ax = figure(PANEL_SIZE_IN)
    times, in_view = np.unique(tags.time_s, return_counts=True)
    # Rows come in time order, so each confirmed id's first confident row is its first in this selection.
    ids, first = np.unique(tags.track_id[tags.confident], return_index=True)
    first_confident = np.sort(tags.time_s[tags.confident][first]) if len(ids) else np.zeros(0)
    confirmed = np.searchsorted(first_confident, times, side="right")
    ax.step(times, in_view, where="post", label="in view")
    ax.step(times, confirmed, where="post", label="confirmed so far")
    ax.set_ylabel("animals")
    _finish(ax, record, title)
    return fig


def distance_panel(record: RunRecord, title: str):
    """Horizontal distance from the vehicle to the nearest geotagged animal, against the standoff."""
    fig, ax = figure(PANEL_SIZE_IN)
    vehicle, tags = record.vehicle, record.geotags
    if vehicle is not None and len(tags):
        # One pass over every geotag: its distance from where the vehicle was then, and the least per frame time.
        north = np.interp(tags.time_s, vehicle.time_s, vehicle.north_m)
        east = np.interp(tags.time_s, vehicle.time_s, vehicle.east_m)
        distance = np.hypot(tags.north_m - north, tags.east_m - east)
        flown = (tags.time_s >= vehicle.time_s[0]) & (tags.time_s <= vehicle.time_s[-1])
        distance[~flown] = np.nan
        times, frame_of = np.unique(tags.time_s, return_inverse=True)
        nearest = np.full(len(times), np.inf)
        np.minimum.at(nearest, frame_of, np.where(np.isnan(distance), np.inf, distance))
        nearest[np.isinf(nearest)] = np.nan
        ax.plot(times, nearest, label="nearest animal")
    if record.standoff_m is not None:
        ax.axhline(record.standoff_m, color="tab:red", ls="--", label=f"standoff {record.standoff_m:g} m")
    ax.set_ylabel("distance (m)")
    _finish(ax, record, title)
    return fig


def height_panel(record: RunRecord, title: str):
    """Height above home ground as the app flew it, the true height above ground where known, and the minimum."""
    fig, ax = figure(PANEL_SIZE_IN)
    if record.vehicle is not None:
        ax.plot(record.vehicle.time_s, record.vehicle.height_m, label="height (app)")
    if record.truth_vehicle is not None:
        ax.plot(
            record.truth_vehicle.time_s,
            record.truth_vehicle.height_m,
            color="0.4",
            ls="--",
            lw=0.8,
            label="true height above ground",
        )
    if record.min_height_m is not None:
        ax.axhline(record.min_height_m, color="tab:red", ls="--", label=f"minimum {record.min_height_m:g} m")
    ax.set_ylabel("height (m)")
    _finish(ax, record, title)
    return fig


def interventions_panel(record: RunRecord, title: str):
    """Governor interventions per second, and each failsafe as a vertical line."""
    fig, ax = figure(PANEL_SIZE_IN)
    times = np.array([m.time_s for m in record.interventions])
    if len(times):
        bins = np.arange(np.floor(times.min()), np.ceil(times.max()) + 2.0)
        counts, edges = np.histogram(times, bins)
        ax.step(edges[:-1], counts, where="post", color="tab:orange", label=f"governor interventions ({len(times)})")
    for k, mark in enumerate(record.failsafes):
        ax.axvline(mark.time_s, color="red", lw=1.2, label="failsafe" if k == 0 else None)
    ax.set_ylabel("per second")
    _finish(ax, record, title)
    return fig


def latency_panel(record: RunRecord, title: str):
    """Capture-to-tracks latency of every processed frame."""
    fig, ax = figure(PANEL_SIZE_IN)
    frames = record.frames
    if frames.latency_s is not None and len(frames.time_s):
        ax.plot(frames.time_s, 1000.0 * frames.latency_s, lw=0.8, label="latency")
    ax.set_ylabel("ms")
    _finish(ax, record, title)
    return fig


PANELS = (
    ("Animals in view and confirmed", animals_panel),
    ("Distance to the nearest animal", distance_panel),
    ("Height above ground", height_panel),
    ("Governor interventions and failsafes", interventions_panel),
    ("Perception latency", latency_panel),
)


def _finish(ax, record: RunRecord, title: str) -> None:
    """Title, phase bands behind the data, legend."""
    ends = [t for t, _ in record.phases[1:]] + [ax.get_xlim()[1]]
    for (start, phase), end in zip(record.phases, ends):
        ax.axvspan(start, end, color=PHASE_COLOURS.get(phase, "white"), alpha=0.08, lw=0)
    ax.set_title(title, fontsize=10, loc="left")
    ax.set_xlabel("run time (s)")
    ax.grid(True, color="0.9")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper right", fontsize=8)
    else:
        ax.text(0.5, 0.5, "not recorded in this run", transform=ax.transAxes, ha="center", color="0.5")
    pyplot().tight_layout()
