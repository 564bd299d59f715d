"""What ``harstream run`` is asked to do: one frozen config, from flags and/or a TOML file.

Every run option is one row of :data:`OPTIONS`: its TOML key (``--`` and the key with ``-``
for ``_`` on the command line: ``min_pts`` is ``--min-pts``), the kind of its value and its
help. The command lines of ``run``, ``watch`` and ``batch`` (and the method options of
``regions`` and ``eval``) are built from it, and a TOML file's values are converted by the same
kinds (:mod:`harstream.engine.values`), so a value means the same wherever it is given. Flags
given on the command line win over the file. :func:`config_options` gives every option's value
in a config back (a run's summary holds them).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harstream.engine.regions import RegionParams
from harstream.engine.values import (
    COUNT,
    DURATION,
    FILE,
    FLAG,
    FRACTION,
    LEG_MODEL,
    NATURAL,
    NON_NEGATIVE,
    POSITIVE,
    POSITIVE_OR_AUTO,
    TOPICS,
    Kind,
    KindError,
    choice,
    names_of,
    number,
)
from harstream.errors import ParameterError, UsageError
from harstream.perception.leg_model import THRESHOLD as LEG_THRESHOLD
from harstream.preprocess.reject import DEFAULT_MAX_RANGE
from harstream.presence import params as P
from harstream.presence.dwell import MIN_S, SPEED

METHODS = ("presence", "thesis")
SOURCES = ("camera", "laser", "positions")
DETECTORS = ("depth", "onnx", "hog")
TOPIC_ROLES = ("camera", "depth", "camera_info", "scan", "positions", "map")
MIN_RECLUSTER_S = 0.1  # a smaller step would re-cluster without end on a long recording


@dataclass(frozen=True)
class RunConfig:
    """Parameters of one streaming run (defaults: the SPEC's).

    Attributes:
        method: ``presence`` (the default: dwell per observed second) or ``thesis`` (density
            filter + DBSCAN, Algorithms 1 and 2).
        regions: the thesis method's parameters (and the pre-processing range limit).
        presence: the presence method's parameters.
        recluster_every: seconds of bag time between re-clusterings (and once at the end).
        sources: which detections become positions.
        detector: image backend; None = ``onnx`` with a model, else ``depth`` when the recording
            has depth, else ``hog``.
        model: ONNX image detector; leg_model: a shipped leg classifier's name (``auto``,
            ``real``, ``real+sim``) or an ONNX file (None = ``auto``).
        leg_threshold: leg probability for a segment to count as a leg; lone_legs: unpaired
            legs count as people.
        camera_every / scan_every: run perception on every n-th frame / scan.
        image_every: log every n-th camera image to the ``.rrd`` (0: none).
        scan_log_hz: scans per second of bag time logged to the ``.rrd`` (0: none).
        map_limit: reject positions outside the map's known area or in occupied cells.
        map_file: a map_server YAML map used instead of (or without) a map topic.
        topics: role -> topic name, overriding detection by type.
        latency: seconds of bag time a sensor message waits for the TF that places it.
        heatmap: log the density heatmap at each re-clustering.
    """

    method: str = "presence"
    regions: RegionParams = field(default_factory=lambda: RegionParams(sigma="auto"))
    presence: P.PresenceParams = field(default_factory=P.PresenceParams)
    recluster_every: float = 30.0
    sources: tuple[str, ...] = SOURCES
    detector: str | None = None
    model: Path | None = None
    leg_model: str | Path | None = None
    leg_threshold: float = LEG_THRESHOLD
    lone_legs: bool = False
    camera_every: int = 1
    scan_every: int = 1
    image_every: int = 1
    scan_log_hz: float = 5.0
    map_limit: bool = True
    map_file: Path | None = None
    topics: dict[str, str] = field(default_factory=dict)
    latency: float = 1.0
    heatmap: bool = True

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ParameterError(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")
        if not (math.isfinite(self.recluster_every) and self.recluster_every >= MIN_RECLUSTER_S):
            raise ParameterError(
                f"recluster_every must be >= {MIN_RECLUSTER_S:g} s, got {self.recluster_every!r}"
            )
        bad = set(self.sources) - set(SOURCES)
        if bad or not self.sources:
            raise ParameterError(
                f"sources must be some of {', '.join(SOURCES)}, got {', '.join(self.sources)!r}"
            )
        if self.detector is not None and self.detector not in DETECTORS:
            raise ParameterError(
                f"detector must be one of {', '.join(DETECTORS)}, got {self.detector!r}"
            )
        if self.detector == "onnx" and self.model is None:
            raise ParameterError("the onnx detector needs --model")
        for name in ("camera_every", "scan_every"):
            if getattr(self, name) < 1:
                raise ParameterError(f"{name} must be >= 1, got {getattr(self, name)!r}")
        if not (math.isfinite(self.scan_log_hz) and self.scan_log_hz >= 0):
            raise ParameterError(f"scan_log_hz must be >= 0, got {self.scan_log_hz!r}")
        if self.image_every < 0:
            raise ParameterError(f"image_every must be >= 0, got {self.image_every!r}")
        if not 0.0 <= self.leg_threshold <= 1.0:
            raise ParameterError(f"leg_threshold must be in [0, 1], got {self.leg_threshold!r}")
        unknown = set(self.topics) - set(TOPIC_ROLES)
        if unknown:
            raise ParameterError(
                f"topics can name {', '.join(TOPIC_ROLES)}; unknown: {', '.join(sorted(unknown))}"
            )


@dataclass(frozen=True)
class Option:
    """One run option.

    Attributes:
        key: the TOML key; on the command line ``--`` + key with ``-`` for ``_``.
        kind: what its value may be (a :class:`Kind`; FLAG: a switch, no value on the
            command line).
        group: the help's heading it is listed under.
        help: one line for ``--help``.
        metavar: the value's name in the help.
        flag: the command-line flag when it is not the key's (``--topic`` for ``topics``,
            given once per role).
    """

    key: str
    kind: Kind
    group: str
    help: str
    metavar: str | None = None
    flag: str | None = None

    @property
    def cli(self) -> str:
        """The command-line flag."""
        return self.flag or "--" + self.key.replace("_", "-")


_PRESENCE, _BOTH, _THESIS = "presence method", "both methods", "thesis method"
_PRE, _PERCEPTION, _RRD = "pre-processing and timing", "perception", "what the .rrd holds"
OPTIONS: tuple[Option, ...] = (
    Option(
        "method",
        choice(METHODS),
        _BOTH,
        "presence (default): dwell per observed second; thesis: density filter + DBSCAN",
        "presence|thesis",
    ),
    Option(
        "rate_threshold",
        NON_NEGATIVE,
        _PRESENCE,
        f"HAR where the rate's lower bound exceeds this (person-s per observed s; {P.RATE:g})",
        "R",
    ),
    Option(
        "min_observed",
        NON_NEGATIVE,
        _PRESENCE,
        f"seconds a cell must be observed ({P.MIN_OBSERVED_S:g})",
        "S",
    ),
    Option(
        "view_range",
        POSITIVE,
        _PRESENCE,
        "metres a sensor observes (default: --max-range, or each sensor's own reach)",
        "M",
    ),
    Option("dwell_speed", POSITIVE, _PRESENCE, f"m/s; slower is staying ({SPEED:g})", "V"),
    Option("dwell_min", POSITIVE, _PRESENCE, f"seconds a stay must last ({MIN_S:g})", "S"),
    Option(
        "half_life",
        DURATION,
        _PRESENCE,
        "forget: what was learnt counts half after this much bag time (90s, 30m, 12h, 7d; "
        "default: never), so habits that ended fade out",
        "DURATION",
    ),
    Option(
        "sigma",
        POSITIVE_OR_AUTO,
        _BOTH,
        f"kernel width in metres, or 'auto' (presence: {P.SIGMA:g}; thesis: auto, LSCV)",
        "M|auto",
    ),
    Option("theta", FRACTION, _THESIS, "keep density > theta * peak (0.4)", "T"),
    Option("eps", POSITIVE_OR_AUTO, _THESIS, "DBSCAN radius in metres, or 'auto' (1.4)", "M|auto"),
    Option("min_pts", COUNT, _THESIS, "DBSCAN MinPts, the point itself included (3)", "N"),
    Option(
        "peak_quantile",
        number(above=0, at_most=1),
        _THESIS,
        "reference peak = this quantile of the densities (1 = max)",
        "Q",
    ),
    Option(
        "max_range",
        POSITIVE_OR_AUTO,
        _PRE,
        "reject positions farther from the robot, where its position is known, in metres; "
        "auto (the default): presence takes each sensor's own reach (a laser's from its "
        "beams and range_max, a given detector's from its detections), thesis "
        f"{DEFAULT_MAX_RANGE:g} m",
        "M|auto",
    ),
    Option("no_range_limit", FLAG, _PRE, "switch the range limit off"),
    Option(
        "no_map_limit",
        FLAG,
        _PRE,
        "do not reject positions outside the map's known area or in occupied cells",
    ),
    Option(
        "map",
        FILE,
        _PRE,
        "map_server map: reject positions outside it or in occupied cells",
        "MAP.yaml",
    ),
    Option("recluster_every", POSITIVE, _PRE, "seconds of bag time between HAR updates (30)", "S"),
    Option(
        "latency",
        NON_NEGATIVE,
        _PRE,
        "seconds of bag time a sensor message waits for the TF that places it (1)",
        "S",
    ),
    Option(
        "sources",
        names_of(SOURCES),
        _PERCEPTION,
        "comma-separated: camera,laser,positions (default: all there are)",
        "camera,laser,positions",
    ),
    Option(
        "detector",
        choice(DETECTORS),
        _PERCEPTION,
        "image backend (default: onnx with --model, else depth when there is depth, else hog)",
        "depth|onnx|hog",
    ),
    Option("model", FILE, _PERCEPTION, "ONNX image detector", "M.onnx"),
    Option(
        "leg_model",
        LEG_MODEL,
        _PERCEPTION,
        "real+sim (the default, also 'auto': real and simulated scans), real (real scans "
        "only), or an ONNX file from train-legs",
        "auto|real|real+sim|M.onnx",
    ),
    Option(
        "leg_threshold",
        FRACTION,
        _PERCEPTION,
        f"leg probability for a segment to be a leg ({LEG_THRESHOLD:g})",
        "P",
    ),
    Option("lone_legs", FLAG, _PERCEPTION, "unpaired legs count as people"),
    Option("camera_every", COUNT, _PERCEPTION, "detect on every n-th frame (1)", "N"),
    Option("scan_every", COUNT, _PERCEPTION, "detect on every n-th scan (1)", "N"),
    Option(
        "topics",
        TOPICS,
        _PERCEPTION,
        "name a topic for a role (camera, depth, camera_info, scan, positions, map); "
        "a config file: a [topics] table",
        "ROLE=TOPIC",
        flag="--topic",
    ),
    Option("image_every", NATURAL, _RRD, "log every n-th camera image (1; 0 = none)", "N"),
    Option(
        "scan_log_hz", NON_NEGATIVE, _RRD, "scans logged per second of bag time (5; 0 = none)", "HZ"
    ),
    Option("no_heatmap", FLAG, _RRD, "no coverage, rate and density heatmaps"),
)
BY_KEY = {o.key: o for o in OPTIONS}
KEYS = tuple(BY_KEY)
# option -> PresenceParams field
_PRESENCE_FIELD = {
    "rate_threshold": "rate",
    "min_observed": "min_observed_s",
    "view_range": "view_range",
    "dwell_speed": "dwell_speed",
    "dwell_min": "dwell_min_s",
    "half_life": "half_life_s",
}
_THESIS_KEYS = ("theta", "eps", "min_pts", "peak_quantile")
_RUN_FIELDS = (
    "method",
    "recluster_every",
    "latency",
    "sources",
    "detector",
    "model",
    "leg_model",
    "leg_threshold",
    "lone_legs",
    "camera_every",
    "scan_every",
    "image_every",
    "scan_log_hz",
)


def read_toml(path: str | Path) -> dict[str, Any]:
    """A TOML config's option values, converted (a bad file or value is a UsageError)."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text())
    except FileNotFoundError as err:
        raise UsageError(f"{p}: no such config file") from err
    except (OSError, UnicodeDecodeError) as err:
        raise UsageError(f"{p}: cannot read ({err})") from err
    except tomllib.TOMLDecodeError as err:
        raise UsageError(f"{p}: not valid TOML ({err})") from err
    return read_values(data, f"{p}: ")


def read_values(data: dict[str, Any], where: str = "") -> dict[str, Any]:
    """Option values as a config file gives them (keys with ``_`` or ``-``), each converted by
    its option's kind; an unknown key or a bad value is a UsageError starting with ``where``."""
    flat = {str(k).replace("-", "_"): v for k, v in data.items()}
    unknown = set(flat) - set(KEYS)
    if unknown:
        raise UsageError(
            f"{where}unknown key(s) {', '.join(sorted(unknown))} (known: {', '.join(KEYS)})"
        )
    out = {}
    for key, value in flat.items():
        try:
            out[key] = BY_KEY[key].kind(value)
        except KindError as err:
            sep = " " if str(err).startswith("must") else ": "
            raise UsageError(f"{where}{key}{sep}{err}") from None
    return out


def build_config(values: dict[str, Any]) -> RunConfig:
    """A RunConfig from converted option values (keys of KEYS; missing ones, and None, take
    the defaults). The bounds are the parameter classes' own checks (ParameterError)."""
    v = {k: x for k, x in values.items() if x is not None}
    unknown = set(v) - set(KEYS)
    if unknown:
        raise ParameterError(f"unknown option(s) {', '.join(sorted(unknown))}")
    method = v.get("method", "presence")
    max_range = None if v.get("no_range_limit") else v.get("max_range", "auto")
    region_kw: dict[str, Any] = {k: v[k] for k in _THESIS_KEYS if k in v}
    presence_kw: dict[str, Any] = {f: v[k] for k, f in _PRESENCE_FIELD.items() if k in v}
    if "sigma" in v:  # each method has its own default
        (region_kw if method == "thesis" else presence_kw)["sigma"] = v["sigma"]
    run_kw: dict[str, Any] = {k: v[k] for k in _RUN_FIELDS if k in v}
    return RunConfig(
        regions=RegionParams(
            max_range=DEFAULT_MAX_RANGE if max_range == "auto" else max_range, **region_kw
        ),
        presence=P.PresenceParams(max_range=max_range, **presence_kw),
        map_limit=not v.get("no_map_limit", False),
        map_file=v.get("map"),
        topics=dict(v.get("topics", {})),
        heatmap=not v.get("no_heatmap", False),
        **run_kw,
    )


def config_options(cfg: RunConfig) -> dict[str, Any]:
    """Every option's value in ``cfg`` (None: not set, the method's default), in KEYS order:
    ``build_config`` of it gives ``cfg`` again."""
    r, p = cfg.regions, cfg.presence
    out: dict[str, Any] = {k: getattr(cfg, k) for k in _RUN_FIELDS}
    out.update({k: getattr(p, f) for k, f in _PRESENCE_FIELD.items()})
    out.update({k: getattr(r, k) for k in _THESIS_KEYS})
    out["sigma"] = r.sigma if cfg.method == "thesis" else p.sigma
    out["max_range"] = p.max_range
    out["no_range_limit"] = p.max_range is None
    out["no_map_limit"] = not cfg.map_limit
    out["map"] = cfg.map_file
    out["topics"] = dict(cfg.topics)
    out["no_heatmap"] = not cfg.heatmap
    return {k: out[k] for k in KEYS}
