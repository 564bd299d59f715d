"""The vectorised segment features equal a slow, one-segment-at-a-time reference written from
their definitions (harstream/perception/legs.py's docstring), on real scans."""

from __future__ import annotations

import math

import numpy as np

from harstream.perception import leg_model as L
from harstream.perception.legs import (
    FEATURES,
    JUMP,
    MAX_RADIUS,
    MIN_POINTS,
    PARTNER_FAR,
    PARTNER_WIDTH,
    PARTNER_WINDOW,
    segment,
)
from tests.conftest import shared

RANGE_MAX = 30.0


def reference(scan) -> tuple[np.ndarray, np.ndarray]:
    """(S, 2) centres and (S, 18) features of one scan's segments, the slow way."""
    ok = np.isfinite(scan.ranges)
    r = scan.ranges[ok]
    pts = np.column_stack([r * np.cos(scan.angles[ok]), r * np.sin(scan.angles[ok])])
    runs: list[list[int]] = []
    for k in range(len(pts)):
        if k == 0 or math.dist(pts[k], pts[k - 1]) > JUMP:
            runs.append([k])
        else:
            runs[-1].append(k)
    rows, centres = [], []
    for n, run in enumerate(runs):
        if len(run) < MIN_POINTS:
            continue
        p, rr = pts[run], r[run]
        mean = p.mean(axis=0)
        d = p - mean
        prev, nxt = (runs[n - 1] if n > 0 else None), (runs[n + 1] if n + 1 < len(runs) else None)
        jump_prev = math.dist(p[0], pts[prev[-1]]) if prev else RANGE_MAX
        jump_next = math.dist(p[-1], pts[nxt[0]]) if nxt else RANGE_MAX
        occl_prev = rr[0] - r[prev[-1]] if prev else 0.0
        occl_next = rr[-1] - r[nxt[0]] if nxt else 0.0
        std = math.sqrt((d * d).sum() / (len(p) - 1))
        med = np.median(p, axis=0)
        mad = float(np.mean(np.hypot(*(p - med).T)))
        width = math.dist(p[0], p[-1])
        # circle x^2 + y^2 + D x + E y + F = 0 by least squares (the Kasa fit)
        a = np.column_stack([d, np.ones(len(d))])
        sol = np.linalg.lstsq(a, -(d * d).sum(axis=1), rcond=None)[0]
        centre = -0.5 * sol[:2]
        radius = min(math.sqrt(max(centre @ centre - sol[2], 0.0)), MAX_RADIUS)
        circ = float(((radius - np.hypot(*(d - centre).T)) ** 2).sum())
        cov = d.T @ d / len(p)
        linearity = float(np.linalg.eigvalsh(cov)[0])
        gaps = np.hypot(*np.diff(p, axis=0).T)
        rows.append(
            [
                jump_prev,
                jump_next,
                std,
                mad,
                width,
                radius,
                circ,
                len(p),
                math.hypot(*mean),
                linearity,
                gaps.sum(),
                gaps.std(),
                occl_prev,
                occl_next,
                rr.min(),
                rr.max() - rr.min(),
            ]
        )
        centres.append(mean)
    centres_a = np.array(centres).reshape(-1, 2)
    widths = np.array([row[4] for row in rows])
    for i, row in enumerate(rows):  # the nearest leg-sized neighbour within the window
        best, best_w = PARTNER_FAR, 0.0
        for j in range(max(0, i - PARTNER_WINDOW), min(len(rows), i + PARTNER_WINDOW + 1)):
            if j != i and widths[j] < PARTNER_WIDTH:
                dist = math.dist(centres_a[i], centres_a[j])
                if dist < best:
                    best, best_w = dist, widths[j]
        row += [best, best_w]
    return centres_a, np.array(rows).reshape(-1, len(FEATURES))


def test_features_equal_the_slow_reference_on_real_scans():
    data = L.read_labelled(shared("laser/leg_tracker/positive_3_extracted.bag"))
    scans = data.scans[::9][:20]
    seg = segment(scans)
    assert len(seg.scan) > 300
    for k, rows in enumerate(seg.of_scan(len(scans))):
        centres, want = reference(scans[k])
        got = seg.features[rows].astype(np.float64)
        assert got.shape == want.shape
        np.testing.assert_allclose(seg.centre[rows], centres, rtol=0, atol=1e-9)
        # a few points almost on a line define no circle: there the fit is regularised (1e-12
        # on the normal equations) and its radius is anyone's guess; compare the rest
        line = want[:, FEATURES.index("linearity")] < 1e-9
        for c, name in enumerate(FEATURES):
            circle = name in ("radius", "circularity")  # normal equations: a few digits less
            sel = ~line if circle else slice(None)
            np.testing.assert_allclose(
                got[sel, c], want[sel, c], rtol=1e-3 if circle else 1e-5, atol=1e-5, err_msg=name
            )
