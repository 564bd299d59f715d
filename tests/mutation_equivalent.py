"""The surviving mutants of ``make mutation`` that are equivalent, each with its argument.

Keyed by the mutated function and the mutated line as mutmut writes it (stripped), so that an
entry outlives mutmut renumbering a function's mutants. A mutant found here counts as
equivalent; any other survivor is a gap a test must close (``tests/mutation_report.py``).
"""

from __future__ import annotations

_SHIFT = "adding a constant to every y moves no argmax of x - y"
_STABLE_INSIDE_LABEL = (
    "the sort only groups equal labels; each group's hull, count, times and label do not "
    "depend on the order inside it"
)
_SPARE_ZEROS = (
    "spare rows hold zeros: scaling them, counting them light and dropping them is a no-op"
)
_NO_PICKLE = "np.load's allow_pickle is False by default (and None is falsy)"
_BOOL_NONE = "None assigned into a bool array is False"
_SHAPE_KEPT = "reshape(None) keeps the (P, 2) shape: indexing with it marks the same legs"
_FLOAT_FLAGS = "float 0/1 flags test and set like bools"
_NAN = "None cast to float64 is NaN"
_ZERO_DEPTH = "a depth of 0 is replaced by 0: >= 0 keeps it as the same 0"
_LAST_SAMPLE = "the last sample is view_range itself, a half or a third of a step short of the end"
_ONE_ARC = (
    "the rays in view are one arc (fov.sectors makes one) whose gap is at least a sector of "
    "5 rays: the two rays before its first are off either way"
)
_PLUS_MINUS_ONE = "the square's corners are +-1: dividing by them is multiplying"
_CANVAS = (
    "one canvas for the batch or one per view rasterise the same cells; only a decaying grid "
    "could tell, by the batch's latest time, which both stamp alike within one batch"
)
_MARGIN = "a canvas one cell wider adds a column of zeros"
_ZERO_SECONDS = "a view of 0 s adds 0 s"
_CV_POINTS = "cv2.fillPoly takes (N, 2) and (N, 1, 2) points alike"
_LINE_8 = "cv2.fillPoly's default lineType is LINE_8"
_CACHE = "the disc cache only saves recomputing the same ray cast: its size and hits change no disc"
_ALL_RAYS = "all-ones rays take the whole-disc path, float or bool"
_BEST = "any arc replaces the initial best; a tie at 36 sectors is the whole disc either way"
_WRAP = "doubled holds 2 SECTORS entries: start - SECTORS ends at start + SECTORS as well"
_ARC = "an arc of 34 or more sectors plus one each side covers all 36 sectors either way"
_FALSY = "endpoint=None is falsy: the same rays"
_INT_FULL = "np.full with an integer fill and no dtype is int64"
_SYMMETRIC = "di and dj run over -1, 0, 1: i - di visits the same neighbours as i + di"
_SKIPPED = "a cell pushed while owned is popped and skipped: the same flood"
_SPARE_SUM = "spare rows of a sum grid hold zeros: summing them adds nothing"
_SAME_ROWS = "rebuilding the arrays from unchanged rows gives the same grid"
_SPARE_ROWS = "the copy holds the spare (empty) rows too; they are never read before reuse"

_NEGATIVE_ID = "every negative id means 'none' (an id is given where it is >= 0)"
_STAMP_ORDER = (
    "the rows of one stamp are one message's: their order changes no status, track or total "
    "(test_the_order_of_one_stamps_rows_changes_nothing)"
)
_EMPTY = "with no positions there are no stamps, periods or rows to read"
_LOOKUP_FLAT = "OccupancyMap.lookup reshapes its points to (N, 2) itself: the same points in order"
_DONE_ONE = "with done = 1 the cut is min(..., max(1 - _KEEP, 0)) = 0: nothing is trimmed"
_LEFT = "searchsorted's default side is 'left'"
_SORTED_RUN = "the run's indices ascend: its second is never below its first"
_NO_CUT = "a cut of 0 deletes nothing and shifts nothing"
_FOV_FINITE = "FieldOfView.add drops bearings that are not finite: headless sightings add nothing"
_NAN_DEFAULT = "nan_to_num's default nan is 0.0"
_NAN_POSE = "poses that are not finite are skipped before their cell is used"
_BUCKET = (
    "the heading bucket only decides which messages at one cell share a view (the first's): "
    "a coarser or finer bucket moves the shared view by less than one ray step per member"
)
_TRACKER_ID = "the HAR tracker gives every HAR its id; the provisional one is never read"
_INJECTIVE = "any injective key of a cell works: |j| < 2^31, so i << 32 - j and i << 33 + j are"
_FLOAT_COUNTS = "overlap counts compare and argmax alike as floats"
_GONE_READY = (
    "a track ends 60 s after its last detection, more than window_s / 2 (2 s): every "
    "detection is ready whether or not the end forces it"
)
_RUN_FLAG = (
    "once a run has lasted min_s every later slow detection passes the same test again: "
    "flagged or not, it is dwell"
)
_RESET = "the flag is set again (False) when the next run starts"
_DELETED = "an ended track is deleted right after: its run is never read"
_NO_READER = "with no detection ready no speed is read"
_FLOAT_KEY = "float track numbers (1.0) and ints (1) are the same dictionary key"
_NEVER = "a track's first position is always kept: any 'never' far enough in the past works"
_NO_TIMES = "with the provisional HARs given, the tracker reads no point times"
_TRUNCATED = (
    "the kernel's radius, round(3 s), is at most the h-cell margin: a wider margin or another "
    "boundary mode changes no kept cell"
)
_SUPPORT_TIE = (
    "k_seen is a Gaussian filter's output: it equals MIN_SUPPORT exactly only by rounding "
    "accident, where either side of the limit is as right"
)
_BRIDGE = (
    "a cell at exactly outline x rate_min lies below every place's own outline (their peaks "
    "exceed rate_min), so it never joins a region; the places it could bridge are split by "
    "the watershed all the same"
)
_INT_FILL = "zeros without a dtype are float zeros: owner == k compares them alike"
_ONE_PLACE = (
    "with one place the flood reaches every cell of its 8-connected component: owner 0 "
    "everywhere, as without the watershed"
)
_UNDIRECTED = (
    "the graph is undirected: each neighbour offset stands for its negative too, so any "
    "four offsets that with their negatives make the 8 neighbours give the same components"
)
_WEAK = "connected_components' default connection is 'weak': a directed graph's are the same"
_FIRST_CORNER = (
    "the lowest corner of a boundary starts one edge only (a shared corner has a cell below "
    "or left of it), so the initial heading is never compared"
)
_AXIS_ALIGNED = (
    "edges are axis-aligned: at a corner one product is 0 and the other is not, whatever the "
    "sign between them; on a straight run both are 0"
)
_KEEP_ALL = "keep starts all True: &= is ="
_RIGHT_BEFORE_LEFT = (
    "only shared corners offer two edges, one turning right and one left: any ranking with "
    "right before left chooses the same"
)
_FILL_TYPE = (
    "the fill is a Python 0.0 for sums and an int64 extreme for min / max: np.full without a "
    "dtype makes the grid's own dtype"
)
_ABSENT = "every negative row means 'no tile' (ok = r >= 0)"
_FLAT = "np.unique's inverse of a 1-D key array is 1-D: reshape(None) keeps it"
_BEYOND = "a tile past the window or raster overlaps none of it: nothing is copied or added"
_CAPACITY = "the growth policy only sets spare capacity"
_FIRST_ONE = "only the first element of the scale is read"
_WEIGHTS = "the weights reach it as a 1-D array of the grid's dtype"
_REBASE_ANYTIME = (
    "a rebase moves the reference time and forgets tiles whose values are all below prune; "
    "any read of the others is the same"
)
_LAST_REF = "TileGrid._rebase(None) rebases to the latest time, which it is given here"
_FIRST_RESET = (
    "any first value that is not a map makes the first disc reset the cache, as None does"
)
_GROWN = "the empty first array is replaced by one of the grid's dtype when the first tile comes"
_IRFFT_SHAPE = "irfft2 infers the even last axis 2 bins from rfft2's half spectrum: the same shape"
_INTEGER_COUNTS = "the counts are whole numbers: >= 0.5 is > 0.5"
_EVEN = "ordered pairs come in twos, (i, j) and (j, i) of one length: no count is 1"
_CONVERTED = "bincount's weighted counts are float64 already"
_STACKLEVEL = (
    "stacklevel only picks the location a warning is filed under; harstream's CLI prints the "
    "message alone (cli._warn), and mutmut's trampoline adds a frame, so no test can tell"
)
_CHUNK = "the chunk only bounds memory: every row is computed alike"
_INT_OFFSETS = "integer offsets enter the float arithmetic as the same values"
_RANK_OFFSET = "ranks are only compared with each other: a constant offset changes nothing"
_AXIS0 = "reduceat's default axis is 0"
_SELF_ONLY = "a lone segment's only candidate is itself, which is skipped (j != me)"
_BEYOND_WINDOW = "slots past the window fail at < hi: more of them find nothing"
_ZEROED = "the last gap of every segment, this one included, is set to 0 on the next line"
_CLIP_RANGE = (
    "segment points lie within range_max (30 m) of the laser: the +-499 m clip, which only keeps "
    "a segment's keys in its own 1000-wide slot, never acts"
)
_LAST_AXIS = "stacking (S,) arrays, axis +1 is the last axis"
_REGULARISER = (
    "the 1e-12 regulariser only makes exactly collinear segments solvable, whose radius is "
    "arbitrary either way (a known defect, noted on issue 11); it moves no other fit"
)
_SLOW_PATH = (
    "the per-scan path gives the same points as the shared-layout one (tested): only slower"
)
_PY_INT = "np.full with a Python int fill and no dtype is int64"
_SPARE_IJ = "the first tile replaces the empty (or spare) tile index; it is never read before"
_LOW_ORDERS = "orders 0 and 1 err by more than 1 / (3 e), beyond reach of any tol < 1"
_KEYS_CAST = "cell_keys casts the cells to int64: float cells give the same keys"
_NEW_ARRAY = "cumprod into a new array: the same values"
_KEY_WRAP = "(c + 2^31) << 32 and (c - 2^31) << 32 differ by 2^64: the same int64 bits"
_COUNT_HINT = "np.fromiter's count only preallocates"
_SUM_ORDER = (
    "a cell's points summed in another order, or in finer groups of the same rows, give its "
    "moments up to rounding (1e-16 relative), far inside the stated bound"
)
_TWO_WAYS = "cells of many points take the matrix product, others the reduceat: the same sums"
_FIRST_GUESS = (
    "the first radius and order come from a lower bound of the peak (the heaviest cells, "
    "evaluated exactly); the loop then checks worst <= tol (peak - worst) and widens: a "
    "different first guess, a wider step or a looser stop (reachable only when the first "
    "guess misses, which no state tried does) gives a result within the stated bound"
)
_BATCHING = (
    "queries are grouped by cell and batched to share work; another grouping or batch size "
    "computes every query from the same cells (checked on 70,000 queries against the exact sum)"
)
_EINSUM_CASE = "einsum subscripts are any letters: QA,QA->Q is qa,qa->q"
_SYMMETRIC_OFFS = "offs runs over -m..m: subtracting it visits the same neighbours"
_FIRST_GROWTH = (
    "the first growth copies the first len(weight) = 0 rows only: the initial arrays are never read"
)
_T_REF_SET = (
    "the reference time is set at the first insertion of a decaying state, and unused otherwise"
)
_EVERY_ROW = "every row has a position: the counts reach len(rows) without minlength"
_CLOCK = (
    "update cannot move a grid's clock back (decay_to takes the later time), and find_presence "
    "returns no events: an end of 0 changes nothing"
)
_MAX_NAN = "max(floor, NaN) is floor: comparisons with NaN are false"

EQUIVALENT: dict[tuple[str, str], str] = {
    ("clustering.eps.x_knee_eps", "y = (d + d[0]) / (d[-1] - d[0])"): _SHIFT,
    ("clustering.eps.x_knee_eps", "y = (d - d[1]) / (d[-1] - d[0])"): _SHIFT,
    ("clustering.hars.x_build_hars", "order = np.argsort(labels, kind=None)"): _STABLE_INSIDE_LABEL,
    ("clustering.hars.x_build_hars", "order = np.argsort(labels, )"): _STABLE_INSIDE_LABEL,
    ("density.grid.xǁGridDensityǁ_rebase", "n = None"): _SPARE_ZEROS,
    ("density.state.x_load_state", "with np.load(path, allow_pickle=None) as npz:"): _NO_PICKLE,
    ("density.state.x_load_state", "with np.load(path, ) as npz:"): _NO_PICKLE,
    ("perception.legs.x_split_pairs", "lone[pairs.reshape(-1)] = None"): _BOOL_NONE,
    ("perception.legs.x_split_pairs", "lone[pairs.reshape(None)] = False"): _SHAPE_KEPT,
    ("perception.legs.x_pair_indices", "used = np.zeros(n, dtype=None)"): _FLOAT_FLAGS,
    ("perception.legs.x_pair_indices", "used = np.zeros(n, )"): _FLOAT_FLAGS,
    (
        "presence.batch.x__robot_views",
        "poses = np.column_stack([obs.robot_xy[at[keep]], np.full(int(keep.sum()), None)])",
    ): _NAN,
    (
        "presence.coverage.x_column_depths",
        "rows = np.where(np.isfinite(rows) & (rows >= 0), rows, 0.0)",
    ): _ZERO_DEPTH,
    (
        "presence.coverage.x_disc_reach",
        "s = np.arange(step, view_range + step / 3, step)",
    ): _LAST_SAMPLE,
    (
        "presence.coverage.x_sector_polygon",
        "start = int(np.flatnonzero(rays & ~np.roll(rays, 2))[0])",
    ): _ONE_ARC,
    (
        "presence.coverage.x_footprints",
        "sq = FOOTPRINT / np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])",
    ): _PLUS_MINUS_ONE,
    (
        "presence.coverage.xǁCoverageǁadd",
        "if np.ptp(allp, axis=None).max() <= GROUP_CELLS:",
    ): _CANVAS,
    ("presence.coverage.xǁCoverageǁadd", "if np.ptp(allp, ).max() <= GROUP_CELLS:"): _CANVAS,
    ("presence.coverage.xǁCoverageǁadd", "if np.ptp(allp, axis=1).max() <= GROUP_CELLS:"): _CANVAS,
    ("presence.coverage.xǁCoverageǁadd", "if np.ptp(allp, axis=0).max() < GROUP_CELLS:"): _CANVAS,
    ("presence.coverage.xǁCoverageǁ_draw", "w, h = i1 - i0 + 2, j1 - j0 + 1"): _MARGIN,
    ("presence.coverage.xǁCoverageǁ_draw", "w, h = i1 - i0 + 1, j1 - j0 + 2"): _MARGIN,
    ("presence.coverage.xǁCoverageǁ_draw", "if s < 0:"): _ZERO_SECONDS,
    (
        "presence.coverage.xǁCoverageǁ_draw",
        "np.round((p / cell - offset) * scale).astype(np.int32).reshape(-1, 2)",
    ): _CV_POINTS,
    (
        "presence.coverage.xǁCoverageǁ_draw",
        "cv2.fillPoly(layer, [q], s, lineType=None, shift=_SHIFT)",
    ): _LINE_8,
    ("presence.coverage.xǁCoverageǁ_draw", "cv2.fillPoly(layer, [q], s, shift=_SHIFT)"): _LINE_8,
    (
        "presence.coverage.xǁCoverageǁdisc",
        "if occupancy is not self._discs_map or len(self._discs) >= 100_000:",
    ): _CACHE,
    (
        "presence.coverage.xǁCoverageǁdisc",
        "if occupancy is not self._discs_map or len(self._discs) > 100001:",
    ): _CACHE,
    ("presence.coverage.xǁCoverageǁdisc", "reach = None"): _CACHE,
    ("presence.coverage.xǁCoverageǁdisc", "reach = self._discs.get(None)"): _CACHE,
    (
        "presence.coverage.xǁCoverageǁdisc",
        "return sector_polygon(c, reach, np.ones(DISC_RAYS, None) if rays is None else rays)",
    ): _ALL_RAYS,
    (
        "presence.coverage.xǁCoverageǁdisc",
        "return sector_polygon(c, reach, np.ones(DISC_RAYS, ) if rays is None else rays)",
    ): _ALL_RAYS,
    ("presence.fov.xǁFieldOfViewǁsectors", "best = (SECTORS, 1)"): _BEST,
    (
        "presence.fov.xǁFieldOfViewǁsectors",
        "run = np.cumsum(doubled[start : start - SECTORS])",
    ): _WRAP,
    ("presence.fov.xǁFieldOfViewǁsectors", "if length - 2 >= SECTORS:"): _ARC,
    ("presence.fov.xǁFieldOfViewǁsectors", "if length + 2 > SECTORS:"): _ARC,
    (
        "presence.fov.x_rays_in_view",
        "ang = np.linspace(0.0, 2 * math.pi, n_rays, endpoint=None) - yaw",
    ): _FALSY,
    ("presence.regions.x__watershed", "n = where.get((int(i) - di, int(j) + dj))"): _SYMMETRIC,
    ("presence.regions.x__watershed", "n = where.get((int(i) + di, int(j) - dj))"): _SYMMETRIC,
    ("presence.regions.x__watershed", "if n is not None and owner[n] <= 0:"): _SKIPPED,
    ("presence.regions.x__watershed", "if n is not None and owner[n] < 1:"): _SKIPPED,
    ("presence.tiles.xǁTileGridǁtotal", "n = None"): _SPARE_SUM,
    ("presence.tiles.xǁTileGridǁ_rebase", "if len(keep) <= n:"): _SAME_ROWS,
    ("presence.tiles.xǁTileGridǁcopy", "n = None"): _SPARE_ROWS,
    (
        "presence.batch.x_find_presence",
        "known = np.full(n, -2, np.int64) if track is None else np.asarray(track, np.int64)",
    ): _NEGATIVE_ID,
    ("presence.batch.x_find_presence", "order = np.argsort(obs.t_ns, kind=None)"): _STAMP_ORDER,
    ("presence.batch.x_find_presence", "order = np.argsort(obs.t_ns, )"): _STAMP_ORDER,
    (
        "presence.batch.x_find_presence",
        "gaps = np.minimum(np.diff(stamps, append=stamps[-1] if len(stamps) else 1) / NS, "
        "MAX_PERIOD_S)",
    ): _EMPTY,
    (
        "presence.batch.x_find_presence",
        "period = gaps[np.searchsorted(stamps, obs.t_ns)] if (n) or True else np.zeros(0)",
    ): _EMPTY,
    (
        "presence.batch.x_find_presence",
        "period = gaps[np.searchsorted(stamps, obs.t_ns)] if n else np.zeros(1)",
    ): _EMPTY,
    ("presence.batch.x_find_presence", "end = int(obs.t_ns.max()) if n else 1"): _EMPTY,
    (
        "presence.coverage.x_disc_reach",
        "cells = occupancy.lookup(pts.reshape(-1, )).reshape(DISC_RAYS, len(s))",
    ): _LOOKUP_FLAT,
    (
        "presence.coverage.x_disc_reach",
        "cells = occupancy.lookup(pts.reshape(-1, 3)).reshape(DISC_RAYS, len(s))",
    ): _LOOKUP_FLAT,
    ("presence.dwell.xǁDwellClassifierǁ_trim", "if rec.done == 1:"): _DONE_ONE,
    (
        "presence.dwell.xǁDwellClassifierǁ_trim",
        "cut = int(np.searchsorted(np.asarray(t, np.int64), first - self.window_s / 2 * NS, ))",
    ): _LEFT,
    (
        "presence.dwell.xǁDwellClassifierǁ_trim",
        "cut = min(cut, max(rec.done - _KEEP, 0), *(rec.run[:2] or [cut]))",
    ): _SORTED_RUN,
    ("presence.dwell.xǁDwellClassifierǁ_trim", "if cut < 0:"): _NO_CUT,
    (
        "presence.model.xǁPresenceModelǁobserve_discs",
        "if len(pts) or math.isfinite(yaw):",
    ): _FOV_FINITE,
    (
        "presence.model.xǁPresenceModelǁobserve_discs",
        "cells = self.coverage.grid.cell_of(np.nan_to_num(poses[:, :2], ))",
    ): _NAN_DEFAULT,
    (
        "presence.model.xǁPresenceModelǁobserve_discs",
        "cells = self.coverage.grid.cell_of(np.nan_to_num(poses[:, :2], nan=1.0))",
    ): _NAN_POSE,
    ("presence.model.xǁPresenceModelǁobserve_discs", "step = 2 / math.pi / DISC_RAYS"): _BUCKET,
    ("presence.model.xǁPresenceModelǁobserve_discs", "step = 3 * math.pi / DISC_RAYS"): _BUCKET,
    (
        "presence.model.xǁPresenceModelǁobserve_discs",
        "if s < 0 or not np.isfinite(pose[:2]).all():",
    ): _ZERO_SECONDS,
    ("presence.model.xǁPresenceModelǁ_har", "id=None,"): _TRACKER_ID,
    ("presence.model.xǁPresenceModelǁ_har", "id=label - 1,"): _TRACKER_ID,
    ("presence.model.xǁPresenceModelǁ_har", "id=label + 2,"): _TRACKER_ID,
    ("presence.model.xǁPresenceModelǁresult", "rate[~ok] = None"): _NAN,
    (
        "presence.model.x__key",
        "return np.asarray((ij[:, 0] << 32) - ij[:, 1], np.int64)",
    ): _INJECTIVE,
    (
        "presence.model.x__key",
        "return np.asarray((ij[:, 0] << 33) + ij[:, 1], np.int64)",
    ): _INJECTIVE,
    (
        "clustering.hars.xǁHarTrackerǁupdate",
        "overlap = np.zeros((len(fresh), len(prev)), dtype=None)",
    ): _FLOAT_COUNTS,
    (
        "clustering.hars.xǁHarTrackerǁupdate",
        "overlap = np.zeros((len(fresh), len(prev)), )",
    ): _FLOAT_COUNTS,
    ("presence.dwell.xǁDwellClassifierǁ_decide", "if ended and now_ns is None:"): _GONE_READY,
    ("presence.dwell.xǁDwellClassifierǁ_decide", "rec.run_dwell = None"): _RUN_FLAG,
    ("presence.dwell.xǁDwellClassifierǁ_decide", "rec.run_dwell = False"): _RUN_FLAG,
    (
        "presence.dwell.xǁDwellClassifierǁ_decide",
        "rec.run, rec.run_start, rec.run_dwell = [], None, True",
    ): _RESET,
    ("presence.dwell.xǁDwellClassifierǁ_decide", "rec.run = None"): _DELETED,
    ("presence.speeds.x_track_speeds", "return np.zeros(1)"): _NO_READER,
    (
        "presence.speeds.x_track_speeds",
        "lo = np.searchsorted(t, t[a:b] - half_ns, )",
    ): _LEFT,
    ("presence.model.xǁPresenceModelǁdetect", "local = np.zeros(len(t), None)"): _FLOAT_KEY,
    ("presence.model.xǁPresenceModelǁdetect", "local = np.zeros(len(t), )"): _FLOAT_KEY,
    (
        "presence.model.xǁPresenceModelǁ_thin",
        "if tt - self._thin_t.get(k, -(2 << 62)) >= gap:",
    ): _NEVER,
    (
        "presence.model.xǁPresenceModelǁ_thin",
        "if tt - self._thin_t.get(k, -(1 << 63)) >= gap:",
    ): _NEVER,
    (
        "presence.model.xǁPresenceModelǁupdate",
        "f.centres(members), None, labels, t_ns, fresh",
    ): _NO_TIMES,
    (
        "presence.model.xǁPresenceModelǁupdate",
        "f.centres(members), np.zeros(len(members), None), labels, t_ns, fresh",
    ): _NO_TIMES,
    (
        "presence.model.xǁPresenceModelǁupdate",
        "f.centres(members), np.zeros(len(members), ), labels, t_ns, fresh",
    ): _NO_TIMES,
    ("presence.regions.x_smooth", "h = max(2, math.ceil(3.0 * s))"): _TRUNCATED,
    ("presence.regions.x_smooth", "h = max(1, math.ceil(4.0 * s))"): _TRUNCATED,
    (
        "presence.regions.x_smooth",
        "k_cov = gaussian_filter(cov, s, truncate=3.0)[h:-h, h:-h]",
    ): _TRUNCATED,
    (
        "presence.regions.x_smooth",
        "k_seen = gaussian_filter(seen, s, truncate=3.0)[h:-h, h:-h]",
    ): _TRUNCATED,
    ("presence.regions.x_smooth", "dwell.window(i0, j0, size, size), s, truncate=3.0"): _TRUNCATED,
    ("presence.regions.x_smooth", "ok = k_seen > MIN_SUPPORT"): _SUPPORT_TIE,
    ("presence.regions.x_regions", "cand = np.flatnonzero(f.rate > outline * rate_min)"): _BRIDGE,
    (
        "presence.regions.x_regions",
        "owner = np.zeros(len(comp), None)  # one place: all of the component is its own",
    ): _INT_FILL,
    (
        "presence.regions.x_regions",
        "owner = np.zeros(len(comp), )  # one place: all of the component is its own",
    ): _INT_FILL,
    ("presence.regions.x_regions", "if places.max() >= 0:"): _ONE_PLACE,
    ("presence.regions.x_components", "key = (ij[:, 0] << 32) - ij[:, 1]"): _INJECTIVE,
    ("presence.regions.x_components", "nk = key + (di << 32) - dj"): _UNDIRECTED,
    ("presence.regions.x_components", "nk = key - (di << 32) + dj"): _UNDIRECTED,
    (
        "presence.regions.x_components",
        "return np.asarray(connected_components(graph, directed=None)[1], np.int64)",
    ): _WEAK,
    (
        "presence.regions.x_components",
        "return np.asarray(connected_components(graph, )[1], np.int64)",
    ): _WEAK,
    (
        "presence.regions.x_components",
        "return np.asarray(connected_components(graph, directed=True)[1], np.int64)",
    ): _WEAK,
    ("presence.regions.x_outline", "loop, here, heading = [first], first, (2, 0)"): _FIRST_CORNER,
    ("presence.regions.x_outline", "loop, here, heading = [first], first, (1, 1)"): _FIRST_CORNER,
    (
        "presence.regions.x_outline",
        "cross = (pts[:, 0] - prev[:, 0]) * (after[:, 1] - pts[:, 1]) "
        "+ (pts[:, 1] - prev[:, 1]) * (",
    ): _AXIS_ALIGNED,
    ("presence.regions.x_outline", "keep = cross != 0"): _KEEP_ALL,
    ("presence.regions.x__turn", "if cross <= 0:"): _RIGHT_BEFORE_LEFT,
    ("presence.regions.x__turn", "if cross < 1:"): _RIGHT_BEFORE_LEFT,
    ("presence.regions.x__turn", "return 1"): _RIGHT_BEFORE_LEFT,
    ("presence.regions.x__turn", "if cross != 0:"): _RIGHT_BEFORE_LEFT,
    ("presence.regions.x__turn", "if cross == 1:"): _RIGHT_BEFORE_LEFT,
    (
        "presence.regions.x__turn",
        "return 1 if (heading == step) and False else 3",
    ): _RIGHT_BEFORE_LEFT,
    (
        "presence.regions.x__turn",
        "return 1 if (heading == step) or True else 3",
    ): _RIGHT_BEFORE_LEFT,
    ("presence.regions.x__turn", "return 2 if heading == step else 3"): _RIGHT_BEFORE_LEFT,
    ("presence.regions.x__turn", "return 1 if heading != step else 3"): _RIGHT_BEFORE_LEFT,
    ("presence.regions.x__turn", "return 1 if heading == step else 4"): _RIGHT_BEFORE_LEFT,
    ("presence.regions.x__turn", "return 3"): _RIGHT_BEFORE_LEFT,
    (
        "presence.tiles.xǁTileGridǁvalues_at",
        "out = np.full(len(cells), self._fill, None)",
    ): _FILL_TYPE,
    ("presence.tiles.xǁTileGridǁvalues_at", "out = np.full(len(cells), self._fill, )"): _FILL_TYPE,
    (
        "presence.tiles.xǁTileGridǁvalues_at",
        "rows = np.array([self._index.get((a, b), -2) for a, b in keys.tolist()], np.int64)",
    ): _ABSENT,
    ("presence.tiles.xǁTileGridǁvalues_at", "r = rows[inverse.reshape(None)]"): _FLAT,
    (
        "presence.tiles.xǁTileGridǁwindow",
        "out = np.full((width, height), self._fill, None)",
    ): _FILL_TYPE,
    (
        "presence.tiles.xǁTileGridǁwindow",
        "out = np.full((width, height), self._fill, )",
    ): _FILL_TYPE,
    (
        "presence.tiles.xǁTileGridǁwindow",
        "for tj in range(j0 // TILE, (j0 + height + 1) // TILE + 1):",
    ): _BEYOND,
    (
        "presence.tiles.xǁTileGridǁwindow",
        "for ti in range(i0 // TILE, (i0 + width + 1) // TILE + 1):",
    ): _BEYOND,
    (
        "presence.tiles.xǁTileGridǁadd_points",
        "w: Values = np.asarray(weights, self._dtype).reshape(None)",
    ): _WEIGHTS,
    (
        "presence.tiles.xǁTileGridǁadd_points",
        "w: Values = np.asarray(weights, None).reshape(len(pts))",
    ): _WEIGHTS,
    (
        "presence.tiles.xǁTileGridǁadd_points",
        "w: Values = np.asarray(weights, ).reshape(len(pts))",
    ): _WEIGHTS,
    (
        "presence.tiles.xǁTileGridǁadd_raster",
        "scale = float(self._scaled(np.ones(2), None if t_ns is None else [t_ns])[0])",
    ): _FIRST_ONE,
    (
        "presence.tiles.xǁTileGridǁadd_raster",
        "for ti in range(i0 // TILE, (i0 + w + 1) // TILE + 1):",
    ): _BEYOND,
    (
        "presence.tiles.xǁTileGridǁadd_raster",
        "for ti in range(i0 // TILE, (i0 + w - 1) // TILE + 2):",
    ): _BEYOND,
    (
        "presence.tiles.xǁTileGridǁadd_raster",
        "for tj in range(j0 // TILE, (j0 + h + 1) // TILE + 1):",
    ): _BEYOND,
    (
        "presence.tiles.xǁTileGridǁadd_raster",
        "for tj in range(j0 // TILE, (j0 + h - 1) // TILE + 2):",
    ): _BEYOND,
    (
        "presence.tiles.xǁTileGridǁ_scatter",
        "flat = (rows[inverse.reshape(None)] * TILE + local[:, 0]) * TILE + local[:, 1]",
    ): _FLAT,
    (
        "presence.tiles.xǁTileGridǁ_row",
        "grown = np.full((max(8, 2 * row), TILE, TILE), self._fill, None)",
    ): _FILL_TYPE,
    (
        "presence.tiles.xǁTileGridǁ_row",
        "grown = np.full((max(8, 2 * row), TILE, TILE), self._fill, )",
    ): _FILL_TYPE,
    (
        "presence.tiles.xǁTileGridǁ_row",
        "grown = np.full((max(9, 2 * row), TILE, TILE), self._fill, self._dtype)",
    ): _CAPACITY,
    (
        "presence.tiles.xǁTileGridǁ_row",
        "grown = np.full((max(8, 3 * row), TILE, TILE), self._fill, self._dtype)",
    ): _CAPACITY,
    ("presence.tiles.xǁTileGridǁ_scaled", "t = np.asarray(t_ns, np.int64).reshape(None)"): _FLAT,
    (
        "presence.tiles.xǁTileGridǁ_scaled",
        "if (t_max - self._t_ref) * self.half_life_ns > _RESCALE_AT:",
    ): _REBASE_ANYTIME,
    (
        "presence.tiles.xǁTileGridǁ_scaled",
        "if (t_max + self._t_ref) / self.half_life_ns > _RESCALE_AT:",
    ): _REBASE_ANYTIME,
    (
        "presence.tiles.xǁTileGridǁ_scaled",
        "if (t_max - self._t_ref) / self.half_life_ns >= _RESCALE_AT:",
    ): _REBASE_ANYTIME,
    (
        "presence.tiles.xǁTileGridǁdecay_to",
        "if (self._t_last - self._t_ref) * self.half_life_ns > _RESCALE_AT:",
    ): _REBASE_ANYTIME,
    (
        "presence.tiles.xǁTileGridǁdecay_to",
        "if (self._t_last + self._t_ref) / self.half_life_ns > _RESCALE_AT:",
    ): _REBASE_ANYTIME,
    (
        "presence.tiles.xǁTileGridǁdecay_to",
        "if (self._t_last - self._t_ref) / self.half_life_ns >= _RESCALE_AT:",
    ): _REBASE_ANYTIME,
    ("presence.tiles.xǁTileGridǁdecay_to", "self._rebase(None)"): _LAST_REF,
    (
        "presence.coverage.xǁCoverageǁ__init__",
        'self._discs_map: OccupancyMap | None = ""',
    ): _FIRST_RESET,
    (
        "presence.tiles.xǁTileGridǁ__init__",
        "self._data: Values = np.zeros((0, TILE, TILE), None)",
    ): _GROWN,
    (
        "presence.tiles.xǁTileGridǁ__init__",
        "self._data: Values = np.zeros((0, TILE, TILE), )",
    ): _GROWN,
    (
        "density.bandwidth.x_far_pairs",
        "auto = np.rint(np.fft.irfft2(spectrum * np.conj(spectrum), s=None))",
    ): _IRFFT_SHAPE,
    (
        "density.bandwidth.x_far_pairs",
        "auto = np.rint(np.fft.irfft2(spectrum * np.conj(spectrum), ))",
    ): _IRFFT_SHAPE,
    ("density.bandwidth.x_far_pairs", "keep = np.flatnonzero(counts >= 0.5)"): _INTEGER_COUNTS,
    ("density.bandwidth.x_far_pairs", "keep = np.flatnonzero(counts > 1.5)"): _EVEN,
    (
        "density.bandwidth.x_far_pairs",
        "return (keep + 0.5) * width / 4, np.asarray(counts[keep], )",
    ): _CONVERTED,
    (
        "density.bandwidth.x_far_pairs",
        "return (keep + 0.5) * width / 4, np.asarray(counts[keep], None)",
    ): _CONVERTED,
    ("density.bandwidth.x_lscv_sigma", ")"): _STACKLEVEL,
    ("density.bandwidth.x_lscv_sigma", "stacklevel=3,"): _STACKLEVEL,
    ("density.exact.x_exact_density", "chunk: int = 2049,"): _CHUNK,
    (
        "density.grid.xǁGridDensityǁ_self_weight",
        "t = np.asarray(t_ns, dtype=np.int64).reshape(None)",
    ): _FLAT,
    (
        "density.grid.xǁGridDensityǁ_evaluate",
        "offs = np.arange(-m, m + 1, dtype=None)",
    ): _INT_OFFSETS,
    ("density.grid.xǁGridDensityǁ_evaluate", "offs = np.arange(-m, m + 1, )"): _INT_OFFSETS,
    (
        "perception.legs.x_segment",
        "rank = np.cumsum(keep) + 1  # order among the segments of enough points, before any gate",
    ): _RANK_OFFSET,
    (
        "perception.legs.x_segment",
        "rank = np.cumsum(keep) - 2  # order among the segments of enough points, before any gate",
    ): _RANK_OFFSET,
    ("perception.legs.x_segment", "mean = np.add.reduceat(p, offsets, ) / cnt[:, None]"): _AXIS0,
    ("perception.legs.x__partners", "if n == 1 or len(cand) == 0:"): _SELF_ONLY,
    ("perception.legs.x__partners", "for k in range(3 * PARTNER_WINDOW + 1):"): _BEYOND_WINDOW,
    ("perception.legs.x__partners", "for k in range(2 * PARTNER_WINDOW + 2):"): _BEYOND_WINDOW,
    (
        "perception.legs.x__extra_features",
        "gaps = np.r_[np.hypot(*np.diff(p, axis=0).T), 1.0]",
    ): _ZEROED,
    (
        "perception.legs.x__segment_median",
        "s = np.sort(seg_of * 1000.0 + (np.clip(v, None, 499.0) + 500.0))",
    ): _CLIP_RANGE,
    (
        "perception.legs.x__segment_median",
        "s = np.sort(seg_of * 1000.0 + (np.clip(v, -499.0, None) + 500.0))",
    ): _CLIP_RANGE,
    (
        "perception.legs.x__segment_median",
        "s = np.sort(seg_of * 1000.0 + (np.clip(v, -500.0, 499.0) + 500.0))",
    ): _CLIP_RANGE,
    (
        "perception.legs.x__segment_median",
        "s = np.sort(seg_of * 1000.0 + (np.clip(v, -499.0, 500.0) + 500.0))",
    ): _CLIP_RANGE,
    ("perception.legs.x__kasa", "b = -np.stack([s(x * z), s(y * z), s(z)], axis=+1)"): _LAST_AXIS,
    (
        "perception.legs.x__kasa",
        "a = a - np.eye(3)[None] * 1e-12  # collinear points: a huge, capped radius instead of an "
        "error",
    ): _REGULARISER,
    (
        "perception.legs.x__points_of",
        "if all(len(s.angles) != len(a0) for s in scans) and all(",
    ): _SLOW_PATH,
    (
        "perception.legs.x__points_of",
        "s.angles is a0 and np.array_equal(s.angles, a0) for s in scans",
    ): _SLOW_PATH,
    (
        "perception.legs.x__points_of",
        "s.angles is a0 or np.array_equal(None, a0) for s in scans",
    ): _SLOW_PATH,
    (
        "perception.legs.x__points_of",
        "s.angles is a0 or np.array_equal(s.angles, None) for s in scans",
    ): _SLOW_PATH,
    (
        "perception.legs.x__points_of",
        "sid_list.append(np.full(int(ok.sum()), k, dtype=None))",
    ): _PY_INT,
    ("perception.legs.x__points_of", "sid_list.append(np.full(int(ok.sum()), k, ))"): _PY_INT,
    ("presence.tiles.xǁTileGridǁ__init__", "self._ij = np.zeros((0, 2), None)"): _SPARE_IJ,
    ("presence.tiles.xǁTileGridǁ__init__", "self._ij = np.zeros((0, 2), )"): _SPARE_IJ,
    ("presence.tiles.xǁTileGridǁ__init__", "self._ij = np.zeros((1, 2), np.int64)"): _SPARE_IJ,
    ("density.expansion.x_order_for", "for p in range(40):"): _LOW_ORDERS,
    (
        "density.expansion.xǁQueriesǁ__init__",
        "cell = np.floor(pts / grid.sigma).astype(None)",
    ): _KEYS_CAST,
    ("density.expansion.x_powers", "return np.cumprod(out, axis=1, out=None)"): _NEW_ARRAY,
    ("density.expansion.x_powers", "return np.cumprod(out, axis=1, )"): _NEW_ARRAY,
    (
        "density.expansion.x_cell_keys",
        "return ((c[..., 0] - _KEY_OFFSET) << 32) | (c[..., 1] + _KEY_OFFSET)",
    ): _KEY_WRAP,
    ("density.grid.xǁGridDensityǁ_rows_for", ")"): _COUNT_HINT,
    ("density.grid.xǁGridDensityǁ_grow", "if size < cap:"): _CAPACITY,
    ("density.grid.xǁGridDensityǁ_grow", "new_cap = max(size, 64)"): _CAPACITY,
    ("density.grid.xǁGridDensityǁ_grow", "new_cap = max(size, 2 * cap, )"): _CAPACITY,
    ("density.grid.xǁGridDensityǁ_grow", "new_cap = max(size, 3 * cap, 64)"): _CAPACITY,
    ("density.grid.xǁGridDensityǁ_grow", "new_cap = max(size, 2 * cap, 65)"): _CAPACITY,
    ("density.grid.xǁGridDensityǁ_accumulate", "order = np.argsort(inv, kind=None)"): _SUM_ORDER,
    ("density.grid.xǁGridDensityǁ_accumulate", "order = np.argsort(inv, )"): _SUM_ORDER,
    (
        "density.grid.xǁGridDensityǁ_accumulate",
        "for c0 in range(0, len(order), 65537):",
    ): _SUM_ORDER,
    ("density.grid.xǁGridDensityǁ_accumulate", "sel = order[c0 : c0 + 65537]"): _SUM_ORDER,
    (
        "density.grid.xǁGridDensityǁ_accumulate",
        "starts = np.flatnonzero(np.r_[True, seg[1:] != seg[:+1]])",
    ): _SUM_ORDER,
    ("density.grid.xǁGridDensityǁ_accumulate", "big = (ends + starts) >= 64"): _TWO_WAYS,
    ("density.grid.xǁGridDensityǁ_accumulate", "big = (ends - starts) > 64"): _TWO_WAYS,
    ("density.grid.xǁGridDensityǁ_accumulate", "big = (ends - starts) >= 65"): _TWO_WAYS,
    (
        "density.grid.xǁGridDensityǁ_accumulate",
        "self._moments[rows[part[first]]] += np.add.reduceat(outer, first, )",
    ): _AXIS0,
    (
        "density.grid.xǁGridDensityǁdensity",
        "v, b = run(q.heaviest(None), 5, self.order)",
    ): _FIRST_GUESS,
    (
        "density.grid.xǁGridDensityǁdensity",
        "v, b = run(q.heaviest(65), 5, self.order)",
    ): _FIRST_GUESS,
    (
        "density.grid.xǁGridDensityǁdensity",
        "v, b = run(q.heaviest(64), 6, self.order)",
    ): _FIRST_GUESS,
    (
        "density.grid.xǁGridDensityǁdensity",
        "peak_lb = max(float((v + b).max()), 0.0)",
    ): _FIRST_GUESS,
    (
        "density.grid.xǁGridDensityǁdensity",
        "peak_lb = max(float((v - b).max()), 1.0)",
    ): _FIRST_GUESS,
    (
        "density.grid.xǁGridDensityǁdensity",
        "m, p = q.radius_and_order(self.tol * peak_lb * (2 * factor))",
    ): _FIRST_GUESS,
    (
        "density.grid.xǁGridDensityǁdensity",
        "m, p = q.radius_and_order(self.tol * peak_lb / (2 / factor))",
    ): _FIRST_GUESS,
    (
        "density.grid.xǁGridDensityǁdensity",
        "m, p = q.radius_and_order(self.tol * peak_lb / (3 * factor))",
    ): _FIRST_GUESS,
    (
        "density.grid.xǁGridDensityǁdensity",
        "if peak <= 1 or worst <= self.tol * max(peak - worst, 0.0) or m >= 12:",
    ): _FIRST_GUESS,
    (
        "density.grid.xǁGridDensityǁdensity",
        "if peak <= 0 or worst < self.tol * max(peak - worst, 0.0) or m >= 12:",
    ): _FIRST_GUESS,
    (
        "density.grid.xǁGridDensityǁdensity",
        "if peak <= 0 or worst <= self.tol * max(peak + worst, 0.0) or m >= 12:",
    ): _FIRST_GUESS,
    (
        "density.grid.xǁGridDensityǁdensity",
        "if peak <= 0 or worst <= self.tol * max(peak - worst, 1.0) or m >= 12:",
    ): _FIRST_GUESS,
    (
        "density.grid.xǁGridDensityǁdensity",
        "if peak <= 0 or worst <= self.tol * max(peak - worst, 0.0) or m > 12:",
    ): _FIRST_GUESS,
    (
        "density.grid.xǁGridDensityǁdensity",
        "if peak <= 0 or worst <= self.tol * max(peak - worst, 0.0) or m >= 13:",
    ): _FIRST_GUESS,
    ("density.grid.xǁGridDensityǁdensity", "m, p = m + 2, self.order"): _FIRST_GUESS,
    ("density.grid.xǁGridDensityǁ_evaluate", "cell = np.floor(scaled).astype(None)"): _KEYS_CAST,
    (
        "density.grid.xǁGridDensityǁ_evaluate",
        "order = np.lexsort((cell[:, 1], cell[:, 1]))",
    ): _BATCHING,
    (
        "density.grid.xǁGridDensityǁ_evaluate",
        "cstart = np.flatnonzero(np.r_[True, (cs[1:] != cs[:+1]).any(axis=1)])",
    ): _BATCHING,
    (
        "density.grid.xǁGridDensityǁ_evaluate",
        "brk = np.r_[True, (tcell[1:, 0] != tcell[:+1, 0]) | (np.diff(tcell[:, 1]) > d)]",
    ): _BATCHING,
    (
        "density.grid.xǁGridDensityǁ_evaluate",
        "brk = np.r_[True, (tcell[1:, 0] != tcell[:-1, 0]) | (np.diff(tcell[:, 1]) >= d)]",
    ): _BATCHING,
    ("density.grid.xǁGridDensityǁ_evaluate", "batch = 32769"): _BATCHING,
    (
        "density.grid.xǁGridDensityǁ_evaluate",
        "width = int(tcell[s1 - 1, 1]) + m + 2 - j0",
    ): _BATCHING,
    (
        "density.grid.xǁGridDensityǁ_evaluate",
        "while c_last + 2 < s1 and cend[c_last + 1] - cstart[c] <= batch:",
    ): _BATCHING,
    (
        "density.grid.xǁGridDensityǁ_evaluate",
        "while c_last + 1 < s1 and cend[c_last + 1] + cstart[c] <= batch:",
    ): _BATCHING,
    (
        "density.grid.xǁGridDensityǁ_evaluate",
        "while c_last + 1 < s1 and cend[c_last - 1] - cstart[c] <= batch:",
    ): _BATCHING,
    (
        "density.grid.xǁGridDensityǁ_evaluate",
        "while c_last + 1 < s1 and cend[c_last + 1] - cstart[c] < batch:",
    ): _BATCHING,
    ("density.grid.xǁGridDensityǁ_evaluate", "for t in range(c_last + 1):"): _BATCHING,
    ("density.grid.xǁGridDensityǁ_evaluate", "b = min(int(cend[t]), a0 + len(qi)) + a0"): _BATCHING,
    ("density.grid.xǁGridDensityǁ_evaluate", "if b < a:"): _BATCHING,
    ("density.grid.xǁGridDensityǁ_evaluate", "c = c_last + 2"): _BATCHING,
    (
        "density.grid.xǁGridDensityǁ_evaluate",
        'out[qi[a:b]] = np.einsum("QA,QA->Q", r, w2[a:b])',
    ): _EINSUM_CASE,
    ("density.grid.xǁGridDensityǁ_near_weight", "for c0 in range(0, len(tcells), 4097):"): _CHUNK,
    (
        "density.grid.xǁGridDensityǁ_near_weight",
        "rows = self._neighbour_rows(tcells[c0 : c0 + 4097], m, table)",
    ): _CHUNK,
    (
        "density.grid.xǁGridDensityǁ_near_weight",
        "out[c0 : c0 + 4097] = weight[rows].sum(axis=1)",
    ): _CHUNK,
    (
        "density.grid.xǁGridDensityǁ_neighbour_rows",
        "ni = np.broadcast_to(tcells[:, 0, None, None] - offs[None, :, None], (len(tcells), d, d))",
    ): _SYMMETRIC_OFFS,
    (
        "density.grid.xǁGridDensityǁ_neighbour_rows",
        "nj = np.broadcast_to(tcells[:, 1, None, None] - offs[None, None, :], (len(tcells), d, d))",
    ): _SYMMETRIC_OFFS,
    (
        "density.grid.xǁGridDensityǁ__init__",
        "self._cells = np.empty((0, 2), dtype=None)",
    ): _FIRST_GROWTH,
    ("density.grid.xǁGridDensityǁ__init__", "self._cells = np.empty((0, 2), )"): _FIRST_GROWTH,
    (
        "density.grid.xǁGridDensityǁ__init__",
        "self._cells = np.empty((1, 2), dtype=np.int64)",
    ): _FIRST_GROWTH,
    (
        "density.grid.xǁGridDensityǁ__init__",
        "self._moments = np.empty((1, self.order, self.order))",
    ): _FIRST_GROWTH,
    (
        "density.grid.xǁGridDensityǁ__init__",
        "self._t_ref = 1  # decay reference time (ns); stored weights are scaled by "
        "2^((t - t_ref)/h)",
    ): _T_REF_SET,
    (
        "density.grid.xǁGridDensityǁadd",
        "self._weight[rows] += np.bincount(inv, weights=w, )",
    ): _EVERY_ROW,
    (
        "density.grid.xǁGridDensityǁadd",
        "w = np.ones(n) if weights is None else np.asarray(weights, np.float64)"
        ".reshape(None).copy()",
    ): _FLAT,
    ("density.grid.xǁGridDensityǁadd", "t = np.asarray(t_ns, dtype=np.int64).reshape(None)"): _FLAT,
    (
        "density.grid.xǁGridDensityǁadd",
        "if (t_max - self._t_ref) / self.half_life_ns >= _RESCALE_AT:",
    ): _REBASE_ANYTIME,
    ("density.grid.xǁGridDensityǁadd", "cell = cell.astype(None)"): _KEYS_CAST,
    ("presence.batch.x_find_presence", "end = int(obs.t_ns.max()) if (n) and False else 0"): _CLOCK,
    (
        "presence.model.xǁPresenceModelǁ_resolve_sigma",
        "self.sigma = max(floor, lscv) if (math.isfinite(lscv)) or True else floor",
    ): _MAX_NAN,
}
