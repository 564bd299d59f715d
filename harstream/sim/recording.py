"""``harstream simulate``: the simulated office as a real recording, plus its ground truth.

Topics (rates): /map (once), /tf_static (once), /tf (odom -> base_link 20 Hz, map -> odom 10 Hz),
/odom (20 Hz), /amcl_pose (2 Hz), /scan (10 Hz), /camera/rgb/image_raw/compressed (JPEG, 2 Hz),
/camera/depth_registered/image_raw (16UC1 mm, 2 Hz), /camera/rgb/camera_info (2 Hz).
Odometry drifts (scale and heading bias); map -> odom corrects it, except during a few
localisation-error bursts, when the published correction is off by up to 0.6 m / 8 degrees.
The truth file (``OUT.truth.json``) holds the people's tracks, the marked regions, the robot's
true path, the bursts, per camera frame every visible person's box and per scan the people its
returns fell on (laser frame).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from harstream.errors import ParameterError, SinkError
from harstream.geometry.occupancy import OccupancyMap
from harstream.sim import sensors as S
from harstream.sim.activity import simulate_activity
from harstream.sim.layout import random_layout
from harstream.sim.messages import MessageFactory
from harstream.sim.office import Office, build_office
from harstream.sim.regimes import LEGACY, Scenario, draw_scenario
from harstream.sim.robot import queue_slots
from harstream.sim.truth import (
    Place,
    Reach,
    layout_places,
    office_places,
    place_truth,
    places_note,
    tracks,
)
from harstream.sim.world import DT, SITTING, STANDING, WALKING, World, simulate_world
from harstream.sim.writer import Writer as _Writer
from harstream.sim.writer import compose as _compose
from harstream.sim.writer import drifting_odometry
from harstream.sim.writer import inverse as _inverse
from harstream.sources.convert import yaw_to_quat

FORMATS = ("bag", "mcap", "db3")
START_NS = 1_767_603_600 * 10**9  # 2026-01-05 09:00 UTC: a Monday morning
CAMERA_FRAME = "camera_rgb_optical_frame"
TOPICS = {
    "map": "/map",
    "tf": "/tf",
    "tf_static": "/tf_static",
    "odom": "/odom",
    "pose": "/amcl_pose",
    "scan": "/scan",
    "camera": "/camera/rgb/image_raw/compressed",
    "depth": "/camera/depth_registered/image_raw",
    "camera_info": "/camera/rgb/camera_info",
}
# camera_link (x forward, z up) -> optical frame (z forward, x right, y down)
OPTICAL = np.array([-0.5, 0.5, -0.5, 0.5])


TRUTH_FORMAT = "harstream.sim-truth/2"  # /2: corridor groups marked as gathering places


@dataclass(frozen=True)
class Simulated:
    """Where the recording and its truth went, and how many messages per topic."""

    path: Path
    truth: Path
    counts: dict[str, int]


def truth_path(out: Path) -> Path:
    """The truth file beside a recording: ``OUT.truth.json``."""
    return out.with_name(out.name + ".truth.json")


LAYOUTS = ("office", "random")
SENSORS = ("laser", "camera", "people")
PEOPLE_TOPIC = "/people_tracker_measurements"


@dataclass(frozen=True)
class Floor:
    """What is simulated: walls and furniture, the map, the world, the marked places, and the
    robot, sensors and people drawn (the office's: :data:`~harstream.sim.regimes.LEGACY`)."""

    office: Office
    grid: OccupancyMap
    world: World
    places: list[Place]
    scenario: Scenario = LEGACY

    @property
    def reaches(self) -> dict[str, Reach] | None:
        """Per source, what its sensor can see (None: the office's rule)."""
        if self.scenario is LEGACY:
            return None
        sc, g = self.scenario.scanner, self.scenario.given
        return {"laser": Reach(sc.reach, sc.fov), "positions": Reach(g.range_m, g.fov)}


def simulate_floor(
    layout: str,
    duration_s: float,
    seed: int,
    traffic: str | None = None,
    regime: str | None = None,
    scenario: Scenario | None = None,
) -> Floor:
    """The fixed office (``office``) or a random floor drawn from ``seed`` (``random``) under
    ``regime`` (default ``default``: everything drawn), or with the robot, sensors and people
    of ``scenario`` (instead of the regime's)."""
    if layout == "office":
        if regime is not None or scenario is not None:
            raise ParameterError("a regime needs the random layout (--layout random)")
        office = build_office()
        return Floor(office, office.occupancy(), simulate_world(duration_s, seed), office_places())
    if layout != "random":
        raise ParameterError(f"layout must be one of {', '.join(LAYOUTS)}, got {layout!r}")
    lay = random_layout(seed)
    scenario = scenario or draw_scenario(seed, regime or "default")
    if traffic is not None:
        from dataclasses import replace

        scenario = replace(scenario, crowd=replace(scenario.crowd, traffic=traffic))
    world = simulate_activity(lay, duration_s, seed, scenario=scenario)
    queue = queue_slots(lay) if scenario.motion.fixed else None
    places = layout_places(lay, queue, world)
    return Floor(lay.office, lay.occupancy(), world, places, scenario)


def simulate_recording(
    out: str | Path,
    fmt: str = "bag",
    duration_s: float = 300.0,
    seed: int = 0,
    layout: str = "office",
    sensors: tuple[str, ...] = ("laser", "camera"),
    traffic: str | None = None,
    start_ns: int = START_NS,
    regime: str | None = None,
    scenario: Scenario | None = None,
) -> Simulated:
    """Write a simulated recording to ``out`` (a file for ``bag``, a ROS2 bag folder for
    ``mcap`` and ``db3``) and its truth beside it.

    ``layout``: the fixed office or a random floor; ``sensors``: some of laser (LaserScan),
    camera (RGB + depth + CameraInfo) and people (people_msgs positions as a leg tracker would
    publish them, in base_link, 10 Hz); ``start_ns``: the bag time it starts at (default
    2026-01-05 09:00 UTC; later hours of a patrol written bag after bag start later);
    ``regime``: what a random floor pins (:mod:`harstream.sim.regimes`; default ``default``);
    ``scenario``: a random floor's robot, sensors and people given outright."""
    import cv2

    if fmt not in FORMATS:
        raise ParameterError(f"format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    if not (math.isfinite(duration_s) and 1.0 <= duration_s <= 7 * 86400):
        raise ParameterError(f"duration must be between 1 s and a week, got {duration_s!r}")
    bad = set(sensors) - set(SENSORS)
    if bad or not sensors:
        raise ParameterError(f"sensors must be some of {', '.join(SENSORS)}, got {sensors!r}")
    out = Path(out)
    if out.exists():
        raise SinkError(f"{out} exists; remove it or choose another name")
    floor = simulate_floor(layout, duration_s, seed, traffic, regime, scenario)
    scanner, given = floor.scenario.scanner, floor.scenario.given
    fixed = floor.scenario.motion.fixed
    out.parent.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    people_rng = np.random.default_rng([seed, 7003])
    world, office, grid = floor.world, floor.office, floor.grid
    cam = S.Pinhole()
    n = len(world.t_ns)
    xy = np.stack([p.xy for p in world.people], axis=1) if world.people else np.zeros((n, 0, 2))
    heading = (
        np.stack([p.heading for p in world.people], axis=1) if world.people else np.zeros((n, 0))
    )
    state = (
        np.stack([p.state for p in world.people], axis=1)
        if world.people
        else np.zeros((n, 0), np.int8)
    )
    ids = np.array([p.id for p in world.people], dtype=np.int64)
    hidden = np.array([p.hidden for p in world.people], dtype=bool)
    shirts = rng.integers(40, 220, (len(ids), 3)).astype(np.float64)

    odom, bursts = drifting_odometry(world, rng, duration_s, start_ns, fixed)

    def error_at(t: int) -> tuple[float, float, float]:
        for b in bursts:
            if b["start_ns"] <= t < b["end_ns"]:
                return (b["dx"], b["dy"], b["dyaw"])
        return (0.0, 0.0, 0.0)

    writer = _Writer(out, fmt)
    f = MessageFactory(writer.store, writer.ros1)
    frames: list[dict[str, Any]] = []
    scanned: list[list[Any]] = []  # per scan: its stamp and the people its beams fell on
    try:
        t0 = start_ns
        writer.write(
            TOPICS["map"],
            "nav_msgs/msg/OccupancyGrid",
            t0,
            f.occupancy(t0, grid.data, grid.resolution, grid.origin),
        )
        identity = np.array([0.0, 0.0, 0.0, 1.0])
        writer.write(
            TOPICS["tf_static"],
            "tf2_msgs/msg/TFMessage",
            t0,
            f.tf(
                [
                    f.transform(t0, "base_link", "laser", S.LASER_OFFSET, identity),
                    f.transform(t0, "base_link", "camera_link", S.CAMERA_OFFSET, identity),
                    f.transform(t0, "camera_link", CAMERA_FRAME, (0.0, 0.0, 0.0), OPTICAL),
                ]
            ),
        )
        for k in range(n):
            t = start_ns + int(world.t_ns[k])
            ox, oy, oth = odom[k]
            v = math.hypot(*(odom[k, :2] - odom[k - 1, :2])) / DT if k else 0.0
            w = (odom[k, 2] - odom[k - 1, 2]) / DT if k else 0.0
            writer.write(
                TOPICS["odom"], "nav_msgs/msg/Odometry", t, f.odometry(t, ox, oy, oth, v, w)
            )
            writer.write(
                TOPICS["tf"],
                "tf2_msgs/msg/TFMessage",
                t,
                f.tf([f.transform(t, "odom", "base_link", (ox, oy, 0.0), yaw_to_quat(oth))]),
            )
            if k % 2 == 0:  # 10 Hz: map -> odom and the laser
                believed = _compose(error_at(t), tuple(world.robot[k]))
                m2o = _compose(believed, _inverse(tuple(odom[k])))
                writer.write(
                    TOPICS["tf"],
                    "tf2_msgs/msg/TFMessage",
                    t + 1,
                    f.tf(
                        [f.transform(t, "map", "odom", (m2o[0], m2o[1], 0.0), yaw_to_quat(m2o[2]))]
                    ),
                )
                if "laser" in sensors:
                    ranges = S.laser_scan(
                        office,
                        world.robot[k],
                        xy[k],
                        heading[k],
                        state[k],
                        k * DT,
                        rng,
                        scanner=scanner,
                        hidden=hidden,
                    )
                    writer.write(
                        TOPICS["scan"],
                        "sensor_msgs/msg/LaserScan",
                        t + 2,
                        f.scan(t, ranges, scanner.fov, scanner.range_min, scanner.range_max)
                        if floor.scenario is LEGACY
                        else f.scan(
                            t,
                            ranges,
                            scanner.fov,
                            scanner.range_min,
                            scanner.range_max,
                            scanner.increment,
                        ),
                    )
                    beams = S.beams_on_people(
                        world.robot[k],
                        ranges,
                        xy[k],
                        heading[k],
                        state[k],
                        k * DT,
                        scanner=scanner,
                        hidden=hidden,
                    )
                    seen_now = S.in_view(world.robot[k], xy[k], state[k], scanner)
                    near = np.flatnonzero(beams | seen_now)
                    at = S.to_laser(world.robot[k], xy[k][near])
                    scanned.append(
                        [
                            t,
                            [
                                [
                                    int(ids[j]),
                                    round(float(px), 3),
                                    round(float(py), 3),
                                    int(beams[j]),
                                    int(state[k, j]),
                                ]
                                for j, (px, py) in zip(near, at, strict=True)
                            ],
                        ]
                    )
                if "people" in sensors:
                    seen = S.people_seen(
                        office, world.robot[k], xy[k], state[k], people_rng, given=given
                    )
                    writer.write(
                        PEOPLE_TOPIC,
                        "people_msgs/msg/PositionMeasurementArray",
                        t + 7,
                        f.people(t, "base_link", seen),
                    )
            if k % 10 == 5:  # 2 Hz: localisation (and the camera)
                believed = _compose(error_at(t), tuple(world.robot[k]))
                writer.write(
                    TOPICS["pose"],
                    "geometry_msgs/msg/PoseWithCovarianceStamped",
                    t + 3,
                    f.localisation(t, *believed),
                )
                if "camera" not in sensors:
                    continue
                frame = S.render(
                    office,
                    cam,
                    world.robot[k],
                    xy[k],
                    heading[k],
                    state[k],
                    ids,
                    shirts,
                    k * DT,
                    rng,
                )
                _, jpeg = cv2.imencode(
                    ".jpg",
                    cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR),
                    [cv2.IMWRITE_JPEG_QUALITY, 85],
                )
                writer.write(
                    TOPICS["camera_info"],
                    "sensor_msgs/msg/CameraInfo",
                    t + 4,
                    f.camera_info(t, CAMERA_FRAME, cam.K, cam.width, cam.height),
                )
                writer.write(
                    TOPICS["camera"],
                    "sensor_msgs/msg/CompressedImage",
                    t + 5,
                    f.compressed(t, CAMERA_FRAME, jpeg.tobytes()),
                )
                writer.write(
                    TOPICS["depth"],
                    "sensor_msgs/msg/Image",
                    t + 6,
                    f.depth_image(t, CAMERA_FRAME, frame.depth_mm),
                )
                frames.append(
                    {
                        "t_ns": t,
                        "people": [
                            {
                                "id": pid,
                                "box": list(box),
                                "pixels": px,
                                "xy": [
                                    round(float(v), 3)
                                    for v in xy[k, int(np.flatnonzero(ids == pid)[0])]
                                ],
                            }
                            for pid, (box, px) in sorted(frame.boxes.items())
                        ],
                    }
                )
    except BaseException:
        writer.close()
        raise
    writer.close()

    places = place_truth(world, office, floor.places, floor.reaches)
    truth = {
        "format": TRUTH_FORMAT,
        "seed": seed,
        "duration_s": duration_s,
        "start_ns": start_ns,
        "recording": str(out),
        "topics": {
            role: topic
            for role, topic in {**TOPICS, "people": PEOPLE_TOPIC}.items()
            if topic in writer.counts
        },
        "frames_note": "camera boxes are (x0, y0, x1, y1) pixels of the visible body",
        "map": {"frame": "map", "resolution": grid.resolution, "origin": list(grid.origin)},
        "layout": layout,
        "sensors": list(sensors),
        "regions": [
            {"name": p["name"], "kind": p["kind"], "polygon": p["polygon"]} for p in places
        ],
        "places": places,
        "places_note": places_note(floor.reaches),
        "regime": floor.scenario.regime,
        "drawn": floor.scenario.as_dict(),
        **tracks(world, start_ns, round(0.5 / DT)),
        "laser_people": {
            "frame": "laser",
            "columns": ["id", "x", "y", "beams", "state"],
            "note": "per scan (its stamp): the people in the laser's range and field of view "
            "or whose legs its returns fell on, their centre in the laser frame, the returns on "
            "their better-seen leg (0: hidden) and their state "
            f"({STANDING} standing, {WALKING} walking, {SITTING} sitting)",
            "scans": scanned,
        },
        "localisation_errors": bursts,
        "camera_frames": frames,
    }
    tpath = truth_path(out)
    tpath.write_text(json.dumps(truth) + "\n")
    return Simulated(out, tpath, writer.counts)
