"""Ray casting against the simulated floor: rays against wall and furniture segments and
against circles (legs, body parts), and where a person's two legs are."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from harstream.observation import FloatArray
from harstream.sim.world import ABSENT, WALKING


def _ray_segments(o: FloatArray, d: FloatArray, segs: FloatArray) -> FloatArray:
    """(R, S) ray parameter t where rays o + t d (d (R, 2)) meet segments; inf where not."""
    if len(segs) == 0:
        return np.full((len(d), 0), np.inf)
    p0, e = segs[:, :2], segs[:, 2:] - segs[:, :2]
    w = p0 - o
    denom = d[:, 0, None] * e[None, :, 1] - d[:, 1, None] * e[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[None, :, 0] * e[None, :, 1] - w[None, :, 1] * e[None, :, 0]) / denom
        u = (w[None, :, 0] * d[:, 1, None] - w[None, :, 1] * d[:, 0, None]) / denom
    ok = np.isfinite(t) & (t > 1e-6) & (u >= 0) & (u <= 1)
    return np.where(ok, t, np.inf)


def _ray_circles(
    o: FloatArray, d: FloatArray, centres: FloatArray, radii: FloatArray
) -> FloatArray:
    """(R, C) first ray parameter where rays o + t d meet circles; inf where not."""
    if len(centres) == 0:
        return np.full((len(d), 0), np.inf)
    oc = o - centres  # (C, 2)
    a = (d * d).sum(axis=1)[:, None]
    b = 2 * (d[:, None, 0] * oc[None, :, 0] + d[:, None, 1] * oc[None, :, 1])
    c = (oc * oc).sum(axis=1)[None, :] - radii[None, :] ** 2
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore"):
        t = (-b - np.sqrt(disc)) / (2 * a)
    return np.where((disc >= 0) & (t > 1e-6), t, np.inf)


def _ray_circle_span(
    o: FloatArray, d: FloatArray, centre: FloatArray, r: float
) -> tuple[FloatArray, FloatArray]:
    """(R,) entry and exit ray parameters of rays o + t d through one circle (NaN where a ray
    misses it or the circle is behind)."""
    oc = o - centre
    a = (d * d).sum(axis=1)
    b = 2 * (d @ oc)
    c = float(oc @ oc) - r * r
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore"):
        root = np.sqrt(disc)
        t_in = (-b - root) / (2 * a)
        t_out = (-b + root) / (2 * a)
    miss = ~(disc >= 0) | (t_in <= 1e-6)
    t_in[miss] = np.nan
    t_out[miss] = np.nan
    return t_in, t_out


def legs(
    xy: FloatArray,
    heading: FloatArray,
    state: npt.NDArray[np.int8],
    t_s: float,
    half_gap: float = 0.1,
) -> FloatArray:
    """(2 P, 2) leg centres of present people (NaN for absent ones), ``half_gap`` metres either
    side of the person's centre."""
    n = np.column_stack([-np.sin(heading), np.cos(heading)])
    f = np.column_stack([np.cos(heading), np.sin(heading)])
    swing = np.where(
        state == WALKING, 0.18 * np.sin(2 * np.pi * 1.8 * t_s + np.arange(len(xy))), 0.0
    )
    left = xy + half_gap * n + swing[:, None] * f
    right = xy - half_gap * n - swing[:, None] * f
    out = np.concatenate([left, right])
    out[np.tile(state == ABSENT, 2)] = np.nan
    return out
