"""Car bodies in one laser scan: the points over the line, clustered, each fitted as an
oriented rectangle (L-shape fitting) with a covariance that says what the view fixed.

Input is one scan's endpoints in the map frame (the points localization rejects as over the
line), their beam indices, the scan's ranges and the scanner's origin. Per cluster:

- heading: the closeness criterion of Zhang et al. (2017, "Efficient L-shape fitting for
  vehicle detection using laser scanners"), searched coarse over 90 degrees, then fine, the
  axis nearest ``yaw_hint`` (the line's direction) taken as the car's +x; refined by least
  squares on the long side the scanner sees;
- the near long side (the one facing the scanner) from the mean of its points (the side's
  offset is what a scan measures best);
- along the car: an end face seen by the scanner (the short leg of the L) fixes its end; else a
  free end of the side (the neighbouring beam passes the car: nothing nearer occludes it) fixes
  it to within the beam spacing there (variance spacing^2 / 12); else the along position is
  left to the size prior with a large variance;
- the centre from the fixed edges and the car's size (given by the caller: the track's
  estimate), and the observed length / width when both of its edges were fixed.

Coordinates: ``u`` along the car's +x, ``v`` along its +y (left). SI units. Pure numpy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from assembly_line_nav.common.se2 import rotation_2d, wrap_angle

#: Variance (m^2) of a coordinate the scan did not fix (the along position of a side alone).
UNFIXED_VAR_M2 = 1.0


@dataclass(frozen=True)
class FitConfig:
    """Clustering and rectangle-fit settings (m, rad, counts)."""

    line_margin_m: float = 0.05        # points within the line grown by this are car points
    cluster_gap_m: float = 0.5         # consecutive points farther apart start a new cluster
    max_beam_skip: int = 8             # beams without a car point before a new cluster
    min_points: int = 8                # smaller clusters are dropped
    min_extent_m: float = 0.25         # clusters shorter than this are dropped
    coarse_step_rad: float = math.radians(2.0)
    fine_step_rad: float = math.radians(0.1)
    heading_window_rad: float = math.radians(30.0)   # searched around the line's direction
    heading_max_points: int = 120      # the heading search subsamples larger clusters
    closeness_floor_m: float = 0.01    # d0 of the closeness criterion
    edge_band_m: float = 0.06          # points this close to an edge belong to it
    min_face_points: int = 4           # an end face needs this many points
    range_noise_m: float = 0.01        # sigma of one range reading
    occlusion_margin_m: float = 0.1    # a neighbour beam this much nearer occludes the end
    max_end_gap_m: float = 0.25        # a free end with a wider beam spacing is not fixed
    spike_m: float = 0.1               # an isolated point this far from both neighbours
    edge_rank: int = 2                 # the side's edge is the (rank+1)-th outermost point
    static_margin_m: float = 0.1       # growth of the hall's walls and obstacles
    along_floor_m: float = 0.005        # sigma floor of a fixed end (edge points, quantization)
    across_floor_m: float = 0.002      # sigma floor of the seen side's offset
    size_min_incidence_rad: float = math.radians(20.0)   # a free end seen at a more grazing
    #                                  angle to its edge measures no size


@dataclass(frozen=True)
class CarObservation:
    """One fitted car in one scan (map frame)."""

    center: np.ndarray        # (2,) m
    yaw: float                # rad, the car's +x
    cov: np.ndarray           # (3, 3) of x, y, yaw (m^2, rad^2)
    length_obs: float         # m, nan unless both ends were fixed
    width_obs: float          # m, nan unless both sides were fixed (an end face seen whole)
    extent: tuple             # (along, across) m, the points' extents without the edge_rank
                              # outermost at each end (lower bounds of the size)
    n_points: int
    along_fixed: bool         # an end fixed the along position
    stamp: float


def line_points(points, line, margin):
    """Mask of map points (N, 2) over the line ``line`` (line_world.LineGeometry) grown by
    ``margin`` m: the points localization rejects."""
    if len(points) == 0:
        return np.zeros(0, dtype=bool)
    return line.contains(points, margin)


def spikes(points, cfg):
    """Mask of isolated points (N, 2, in beam order): farther than ``spike_m`` from both
    neighbours while the neighbours are close to each other (a stray reading, a mixed pixel)."""
    n = len(points)
    out = np.zeros(n, dtype=bool)
    if n < 3:
        return out
    prev = np.hypot(*(points[1:-1] - points[:-2]).T)
    nxt = np.hypot(*(points[1:-1] - points[2:]).T)
    across = np.hypot(*(points[2:] - points[:-2]).T)
    out[1:-1] = (prev > cfg.spike_m) & (nxt > cfg.spike_m) & (across < np.minimum(prev, nxt))
    return out


def split_clusters(points, beam_index, cfg):
    """Index arrays of the clusters of points (N, 2) in beam order: a new cluster starts where
    consecutive points are more than ``cluster_gap_m`` apart or ``max_beam_skip`` beams."""
    n = len(points)
    if n == 0:
        return []
    step = np.hypot(*np.diff(points, axis=0).T)
    skip = np.diff(beam_index)
    breaks = np.flatnonzero((step > cfg.cluster_gap_m) | (skip > cfg.max_beam_skip)) + 1
    bounds = np.concatenate([[0], breaks, [n]])
    return [np.arange(a, b) for a, b in zip(bounds[:-1], bounds[1:])]


def closeness_heading(points, cfg, heading_hint=0.0):
    """The heading in [0, pi/2) that maximises the closeness criterion of the points (N, 2):
    every point near one of the two edges of the L at that heading scores 1/max(d, d0).
    Searched within ``heading_window_rad`` around ``heading_hint`` (the line's direction:
    cars ride along it; pi/2 searches every heading), on at most ``heading_max_points``."""
    def score(angles):
        c, s = np.cos(angles), np.sin(angles)
        c1 = points[:, :1] * c + points[:, 1:] * s            # (N, K) along
        c2 = -points[:, :1] * s + points[:, 1:] * c           # (N, K) across
        d1 = np.minimum(c1.max(0) - c1, c1 - c1.min(0))
        d2 = np.minimum(c2.max(0) - c2, c2 - c2.min(0))
        d = np.maximum(np.minimum(d1, d2), cfg.closeness_floor_m)
        return (1.0 / d).sum(0)

    if len(points) > cfg.heading_max_points:
        points = points[np.linspace(0, len(points) - 1, cfg.heading_max_points).astype(int)]
    half = 0.5 * min(cfg.heading_window_rad, math.pi / 2)
    coarse = heading_hint + np.arange(-half, half + 1e-12, cfg.coarse_step_rad)
    best = coarse[int(np.argmax(score(coarse)))]
    fine = best + np.arange(-cfg.coarse_step_rad, cfg.coarse_step_rad + 1e-12,
                            cfg.fine_step_rad)
    return float(fine[int(np.argmax(score(fine)))] % (math.pi / 2))


def car_axis(heading, yaw_hint):
    """The car's +x of the four axes ``heading + k pi/2``: the one nearest ``yaw_hint``."""
    candidates = heading + np.arange(4) * (math.pi / 2)
    return float(wrap_angle(candidates[int(np.argmin(np.abs(wrap_angle(candidates - yaw_hint))))]))


def _refine_yaw(u, v, yaw):
    """Yaw corrected by a least-squares line v = a + b u through the side's points."""
    if len(u) < 3 or np.ptp(u) < 0.1:
        return yaw, math.inf
    du = u - u.mean()
    b = float(du @ (v - v.mean()) / (du @ du))
    return float(wrap_angle(yaw + math.atan(b))), float(du @ du)


def _free_end(beam, ranges, point_range, outward_step):
    """True if the beam beyond a cluster's end (``beam + outward_step``) passes the car: no
    return or a farther one (nothing nearer occludes the end)."""
    nb = beam + outward_step
    if nb < 0 or nb >= len(ranges):
        return False
    r = ranges[nb]
    return not math.isfinite(r) or r > point_range


def _next_beam_gap(a, b, c, o_ab, beams, last, prev):
    """Distance along an edge (the line ``b = c`` in edge coordinates, points ``(a, b)``) from
    its extreme point ``last`` to where the next beam beyond it meets that line (the beam's
    angle from the two extreme points' angles per beam index); inf if it never does."""
    th_l = math.atan2(b[last] - o_ab[1], a[last] - o_ab[0])
    th_p = math.atan2(b[prev] - o_ab[1], a[prev] - o_ab[0])
    d_idx = int(beams[last]) - int(beams[prev])
    if d_idx == 0:
        return math.inf
    th_n = th_l + wrap_angle(th_l - th_p) / abs(d_idx)    # one beam on, away from prev
    sn = math.sin(th_n)
    t = (c - o_ab[1]) / sn if abs(sn) > 1e-9 else -1.0
    if t <= 0:
        return math.inf
    return abs(o_ab[0] + t * math.cos(th_n) - a[last])


def _side_ends(a, b, c, o_ab, beams, ranges, cfg):
    """[(end a, variance, sign)] of an edge's free ends (sign +1 at its max a, -1 at its
    min): the true end lies between the extreme point and where the next beam would have met
    the edge; its midpoint, variance gap^2 / 12."""
    out = []
    order = np.argsort(a)
    if len(order) < 2:
        return out
    for sign, last, prev in ((1, order[-1], order[-2]), (-1, order[0], order[1])):
        step = 1 if beams[last] > beams[prev] else -1
        r_last = ranges[beams[last]]
        nb = beams[last] + step
        occluded = (0 <= nb < len(ranges) and math.isfinite(ranges[nb])
                    and ranges[nb] < r_last - cfg.occlusion_margin_m)
        if occluded or not _free_end(beams[last], ranges, r_last, step):
            continue
        gap = _next_beam_gap(a, b, c, o_ab, beams, last, prev)
        if gap > cfg.max_end_gap_m:
            continue
        out.append((float(a[last] + sign * gap / 2), gap * gap / 12.0
                    + cfg.range_noise_m ** 2, sign))
    return out


def _along(u, v, side, v_near, origin_uv, beams, ranges, cfg):
    """(end u, variance, sign, face points mask) of the best fixed end, or None."""
    u_min, u_max = float(u.min()), float(u.max())
    best = None
    for sign, u_end in ((1, u_max), (-1, u_min)):
        if sign * (origin_uv[0] - u_end) <= 0:
            continue                      # the scanner does not see this end face
        face = (np.abs(u - u_end) < cfg.edge_band_m) & ~side
        if np.count_nonzero(face) >= cfg.min_face_points:
            var = cfg.range_noise_m ** 2 / np.count_nonzero(face) + 1e-6
            best = (float(u[face].mean()), var, sign, face)
    if best is not None:
        return best
    ends = _side_ends(u[side], v[side], v_near, o_uv_of(origin_uv), beams[side], ranges, cfg)
    if not ends:
        return None
    u_end, var, sign = min(ends, key=lambda e: e[1])
    return u_end, var, sign, np.zeros(len(u), dtype=bool)


def o_uv_of(origin_uv):
    return float(origin_uv[0]), float(origin_uv[1])


def grazing(origin_ab, end_ab, cfg):
    """True if the beam from ``origin_ab`` to an edge's end ``end_ab`` (edge coordinates, a
    along the edge) meets the edge at less than ``size_min_incidence_rad``: the range noise
    then lies along the edge, and the end found from its outermost return is biased outward
    (on synthetic scans widths 3-7 mm too large on average from 5 to 16 degrees)."""
    da, db = end_ab[0] - origin_ab[0], end_ab[1] - origin_ab[1]
    return math.atan2(abs(db), abs(da)) < cfg.size_min_incidence_rad


def _face_width(v_face, u_face, u_line, o_uv, beams, ranges, v_near, v_sign, width, cfg):
    """The width from an end face (points (u_face, v_face) on the line u = ``u_line``) whose
    far corner is free (see :func:`_side_ends`) and not seen at grazing incidence, else nan;
    one that is less than 0.8 ``width`` is taken for a partial face (nan)."""
    o_vu = (float(o_uv[1]), float(o_uv[0]))
    for v_end, var, s in _side_ends(v_face, u_face, u_line, o_vu, beams, ranges, cfg):
        if s == -v_sign and var < 0.02 ** 2 and not grazing(o_vu, (v_end, u_line), cfg):
            observed = abs(v_near - v_end)
            return observed if observed > 0.8 * width else math.nan
    return math.nan


def _second_end(u, v, side, v_near, o_uv, sign, beams, ranges, cfg):
    """The side's free end opposite ``sign`` (for the observed length), or None (also when
    it is seen at grazing incidence)."""
    o = o_uv_of(o_uv)
    for u_end, var, s in _side_ends(u[side], v[side], v_near, o, beams[side], ranges, cfg):
        if s == -sign and not grazing(o, (u_end, v_near), cfg):
            return u_end, var
    return None


def _car_coordinates(points, origin, yaw):
    """(u, v) of the points and (2,) of the origin in axes turned by ``yaw``."""
    rot = rotation_2d(yaw)
    uv = points @ rot
    return uv[:, 0], uv[:, 1], np.asarray(origin, dtype=float) @ rot


def _edge(v, sign, cfg):
    """The outermost coordinate on the ``sign`` side, ignoring the ``edge_rank`` most extreme
    points (strays the spike filter left)."""
    k = min(cfg.edge_rank, len(v) - 1)
    ordered = np.sort(v)
    return float(ordered[-1 - k] if sign > 0 else ordered[k])


def _extent(w, cfg):
    """The points' extent along one axis between their edges (:func:`_edge`, strays at each
    end ignored): a lower bound of the car's size that one noisy reading at either end does
    not push up (the plain extent of n readings exceeds the size by their noise's tails)."""
    return max(_edge(w, 1, cfg) - _edge(w, -1, cfg), 0.0)


def fit_car(points, beams, ranges, origin, yaw_hint, size, stamp, cfg):
    """CarObservation of one cluster (points (N, 2) in map, their beam indices into the
    scan's ``ranges``), seen from ``origin`` (2,); ``size`` (length, width) m is the car's
    current estimate (the centre is the fixed edges moved in by half of it)."""
    yaw = car_axis(closeness_heading(points, cfg, yaw_hint), yaw_hint)
    u, v, o_uv = _car_coordinates(points, origin, yaw)
    v_sign = 1 if o_uv[1] > 0.5 * (v.max() + v.min()) else -1
    side = np.abs(v - _edge(v, v_sign, cfg)) < cfg.edge_band_m
    yaw, suu = _refine_yaw(u[side], v[side], yaw)
    u, v, o_uv = _car_coordinates(points, origin, yaw)
    v_edge = _edge(v, v_sign, cfg)
    side = np.abs(v - v_edge) < cfg.edge_band_m
    n_side = max(int(np.count_nonzero(side)), 1)
    v_near = float(v[side].mean()) if n_side > 1 else v_edge
    var_v = cfg.range_noise_m ** 2 / n_side + 1e-6
    return _assemble(points, u, v, side, v_near, v_sign, var_v, yaw, suu, o_uv, beams,
                     ranges, size, stamp, cfg)


def _assemble(points, u, v, side, v_near, v_sign, var_v, yaw, suu, o_uv, beams, ranges,
              size, stamp, cfg):
    length, width = size
    along = _along(u, v, side, v_near, o_uv, beams, ranges, cfg)
    length_obs = width_obs = math.nan
    if along is None:
        c_u, var_u = 0.5 * (u.min() + u.max()), UNFIXED_VAR_M2
    else:
        u_end, var_u, sign, face = along
        c_u = u_end - sign * length / 2
        other = _second_end(u, v, side, v_near, o_uv, sign, beams, ranges, cfg)
        if other is not None and other[1] < 0.02 ** 2:
            length_obs = abs(u_end - other[0])
        if np.count_nonzero(face) >= cfg.min_face_points:
            width_obs = _face_width(v[face], u[face], u_end, o_uv, beams[face], ranges, v_near,
                                    v_sign, width, cfg)
    c_v = v_near - v_sign * width / 2
    rot = rotation_2d(yaw)
    center = rot @ np.array([c_u, c_v])
    var_u = max(var_u, cfg.along_floor_m ** 2)
    var_v = max(var_v, cfg.across_floor_m ** 2)
    var_yaw = cfg.range_noise_m ** 2 / suu + 1e-8 if math.isfinite(suu) else 0.05
    # a yaw error turns the centre about the seen side's middle: its lever arm in the cov
    lever = np.array([c_u - float(u[side].mean()), c_v - v_near])
    jac = rot @ np.array([-lever[1], lever[0]])
    cov = np.zeros((3, 3))
    cov[:2, :2] = rot @ np.diag([var_u, var_v]) @ rot.T + var_yaw * np.outer(jac, jac)
    cov[:2, 2] = cov[2, :2] = var_yaw * jac
    cov[2, 2] = var_yaw
    return CarObservation(center=center, yaw=yaw, cov=cov, length_obs=length_obs,
                          width_obs=width_obs, extent=(_extent(u, cfg), _extent(v, cfg)),
                          n_points=len(points), along_fixed=along is not None,
                          stamp=float(stamp))


def in_boxes(points, boxes, margin):
    """Mask of points (N, 2) inside any of ``boxes`` [(center (2,), size (2,), yaw)] grown by
    ``margin`` m (the hall's walls and fixed obstacles that stand over the line)."""
    out = np.zeros(len(points), dtype=bool)
    for center, size, yaw in boxes:
        local = (points - np.asarray(center, dtype=float)) @ rotation_2d(yaw)
        half = 0.5 * np.asarray(size, dtype=float) + margin
        out |= (np.abs(local[:, 0]) <= half[0]) & (np.abs(local[:, 1]) <= half[1])
    return out


def observe_cars(points, beam_index, ranges, origin, line, size_of, stamp, cfg,
                 static_boxes=()):
    """CarObservations of one scan: ``points`` (M, 2) in map with their ``beam_index`` into
    ``ranges`` (the scan's ranges, m), ``origin`` the scanner's position; ``size_of(center)``
    gives the (length, width) to use for a cluster near ``center`` (the tracker's estimate).
    Points in ``static_boxes`` (the hall's walls and obstacles, grown by ``static_margin_m``)
    are no car."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    mask = line_points(pts, line, cfg.line_margin_m)
    if len(static_boxes) and mask.any():
        mask[mask] = ~in_boxes(pts[mask], static_boxes, cfg.static_margin_m)
    pts, beams = pts[mask], np.asarray(beam_index)[mask]
    keep = ~spikes(pts, cfg)
    pts, beams = pts[keep], beams[keep]
    ranges = np.asarray(ranges, dtype=float)
    out = []
    for idx in split_clusters(pts, beams, cfg):
        if len(idx) < cfg.min_points:
            continue
        cp = pts[idx]
        if np.hypot(*np.ptp(cp, axis=0)) < cfg.min_extent_m:
            continue
        out.append(fit_car(cp, beams[idx], ranges, origin, line.yaw,
                           size_of(cp.mean(axis=0)), stamp, cfg))
    return out
