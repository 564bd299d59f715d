"""The default blueprint of a run's ``.rrd`` — a function of what the recording holds — and
the legend document that explains the map's colours."""

from __future__ import annotations

import rerun.blueprint as rrb

from harstream.geometry.raster import Heatmap
from harstream.sinks import entities as E
from harstream.sinks.style import POSITION_PATHS, ROBOT_PATH_WINDOW_S, VIEW_ASPECT


def view_side(extent: tuple[float, float, float, float]) -> float:
    """How high above the map the default view's eye is (m), which is about how many metres
    of it the view shows north to south: the viewer's vertical field of view is about 53°,
    so from a height d it sees about d metres north-south and VIEW_ASPECT * d east-west; a
    tenth more for a margin."""
    x0, y0, x1, y1 = extent
    return 1.1 * max(y1 - y0, (x1 - x0) / VIEW_ASPECT, 1.0)


def default_blueprint(
    extent: tuple[float, float, float, float] | None = None,
    camera: bool = True,
    stream: bool = True,
) -> rrb.Blueprint:
    """Camera view (when there is a camera), the map seen straight from above (fitted to
    ``extent``, x0, y0, x1, y1 metres, when known; every position so far, the robot's path
    over the last ROBOT_PATH_WINDOW_S), one plot per metric, the events, the HAR table and the
    legend; it opens following the end of the data. ``stream`` False (positions and HARs
    only): the map over the HAR table."""
    history = rrb.VisibleTimeRanges(
        timeline=E.TIMELINE,
        start=rrb.TimeRangeBoundary.infinite(),
        end=rrb.TimeRangeBoundary.cursor_relative(),
    )
    eye = rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital)
    if extent is not None:
        x0, y0, x1, y1 = extent
        cx, cy, side = (x0 + x1) / 2, (y0 + y1) / 2, view_side(extent)
        eye = rrb.EyeControls3D(
            kind=rrb.Eye3DKind.Orbital,
            position=[cx, cy - 1e-3 * side, side],  # straight down, north up
            look_target=[cx, cy, 0.0],
            eye_up=[0.0, 1.0, 0.0],
        )
    recent = rrb.VisibleTimeRanges(
        timeline=E.TIMELINE,
        start=rrb.TimeRangeBoundary.cursor_relative(seconds=-ROBOT_PATH_WINDOW_S),
        end=rrb.TimeRangeBoundary.cursor_relative(),
    )
    world = rrb.Spatial3DView(
        origin=E.WORLD,
        name="map (top-down)",
        overrides={**dict.fromkeys(POSITION_PATHS, history), E.ROBOT_PATH: recent},
        eye_controls=eye,
    )
    table = rrb.TextDocumentView(origin=E.HAR_TABLE, name="HAR table")
    follow = rrb.TimePanel(timeline=E.TIMELINE, play_state="following")
    if not stream:  # positions and HARs only (harstream regions)
        return rrb.Blueprint(rrb.Vertical(world, table, row_shares=[4, 1]), follow)
    metrics = rrb.Vertical(
        rrb.TimeSeriesView(origin=E.METRIC_RATE, name="positions per second"),
        rrb.TimeSeriesView(origin=E.METRIC_KEPT, name="share kept or dwelling (0-1)"),
        rrb.TimeSeriesView(origin=E.METRIC_HARS, name="number of HARs"),
        rrb.TimeSeriesView(origin=E.HAR_RATES, name="rate per HAR: observed, forecast"),
    )
    left = (
        rrb.Vertical(rrb.Spatial2DView(origin=E.CAMERA, name="camera"), metrics, row_shares=[3, 2])
        if camera
        else metrics
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            left,
            rrb.Vertical(
                world,
                rrb.Horizontal(
                    rrb.TextLogView(origin=E.EVENTS, name="HAR events"),
                    table,
                    rrb.TextDocumentView(origin=E.LEGEND, name="legend"),
                    column_shares=[2, 3, 2],
                ),
                row_shares=[3, 1],
            ),
            column_shares=[2, 3],
        ),
        follow,
        collapse_panels=False,
    )


def legend(heatmaps: dict[str, Heatmap]) -> str:
    """What the map's colours mean (markdown): each heatmap's units and the value at the top of
    its scale, the position colours, the HAR outlines and the robot."""
    lines = ["**Heatmaps** (viridis: dark blue = 0, yellow = the top value or more)", ""]
    for name in ("rate", "density", "coverage"):
        h = heatmaps.get(name)
        if h is not None:
            lines.append(f"- {name}: 0 – {h.top:.3g} {h.unit}".rstrip())
    if len(lines) == 2:
        lines.append("- none yet")
    names = {
        "dwell": "green",
        "kept": "green",
        "transit": "blue",
        "unknown": "pale yellow",
        "filtered": "orange",
        "rejected (out of range, outside the map, occupied…)": "grey",
    }
    lines += ["", "**Positions** (every one so far): "]
    lines[-1] += ", ".join(f"{k} {v}" for k, v in names.items())
    lines += [
        "",
        "**HARs**: red outlines, labelled HAR id · area · minutes of dwell",
        "",
        f"**Robot**: dark-blue arrow, its path over the last {ROBOT_PATH_WINDOW_S:.0f} s "
        "(dots); laser points violet",
    ]
    return "\n".join(lines)
