"""Hector-style scan-to-map matching: Gauss-Newton, coarse to fine, on a log-odds grid.

The pose xi = (x, y, yaw) of base_footprint in map minimises
``sum_i w_i (1 - M(S_i(xi)))^2`` with ``S_i = R(yaw) p_i + t`` over the endpoints ``p_i`` of
every scan (two S300s jointly, each already placed in base_footprint at the match stamp with
its own origin and stamp, see :func:`compensate_motion`). Differences from hector_mapping:

- the bilinear gradient is the correct one (:mod:`occupancy_grid`);
- a robust loss (Huber or Cauchy on the residual), a step clamp, iteration limits per level and a
  convergence test, all parameters;
- points over the moving line (and whatever rides on it) and points that fall in known free
  space are rejected before matching and never reach the map;
- the covariance is ``s * sigma^2 * H^-1`` in metres and radians (not the raw Hessian), with
  floors; directions the scan constrains poorly (eigenvalues of the scaled Hessian below a
  ratio of the largest) are flagged degenerate, not updated (the prior is kept along them) and
  given a large variance.

Everything works on numpy arrays with time passed in; nothing here imports rospy.
"""
import math
from dataclasses import dataclass, field, replace

import numpy as np

from assembly_line_nav.common.line_world import LineGeometry
from assembly_line_nav.localization.correlative_search import (
    RecoveryConfig,
    ScoreField,
    correlative_search,
)
from assembly_line_nav.localization.scan_geometry import transform_points
from assembly_line_nav.localization.velocity_filter import inverse_3x3


class MatcherConfigError(ValueError):
    """A matcher parameter is out of range; the message says which and why."""


@dataclass(frozen=True)
class MatcherConfig:
    """Parameters of :func:`match_points` (units in the names or comments)."""

    iterations: tuple = (4, 4, 6)           # GN iterations per level, coarsest first
    max_step_m: float = 0.2                 # translation clamp per iteration
    max_step_rad: float = 0.2               # rotation clamp per iteration (hector: 0.2)
    converge_m: float = 2.5e-4              # stop a level when the step is below both
    converge_rad: float = 2.5e-4            # (0.25 mm, 1 % of a cell; 0.014 deg)
    robust_loss: str = 'cauchy'             # 'cauchy', 'huber' or 'none'
    robust_scale: float = 0.5               # residual (1 - M) scale of the robust loss
    inlier_residual: float = 0.5            # residual below which a point counts as matched
    line_margin_m: float = 0.25             # grow the line polygon by this for rejection
    free_space_weight: float = 0.0          # weight of points in known free space (0 rejects)
    degeneracy_ratio: float = 0.02          # eigenvalue ratio below which a direction is weak
    covariance_scale: float = 1.0           # inflation of sigma^2 H^-1 (correlated residuals)
    position_std_floor_m: float = 0.003
    heading_std_floor_rad: float = 0.001
    degenerate_std_m: float = 1.0           # std given along a degenerate direction
    min_points: int = 20                    # fewer matched points -> match refused
    # a match with fewer than this fraction of its points matched is poor (a good one matches
    # ~100 %, one locked 0.5 m / 15 deg off ~5 %); its covariance gets the stds below
    poor_inlier_ratio: float = 0.5
    poor_match_std_m: float = 0.5
    poor_match_std_rad: float = 0.26
    # tracking (localization mode): while the prior is the velocity filter's prediction (at
    # most tracking_max_gap_s old) from a good match, match on the finest tracking_levels
    # levels only; a failed or poor result is matched again on the whole pyramid (0: always
    # the whole pyramid, as mapping always does)
    tracking_levels: int = 1
    tracking_max_gap_s: float = 0.1
    # while tracking, the blurred-map degeneracy analysis at the result runs on every this
    # many-th match (the others keep the last one's weak directions; 1: every match)
    tracking_analysis_every: int = 4

    def __post_init__(self):
        if not self.iterations or any(int(n) < 1 for n in self.iterations):
            raise MatcherConfigError(f'iterations must be >= 1 per level, got {self.iterations}')
        if self.robust_loss not in ('cauchy', 'huber', 'none'):
            raise MatcherConfigError(f"robust_loss must be cauchy, huber or none, got "
                                     f"{self.robust_loss!r}")
        for name in ('max_step_m', 'max_step_rad', 'robust_scale',
                     'covariance_scale', 'degenerate_std_m'):
            if not getattr(self, name) > 0:
                raise MatcherConfigError(f'{name} must be > 0, got {getattr(self, name)}')
        if not 0 < self.degeneracy_ratio < 1:
            raise MatcherConfigError('degeneracy_ratio must be in (0, 1)')
        if not 0 <= self.free_space_weight <= 1:
            raise MatcherConfigError('free_space_weight must be in [0, 1]')
        if not 0 < self.inlier_residual <= 1:
            raise MatcherConfigError('inlier_residual must be in (0, 1]')
        if not 0 <= self.poor_inlier_ratio < 1:
            raise MatcherConfigError('poor_inlier_ratio must be in [0, 1)')
        if not (self.poor_match_std_m > 0 and self.poor_match_std_rad > 0):
            raise MatcherConfigError('poor_match_std_m and poor_match_std_rad must be > 0')
        if isinstance(self.tracking_levels, bool) or not isinstance(self.tracking_levels, int) \
                or self.tracking_levels < 0:
            raise MatcherConfigError(f'tracking_levels must be an integer >= 0, got '
                                     f'{self.tracking_levels!r}')
        if isinstance(self.tracking_analysis_every, bool) \
                or not isinstance(self.tracking_analysis_every, int) \
                or self.tracking_analysis_every < 1:
            raise MatcherConfigError(f'tracking_analysis_every must be an integer >= 1, got '
                                     f'{self.tracking_analysis_every!r}')
        if not self.tracking_max_gap_s > 0:
            raise MatcherConfigError(f'tracking_max_gap_s must be > 0, got '
                                     f'{self.tracking_max_gap_s}')

    @classmethod
    def from_dict(cls, cfg):
        """Build from a parameter dict (unknown keys are an error, so typos are caught)."""
        cfg = dict(cfg or {})
        known = set(cls.__dataclass_fields__)
        unknown = set(cfg) - known
        if unknown:
            raise MatcherConfigError(f'unknown matcher parameters {sorted(unknown)}; '
                                     f'known: {sorted(known)}')
        if 'iterations' in cfg:
            cfg['iterations'] = tuple(int(n) for n in cfg['iterations'])
        try:
            return cls(**cfg)
        except TypeError as exc:
            raise MatcherConfigError(str(exc)) from None


@dataclass
class MatchResult:
    """Outcome of one match. ``ok`` False means the pose is the prior and must not be used."""

    ok: bool
    pose: np.ndarray                  # (3,) x m, y m, yaw rad in map
    covariance: np.ndarray            # (3, 3) m^2, m rad, rad^2
    degenerate: bool
    weak_directions: np.ndarray       # (K, 3) unit vectors (x, y, yaw*L) the scan cannot fix
    information_eigenvalues: np.ndarray  # (3,) of the scaled Hessian, ascending
    hessian: np.ndarray               # (3, 3) finest-level H at the result, m / rad units
    iterations: int
    residual_rms: float
    n_points: int
    n_matched: int
    n_rejected_line: int
    n_rejected_free: int
    map_mask: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    message: str = ''
    inlier_ratio: float = float('nan')   # n_matched / points not over the line
    poor: bool = False                    # ok, but too few points matched (assess_match)
    recovered: bool = False               # the pose came from a correlative search


def robust_weights(residual, loss, scale):
    """IRLS weights of the robust loss for residuals (N,)."""
    if loss == 'cauchy':
        s2 = scale * scale                    # 1 / (1 + (r / s)^2) = s^2 / (s^2 + r^2)
        w = residual * residual
        w += s2
        return np.divide(s2, w, out=w)
    r = np.abs(residual)
    if loss == 'huber':
        return np.where(r <= scale, 1.0, scale / np.maximum(r, 1e-12))
    return np.ones_like(r)


def wrap(angle):
    return (angle + math.pi) % (2 * math.pi) - math.pi


def se2_compose(a, b):
    """Pose a (+) b: b expressed in a's frame, result in a's parent."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return np.array([a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], wrap(a[2] + b[2])])


def se2_inverse(a):
    c, s = math.cos(a[2]), math.sin(a[2])
    return np.array([-c * a[0] - s * a[1], s * a[0] - c * a[1], wrap(-a[2])])


def se2_exp(twist, dt):
    """Relative pose after moving with constant body twist (vx, vy, wz) for dt seconds."""
    vx, vy, wz = (float(v) * dt for v in twist)
    if abs(wz) < 1e-9:
        return np.array([vx, vy, wz])
    s, c = math.sin(wz), math.cos(wz)
    a, b = s / wz, (1 - c) / wz
    return np.array([a * vx - b * vy, b * vx + a * vy, wz])


def compensate_motion(points, origin, stamp, ref_stamp, body_twist):
    """Express a scan taken at ``stamp`` in base_footprint at ``ref_stamp``.

    ``points`` (N, 2) and ``origin`` (2,) are in base_footprint at the scan's own stamp; the
    robot is assumed to move with the constant body twist between the two stamps.
    """
    rows = np.asarray(points, dtype=float).reshape(-1, 2).T
    rows, origin = _compensate_rows(rows, origin, float(stamp) - float(ref_stamp), body_twist)
    return np.array(rows.T), origin


def _compensate_rows(rows, origin, dt, body_twist):
    """:func:`compensate_motion` of points given as (2, N) x and y rows, ``dt`` the scan's
    stamp less the reference stamp; (rows, origin), the rows themselves when ``dt`` is 0 (the
    scanners share a stamp)."""
    if dt == 0.0:
        return rows, np.array(origin[:2], dtype=float)
    x, y, yaw = se2_exp(body_twist, dt).tolist()
    c, s = math.cos(yaw), math.sin(yaw)
    out = np.dot(((c, -s), (s, c)), rows)
    out += ((x,), (y,))
    return out, np.array((x + c * origin[0] - s * origin[1], y + s * origin[0] + c * origin[1]))


def lever_arm(points, weights):
    """RMS distance (m) of the used points from the robot: the length L that makes a yaw
    step comparable to a translation (a yaw of 1/L rad moves the points by about 1 m)."""
    used = weights > 0
    n = int(np.count_nonzero(used))
    if not n:
        return 1.0
    p = np.reshape(points, (-1, 2))
    sq = np.einsum('ij,ij->i', p, p)
    return max(math.sqrt(float(np.dot(sq, used)) / n), 0.1)


def _lever_arm_rows(rows, weights):
    """:func:`lever_arm` of points given as (2, N) x and y rows."""
    used = weights > 0
    n = int(np.count_nonzero(used))
    if not n:
        return 1.0
    return max(math.sqrt(float(np.vdot(rows * used, rows)) / n), 0.1)


def analyse_information(hessian, length_scale, ratio):
    """Eigen-analysis of H in scaled coordinates (x, y, L*yaw), L from :func:`lever_arm`.

    Returns ``(eigenvalues ascending, eigenvectors (3, 3) columns, strong mask)``; a
    direction is strong if its eigenvalue is at least ``ratio`` times the largest.
    """
    d = np.array([1.0, 1.0, 1.0 / length_scale])
    hs = hessian * d[:, None] * d[None, :]
    lam, vec = np.linalg.eigh(0.5 * (hs + hs.T))
    top = max(float(lam[-1]), 1e-300)
    strong = lam >= ratio * top
    return lam, vec, strong


#: Relative margin of :func:`surely_strong` (far above the rounding of its own arithmetic and of
#: the eigenvalues numpy.linalg.eigh computes, ~1e-15 of the largest).
_STRONG_MARGIN = 1e-9
_ALL_STRONG = np.ones(3, dtype=bool)
_ALL_STRONG.setflags(write=False)


def surely_strong(hessian, length_scale, ratio):
    """True only if every direction of ``hessian`` is strong in :func:`analyse_information`'s
    sense (its scaled, symmetrised matrix A positive definite with every eigenvalue at least
    ``ratio`` times the largest), shown without an eigen-decomposition: the largest eigenvalue
    is at most the trace, so A - (ratio + margin) trace I positive definite (Sylvester's
    leading minors, each above a margin) puts every eigenvalue above ``ratio`` times the largest
    with room to spare for eigh's rounding. False means undecided (analyse as before)."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = hessian.tolist()
    k = 1.0 / length_scale
    # 0.5 (hs + hs^T) of hs = D H D, D = diag(1, 1, 1/L), entry by entry
    b01 = 0.5 * (a01 + a10)
    b02 = 0.5 * (a02 * k + a20 * k)
    b12 = 0.5 * (a12 * k + a21 * k)
    b22 = a22 * k * k
    trace = a00 + a11 + b22
    if not (math.isfinite(trace) and trace > 0.0):
        return False
    shift = (ratio + _STRONG_MARGIN) * trace
    m00, m11, m22 = a00 - shift, a11 - shift, b22 - shift
    tiny = _STRONG_MARGIN * trace
    minor2 = m00 * m11 - b01 * b01
    det = (m00 * (m11 * m22 - b12 * b12) - b01 * (b01 * m22 - b12 * b02)
           + b02 * (b01 * b12 - m11 * b02))
    return m00 > tiny and minor2 > tiny * trace and det > tiny * trace * trace


def _normal_equations(level, snap, pose, pts, base_w, cfg, smooth=False, need_valid=False):
    """Gauss-Newton normal equations (H, g) at ``pose`` on one level of the points ``pts``
    ((2, N) x and y rows, base_footprint), with the residuals, the weights (0 where invalid
    only if ``need_valid``) and the validity mask (None unless ``need_valid``). Everything in
    cell units (the points rotated and scaled into cells, the Jacobian per cell) and scaled to
    metres on the 4 x 4 product at the end: one matrix product gives H and g."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    inv = level.inv_resolution
    # the points rotated into map, unshifted, in cells: the lever of the yaw Jacobian
    rot = np.dot(((c * inv, -s * inv), (s * inv, c * inv)), pts)
    uv = rot + level.table_offset_cells(pose)
    jac = np.empty((4, pts.shape[1]))        # dM/du, dM/dv, dM/dyaw, residual
    valid = level.interpolate_rows(uv, jac, snap, smooth, need_valid)
    r = np.subtract(1.0, jac[3], out=jac[3])
    w = robust_weights(r, cfg.robust_loss, cfg.robust_scale)
    w *= base_w
    if need_valid:
        w *= valid
    np.multiply(jac[1], rot[0], out=jac[2])    # dM/dyaw = dM/dv rx - dM/du ry (cells)
    rot[1] *= jac[0]
    jac[2] -= rot[1]
    jw = jac * w
    hg = np.dot(jw, jac.T)
    hg *= _cell_scales(inv)                    # per cell -> per metre (the yaw row is)
    return hg[:3, :3], hg[:3, 3], r, w, valid


_CELL_SCALES = {}


def _cell_scales(inv):
    """(4, 4) factors taking the cell-unit product of (du, dv, dyaw, r) rows to metres."""
    scales = _CELL_SCALES.get(inv)
    if scales is None:
        d = np.array([inv, inv, 1.0, 1.0])
        scales = _CELL_SCALES[inv] = np.outer(d, d)
        scales.setflags(write=False)
    return scales


def _rows(points):
    """Points (N, 2) as contiguous (2, N) x and y rows (what :func:`_normal_equations` takes)."""
    return np.ascontiguousarray(np.reshape(points, (-1, 2)).T)


def _scales(length):
    return np.array([1.0, 1.0, 1.0 / length])


def _scaled_directions(directions, length):
    """Orthonormal columns (3, K) in scaled coordinates (x, y, L yaw) spanning directions
    (K, 3) given in (x, y, yaw)."""
    u = np.reshape(np.asarray(directions, dtype=float), (-1, 3))
    if len(u) == 0:
        return np.zeros((3, 0))
    q, _ = np.linalg.qr((u / _scales(length)).T)
    return q


def _remove_weak(delta, weak, length):
    """Drop the components of a pose change along weak (scaled) directions."""
    if weak.shape[1] == 0:
        return delta
    d = _scales(length)
    ds = delta / d
    ds = ds - weak @ (weak.T @ ds)
    return ds * d


def _constrained_step(hessian, gradient, cfg, length, weak, well_posed=False):
    """The clamped Gauss-Newton step and whether every direction was strong (no weak ones
    given, none of H's below ``degeneracy_ratio``). ``well_posed`` (the level's first step
    found it so) skips the eigen-analysis: then the step is ``H^-1 g`` itself, which is what
    the analysis gives when every direction is strong (an H that has become singular since,
    the points gone off the map, is analysed after all)."""
    step = None
    if well_posed:
        try:
            step, strong_all = inverse_3x3(hessian) @ gradient, True
        except np.linalg.LinAlgError:
            step = None
    if step is None:
        lam, vec, strong = analyse_information(hessian, length, cfg.degeneracy_ratio)
        if lam[-1] <= 0:
            return np.zeros(3), False
        d = _scales(length)
        bs = gradient * d
        coeff = np.where(strong, (vec.T @ bs) / np.where(strong, lam, 1.0), 0.0)
        step = _remove_weak(d * (vec @ coeff), weak, length)
        strong_all = bool(strong.all()) and weak.shape[1] == 0
    trans = math.hypot(step[0], step[1])
    scale = 1.0
    if trans > cfg.max_step_m:
        scale = cfg.max_step_m / trans
    if abs(step[2]) * scale > cfg.max_step_rad:
        scale = cfg.max_step_rad / abs(step[2])
    return step * scale, strong_all


def weak_directions(grid, rows, pose, base_w, cfg, length):
    """Directions (scaled, columns (3, K)) the scan constrains poorly at ``pose``, judged on the
    finest level's blurred copy, and the eigenvalues of that analysis. ``rows``: the points as
    (2, N) x and y rows (:func:`_rows`)."""
    level = grid.finest
    h = _normal_equations(level, level.snapshot, pose, rows, base_w, cfg, smooth=True)[0]
    lam, vec, strong = analyse_information(h, length, cfg.degeneracy_ratio)
    return vec[:, ~strong], lam


def reject_points(points_map, grid, cfg, zones=()):
    """Base weights (N,) for endpoints at their prior map positions, and rejection masks.

    Points over a zone (the moving line, grown by ``line_margin_m``) get weight 0; points in
    known free space of the finest level get ``free_space_weight``.
    """
    over_line = None
    for zone in zones:
        inside = zone.contains(points_map, margin=cfg.line_margin_m)
        over_line = inside if over_line is None else over_line | inside
    return _rejection_weights(over_line, grid.finest.is_known_free(points_map), cfg)


def _rejection_weights(over_line, free, cfg):
    """(weights, over_line, free) from the zone mask (None: no zone) and the known-free mask:
    0 over a zone, ``free_space_weight`` in known free space, else 1."""
    if over_line is None:
        over_line = np.zeros(len(free), dtype=bool)
    else:
        free &= ~over_line
    w = np.where(free, cfg.free_space_weight, 1.0)
    w[over_line] = 0.0
    return w, over_line, free


def _zone_contains_rows(zone, xy, margin):
    """``zone.contains`` of map points given as (2, N) rows; for the line
    (line_world.LineGeometry) on the rows themselves (one product, no transposed copy)."""
    if not isinstance(zone, LineGeometry):
        return zone.contains(xy.T, margin=margin)
    c, s = math.cos(zone.yaw), math.sin(zone.yaw)
    local = np.dot(((c, s), (-s, c)), xy - np.reshape(zone.center, (2, 1)))
    np.abs(local, out=local)
    inside = local <= ((zone.length / 2 + margin,), (zone.width / 2 + margin,))
    return inside[0] & inside[1]


def _reject_rows(rows, pose, grid, cfg, zones=()):
    """:func:`reject_points` of the points ``rows`` ((2, N) x and y rows, base_footprint)
    placed at ``pose``."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    xy = np.dot(((c, -s), (s, c)), rows)
    xy += ((pose[0],), (pose[1],))
    over_line = None
    for zone in zones:
        inside = _zone_contains_rows(zone, xy, cfg.line_margin_m)
        over_line = inside if over_line is None else over_line | inside
    free = grid.finest.is_known_free_rows(xy)      # (overwrites xy)
    return _rejection_weights(over_line, free, cfg)


def _gauss_newton(grid, rows, pose, base_w, cfg, length, weak, levels, well_posed_hint):
    """Gauss-Newton from ``pose`` on the finest ``levels`` levels (None: all), coarse to fine,
    the steps held off the ``weak`` directions; returns (pose, iterations, evaluation).
    Each level's first step analyses H and later ones reuse it; ``well_posed_hint`` (the last
    match, a few millimetres away, had nothing weak) skips even the first when matching one
    level. ``evaluation`` is the finest level's last :func:`_normal_equations` (with the
    validity mask) when its step was below the convergence test, i.e. taken within
    ``converge_m`` / ``converge_rad`` of the returned pose, else None."""
    n_levels = len(grid.levels)
    iters = list(cfg.iterations)[-n_levels:]
    iters = [iters[0]] * (n_levels - len(iters)) + iters
    total_iter = 0
    evaluation = None
    first = n_levels if levels is None else max(1, min(int(levels), n_levels))
    for level_index in range(first - 1, -1, -1):
        level = grid.levels[level_index]
        snap = level.snapshot
        well_posed = well_posed_hint and first == 1
        for _ in range(iters[n_levels - 1 - level_index]):
            ev = _normal_equations(level, snap, pose, rows, base_w, cfg,
                                   need_valid=level_index == 0)
            h, b = ev[0], ev[1]
            total_iter += 1
            if h[0, 0] <= 0 or h[1, 1] <= 0:
                break
            step, well_posed = _constrained_step(h, b, cfg, length, weak, well_posed)
            pose = pose + step
            pose[2] = wrap(pose[2])
            if math.hypot(step[0], step[1]) < cfg.converge_m and abs(step[2]) < cfg.converge_rad:
                evaluation = ev if level_index == 0 else None
                break
    return pose, total_iter, evaluation


def match_points(grid, points, prior_pose, cfg=None, zones=(), levels=None, weak_prior=None,
                 weak_hint=None, need_map_mask=True, analyse_result=True):
    """Match endpoints ``points`` (N, 2, base_footprint at the match stamp) against ``grid``.

    :param prior_pose: (x, y, yaw) start estimate in map.
    :param zones: objects with ``contains(points_xy, margin)`` (the line): points over them are
        rejected.
    :param levels: match on the finest this many levels only (None: all, coarse to fine). A
        prior within a cell of the pose needs no coarse level: those only bring a far prior
        into the finest level's reach, and their blocky maps pull a near one off by
        millimetres that the finest level then walks back.
    :param weak_prior: the pose whose components the result keeps along the directions the
        scan cannot fix (default ``prior_pose``): the odometry's prediction, which keeps
        counting where the scans see a corridor.
    :param weak_hint: the weak directions to hold during the iterations ((K, 3) unit vectors
        in (x, y, yaw), as :attr:`MatchResult.weak_directions`), instead of analysing the scan
        at the prior: while tracking, the last match's (a few millimetres away). The result's
        own are analysed at its pose either way.
    :param analyse_result: False skips the blurred-map analysis at the result and keeps
        ``weak_hint`` (the finest level's own Hessian is analysed either way): while tracking
        the scene changes little from one scan to the next.
    :param need_map_mask: False leaves ``map_mask`` empty (a map that is never written needs
        no second line test at the result).
    :return: :class:`MatchResult`; ``map_mask`` marks the points that may be written into the
        map (matched or new, never over the line or in known free space). Along weak
        directions the result keeps ``weak_prior``.
    """
    cfg = cfg or MatcherConfig()
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    prior = np.array(prior_pose, dtype=float)
    pose = prior.copy()
    rows = _rows(pts)
    base_w, over_line, free = _reject_rows(rows, pose, grid, cfg, zones)
    length = _lever_arm_rows(rows, base_w)
    if weak_hint is None:
        weak, _ = weak_directions(grid, rows, pose, base_w, cfg, length)
    else:
        weak = _scaled_directions(weak_hint, length)
    pose, total_iter, evaluation = _gauss_newton(grid, rows, pose, base_w, cfg, length, weak,
                                                 levels, weak_hint is not None
                                                 and len(weak_hint) == 0)
    if analyse_result or weak_hint is None:
        weak, lam_analysis = weak_directions(grid, rows, pose, base_w, cfg, length)
    else:
        lam_analysis = np.full(3, np.nan)           # not analysed at this result
    if weak.shape[1]:
        anchor = prior if weak_prior is None else np.asarray(weak_prior, dtype=float)
        delta = pose - anchor
        delta[2] = wrap(delta[2])
        pose = anchor + _remove_weak(delta, weak, length)
        pose[2] = wrap(pose[2])
        evaluation = None                           # the pose moved along weak directions
    return _finish(grid, pts, pose, prior, base_w, over_line, free, cfg, total_iter, zones,
                   length, weak, lam_analysis, rows, need_map_mask, evaluation)


def _finish(grid, pts, pose, prior, base_w, over_line, free, cfg, total_iter, zones, length,
            weak, lam_analysis, rows=None, need_map_mask=True, evaluation=None):
    """The :class:`MatchResult` at ``pose``: inliers, covariance and degeneracy from the
    finest level's normal equations there, or from ``evaluation`` (the converged Gauss-Newton's
    last, within the convergence test of ``pose``: the same to well below the noise)."""
    level = grid.finest
    if evaluation is None:
        evaluation = _normal_equations(level, level.snapshot, pose,
                                       _rows(pts) if rows is None else rows, base_w, cfg,
                                       need_valid=True)
    h, _, r, w, _valid = evaluation
    # w is the robust weight (> 0 for a residual in [0, 1]) times base_w times validity
    inlier = w > 0
    inlier &= r < cfg.inlier_residual
    n_matched = int(np.count_nonzero(inlier))
    if weak.shape[1] == 0 and surely_strong(h, length, cfg.degeneracy_ratio):
        # nothing weak (the covariance is then s sigma^2 H^-1 itself): no eigen-decomposition
        lam, vec, strong = None, None, _ALL_STRONG
    else:
        lam, vec, strong = analyse_information(h, length, cfg.degeneracy_ratio)
    map_mask = np.zeros(0, dtype=bool)
    if need_map_mask:
        # final map positions may differ from the prior ones: re-check the line at the result
        over_final = over_line | free
        c, s = math.cos(pose[2]), math.sin(pose[2])
        xy = np.dot(((c, -s), (s, c)), _rows(pts) if rows is None else rows)
        xy += ((pose[0],), (pose[1],))
        for zone in zones:
            over_final |= _zone_contains_rows(zone, xy, cfg.line_margin_m)
        map_mask = ~over_final
    wi = w * inlier
    r2 = r * r
    dof = max(float(wi.sum()) - 3.0, 1.0)
    sigma2 = float(np.dot(wi, r2)) / dof
    residual_rms = math.sqrt(float(np.dot(r2, inlier)) / n_matched) if n_matched \
        else float('nan')
    weak_all = weak if strong.all() else np.concatenate([weak, vec[:, ~strong]], axis=1)
    if weak_all.shape[1]:
        d = _scales(length)
        unscaled = weak_all / d[:, None]
        weak_dirs = unscaled.T / np.linalg.norm(unscaled, axis=0)[:, None]
    else:
        weak_dirs = np.zeros((0, 3))
    n_line = int(np.count_nonzero(over_line))
    common = dict(degenerate=bool(weak_all.shape[1] > 0), weak_directions=weak_dirs,
                  information_eigenvalues=lam_analysis, hessian=h, iterations=total_iter,
                  residual_rms=residual_rms, n_points=len(pts), n_matched=n_matched,
                  n_rejected_line=n_line, n_rejected_free=int(np.count_nonzero(free)),
                  map_mask=map_mask, inlier_ratio=n_matched / max(len(pts) - n_line, 1))
    if n_matched < cfg.min_points or (lam is not None and lam[-1] <= 0):
        why = (f'only {n_matched} matched points (min_points {cfg.min_points})'
               if n_matched < cfg.min_points else 'the map gives no gradient at the points')
        return MatchResult(ok=False, pose=prior, covariance=np.diag([1.0, 1.0, 1.0]),
                           message=why, **common)
    cov = covariance_from_information(lam, vec, strong, sigma2, cfg, length, weak, h)
    return assess_match(MatchResult(ok=True, pose=pose, covariance=cov, **common), cfg)


def assess_match(result, cfg):
    """The matcher's own verdict on a match: its inlier ratio (of the points not over the line,
    which may be cars: those in known free space count, they are what a wrong pose sees; set by
    :func:`_finish`, else taken over all points), and for an ``ok`` match with
    fewer than ``cfg.poor_inlier_ratio`` of its points matched, ``poor`` set, a message, and
    the covariance grown by ``poor_match_std_m`` / ``poor_match_std_rad`` (a match locked on a
    wrong pose still has a sharp Hessian: only the ratio tells). Returns ``result``."""
    if not math.isfinite(result.inlier_ratio):
        result.inlier_ratio = result.n_matched / result.n_points if result.n_points else 0.0
    if result.ok and result.inlier_ratio < cfg.poor_inlier_ratio:
        result.poor = True
        result.covariance = result.covariance + np.diag(
            [cfg.poor_match_std_m ** 2] * 2 + [cfg.poor_match_std_rad ** 2])
        result.message = (f'poor match: {100 * result.inlier_ratio:.0f} % of '
                          f'{result.n_points - result.n_rejected_line} points matched')
    return result


def covariance_from_information(lam, vec, strong, sigma2, cfg, length, weak=None,
                                hessian=None):
    """``s sigma^2 H^-1`` from the scaled eigen-decomposition, in m and rad, with floors and
    ``degenerate_std_m`` along weak directions (of H itself and the extra scaled ``weak``
    columns from the blurred-map analysis); from ``hessian`` (the H that was decomposed)
    directly when every direction is strong."""
    if hessian is not None and strong.all() and (weak is None or not weak.shape[1]):
        # every direction strong: s sigma^2 H^-1 itself (the eigen-decomposition is H's)
        cov = (cfg.covariance_scale * sigma2) * inverse_3x3(hessian)
        cov[0, 0] += cfg.position_std_floor_m ** 2
        cov[1, 1] += cfg.position_std_floor_m ** 2
        cov[2, 2] += cfg.heading_std_floor_rad ** 2
        return 0.5 * (cov + cov.T)
    var = np.where(strong, cfg.covariance_scale * sigma2 / np.where(strong, lam, 1.0),
                   cfg.degenerate_std_m ** 2)
    cov_s = (vec * var[None, :]) @ vec.T
    if weak is not None and weak.shape[1]:
        cov_s = cov_s + cfg.degenerate_std_m ** 2 * (weak @ weak.T)
    d = np.array([1.0, 1.0, 1.0 / length])
    cov = cov_s * d[:, None] * d[None, :]
    floor = np.array([cfg.position_std_floor_m ** 2, cfg.position_std_floor_m ** 2,
                      cfg.heading_std_floor_rad ** 2])
    cov = cov + np.diag(floor)
    return 0.5 * (cov + cov.T)


MODE_MAPPING = 'mapping'
#: A searched pose replaces an ok match only if it matches this much larger a fraction of its
#: points (at start-up both are usually the same pose; a pose that is only as good along a
#: corridor is no recovery).
SEARCH_MARGIN = 0.1
MODE_LOCALIZATION = 'localization'


@dataclass(frozen=True)
class MapUpdateJob:
    """Rays to integrate into the map (map frame), produced by :meth:`ScanLocalizer.process`."""

    origins: np.ndarray      # (K, 2) scanner positions
    endpoints: np.ndarray    # (N, 2)
    origin_index: np.ndarray  # (N,)
    pose: np.ndarray
    stamp: float


@dataclass(frozen=True)
class MapUpdateGate:
    """When mapping, update the map after this much motion or time since the last update.
    The rays go into the log-odds at once; the snapshots the matcher reads (the expensive
    part: probabilities, tables, free mask over the whole grid) are rebuilt after the queued
    updates are in and at most every ``refresh_period_s`` (the node's map worker; 0: after
    each batch of updates; a view 0.5 s stale made matches in a loop at 0.5 m/s fail)."""

    distance_m: float = 0.1
    angle_rad: float = 0.05
    period_s: float = 2.0
    refresh_period_s: float = 0.0

    def __post_init__(self):
        for name in ('distance_m', 'angle_rad', 'period_s', 'refresh_period_s'):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise MatcherConfigError(f'{name} must be a finite number >= 0, got '
                                         f'{getattr(self, name)}')


@dataclass
class LocalizerOutput:
    result: MatchResult
    velocity: np.ndarray              # (3,) body twist of base_footprint (m/s, rad/s)
    velocity_covariance: np.ndarray   # (3, 3)
    prior: np.ndarray                 # (3,) pose the match started from
    map_job: MapUpdateJob = None
    velocity_stamp: float = None      # s, the time ``velocity`` refers to (smoothed: older)


class ScanLocalizer:
    """The scan matcher's pipeline: motion prior, joint match of all scanners, velocity
    filter, map-update gating. The node feeds it projected scans; the map update itself
    (:meth:`MultiResolutionGrid.update`) is left to the caller so it can run off the critical
    path.

    :param grid: the :class:`occupancy_grid.MultiResolutionGrid` (loaded in localization mode).
    :param mode: ``'mapping'`` (SLAM from an empty map) or ``'localization'`` (map never written).
    :param velocity_filter: a :class:`velocity_filter.VelocityFilter`.
    :param zones: moving-line zones (``contains(points, margin)``); their points are rejected.
    :param recovery: :class:`correlative_search.RecoveryConfig`. In localization mode, the first
        match after :meth:`set_pose` and every failed or poor match (at most once per
        ``min_interval_s``) also search a window around the prior (:meth:`_recover`); a found
        pose that is not poor replaces the match and restarts the velocity filter there.
    """

    def __init__(self, grid, velocity_filter, mode=MODE_LOCALIZATION, config=None, zones=(),
                 gate=None, recovery=None):
        if mode not in (MODE_MAPPING, MODE_LOCALIZATION):
            raise MatcherConfigError(f"mode must be 'mapping' or 'localization', got {mode!r}")
        self.grid = grid
        self.vf = velocity_filter
        self.mode = mode
        self.cfg = config or MatcherConfig()
        # mapping: unmatched points are new map content, not a sign of a wrong pose
        self._match_cfg = (replace(self.cfg, poor_inlier_ratio=0.0) if mode == MODE_MAPPING
                           else self.cfg)
        self.zones = tuple(zones)
        self.gate = gate or MapUpdateGate()
        self.pose = None
        self.stamp = None
        self._last_map_pose = None
        self._last_map_stamp = None
        self.matches = 0
        self.failures = 0
        self.recovery = recovery or RecoveryConfig()
        self._score_field = ScoreField()
        self._search_window = None        # (m, rad): search on the next match (pose just set)
        self._last_search_stamp = None
        self.searches = 0
        self.recoveries = 0
        self._tracking = False            # the last match was good: the next may track
        self._degenerate = False          # the last match was degenerate: odometry leads
        self._last_weak = None            # its weak directions (x, y, yaw), held while tracking
        self.tracked = 0                  # matches on the finest tracking_levels only
        self.retracked = 0                # of those, matched again on the whole pyramid

    @property
    def initialised(self):
        return self.pose is not None

    def set_pose(self, pose, stamp, covariance=None, initialpose=False):
        """(Re)initialise at a pose; the velocity restarts at zero. The next match searches
        around it (the ``initialpose_window_*`` for an operator's ``initialpose``, within 1 m,
        else the ``window_*``: the robot may have moved since the start-up pose)."""
        self.pose = np.asarray(pose, dtype=float).copy()
        self.stamp = float(stamp)
        self.vf.reset(self.pose, stamp, covariance)
        self._tracking = self._degenerate = False
        rc = self.recovery
        self._search_window = ((rc.initialpose_window_m, rc.initialpose_window_rad)
                               if initialpose else (rc.window_m, rc.window_rad))

    def _search_due(self, result, stamp):
        if self.mode != MODE_LOCALIZATION or not self.recovery.enabled:
            return None
        if self._search_window is not None:
            return self._search_window
        if result.ok and not result.poor:
            return None
        last = self._last_search_stamp
        if last is not None and 0.0 <= stamp - last < self.recovery.min_interval_s:
            return None
        return self.recovery.window_m, self.recovery.window_rad

    def _recover(self, result, pts, prior, stamp):
        """The match, or a better pose found by a correlative search around ``prior`` when
        one is due (:meth:`_search_due`): taken if it is ok and not poor and the match failed
        or matches ``SEARCH_MARGIN`` less of its points. A search that finds
        nothing leaves the match (still poor or failed) and is retried after
        ``min_interval_s``."""
        window = self._search_due(result, stamp)
        if window is None:
            return result
        self._search_window = None
        self._last_search_stamp = stamp
        self.searches += 1
        usable = np.ones(len(pts), dtype=bool)
        pts_prior = transform_points(prior, pts)
        for zone in self.zones:
            usable &= ~zone.contains(pts_prior, margin=self.cfg.line_margin_m)
        found = correlative_search(
            self.grid, pts, prior, window, self.recovery,
            lambda pose: match_points(self.grid, pts, pose, self._match_cfg, self.zones),
            usable=usable, cache=self._score_field).best
        if found is None or found.poor:
            if result.ok and not result.poor:
                return result
            result.message += (f'; no pose within {window[0]:.2f} m / {window[1]:.2f} rad '
                               'matches better')
            return result
        if result.ok and found.inlier_ratio < result.inlier_ratio + SEARCH_MARGIN:
            return result
        self.recoveries += 1
        found.recovered = True
        found.message = (f'recovered by a search within {window[0]:.2f} m / {window[1]:.2f} rad:'
                         f' {100 * found.inlier_ratio:.0f} % matched'
                         f' (was {100 * result.inlier_ratio:.0f} %)')
        return found

    def _match(self, pts, prior, tracking, weak_prior=None):
        """Match from ``prior``: on the finest ``tracking_levels`` levels when ``tracking``
        (again on the whole pyramid if that fails or is poor), else on the whole pyramid;
        along weak directions the result keeps ``weak_prior`` (default ``prior``)."""
        if tracking:
            self.tracked += 1
            result = match_points(self.grid, pts, prior, self._match_cfg, self.zones,
                                  levels=self.cfg.tracking_levels, weak_prior=weak_prior,
                                  weak_hint=self._last_weak, need_map_mask=False,
                                  analyse_result=self.tracked % self.cfg.tracking_analysis_every
                                  == 0)
            if result.ok and not result.poor:
                return result
            self.retracked += 1
        return match_points(self.grid, pts, prior, self._match_cfg, self.zones,
                            weak_prior=weak_prior, need_map_mask=self.mode == MODE_MAPPING)

    def _map_due(self, pose, stamp):
        if self.mode != MODE_MAPPING:
            return False
        if self._last_map_pose is None:
            return True
        d = pose - self._last_map_pose
        return (math.hypot(d[0], d[1]) > self.gate.distance_m
                or abs(wrap(d[2])) > self.gate.angle_rad
                or stamp - self._last_map_stamp > self.gate.period_s)

    def _accept(self, result, prior, stamp):
        """The match's pose into the velocity filter (a recovered one restarts it there, a
        jump its gate would refuse, with its twist); a failed match keeps the prior."""
        self._tracking = result.ok and not result.poor
        self._degenerate = result.ok and result.degenerate
        self._last_weak = result.weak_directions if result.ok else None
        if result.ok:
            self.matches += 1
            if result.recovered:
                self.vf.reset(result.pose, stamp, result.covariance,
                              velocity_body=self.vf.velocity_body()[0])
            else:
                self.vf.update(result.pose, result.covariance, stamp)
            self.pose = result.pose.copy()
        else:
            self.failures += 1
            self.pose = prior.copy()
        self.stamp = stamp

    def _prior(self, stamp, odom_prior, max_prediction_s):
        """(prior pose, body twist for the motion compensation, tracking) at ``stamp``: see
        :meth:`process`."""
        stale = not self.vf.initialised or stamp - self.vf.stamp > max_prediction_s
        if odom_prior is not None and stale:
            prior = np.asarray(odom_prior, dtype=float).copy()
            twist = self.vf.velocity_body()[0] if self.vf.initialised else np.zeros(3)
            self.vf.reset(prior, stamp, velocity_body=twist)
            return prior, twist, False
        if not (self.vf.initialised and stamp >= self.vf.stamp):
            return self.pose.copy(), np.zeros(3), False
        # a map being built is matched coarse to fine (its finest level is still sparse)
        tracking = (self._tracking and self.mode == MODE_LOCALIZATION
                    and self.cfg.tracking_levels > 0
                    and stamp - self.vf.stamp <= self.cfg.tracking_max_gap_s)
        prior, _ = self.vf.predict_pose(stamp)
        if odom_prior is not None and self._degenerate:
            prior = np.asarray(odom_prior, dtype=float).copy()
        return prior, self.vf.velocity_body()[0], tracking

    def process(self, scans, stamp, odom_prior=None, max_prediction_s=0.3):
        """Match scans (list of :class:`scan_geometry.ProjectedScan` in base_footprint, each
        with its own stamp and origin) jointly at ``stamp``. Requires :meth:`set_pose` first.

        The start estimate is the velocity filter's prediction. ``odom_prior`` (the pose the
        odometry predicts, last map -> odom times odom -> base at ``stamp``), when given, is
        used instead when that prediction is older than ``max_prediction_s`` (scans were
        missed) or the last match was degenerate (the filter cannot follow along a corridor:
        its poses there carry no information along it), and along the directions a degenerate
        match cannot fix. Returns a :class:`LocalizerOutput`; ``map_job`` is set when the map
        should be updated.
        """
        if not self.initialised:
            raise RuntimeError('ScanLocalizer.process before set_pose')
        stamp = float(stamp)
        prior, twist, tracking = self._prior(stamp, odom_prior, max_prediction_s)
        rows, origins = [], []
        for scan in scans:
            p, o = _compensate_rows(np.asarray(scan.points, dtype=float).reshape(-1, 2).T,
                                    scan.origin, float(scan.stamp) - stamp, twist)
            rows.append(p)
            origins.append(o)
        counts = [p.shape[1] for p in rows]
        # (N, 2) points as the view of contiguous x and y rows (what the matcher works on)
        pts = np.concatenate(rows, axis=1).T if rows else np.zeros((0, 2))
        first_map = self.mode == MODE_MAPPING and self._last_map_pose is None
        if first_map:
            # an empty map cannot be matched against: the first scan defines it
            ones = np.ones(len(pts))
            result = _finish(self.grid, pts, prior, prior, ones, ones < 0, ones < 0, self.cfg,
                             0, self.zones, lever_arm(pts, ones), np.zeros((3, 0)), np.zeros(3))
            result.ok, result.pose = True, prior.copy()
            result.covariance = np.diag([1e-4, 1e-4, 1e-4])
            result.poor, result.message = False, ''     # nothing to match against yet
            # nor is anything weak: the scan *is* the map (tracking must not hold its axes)
            result.degenerate, result.weak_directions = False, np.zeros((0, 3))
        else:
            result = self._match(pts, prior, tracking, odom_prior)
            result = self._recover(result, pts, prior, stamp)
        self._accept(result, prior, stamp)
        velocity_stamp, velocity, vcov = self.vf.smoothed_velocity()
        job = None
        if result.ok and self._map_due(result.pose, stamp):
            keep = result.map_mask
            origins_map = transform_points(result.pose, np.array(origins)) if origins else None
            index = np.repeat(np.arange(len(counts)), counts)   # each point's scanner
            job = MapUpdateJob(origins=origins_map,
                               endpoints=transform_points(result.pose, pts[keep]),
                               origin_index=index[keep], pose=result.pose.copy(), stamp=stamp)
            self._last_map_pose, self._last_map_stamp = result.pose.copy(), stamp
        return LocalizerOutput(result=result, velocity=velocity, velocity_covariance=vcov,
                               prior=prior, map_job=job, velocity_stamp=velocity_stamp)
