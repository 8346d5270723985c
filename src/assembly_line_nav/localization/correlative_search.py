"""Correlative scan matching over a window of poses: the matcher's recovery (issue 10 item 7).

When a Gauss-Newton match is poor (too few of its points matched) or the pose was just (re)set,
:func:`correlative_search` scores every pose of a grid over x, y and yaw around the predicted
pose on the coarsest level of the map (each cell the maximum of its 3x3 neighbourhood, so that a
pose half a grid step off still scores), then refines the best few distinct poses, best score
first, with the ordinary Gauss-Newton match (:func:`scan_matching.match_points`) until one
matches ``sure_inlier_ratio`` of its points, and returns the refinement with the highest inlier
ratio. The translation step is the coarsest cell (0.1 m for 0.025 m
and 3 levels), the yaw step ``yaw_step_rad``; the score of a pose is the sum of the field at the
cells of (at most ``max_points``) endpoints, one gather per yaw for all translations at once.

Plain numpy on arrays, no rospy; :class:`ScanLocalizer` decides when to run it.
"""
import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage


class RecoveryConfigError(ValueError):
    """A recovery parameter is out of range; the message says which."""


@dataclass(frozen=True)
class RecoveryConfig:
    """``~recovery/*``: when and how widely the matcher searches for its pose."""

    enabled: bool = True
    window_m: float = 0.6              # half-width of the x and y window around the prediction
    window_rad: float = 0.3            # half-width of the yaw window (17 deg)
    initialpose_window_m: float = 1.1  # the same after an /initialpose (rviz: within 1 m)
    initialpose_window_rad: float = 0.35
    yaw_step_rad: float = 0.0175       # 1 deg
    max_points: int = 300              # endpoints scored (evenly subsampled)
    candidates: int = 4                # best distinct grid poses refined by Gauss-Newton ...
    sure_inlier_ratio: float = 0.8     # ... best score first, until one matches this many
    min_interval_s: float = 0.25       # a search that found nothing is retried after this

    def __post_init__(self):
        for name in ('window_m', 'window_rad', 'initialpose_window_m', 'initialpose_window_rad',
                     'yaw_step_rad'):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise RecoveryConfigError(f'{name} must be > 0, got {getattr(self, name)}')
        if self.window_rad > math.pi or self.initialpose_window_rad > math.pi:
            raise RecoveryConfigError('the yaw windows must be <= pi')
        if self.max_points < 20 or self.candidates < 1:
            raise RecoveryConfigError('max_points must be >= 20 and candidates >= 1')
        if not 0 < self.sure_inlier_ratio <= 1:
            raise RecoveryConfigError('sure_inlier_ratio must be in (0, 1]')
        if not self.min_interval_s >= 0:
            raise RecoveryConfigError('min_interval_s must be >= 0')


class ScoreField:
    """The coarsest level's probabilities, 3x3 max-filtered and zero-padded, cached per
    snapshot version (the map changes only in mapping mode)."""

    def __init__(self):
        self._key = None
        self._field = None

    def get(self, level, window_cells):
        pad = 2 * window_cells + 1
        key = (id(level), level.snapshot.version, pad)
        if key != self._key:
            prob = ndimage.maximum_filter(level.snapshot.prob, size=3, mode='nearest')
            self._field = np.pad(prob.astype(np.float32), pad)
            self._key = key
        return self._field, pad


def _subsample(points, max_points):
    if len(points) <= max_points:
        return points
    return points[np.linspace(0, len(points) - 1, max_points).astype(np.int64)]


def grid_scores(level, field, pad, points, center, window_cells, yaws):
    """Scores (len(yaws), 2W+1, 2W+1) of the poses ``(center_xy + (dx, dy) * res, yaw)``, rows
    dy and columns dx from -W to W cells: the sum of ``field`` at the endpoints' cells.

    All yaws at once: endpoints that share a cell under a yaw score the same, so each distinct
    (yaw, cell) is gathered once for every translation and weighted by its count."""
    rows_p, cols_p = field.shape
    flat = field.reshape(-1)
    span = np.arange(-window_cells, window_cells + 1)
    offsets = (span[:, None] * cols_p + span[None, :]).reshape(-1)
    c, s = np.cos(yaws)[:, None], np.sin(yaws)[:, None]
    px, py = points[None, :, 0], points[None, :, 1]
    inv = 1.0 / level.resolution
    col = np.floor((c * px - s * py + (center[0] - level.origin[0])) * inv).astype(np.int64)
    row = np.floor((s * px + c * py + (center[1] - level.origin[1])) * inv).astype(np.int64)
    col = np.clip(col + pad, window_cells, cols_p - 1 - window_cells)
    row = np.clip(row + pad, window_cells, rows_p - 1 - window_cells)
    size = rows_p * cols_p
    keys, counts = np.unique((np.arange(len(yaws))[:, None] * size + row * cols_p + col),
                             return_counts=True)
    yaw_of_key, cell = np.divmod(keys, size)
    weighted = flat[cell[:, None] + offsets[None, :]] * counts[:, None].astype(np.float32)
    starts = np.searchsorted(yaw_of_key, np.arange(len(yaws)))
    scores = np.add.reduceat(weighted, starts, axis=0)
    side = 2 * window_cells + 1
    return scores.reshape(len(yaws), side, side)


def best_candidates(scores, count, separation=(2, 2)):
    """Indices (yaw, dy, dx) of the ``count`` best scores, each at least ``separation`` (yaw
    steps, cells) from the better ones (a crude non-maximum suppression)."""
    order = np.argsort(scores, axis=None)[::-1]
    picked = []
    for flat_index in order:
        k, r, c = np.unravel_index(flat_index, scores.shape)
        if all(abs(k - pk) > separation[0] or max(abs(r - pr), abs(c - pc)) > separation[1]
               for pk, pr, pc in picked):
            picked.append((int(k), int(r), int(c)))
            if len(picked) == count:
                break
    return picked


@dataclass
class SearchOutcome:
    """The best refined candidate (a scan_matching.MatchResult, or None) and the grid poses."""

    best: object
    candidates: list          # (x, y, yaw) best distinct grid poses, best score first
    refined: list             # MatchResults of the first of them (until a sure one)


def correlative_search(grid, points, center, window, cfg, refine, usable=None, cache=None):
    """Search poses within ``window`` = (half-width m, half-width rad) of ``center`` (x, y, yaw)
    for endpoints ``points`` (N, 2, base frame); ``refine(pose)`` is the Gauss-Newton match from
    a pose (a MatchResult). ``usable`` (N,) bool marks the points that may be scored (not over
    the line); ``cache`` a :class:`ScoreField` kept between searches. Returns a
    :class:`SearchOutcome`."""
    level = grid.levels[-1]
    window_cells = max(1, int(math.ceil(window[0] / level.resolution)))
    field, pad = (cache or ScoreField()).get(level, window_cells)
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if usable is not None:
        pts = pts[np.asarray(usable, dtype=bool)]
    pts = _subsample(pts, cfg.max_points)
    if len(pts) == 0:
        return SearchOutcome(best=None, candidates=[], refined=[])
    n_yaw = int(math.ceil(window[1] / cfg.yaw_step_rad))
    yaws = center[2] + cfg.yaw_step_rad * np.arange(-n_yaw, n_yaw + 1)
    scores = grid_scores(level, field, pad, pts, center, window_cells, yaws)
    candidates = []
    for k, r, c in best_candidates(scores, cfg.candidates):
        candidates.append(np.array([center[0] + (c - window_cells) * level.resolution,
                                    center[1] + (r - window_cells) * level.resolution,
                                    yaws[k]]))
    refined = []
    for pose in candidates:
        refined.append(refine(pose))
        if refined[-1].ok and refined[-1].inlier_ratio >= cfg.sure_inlier_ratio:
            break
    good = [m for m in refined if m.ok]
    best = max(good, key=lambda m: (m.inlier_ratio, -m.residual_rms)) if good else None
    return SearchOutcome(best=best, candidates=candidates, refined=refined)

