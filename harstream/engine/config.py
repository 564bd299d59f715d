"""What ``harstream run`` is asked to do: one frozen config, from flags and/or a TOML file.

The TOML file takes the same keys as the command line's long options, with ``_`` for ``-``
(``min_pts = 3``, ``no_map_limit = true``, ``sources = ["laser"]``); flags given on the command
line win over the file.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from harstream.engine.regions import RegionParams
from harstream.errors import ParameterError, SourceError
from harstream.perception.leg_model import THRESHOLD as LEG_THRESHOLD
from harstream.preprocess.reject import DEFAULT_MAX_RANGE
from harstream.presence.params import PresenceParams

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
        model: ONNX image detector; leg_model: ONNX leg classifier (None = the shipped one).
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
    presence: PresenceParams = field(default_factory=PresenceParams)
    recluster_every: float = 30.0
    sources: tuple[str, ...] = SOURCES
    detector: str | None = None
    model: Path | None = None
    leg_model: Path | None = None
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


# option names: RegionParams fields, PresenceParams fields, RunConfig fields, switches
_REGION_KEYS = ("sigma", "theta", "eps", "min_pts", "max_range", "peak_quantile")
_PRESENCE_KEYS = (
    "rate_threshold",
    "min_observed",
    "view_range",
    "dwell_speed",
    "dwell_min",
    "half_life",
)
_RUN_KEYS = tuple(
    f.name for f in fields(RunConfig) if f.name not in ("regions", "presence", "topics")
)
KEYS = (
    *_REGION_KEYS,
    *_PRESENCE_KEYS,
    *_RUN_KEYS,
    "no_map_limit",
    "no_range_limit",
    "map",
    "topics",
)
# option name -> PresenceParams field
_PRESENCE_FIELD = {
    "rate_threshold": "rate",
    "min_observed": "min_observed_s",
    "view_range": "view_range",
    "dwell_speed": "dwell_speed",
    "dwell_min": "dwell_min_s",
    "half_life": "half_life_s",
}


def read_toml(path: str | Path) -> dict[str, Any]:
    """The keys of a TOML config, checked against KEYS (``[topics]`` may name topics by role)."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text())
    except FileNotFoundError as err:
        raise SourceError(f"{p}: no such config file") from err
    except (OSError, UnicodeDecodeError) as err:
        raise SourceError(f"{p}: cannot read ({err})") from err
    except tomllib.TOMLDecodeError as err:
        raise SourceError(f"{p}: not valid TOML ({err})") from err
    flat = {k.replace("-", "_"): v for k, v in data.items()}
    unknown = set(flat) - set(KEYS)
    if unknown:
        raise ParameterError(
            f"{p}: unknown key(s) {', '.join(sorted(unknown))} (known: {', '.join(KEYS)})"
        )
    check_kinds(flat, f"{p}: ")
    return flat


def check_kinds(values: dict[str, Any], where: str = "") -> None:
    """Each value of the kind its parameter takes (from the parameter classes' annotations);
    the bounds are the parameter classes' own checks. Flags and TOML both come through here."""
    for key, value in values.items():
        want = _KIND.get(key)
        if want is not None and not _is(value, want):
            raise ParameterError(f"{where}{key} must be {want}, got {value!r}")


def _kinds() -> dict[str, str]:
    """TOML key -> what its value must be, from the parameter classes' annotations."""
    out = {"no_map_limit": "true or false", "no_range_limit": "true or false", "map": "a path"}
    out["topics"] = "a table of role = topic"
    by_type = {
        "float": "a number",
        "float | None": "a number",
        "int": "an integer",
        "bool": "true or false",
        "str": "a string",
        "str | None": "a string",
        "float | str": "a number or 'auto'",
        "Path | None": "a path",
        "tuple[str, ...]": "a list of strings or one comma-separated string",
    }
    names = {**{k: k for k in _REGION_KEYS}, **_PRESENCE_FIELD}
    for cls in (RegionParams, PresenceParams, RunConfig):
        ann = {f.name: str(f.type) for f in fields(cls)}
        for key, name in names.items():
            if name in ann and ann[name] in by_type and key not in out:
                out[key] = by_type[ann[name]]
        for key in _RUN_KEYS:
            if cls is RunConfig and ann.get(key) in by_type:
                out[key] = by_type[ann[key]]
    return out


def _is(value: Any, kind: str) -> bool:
    number = isinstance(value, int | float) and not isinstance(value, bool)
    return {
        "a number": number,
        "an integer": isinstance(value, int) and not isinstance(value, bool),
        "true or false": isinstance(value, bool),
        "a string": isinstance(value, str),
        "a path": isinstance(value, str),
        "a number or 'auto'": number or value == "auto",
        "a list of strings or one comma-separated string": isinstance(value, str)
        or (isinstance(value, list) and all(isinstance(x, str) for x in value)),
        "a table of role = topic": isinstance(value, dict)
        and all(isinstance(x, str) for x in value.values()),
    }[kind]


def build_config(values: dict[str, Any]) -> RunConfig:
    """A RunConfig from option values (the keys of KEYS; missing ones, and None, take the
    defaults). Kinds are checked here, bounds by the parameter classes."""
    v = {k: x for k, x in values.items() if x is not None}
    check_kinds(v)
    region_kw: dict[str, Any] = {k: v.pop(k) for k in _REGION_KEYS if k in v}
    presence_kw: dict[str, Any] = {_PRESENCE_FIELD[k]: v.pop(k) for k in _PRESENCE_KEYS if k in v}
    if v.pop("no_range_limit", False):
        region_kw["max_range"] = None
    region_kw.setdefault("max_range", DEFAULT_MAX_RANGE)
    presence_kw["max_range"] = region_kw["max_range"]
    if "sigma" in region_kw:
        presence_kw["sigma"] = region_kw["sigma"]
    if v.pop("no_map_limit", False):
        v["map_limit"] = False
    if "map" in v:
        v["map_file"] = v.pop("map")
    for key in ("model", "leg_model", "map_file"):
        if v.get(key) is not None:
            v[key] = Path(v[key])
    if isinstance(v.get("sources"), str):
        v["sources"] = tuple(s.strip() for s in v["sources"].split(",") if s.strip())
    elif "sources" in v:
        v["sources"] = tuple(v["sources"])
    if "topics" in v and not isinstance(v["topics"], dict):
        raise ParameterError("topics must be a table of role = topic")
    try:
        cfg = RunConfig(
            regions=RegionParams(**region_kw), presence=PresenceParams(**presence_kw), **v
        )
    except TypeError as err:
        raise ParameterError(f"bad configuration: {err}") from err
    return replace(cfg)


_KIND = _kinds()
