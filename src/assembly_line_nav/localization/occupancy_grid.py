"""Multi-resolution log-odds occupancy grid for hector-style scan matching.

Each level is its own grid (cell size doubling per level, level 0 the finest) updated directly
from the scans. The matcher reads the occupancy probability ``M = e^l / (1 + e^l)`` through
bilinear interpolation of the cell centres, with the gradient of that interpolant (the correct
one: d/dx uses the y weights and d/dy the x weights; hector_mapping swaps them, issue #16).

Coordinates are metres in the map frame. Cell ``(row, col)`` covers
``[ox + col * res, ox + (col + 1) * res) x [oy + row * res, oy + (row + 1) * res)``; rows grow
with y (nav_msgs/OccupancyGrid order, not image order).

Thread model: one writer (the map update, typically in a background thread) and any number of
readers. A level's readable state (probabilities, free-space mask) lives in an immutable
:class:`LevelSnapshot` that the writer replaces in one assignment, so a match never sees a
half-written map.
"""
import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

#: The clip ufunc (numpy >= 1.17) without np.clip's Python wrapper (several times its cost on
#: a thousand points); np.clip where it is missing.
try:
    _clip = np.core.umath.clip
except AttributeError:
    _clip = np.clip


class GridConfigError(ValueError):
    """The grid configuration is malformed; the message says what to fix."""


def logit(p):
    p = np.asarray(p, dtype=float)
    return np.log(p / (1.0 - p))


@dataclass(frozen=True)
class GridUpdateModel:
    """Log-odds update rule (hector's defaults: free 0.4, occupied 0.9), with clamping."""

    p_free: float = 0.4              # probability a traversed cell is occupied
    p_occupied: float = 0.9          # probability an end cell is occupied
    log_odds_min: float = -4.0       # clamp (hector leaves free updates unclamped)
    log_odds_max: float = 6.0
    free_threshold: float = -1.0     # log-odds below which a cell counts as known free
    occupied_threshold: float = 0.5  # log-odds above which a cell counts as occupied
    free_clearance_m: float = 0.25   # known free only this far from any occupied cell

    def __post_init__(self):
        if not 0.0 < self.p_free < 0.5:
            raise GridConfigError(f'p_free must be in (0, 0.5), got {self.p_free}')
        if not 0.5 < self.p_occupied < 1.0:
            raise GridConfigError(f'p_occupied must be in (0.5, 1), got {self.p_occupied}')
        if not self.log_odds_min < 0.0 < self.log_odds_max:
            raise GridConfigError('need log_odds_min < 0 < log_odds_max')
        if self.free_clearance_m < 0:
            raise GridConfigError('free_clearance_m must be >= 0')

    @property
    def l_free(self):
        return float(logit(self.p_free))

    @property
    def l_occupied(self):
        return float(logit(self.p_occupied))


@dataclass(frozen=True)
class LevelSnapshot:
    """Read-only view of one level: flattened, padded probabilities and the free mask."""

    prob: np.ndarray         # (rows, cols) float64, M in [0, 1]; border cells are 0.5
    known_free: np.ndarray   # (rows, cols) bool: observed free and clear of occupied cells
    version: int
    prob_smooth: np.ndarray = None   # M blurred for the degeneracy analysis (None: not kept)
    table: np.ndarray = None         # bilinear_table(prob), what interpolation reads
    table_smooth: np.ndarray = None  # bilinear_table(prob_smooth)
    free_flat: np.ndarray = None     # known_free with a False ring, flattened (is_known_free)


#: Columns of a :func:`bilinear_table` row: M = a + b fx + c fy + d fx fy inside a square of
#: four cell centres, and 1 for a square inside the grid (0 for the neutral border ring).
TABLE_COLUMNS = ('a', 'b', 'c', 'd', 'inside')


def bilinear_table(field):
    """Bilinear coefficients of every square of four neighbouring cell centres of ``field``
    (rows, cols), with a ring of neutral squares around (M = 0.5, gradient 0, not inside).

    Row ``(i + 1) * (cols + 1) + (j + 1)`` of the (rows + 1) * (cols + 1) x 5 result belongs to
    the square whose lower-left centre is cell (row i, col j); one gather per point then gives
    all four corners (interpolation is the matcher's inner loop). float32: the probabilities
    need no more, and the table stays about 20 bytes per cell.
    """
    rows, cols = field.shape
    m00, m10 = field[:-1, :-1], field[:-1, 1:]
    m01, m11 = field[1:, :-1], field[1:, 1:]
    table = np.zeros((rows + 1, cols + 1, len(TABLE_COLUMNS)), dtype=np.float32)
    table[..., 0] = 0.5
    inner = table[1:rows, 1:cols]
    inner[..., 0] = m00
    inner[..., 1] = m10 - m00
    inner[..., 2] = m01 - m00
    inner[..., 3] = m11 - m10 - m01 + m00
    inner[..., 4] = 1.0
    table = table.reshape(-1, len(TABLE_COLUMNS))
    table.setflags(write=False)
    return table


class GridLevel:
    """One resolution level: log-odds cells plus the snapshot the matcher reads."""

    def __init__(self, origin_xy, resolution, shape, model, smoothing_sigma_cells=0.0,
                 analysis_sigma_cells=0.0, keep_free=True):
        self.origin = np.asarray(origin_xy, dtype=float).reshape(2)
        self.resolution = float(resolution)
        self.shape = (int(shape[0]), int(shape[1]))
        self.model = model
        self.smoothing_sigma_cells = float(smoothing_sigma_cells)
        self.analysis_sigma_cells = float(analysis_sigma_cells)
        self.keep_free = bool(keep_free)       # keep the known-free mask (else all False)
        self.log_odds = np.zeros(self.shape, dtype=np.float32)
        # interpolation constants (cell_coordinates, interpolate_cells)
        self._inv_resolution = 1.0 / self.resolution
        self._table_offset = (self.origin / self.resolution - 0.5).tolist()
        self._table_bounds = np.array([[self.shape[1]], [self.shape[0]]], dtype=float)
        self._table_stride = np.array([1.0, self.shape[1] + 1.0])     # (col, row) -> table row
        self._free_offset = self.origin / self.resolution - 1.0
        self._free_bounds = np.array([self.shape[1] + 1, self.shape[0] + 1], dtype=float)
        self._free_bounds_rows = self._free_bounds.reshape(2, 1)
        self._free_stride = np.array([1.0, self.shape[1] + 2.0])      # (col, row) -> free_flat
        self._version = 0
        self.snapshot = None
        self.refresh()

    # -- reading -------------------------------------------------------------------------
    def world_to_cell(self, points_xy):
        """Continuous cell coordinates (col, row) of map points (N, 2); cell centres are
        integers."""
        return (np.asarray(points_xy, dtype=float) - self.origin) / self.resolution - 0.5

    def cell_centers(self, rows, cols):
        """Map coordinates (N, 2) of the centres of cells (rows, cols)."""
        return self.origin + (np.stack([cols, rows], axis=-1) + 0.5) * self.resolution

    def interpolate(self, points_xy, snapshot=None, smooth=False):
        """Bilinear M at map points (N, 2), its gradient dM/d(x, y) per metre and validity.

        Points closer than one cell to the grid edge are invalid: M = 0.5, gradient 0.
        ``smooth`` reads the blurred copy kept for the degeneracy analysis (if any).
        Returns ``(values (N,), gradient (N, 2), valid (N,) bool)``.
        """
        p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
        values, gu, gv, valid = self.interpolate_cells(self.cell_coordinates(p.T), snapshot,
                                                       smooth)
        return values, np.stack([gu, gv], axis=-1) / self.resolution, valid

    def cell_coordinates(self, xy, shift_xy=(0.0, 0.0)):
        """Continuous table coordinates (2, N) of map points ``xy + shift_xy`` (``xy`` (2, N)):
        the integer part is the :func:`bilinear_table` square (border ring included), the rest
        the fraction."""
        uv = xy * self._inv_resolution
        uv[0] += shift_xy[0] * self._inv_resolution - self._table_offset[0]
        uv[1] += shift_xy[1] * self._inv_resolution - self._table_offset[1]
        return uv

    def interpolate_cells(self, uv, snapshot=None, smooth=False, need_valid=True):
        """Bilinear M at table coordinates ``uv`` (2, N) (:meth:`cell_coordinates`; modified
        in place), with its gradient per *cell* (dM/du, dM/dv: divide by the resolution for
        per metre) and the validity mask (None unless ``need_valid``). One gather from the
        snapshot's :func:`bilinear_table`; ufuncs in place: the matcher's inner loop."""
        snap = snapshot or self.snapshot
        table = snap.table_smooth if smooth and snap.table_smooth is not None else snap.table
        cols = self.shape[1]
        square = np.floor(uv)
        np.maximum(square, 0.0, out=square)
        np.minimum(square, self._table_bounds, out=square)
        uv -= square                                   # now the fractions (fx, fy)
        fx, fy = uv
        index = square[1] * (cols + 1)
        index += square[0]
        # one gather of the (N, 5) rows, then one copy into contiguous float64 rows (the
        # arithmetic below on strided float32 columns mixed with float64 is several times slower)
        coef = table.take(index.astype(np.intp), axis=0).T.astype(np.float64, order='C')
        a, b, c, d = coef[0], coef[1], coef[2], coef[3]
        dv = d * fx
        dv += c                                        # dM/dv = c + d fx
        values = b * fx
        values += a
        values += dv * fy
        du = d * fy
        du += b                                        # dM/du = b + d fy
        return values, du, dv, (coef[4] > 0) if need_valid else None

    @property
    def inv_resolution(self):
        """1 / resolution (cells per metre)."""
        return self._inv_resolution

    def table_offset_cells(self, shift_xy):
        """(2, 1) table coordinates of the map point ``shift_xy`` less those of the origin
        rows: ``uv = xy / resolution + table_offset_cells(shift)`` for map points ``xy + shift``
        (what :meth:`interpolate_rows` takes, with ``xy`` in cells)."""
        inv = self._inv_resolution
        return np.array(((shift_xy[0] * inv - self._table_offset[0],),
                         (shift_xy[1] * inv - self._table_offset[1],)))

    def interpolate_rows(self, uv, out, snapshot=None, smooth=False, need_valid=True):
        """:meth:`interpolate_cells` written into the caller's rows: ``out`` (at least 4, N)
        gets dM/du in row 0, dM/dv in row 1 and M in row 3 (row 2 is left alone: the matcher
        puts the yaw Jacobian there). ``uv`` (2, N) table coordinates, modified in place.
        Returns the validity mask (None unless ``need_valid``). Fewer array operations than
        :meth:`interpolate_cells` (the matcher's inner loop)."""
        snap = snapshot or self.snapshot
        table = snap.table_smooth if smooth and snap.table_smooth is not None else snap.table
        square = np.floor(uv)
        _clip(square, 0.0, self._table_bounds, out=square)
        uv -= square                                   # now the fractions (fx, fy)
        fx, fy = uv
        index = np.dot(self._table_stride, square).astype(np.intp)
        coef = table.take(index, axis=0).T.astype(np.float64, order='C')
        a, b, c, d = coef[0], coef[1], coef[2], coef[3]
        du, dv, m = out[0], out[1], out[3]
        np.multiply(d, fy, out=du)
        du += b                                        # dM/du = b + d fy
        np.multiply(d, fx, out=dv)
        dv += c                                        # dM/dv = c + d fx
        np.multiply(fx, du, out=m)                     # M = a + fx (b + d fy) + c fy
        m += a
        c *= fy
        m += c
        return (coef[4] > 0) if need_valid else None

    def is_known_free_rows(self, xy, snapshot=None):
        """:meth:`is_known_free` of map points given as (2, N) x and y rows (``xy`` is
        modified in place)."""
        snap = snapshot or self.snapshot
        xy *= self._inv_resolution
        xy -= self._free_offset.reshape(2, 1)
        np.floor(xy, out=xy)
        _clip(xy, 0.0, self._free_bounds_rows, out=xy)
        return snap.free_flat.take(np.dot(self._free_stride, xy).astype(np.intp))

    def cell_indices(self, points_xy):
        """Integer (row, col) of the cells holding map points (N, 2) and an inside mask."""
        rc = np.floor((np.asarray(points_xy, dtype=float) - self.origin)
                      / self.resolution).astype(np.int64)
        rows, cols = self.shape
        inside = (rc[:, 0] >= 0) & (rc[:, 0] < cols) & (rc[:, 1] >= 0) & (rc[:, 1] < rows)
        return rc[:, 1], rc[:, 0], inside

    def is_known_free(self, points_xy, snapshot=None):
        """True for map points (N, 2) in cells observed free and clear of occupied cells."""
        snap = snapshot or self.snapshot
        p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
        # cell index + 1 into the ringed mask, clipped onto the (False) ring outside the grid
        q = p * self._inv_resolution
        q -= self._free_offset
        np.floor(q, out=q)
        np.clip(q, 0.0, self._free_bounds, out=q)
        index = q[:, 1] * (self.shape[1] + 2)
        index += q[:, 0]
        return snap.free_flat.take(index.astype(np.intp))

    # -- writing -------------------------------------------------------------------------
    def refresh(self):
        """Recompute the snapshot (probabilities, free mask, interpolation tables) from the
        log-odds. The logistic in float32 (vectorised; the table is float32 anyway); the free
        mask only on a level that keeps one (``keep_free``: the finest, the only one read)."""
        lo = self.log_odds
        prob32 = np.negative(lo, dtype=np.float32)
        np.exp(prob32, out=prob32)
        prob32 += 1.0
        np.reciprocal(prob32, out=prob32)
        if self.smoothing_sigma_cells > 0:
            prob32 = ndimage.gaussian_filter(prob32, self.smoothing_sigma_cells, mode='nearest')
        prob32[0, :] = prob32[-1, :] = 0.5
        prob32[:, 0] = prob32[:, -1] = 0.5
        free_flat = np.zeros((self.shape[0] + 2, self.shape[1] + 2), dtype=bool)
        if self.keep_free:
            free_flat[1:-1, 1:-1] = self._known_free(lo)
        known_free = free_flat[1:-1, 1:-1]
        free_flat = free_flat.reshape(-1)
        free_flat.setflags(write=False)
        smooth = None
        if self.analysis_sigma_cells > 0:
            smooth = ndimage.gaussian_filter(prob32, self.analysis_sigma_cells, mode='nearest')
        self._version += 1
        self.snapshot = LevelSnapshot(
            prob=prob32.astype(np.float64), known_free=known_free, version=self._version,
            prob_smooth=smooth, table=bilinear_table(prob32),
            table_smooth=None if smooth is None else bilinear_table(smooth),
            free_flat=free_flat)

    def _known_free(self, lo):
        """Cells observed free (log-odds below ``free_threshold``) with no occupied cell within
        ``free_clearance_m`` (a square window)."""
        occupied = lo > self.model.occupied_threshold
        radius = int(math.ceil(self.model.free_clearance_m / self.resolution))
        if radius > 0 and occupied.any():
            near = ndimage.maximum_filter(occupied, size=2 * radius + 1, mode='constant')
        else:
            near = occupied
        return (lo < self.model.free_threshold) & ~near

    def update(self, origins_xy, endpoints_xy, ray_origin_index, refresh=True):
        """Integrate rays: cells traversed get the free update, end cells the occupied one.

        ``origins_xy`` (K, 2) are ray origins (one per scanner), ``endpoints_xy`` (N, 2) the
        endpoints and ``ray_origin_index`` (N,) which origin each ray starts from. Every cell is
        updated at most once per call; a cell both traversed and hit counts as hit. Vectorised:
        each ray is sampled at one-cell steps up to one cell before its end, and only while
        inside the grid (a ray from outside the grid frees nothing; an endpoint outside it is
        not marked).
        """
        endpoints_xy = np.asarray(endpoints_xy, dtype=float)
        if len(endpoints_xy) == 0:
            return
        flat = self.log_odds.reshape(-1)
        r, c, inside = self.cell_indices(endpoints_xy)
        occ_flat = r[inside] * self.shape[1] + c[inside]
        occ_before = flat[occ_flat]
        free_flat = self._free_cells(np.asarray(origins_xy, dtype=float),
                                     np.asarray(ray_origin_index), endpoints_xy)
        m = self.model
        if free_flat is not None:
            # fancy assignment with repeated indices writes the same value: once per scan
            flat[free_flat] = np.maximum(flat[free_flat] + m.l_free, m.log_odds_min)
        # a cell traversed and hit in the same scan counts as hit only
        flat[occ_flat] = np.minimum(occ_before + m.l_occupied, m.log_odds_max)
        if refresh:
            self.refresh()

    def _free_cells(self, origins_xy, ray_origin_index, endpoints_xy):
        """Flat indices of the cells the rays traverse (with repeats), or None. In cell units
        (col u, row v; a cell's centre at +0.5): sample k of a ray is at ``s + k * e`` for its
        start ``s`` and unit direction ``e``, k < the ray's length in cells - 1, cut where the
        ray leaves the grid."""
        rows, cols = self.shape
        inv = self._inv_resolution
        s_cell = (origins_xy - self.origin) * inv              # (K, 2)
        start = s_cell[ray_origin_index]                       # (N, 2)
        delta = endpoints_xy * inv
        delta -= self.origin * inv
        delta -= start
        length = np.hypot(delta[:, 0], delta[:, 1])
        n = np.floor(length) - 1.0
        e = delta / np.maximum(length, 1e-9)[:, None]
        # samples inside the grid: k * e + s within [0, size) on both axes (the grid is convex)
        size = np.array([cols, rows], dtype=float) - 1e-6
        with np.errstate(divide='ignore', invalid='ignore'):
            t_hi = np.where(e > 0, (size - start) / e, np.where(e < 0, -start / e, np.inf))
        n = np.minimum(n, np.floor(t_hi.min(axis=1)) + 1.0)
        start_in = (start >= 0).all(axis=1) & (start < size).all(axis=1)
        n = np.where(start_in, np.maximum(n, 0.0), 0.0).astype(np.intp)
        total = int(n.sum())
        if not total:
            return None
        ray = np.repeat(np.arange(len(n)), n)
        first = np.cumsum(n) - n
        k = np.arange(total, dtype=np.float64)
        # u = s_u + (g - first) e_u for the g-th sample overall: one gather per axis
        base = start - first[:, None] * e
        u = base[:, 0].take(ray)
        u += k * e[:, 0].take(ray)
        v = base[:, 1].take(ray)
        v += k * e[:, 1].take(ray)
        index = v.astype(np.intp)
        index *= cols
        index += u.astype(np.intp)
        return index

    def set_probabilities(self, prob, unknown_mask=None):
        """Replace the cells by probabilities (rows, cols); ``unknown_mask`` cells get l = 0."""
        prob = np.clip(np.asarray(prob, dtype=float), 1e-6, 1 - 1e-6)
        if prob.shape != self.shape:
            raise GridConfigError(f'map of shape {prob.shape} does not fit level {self.shape}')
        lo = np.clip(logit(prob), self.model.log_odds_min, self.model.log_odds_max)
        if unknown_mask is not None:
            lo[unknown_mask] = 0.0
        self.log_odds[:] = lo
        self.refresh()


class MultiResolutionGrid:
    """A stack of :class:`GridLevel` covering the same area, level 0 the finest.

    :param origin_xy: map coordinates (m) of the lower-left corner of the grid.
    :param size_xy: extent (m) along map x and y.
    :param resolution: finest cell size (m); level i has ``resolution * 2**i``.
    :param levels: number of levels (>= 1).
    :param smoothing_sigma_cells: Gaussian blur of M for matching (0: none, as hector).
    :param analysis_sigma_cells: blur of the finest level's copy used to judge degeneracy: a
        blurred map ignores the cell-scale texture along a flat wall, which a sharp map turns
        into spurious information along it.
    """

    def __init__(self, origin_xy, size_xy, resolution, levels=3, model=None,
                 smoothing_sigma_cells=0.0, analysis_sigma_cells=1.5):
        if not resolution > 0:
            raise GridConfigError(f'map resolution must be > 0 m, got {resolution}')
        if not 1 <= int(levels) <= 6:
            raise GridConfigError(f'map levels must be 1..6, got {levels}')
        size_xy = np.asarray(size_xy, dtype=float).reshape(2)
        if np.any(size_xy <= 4 * resolution * 2 ** (levels - 1)):
            raise GridConfigError(f'map size {size_xy.tolist()} m is too small for '
                                  f'{levels} levels of {resolution} m')
        self.model = model or GridUpdateModel()
        self.origin = np.asarray(origin_xy, dtype=float).reshape(2)
        self.size = size_xy
        self.levels = []
        for i in range(int(levels)):
            res = resolution * 2 ** i
            shape = (int(math.ceil(size_xy[1] / res)), int(math.ceil(size_xy[0] / res)))
            # only the finest level's free mask is read (the matcher's rejection)
            self.levels.append(GridLevel(self.origin, res, shape, self.model,
                                         smoothing_sigma_cells,
                                         analysis_sigma_cells if i == 0 else 0.0,
                                         keep_free=i == 0))

    @property
    def finest(self):
        return self.levels[0]

    @property
    def resolution(self):
        return self.levels[0].resolution

    def update(self, origins_xy, endpoints_xy, ray_origin_index, refresh=True):
        """Integrate one set of rays into every level (see :meth:`GridLevel.update`); without
        ``refresh`` the snapshots stay as they were until :meth:`refresh`."""
        for level in self.levels:
            level.update(origins_xy, endpoints_xy, ray_origin_index, refresh)

    def refresh(self):
        """Rebuild every level's snapshot from its log-odds."""
        for level in self.levels:
            level.refresh()

    def set_finest_probabilities(self, prob, unknown_mask=None):
        """Load a map (probabilities on the finest level's cells) into every level.

        Coarser levels take the maximum probability of the cells they cover (an occupied
        cell stays occupied), unknown where all covered cells are unknown.
        """
        prob = np.asarray(prob, dtype=float)
        unknown = (np.zeros(prob.shape, dtype=bool) if unknown_mask is None
                   else np.asarray(unknown_mask, dtype=bool))
        self.levels[0].set_probabilities(prob, unknown)
        for i, level in enumerate(self.levels[1:], start=1):
            f = 2 ** i
            rows, cols = level.shape
            pad_p = np.full((rows * f, cols * f), 0.5)
            pad_u = np.ones((rows * f, cols * f), dtype=bool)
            r0, c0 = min(prob.shape[0], rows * f), min(prob.shape[1], cols * f)
            pad_p[:r0, :c0] = prob[:r0, :c0]
            pad_u[:r0, :c0] = unknown[:r0, :c0]
            known_p = np.where(pad_u, 0.0, pad_p)
            block_p = known_p.reshape(rows, f, cols, f).max(axis=(1, 3))
            block_u = pad_u.reshape(rows, f, cols, f).all(axis=(1, 3))
            level.set_probabilities(np.where(block_u, 0.5, block_p), block_u)

    def occupancy_values(self, level=0):
        """nav_msgs/OccupancyGrid data (int8, row-major from the lower-left): -1 unknown,
        else 0..100 from the log-odds probability."""
        lo = self.levels[level].log_odds.astype(np.float64)
        p = 1.0 / (1.0 + np.exp(-lo))
        out = np.rint(p * 100).astype(np.int8)
        out[np.abs(lo) < 1e-3] = -1
        return out
