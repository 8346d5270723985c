"""Laser scans as numpy arrays: beam tables, REP 117 validity, projection, self-filtering.

Also a tiny 2D ray caster against upright boxes, for synthetic scans in tests and benchmarks
(the simulator has its own).

Scanner poses are 4x4 transforms ``T_target_laser`` (from tf), so an upside-down mount
(roll pi, as on the Rob@Work 3) mirrors the beams without any special case here.
"""
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np


@lru_cache(maxsize=16)
def beam_table(angle_min, angle_increment, count):
    """Cached (count, 2) array of (cos, sin) of the beam angles (rad) in the laser frame."""
    angles = angle_min + angle_increment * np.arange(count)
    table = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    table.setflags(write=False)
    return table


def valid_ranges(ranges, range_min, range_max):
    """REP 117: a reading is usable iff range_min <= r <= range_max (rejects NaN and +-Inf;
    comparisons with NaN are False without a warning)."""
    r = np.asarray(ranges, dtype=float)
    return (r >= range_min) & (r <= range_max)


@dataclass(frozen=True)
class ProjectedScan:
    """One scan's endpoints in a target frame, with the ray origin and the scan stamp."""

    points: np.ndarray      # (M, 2) m, endpoints in the target frame
    origin: np.ndarray      # (2,) m, the scanner's position in the target frame
    beam_index: np.ndarray  # (M,) index of each point's beam in the scan
    stamp: float            # s
    rejected_invalid: int   # beams dropped by REP 117 validity
    rejected_self: int      # beams dropped by the footprint filter


_SELF_INTERVALS = {}


def self_intervals(table, transform, polygon):
    """Per beam, the range interval ``[t_in, t_out]`` (m) over which the beam's endpoint lies
    inside the convex ``polygon`` (K, 2, CCW, target frame), for beams ``table`` (N, 2, laser
    frame) of a scanner at ``transform`` (4x4 T_target_laser); ``t_in > t_out`` where it never
    does. A fixed mount's endpoints are then self-filtered by two comparisons per beam
    (Cyrus-Beck clipping of each beam against the polygon's edges)."""
    t = np.asarray(transform, dtype=float)
    poly = np.asarray(polygon, dtype=float)
    origin, dirs = t[:2, 3], table @ t[:2, :2].T
    t_in, t_out = np.zeros(len(dirs)), np.full(len(dirs), np.inf)
    for k in range(len(poly)):
        edge = poly[(k + 1) % len(poly)] - poly[k]
        normal = np.array([-edge[1], edge[0]])          # inward for a CCW polygon
        num = float(normal @ (origin - poly[k]))        # >= 0: the origin is inside this edge
        den = dirs @ normal
        with np.errstate(divide='ignore'):
            cross = -num / den
        t_in = np.where(den > 0, np.maximum(t_in, cross), t_in)
        t_out = np.where(den < 0, np.minimum(t_out, cross), t_out)
        if num < 0:                                     # parallel beams outside this edge
            t_out = np.where(den == 0, -np.inf, t_out)
    return t_in, t_out


def _cached_self_intervals(table, transform, polygon):
    key = (id(table), np.asarray(transform, dtype=float).tobytes(),
           np.asarray(polygon, dtype=float).tobytes())
    if key not in _SELF_INTERVALS:
        if len(_SELF_INTERVALS) >= 16:
            _SELF_INTERVALS.clear()
        _SELF_INTERVALS[key] = self_intervals(table, transform, polygon)
    return _SELF_INTERVALS[key]


def project_scan(ranges, angle_min, angle_increment, range_min, range_max, transform,
                 stamp=0.0, footprint=None):
    """Project a LaserScan's ranges into the target frame of ``transform`` (4x4 T_target_laser).

    Points inside the convex ``footprint`` polygon (K, 2, in the target frame, CCW), if given,
    are dropped (the robot's own body; through :func:`self_intervals`, cached per mount).
    Returns a :class:`ProjectedScan`.
    """
    ranges = np.asarray(ranges, dtype=float)
    table = beam_table(float(angle_min), float(angle_increment), len(ranges))
    ok = valid_ranges(ranges, range_min, range_max)
    n_ok = int(np.count_nonzero(ok))
    n_self = 0
    if footprint is not None and n_ok:
        t_in, t_out = _cached_self_intervals(table, transform, footprint)
        own = ok & (ranges >= t_in) & (ranges <= t_out)
        n_self = int(np.count_nonzero(own))
        if n_self:
            ok &= ~own
    idx = np.flatnonzero(ok)
    t = np.asarray(transform, dtype=float)
    pts = (table[idx] * ranges[idx, None]) @ t[:2, :2].T + t[:2, 3]
    return ProjectedScan(points=pts, origin=t[:2, 3].copy(), beam_index=idx, stamp=float(stamp),
                         rejected_invalid=len(ranges) - n_ok, rejected_self=n_self)


class ScanProjector:
    """:func:`project_scan` for one fixed mount (4x4 ``transform`` T_target_laser) and
    ``footprint``: the beam directions in the target frame and the self-filter intervals are
    computed once per beam layout (angle_min, increment, count) and kept, so that a scan
    costs a few array operations (the scan matcher projects 50 scans a second). The same
    points as :func:`project_scan` (to rounding), as the transposed view of (2, M) x and y
    rows (what the matcher works on)."""

    def __init__(self, transform, footprint=None):
        self.transform = np.array(transform, dtype=float)
        self.footprint = None if footprint is None else np.array(footprint, dtype=float)
        self.origin = self.transform[:2, 3].copy()
        self._origin_rows = self.origin.reshape(2, 1)
        self._layout = None        # (angle_min, increment, count) of the cached beams
        self._dirs = None          # (2, count) x and y rows of the beam directions (target)
        self._self = None          # (t_in, t_out) per beam (self_intervals), or None

    def _beams(self, angle_min, angle_increment, count):
        layout = (angle_min, angle_increment, count)
        if layout != self._layout:
            table = beam_table(angle_min, angle_increment, count)
            self._dirs = np.ascontiguousarray(self.transform[:2, :2] @ table.T)   # (2, count)
            self._self = (None if self.footprint is None
                          else self_intervals(table, self.transform, self.footprint))
            self._layout = layout

    def project(self, ranges, angle_min, angle_increment, range_min, range_max, stamp=0.0):
        """The :class:`ProjectedScan` of a LaserScan's ranges (as :func:`project_scan`)."""
        ranges = np.asarray(ranges, dtype=float)
        self._beams(float(angle_min), float(angle_increment), len(ranges))
        ok = ranges >= range_min                 # REP 117 (NaN and +-Inf fail)
        ok &= ranges <= range_max
        n_ok = int(np.count_nonzero(ok))
        n_self = 0
        if self._self is not None and n_ok:
            own = ranges >= self._self[0]
            own &= ranges <= self._self[1]
            own &= ok
            n_self = int(np.count_nonzero(own))
            if n_self:
                ok ^= own                        # own is a subset of ok
        idx = np.flatnonzero(ok)
        # x and y rows (numpy is slow on (N, 2) arrays, whose inner loops run over 2 items)
        rows = self._dirs.take(idx, axis=1)
        rows *= ranges[idx]
        rows += self._origin_rows
        return ProjectedScan(points=rows.T, origin=self.origin.copy(), beam_index=idx,
                             stamp=float(stamp), rejected_invalid=len(ranges) - n_ok,
                             rejected_self=n_self)


def points_in_convex_polygon(points_xy, polygon):
    """Boolean mask of points (N, 2) inside a convex polygon (K, 2) given in CCW order."""
    pts = np.asarray(points_xy, dtype=float)
    poly = np.asarray(polygon, dtype=float)
    edges = np.roll(poly, -1, axis=0) - poly
    rel = pts[:, None, :] - poly[None, :, :]
    cross = edges[None, :, 0] * rel[:, :, 1] - edges[None, :, 1] * rel[:, :, 0]
    return np.all(cross >= 0.0, axis=1)


def planar_transform(x, y, yaw):
    """4x4 homogeneous transform of a planar pose."""
    c, s = math.cos(yaw), math.sin(yaw)
    t = np.eye(4)
    t[:2, :2] = [[c, -s], [s, c]]
    t[0, 3], t[1, 3] = x, y
    return t


def transform_points(pose, points_xy):
    """Apply a planar pose (x, y, yaw) to points (N, 2)."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    out = p @ np.array([[c, s], [-s, c]])
    out[:, 0] += x
    out[:, 1] += y
    return out


def box_segments(center, size, yaw):
    """(4, 2, 2) wall segments of an upright box (centre, size (sx, sy), yaw)."""
    hx, hy = size[0] / 2, size[1] / 2
    corners = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    c, s = math.cos(yaw), math.sin(yaw)
    corners = corners @ np.array([[c, s], [-s, c]]) + np.asarray(center, dtype=float)
    return np.stack([corners, np.roll(corners, -1, axis=0)], axis=1)


class RayCaster2D:
    """Ray casting against a set of 2D segments (upright walls), vectorised over beams."""

    def __init__(self, segments):
        seg = np.asarray(segments, dtype=float).reshape(-1, 2, 2)
        self.a = seg[:, 0, :]
        self.d = seg[:, 1, :] - seg[:, 0, :]

    @classmethod
    def from_boxes(cls, boxes):
        """``boxes``: iterable of (center (2,), size (2,), yaw)."""
        segs = [box_segments(c, s, y) for c, s, y in boxes]
        return cls(np.concatenate(segs) if segs else np.zeros((0, 2, 2)))

    def cast(self, origin_xy, directions_xy, max_range):
        """Distance along each unit direction (N, 2) from ``origin_xy`` to the first segment;
        +inf where nothing is hit within ``max_range``."""
        o = np.asarray(origin_xy, dtype=float)
        r = np.asarray(directions_xy, dtype=float)
        out = np.full(len(r), np.inf)
        if len(self.a) == 0:
            return out
        # o + t r = a + u d  ->  solve for t, u per beam and segment
        denom = r[:, None, 0] * self.d[None, :, 1] - r[:, None, 1] * self.d[None, :, 0]
        ao = self.a[None, :, :] - o[None, None, :]
        with np.errstate(divide='ignore', invalid='ignore'):
            t = (ao[..., 0] * self.d[None, :, 1] - ao[..., 1] * self.d[None, :, 0]) / denom
            u = (ao[..., 0] * r[:, None, 1] - ao[..., 1] * r[:, None, 0]) / denom
        hit = (np.abs(denom) > 1e-12) & (t > 1e-9) & (u >= 0.0) & (u <= 1.0)
        t = np.where(hit, t, np.inf)
        best = t.min(axis=1)
        out = np.where(best <= max_range, best, np.inf)
        return out


def simulate_scan(caster, base_pose, laser_transform, angle_min, angle_increment, count,
                  range_max, noise_std=0.0, rng=None):
    """Ranges (count,) a laser mounted at ``laser_transform`` (4x4 T_base_laser) would read
    with the robot at ``base_pose`` (x, y, yaw in map); +inf for no return (REP 117)."""
    t_map_laser = planar_transform(*base_pose) @ np.asarray(laser_transform, dtype=float)
    dirs = beam_table(float(angle_min), float(angle_increment), int(count)) @ t_map_laser[:2, :2].T
    ranges = caster.cast(t_map_laser[:2, 3], dirs, range_max)
    if noise_std > 0:
        rng = rng or np.random.default_rng()
        finite = np.isfinite(ranges)
        ranges[finite] += rng.normal(0.0, noise_std, int(finite.sum()))
    return ranges
