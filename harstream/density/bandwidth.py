"""sigma = auto: the kernel width that minimises least-squares cross-validation (LSCV).

LSCV(h) = integral of f_h^2 - (2/n) sum_i f_h,-i(x_i) estimates MISE(h) up to a constant (the
criterion the thesis names). For a 2-D Gaussian kernel of width h,

    LSCV(h) = (n + S(2 h^2)) / (4 pi h^2 n^2) - 2 S(h^2) / (2 pi h^2 n (n - 1)),
    S(v)    = sum_{i != j} exp(-|x_i - x_j|^2 / (2 v)).

Both pair sums come from a table of pair distances: counted exactly (k-d tree, quarter-cell
steps) below 32 grid cells, and
beyond that from one binned autocorrelation of the positions (FFT on a ``2 bins`` square grid),
where moving each point by half a cell changes a distance by < 3 %. Every candidate h then
costs a dot product.
"""

from __future__ import annotations

import warnings

import numpy as np

from harstream.errors import ParameterError
from harstream.observation import FloatArray, IntArray

MAX_EXTENT_M = 1e6  # positions spread wider than this are no building's (1,000 km)
NEAR_CELLS = 32  # pairs closer than this many grid cells are counted exactly
NEAR_STEPS = 128  # ... in this many distance steps


def pair_distance_histogram(
    xy: FloatArray, bins: int = 1024
) -> tuple[FloatArray, FloatArray, float]:
    """Ordered pairs (i != j) by distance: k-d tree counts below 32 grid cells, FFT beyond.

    Returns:
        (distances, counts, cell): pair distances (m) with their pair counts, and the grid
        cell size (m) of the FFT part.
    """
    pts = np.asarray(xy, dtype=np.float64)
    lo = pts.min(axis=0)
    extent = float((pts.max(axis=0) - lo).max())
    if extent <= 0:
        raise ParameterError("sigma=auto needs positions that are not all identical")
    width = extent / (bins - 1)
    near_r, near_c = near_pairs(pts, NEAR_CELLS * width)
    far_r, far_c = far_pairs(np.rint((pts - lo) / width).astype(np.int64), bins, width)
    return np.concatenate([near_r, far_r]), np.concatenate([near_c, far_c]), width


def near_pairs(pts: FloatArray, r0: float) -> tuple[FloatArray, FloatArray]:
    """Ordered pairs closer than ``r0``, exactly (k-d tree), in 128 steps; the first holds the
    pairs of duplicates at distance 0 (each position once, weighted by its copies)."""
    uniq, mult = np.unique(pts, axis=0, return_counts=True)
    w = mult.astype(np.float64)
    edges = np.linspace(0.0, r0, NEAR_STEPS + 1)
    from scipy.spatial import cKDTree  # only when asked for: 0.25 s of scipy to import

    tree = cKDTree(uniq)
    cumulative = tree.count_neighbors(tree, edges, weights=(w, w))  # ordered, with i == j
    return np.r_[0.0, 0.5 * (edges[1:] + edges[:-1])], np.diff(np.r_[len(pts), cumulative])


def far_pairs(idx: IntArray, bins: int, width: float) -> tuple[FloatArray, FloatArray]:
    """Ordered pairs of grid cells ``NEAR_CELLS`` or more cells apart (cell indices in
    ``[0, bins)``), by lag length in quarter-cell steps: one autocorrelation of the cell counts
    on a ``2 bins`` square grid (no lag wraps). Only steps that hold pairs are returned."""
    image = np.zeros((2 * bins, 2 * bins))
    np.add.at(image, (idx[:, 0], idx[:, 1]), 1.0)
    spectrum = np.fft.rfft2(image)
    auto = np.rint(np.fft.irfft2(spectrum * np.conj(spectrum), s=image.shape))
    lag = np.fft.fftfreq(2 * bins, d=1.0 / (2 * bins))  # integer lags, wrapped
    cells = np.hypot(lag[:, None], lag[None, :]).ravel()
    far = cells >= NEAR_CELLS
    steps = np.floor(cells[far] * 4).astype(np.int64)
    counts = np.bincount(steps, weights=auto.ravel()[far])
    keep = np.flatnonzero(counts > 0.5)
    return (keep + 0.5) * width / 4, np.asarray(counts[keep], np.float64)


def lscv_curve(xy: FloatArray, sigmas: FloatArray, bins: int = 1024) -> FloatArray:
    """LSCV score of each candidate sigma (lower is better)."""
    n = len(xy)
    if n < 2:
        raise ParameterError("sigma=auto needs at least 2 positions")
    r, c, _ = pair_distance_histogram(xy, bins)
    h2 = np.asarray(sigmas, dtype=np.float64)[:, None] ** 2
    s_h = np.exp(-(r * r) / (2 * h2)) @ c
    s_2h = np.exp(-(r * r) / (4 * h2)) @ c
    h2 = h2[:, 0]
    return np.asarray((n + s_2h) / (4 * np.pi * h2 * n * n) - s_h / (np.pi * h2 * n * (n - 1)))


def lscv_sigma(xy: FloatArray, *, bins: int = 1024, candidates: int = 400) -> float:
    """The sigma (metres) minimising LSCV over log-spaced candidates.

    Candidates run from one grid cell (extent / (bins - 1)) to half the extent; the best one
    is refined by a parabola through it and its neighbours. A minimum on the lower edge means
    the positions hold (near-)duplicates, as sampled trajectories do: a warning says so.
    """
    pts = np.asarray(xy, dtype=np.float64)
    if len(pts) < 2:
        raise ParameterError("sigma=auto needs at least 2 positions")
    with np.errstate(over="ignore", invalid="ignore"):
        extent = float((pts.max(axis=0) - pts.min(axis=0)).max())
    if not extent <= MAX_EXTENT_M:  # also NaN and inf (coordinates near 1e308)
        raise ParameterError(
            f"sigma=auto: the positions span {extent:.3g} m, more than {MAX_EXTENT_M:g} m "
            "(a coordinate is corrupt); give sigma in metres"
        )
    if extent <= 0:
        raise ParameterError("sigma=auto needs positions that are not all identical")
    sig = np.geomspace(extent / (bins - 1), extent / 2, candidates)
    score = lscv_curve(pts, sig, bins)
    if int(np.argmin(score)) == 0:
        warnings.warn(
            f"sigma=auto: the LSCV minimum lies at the smallest candidate ({sig[0]:.4g} m); "
            "the positions are (near-)duplicates, give sigma explicitly",
            stacklevel=2,
        )
    return lowest(sig, score)


def lowest(sig: FloatArray, score: FloatArray) -> float:
    """The candidate with the lowest score, refined by the parabola (in log sigma) through it
    and its two neighbours; a candidate on either edge as it is."""
    k = int(np.argmin(score))
    if k == 0 or k == len(sig) - 1:
        return float(sig[k])
    x = np.log(sig[k - 1 : k + 2] / sig[k])
    a, b, _ = np.polyfit(x, score[k - 1 : k + 2], 2)
    # the first lowest point has a higher left neighbour: the parabola curves up (a > 0), its
    # vertex lies between the neighbours
    return float(sig[k] * np.exp(-b / (2 * a)))
