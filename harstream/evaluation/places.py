"""HARs scored against marked places: which must-find places got one, which HARs are false.

A HAR belongs to the marked place its centroid lies in. A must-find place is **found** when a
HAR belongs to it; its **area ratio** is the area of its HARs over the place's. A HAR whose
centroid lies in a passing area (a corridor) is a **transit HAR**; one in no marked place at all
is **elsewhere**; one in a simulated **gathering** (where a standing group stood for a while,
once) is counted apart, as neither. HARs at places that are not must-find (a desk the robot
hardly saw) neither count nor cost. Must-find is the sensor's: a place the given detector could
see but the laser could not is must-find for the given positions only (``by_source`` in the
truth file).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from harstream.clustering.hars import Har
from harstream.geometry.polygon import area, contains


@dataclass(frozen=True)
class PlaceScore:
    """One recording's HARs against its places."""

    must: int
    found: int
    transit_hars: int
    elsewhere_hars: int
    area_ratios: list[float] = field(default_factory=list)
    missed: list[str] = field(default_factory=list)
    gathering_hars: int = 0

    def as_dict(self) -> dict[str, Any]:
        return {
            "must": self.must,
            "found": self.found,
            "transit_hars": self.transit_hars,
            "elsewhere_hars": self.elsewhere_hars,
            "gathering_hars": self.gathering_hars,
            "area_ratios": [round(r, 3) for r in self.area_ratios],
            "missed": self.missed,
        }


def score_places(
    hars: list[Har], places: list[dict[str, Any]], source: str | None = None
) -> PlaceScore:
    """Score HARs against places (the truth file's ``places``: name, kind, polygon and, for
    ``har`` places, ``must_find``; with ``source``, the must-find of that source's sensor where
    the place has one in ``by_source``)."""
    polys = [np.asarray(p["polygon"], np.float64) for p in places]
    owner = []
    for h in hars:
        inside = [k for k, poly in enumerate(polys) if contains(poly, h.centroid[None, :])[0]]
        owner.append(inside[0] if inside else -1)
    found = 0
    ratios: list[float] = []
    missed: list[str] = []
    must = 0
    for k, p in enumerate(places):
        must_find = p.get("by_source", {}).get(source, p)
        if p["kind"] != "har" or not must_find.get("must_find", True):
            continue
        must += 1
        mine = [h for h, o in zip(hars, owner, strict=True) if o == k]
        if mine:
            found += 1
            ratios.append(sum(h.area_m2 for h in mine) / max(area(polys[k]), 1e-9))
        else:
            missed.append(str(p["name"]))
    transit = sum(1 for o in owner if o >= 0 and places[o]["kind"] == "passing")
    elsewhere = sum(1 for o in owner if o < 0)
    gathering = sum(1 for o in owner if o >= 0 and places[o]["kind"] == "gathering")
    return PlaceScore(must, found, transit, elsewhere, ratios, missed, gathering)
