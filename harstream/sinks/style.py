"""How the evidence looks, as data: colours, sizes and layers of everything the ``.rrd`` draws,
and the numbers that fit the default view to a map (shared by the sink, the blueprint, the
label places and the report's plan)."""

from __future__ import annotations

from harstream.sinks import entities as E

STATUS_COLORS = {
    "kept": (40, 170, 70),
    "filtered": (230, 150, 30),
    "non_finite": (120, 120, 120),
    "out_of_range": (150, 150, 150),
    "outside_map": (110, 110, 140),
    "occupied": (140, 110, 110),
    "no_depth": (90, 90, 90),
    "no_tf": (90, 90, 90),
    "dwell": (40, 170, 70),
    "transit": (70, 140, 230),
    "unknown": (200, 200, 120),
}
HAR_COLOR = (220, 40, 40)
SCAN_COLOR = (170, 90, 210)  # violet: apart from the transit blue and the HAR red
ROBOT_COLOR = (30, 30, 140)

HEATMAPS = {"density": E.DENSITY, "coverage": E.COVERAGE, "rate": E.RATE}
HEATMAP_OPACITY = {"density": 0.55, "coverage": 0.35, "rate": 0.55}
HEATMAP_Z = {"density": 0.0, "coverage": -0.005, "rate": 0.005}  # coverage under, rate on top

DECIDED = {  # positions by the status the region model gave them; the rest are "rejected"
    "kept": E.POSITIONS_KEPT,
    "filtered": E.POSITIONS_FILTERED,
    "dwell": E.POSITIONS_DWELL,
    "transit": E.POSITIONS_TRANSIT,
    "unknown": E.POSITIONS_UNKNOWN,
}
POSITION_PATHS = (*DECIDED.values(), E.POSITIONS_REJECTED)

# sizes on screen: a negative radius is in UI points for Rerun, the same at every zoom, so a
# position stays visible on a whole floor
POSITION_PT, SCAN_PT, PATH_PT, ARROW_PT, HAR_LINE_PT = -2.5, -1.2, -1.5, -2.0, -2.5
ARROW_M = 1.0  # length of the robot's heading arrow

VIEW_ASPECT = 1.4  # width / height of the map view in the default layout (a bit less)
MAP_VIEW_PX = 560  # its height in pixels in a 1920 x 1080 viewer
LABEL_CHAR_PX, LABEL_LINE_PX = 7.0, 20.0  # a viewer label's width per character, its height
ROBOT_PATH_WINDOW_S = 120.0  # the map shows the robot's path over the last two minutes
