"""``map.png``: the run in plan view, metres east and north of home, with no map tiles.

Flown path coloured by mission phase, home and the geofence, every confirmed animal's geotag track with its last
error circle (the geotag's error is one radius, so its ellipse is a circle) and a standoff ring around its last
position, and markers where the governor stepped in or a failsafe fired. Truth, where the world was simulated,
is drawn dashed and grey: the true vehicle path and each animal's true path.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from autonomy.report.figures import PHASE_COLOURS, figure, pyplot
from autonomy.report.run_record import RunRecord

MAP_SIZE_IN = (9.0, 9.0)
MAP_DPI = 110


def draw_map(record: RunRecord):
    """The plan-view figure (matplotlib), not yet saved."""
    plt = pyplot()
    fig, ax = figure(MAP_SIZE_IN, dpi=MAP_DPI)
    ax.set_aspect("equal")
    ax.set_xlabel("east of home (m)")
    ax.set_ylabel("north of home (m)")
    ax.grid(True, color="0.9")
    if record.geofence_ne is not None:
        fence = np.vstack([record.geofence_ne, record.geofence_ne[:1]])
        ax.plot(fence[:, 1], fence[:, 0], color="crimson", lw=1.2, ls="-.", label="geofence")
    for animal, path in record.truth_animals.items():
        ax.plot(
            path.east_m,
            path.north_m,
            color="0.55",
            lw=0.8,
            ls="--",
            label="true animal paths" if animal == next(iter(record.truth_animals)) else None,
        )
    if record.truth_vehicle is not None:
        ax.plot(
            record.truth_vehicle.east_m,
            record.truth_vehicle.north_m,
            color="0.3",
            lw=1.0,
            ls="--",
            label="true vehicle path",
        )
    _flown(ax, record)
    _animals(ax, record)
    _marks(ax, record)
    ax.plot([0.0], [0.0], marker="*", ms=16, color="gold", mec="black", ls="none", label="home", zorder=6)
    ax.legend(loc="upper left", fontsize=8, framealpha=0.9)
    ax.set_title(f"{record.folder.name}: plan view")
    _frame_view(ax, record)
    plt.tight_layout()
    return fig


def save_map(record: RunRecord, path: Path) -> Path:
    fig = draw_map(record)
    fig.savefig(path, dpi=MAP_DPI)
    pyplot().close(fig)
    return path


def _flown(ax, record: RunRecord) -> None:
    vehicle = record.vehicle
    if vehicle is None or not len(vehicle):
        return
    labels = np.array(vehicle.label)
    # Consecutive samples of one phase form one stroke, so a phase met twice keeps one legend entry.
    seen: set[str] = set()
    start = 0
    for end in range(1, len(labels) + 1):
        if end < len(labels) and labels[end] == labels[start]:
            continue
        phase = str(labels[start])
        stop = min(end + 1, len(labels))
        ax.plot(
            vehicle.east_m[start:stop],
            vehicle.north_m[start:stop],
            lw=2.2,
            color=PHASE_COLOURS.get(phase, "black"),
            label=f"flown: {phase}" if phase not in seen else None,
            zorder=7,
        )
        seen.add(phase)
        start = end


def _animals(ax, record: RunRecord) -> None:
    tags = record.geotags
    plt = pyplot()
    colours = plt.get_cmap("tab20")
    for k, track_id in enumerate(record.geotags.confirmed_ids()):
        rows = tags.track_id == track_id
        east, north, error = tags.east_m[rows], tags.north_m[rows], tags.error_m[rows]
        colour = colours(k % 20)
        ax.plot(east, north, lw=1.0, color=colour, zorder=3)
        ax.plot(east[-1:], north[-1:], marker="o", ms=4, color=colour, zorder=5)
        ax.add_patch(plt.Circle((east[-1], north[-1]), error[-1], fill=False, color=colour, lw=0.8, zorder=3))
        if record.standoff_m is not None:
            ax.add_patch(
                plt.Circle(
                    (east[-1], north[-1]),
                    record.standoff_m,
                    fill=False,
                    color="tab:red",
                    lw=0.6,
                    alpha=0.5,
                    ls=":",
                    zorder=2,
                )
            )
        ax.annotate(str(track_id), (east[-1], north[-1]), fontsize=7, xytext=(3, 3), textcoords="offset points")
    if record.standoff_m is not None and record.geotags.confirmed_ids():
        ax.plot([], [], color="tab:red", lw=0.6, ls=":", label=f"standoff {record.standoff_m:g} m")
        ax.plot([], [], color="0.2", lw=0.8, marker="o", ms=4, label="confirmed animals, last error circle")


def _marks(ax, record: RunRecord) -> None:
    vehicle = record.vehicle or record.truth_vehicle
    if vehicle is None:
        return
    for marks, style, label in (
        (record.interventions, dict(marker="x", color="tab:orange", ms=3, alpha=0.6), "governor intervention"),
        (record.failsafes, dict(marker="X", color="red", ms=10, mec="black"), "failsafe"),
    ):
        where = [p for p in (vehicle.at(m.time_s) for m in marks) if p is not None]
        if where:
            north, east = np.array(where).T
            ax.plot(
                east,
                north,
                ls="none",
                label=f"{label} ({len(where)})",
                zorder=3.5 if marks is record.interventions else 5,
                **style,
            )


def _frame_view(ax, record: RunRecord) -> None:
    """A square view around the flight and the animals' standoff rings; the whole geofence in an inset.

    A geofence is often kilometres across around a flight of a few hundred metres: fitted to the fence, the
    flight would be a speck.
    """
    east, north = [np.zeros(1)], [np.zeros(1)]
    for path in (record.vehicle, record.truth_vehicle, *record.truth_animals.values()):
        if path is not None and len(path):
            east.append(path.east_m)
            north.append(path.north_m)
    ring = record.standoff_m or 0.0
    tags = record.geotags
    if len(tags):
        east += [tags.east_m - ring, tags.east_m + ring]
        north += [tags.north_m - ring, tags.north_m + ring]
    east_all, north_all = np.concatenate(east), np.concatenate(north)
    half = max(np.ptp(east_all), np.ptp(north_all), 50.0) / 2 * 1.1
    cx, cy = (east_all.min() + east_all.max()) / 2, (north_all.min() + north_all.max()) / 2
    ax.set_xlim(cx - half, cx + half)
    ax.set_ylim(cy - half, cy + half)
    fence = record.geofence_ne
    if fence is None or (np.abs(fence[:, 1] - cx) <= half).all() and (np.abs(fence[:, 0] - cy) <= half).all():
        return
    inset = ax.inset_axes((0.68, 0.68, 0.3, 0.3))
    closed = np.vstack([fence, fence[:1]])
    inset.plot(closed[:, 1], closed[:, 0], color="crimson", lw=1.0, ls="-.")
    inset.add_patch(pyplot().Rectangle((cx - half, cy - half), 2 * half, 2 * half, fill=False, color="0.3", lw=0.8))
    if record.vehicle is not None:
        inset.plot(record.vehicle.east_m, record.vehicle.north_m, color="black", lw=0.8)
    inset.plot([0.0], [0.0], marker="*", color="gold", mec="black", ms=8)
    inset.set_aspect("equal")
    inset.set_xticks([])
    inset.set_yticks([])
    inset.set_title("geofence", fontsize=7)


def to_pixels(fig, ax, east_m: np.ndarray, north_m: np.ndarray) -> np.ndarray:
    """(N, 2) pixel (column, row) of map points in the figure rendered at its dpi, row 0 at the top."""
    fig.canvas.draw()
    display = ax.transData.transform(np.column_stack([east_m, north_m]))
    height = fig.canvas.get_width_height()[1]
    return np.column_stack([display[:, 0], height - display[:, 1]])
