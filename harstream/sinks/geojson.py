"""HARs as GeoJSON (RFC 7946 structure, but coordinates are map-frame metres, not WGS84)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from harstream.clustering.hars import Har, HarEvent
from harstream.errors import SourceError, read_json
from harstream.observation import FloatArray
from harstream.sinks.files import json_text, write_atomic

CRS_NOTE = "map-frame metres (REP-105 'map'), not WGS84 longitude/latitude"


def hars_to_geojson(hars: list[Har], meta: dict[str, Any] | None = None) -> dict[str, Any]:
    """A FeatureCollection, one Polygon feature per HAR (closed ring, counter-clockwise); the
    presence method's HARs also carry dwell_s (person-seconds), observed_s, rate (person-seconds
    per observed second) and rate_low (its lower credible bound)."""
    features = []
    for h in hars:
        ring = np.vstack([h.polygon, h.polygon[:1]]).round(6).tolist()
        presence = {
            k: round(float(getattr(h, k)), 6)
            for k in ("dwell_s", "observed_s", "rate", "rate_low")
            if math.isfinite(getattr(h, k))
        }
        features.append(
            {
                "type": "Feature",
                "id": h.id,
                "geometry": {"type": "Polygon", "coordinates": [ring]},
                "properties": {
                    "id": h.id,
                    "centroid": h.centroid.round(6).tolist(),
                    "area_m2": round(h.area_m2, 6),
                    "n_positions": h.n_positions,
                    "first_seen_ns": h.first_seen_ns,
                    "last_seen_ns": h.last_seen_ns,
                    **presence,
                    "frame": "map",
                    "units": "m",
                },
            }
        )
    return {
        "type": "FeatureCollection",
        "properties": {"frame": "map", "units": "m", "coordinates": CRS_NOTE, **(meta or {})},
        "features": features,
    }


def write_hars(path: str | Path, hars: list[Har], meta: dict[str, Any] | None = None) -> None:
    """Write HARs to a ``.geojson`` file (written to a temporary name, then renamed)."""
    write_atomic(path, json_text(hars_to_geojson(hars, meta)))


def regions_to_geojson(regions: list[tuple[str, str, FloatArray]]) -> dict[str, Any]:
    """Marked regions (name, kind, polygon) as a FeatureCollection (``kind``: har, passing)."""
    features = [
        {
            "type": "Feature",
            "geometry": {
                "type": "Polygon",
                "coordinates": [np.vstack([p, p[:1]]).round(6).tolist()],
            },
            "properties": {"name": name, "kind": kind},
        }
        for name, kind, p in regions
    ]
    return {
        "type": "FeatureCollection",
        "properties": {"frame": "map", "units": "m", "coordinates": CRS_NOTE},
        "features": features,
    }


def read_regions(
    path: str | Path, kinds: tuple[str, ...] = ("har",)
) -> list[tuple[str, FloatArray]]:
    """Marked regions from a GeoJSON file: (name, (K, 2) outer ring) per Polygon (each part of a
    MultiPolygon counts as one region; holes are ignored). The name is the feature's ``name``,
    ``label`` or ``id`` property, else its index. Features whose ``kind`` property is not in
    ``kinds`` (a feature without one counts as ``har``) are skipped: ``passing`` areas mark
    where people only walk through."""
    doc = read_json(path, "GeoJSON file")
    feats = doc.get("features") if isinstance(doc, dict) else None
    if doc.get("type") == "Feature" if isinstance(doc, dict) else False:
        feats = [doc]
    if not isinstance(feats, list):
        raise SourceError(f"{path}: not a GeoJSON FeatureCollection")
    regions = []
    for k, feat in enumerate(feats):
        geom = (feat or {}).get("geometry") or {}
        props = (feat or {}).get("properties") or {}
        name = str(props.get("name", props.get("label", props.get("id", feat.get("id", k)))))
        if str(props.get("kind", "har")) not in kinds:
            continue
        if geom.get("type") == "Polygon":
            parts = [geom["coordinates"]]
        elif geom.get("type") == "MultiPolygon":
            parts = geom["coordinates"]
        else:
            raise SourceError(f"{path}: feature {k} is a {geom.get('type')!r}, not a Polygon")
        for part in parts:
            ring = np.asarray(part[0], dtype=np.float64)
            if ring.ndim != 2 or ring.shape[1] < 2 or len(ring) < 3:
                raise SourceError(f"{path}: feature {k} has no valid outer ring")
            if np.array_equal(ring[0], ring[-1]):
                ring = ring[:-1]
            regions.append((name, ring[:, :2]))
    return regions


def event_json(e: HarEvent) -> dict[str, Any]:
    """One HAR event for a summary."""
    return {"t_ns": e.t_ns, "kind": e.kind, "har": e.har_id, "other": e.other}


def har_json(h: Har) -> dict[str, Any]:
    """One HAR for the summary (the presence method's evidence included)."""
    out = {
        "id": h.id,
        "centroid": [round(float(v), 4) for v in h.centroid],
        "area_m2": round(h.area_m2, 4),
        "n_positions": h.n_positions,
        "first_seen_ns": h.first_seen_ns,
        "last_seen_ns": h.last_seen_ns,
    }
    for key in ("dwell_s", "observed_s", "rate", "rate_low"):
        v = float(getattr(h, key))
        if np.isfinite(v):
            out[key] = round(v, 4)
    return out
