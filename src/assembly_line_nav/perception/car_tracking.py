"""Tracks of the cars riding the line: association, a constant-velocity Kalman filter per car
(filterpy), the size estimate, birth and death. Time is passed in; pure numpy.

State of a track (map frame): ``[x, y, yaw, vx, vy, wz]``. The process noise is white
acceleration, larger along the line (the line starts and stops) than across it and in yaw;
each update also takes the line's direction as a prior: a pseudo-measurement "velocity across
the line is 0" (``across_velocity_std_mps``). Measurements are car_fitting.CarObservations:
centre and yaw with the covariance of what the view fixed.

Association: each observation goes to the nearest predicted track within ``gate_m`` (greedy,
nearest pairs first); an observation near an already updated track is dropped (a car split in
two clusters), any other starts a tentative track, confirmed after ``confirm_hits`` updates.
A track not updated for ``timeout_s`` (``tentative_timeout_s`` while tentative) is deleted.
Size: starts at ``nominal_size_m``; an observed length or width (both of its edges fixed) is
smoothed in with gain ``size_gain``; the points' extent is a lower bound that pushes it up.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from filterpy.kalman import KalmanFilter

from assembly_line_nav.common.se2 import rotation_2d, wrap_angle


@dataclass(frozen=True)
class TrackConfig:
    """Tracker settings (SI units)."""

    gate_m: float = 1.0
    confirm_hits: int = 3
    timeout_s: float = 1.5
    tentative_timeout_s: float = 0.5
    accel_along_std: float = 0.5        # m/s^2, white acceleration along the line
    accel_across_std: float = 0.02      # m/s^2
    yaw_accel_std: float = 0.02         # rad/s^2
    across_velocity_std_mps: float = 0.005
    initial_velocity_std_mps: float = 0.3
    nominal_size_m: tuple = (3.0, 0.8)  # (length, width) before any observation
    size_gain: float = 0.1
    extent_margin_m: float = 0.03       # an extent this much above the size pushes it up
    max_tracks: int = 32
    line_speed_timeout_s: float = 0.3   # an older belt speed is not used


@dataclass
class CarTrack:
    """One car: its filter, size and bookkeeping."""

    track_id: int
    kf: KalmanFilter
    t: float
    size: np.ndarray = field(default_factory=lambda: np.array([3.0, 0.8]))
    hits: int = 1
    last_update: float = 0.0
    confirmed: bool = False

    @property
    def pose(self):
        return self.kf.x[:3, 0].copy()

    @property
    def velocity(self):
        return self.kf.x[3:, 0].copy()


@dataclass(frozen=True)
class CarEstimate:
    """A track's state at a time (map frame), as published."""

    track_id: int
    t: float
    pose: np.ndarray          # (3,) x m, y m, yaw rad
    velocity: np.ndarray      # (3,) vx, vy m/s, wz rad/s
    cov: np.ndarray           # (6, 6) of the state
    size: np.ndarray          # (2,) length, width m
    hits: int
    confirmed: bool


def transition(dt):
    f = np.eye(6)
    f[0, 3] = f[1, 4] = f[2, 5] = dt
    return f


def process_noise(dt, line_yaw, cfg):
    """Q of white acceleration over dt: along / across the line and in yaw."""
    rot = rotation_2d(line_yaw)
    acc = np.zeros((3, 3))
    acc[:2, :2] = rot @ np.diag([cfg.accel_along_std ** 2, cfg.accel_across_std ** 2]) @ rot.T
    acc[2, 2] = cfg.yaw_accel_std ** 2
    g = np.vstack([0.5 * dt * dt * np.eye(3), dt * np.eye(3)])   # (6, 3)
    return g @ acc @ g.T


def scalar_update(kf, h, z, r):
    """A scalar measurement ``h @ x = z`` with variance ``r`` applied to the filter's x and P
    (Joseph form): the line's direction as a prior (velocity across it 0) and the belt's speed
    (a car rides the belt)."""
    ph = kf.P @ h
    gain = ph / (h @ ph + r)
    kf.x[:, 0] += gain * (z - h @ kf.x[:, 0])
    ikh = np.eye(len(h)) - np.outer(gain, h)
    kf.P = ikh @ kf.P @ ikh.T + r * np.outer(gain, gain)


class CarTracker:
    """All tracks of one line (``line_yaw``: its direction of motion in map, rad)."""

    def __init__(self, line_yaw, cfg=None):
        self.cfg = cfg or TrackConfig()
        self.line_yaw = float(line_yaw)
        self.tracks = []
        self.next_id = 1
        self.counters = dict(observations=0, associated=0, born=0, died=0, dropped=0)
        d = np.array([-math.sin(self.line_yaw), math.cos(self.line_yaw)])
        self._h_across = np.zeros((1, 6))
        self._h_across[0, 3:5] = d
        self._h_along = np.zeros((1, 6))
        self._h_along[0, 3:5] = (d[1], -d[0])
        self.line_speed = None      # (t, speed m/s along the line, variance)

    def set_line_speed(self, t, speed, variance):
        """The belt's speed along the line (m/s) at t with its variance: each update then also
        measures the car's velocity along the line with it (the car rides the belt)."""
        self.line_speed = (float(t), float(speed), max(float(variance), 1e-8))

    # -- size used by the fitter ------------------------------------------------------------
    def size_near(self, center):
        """(length, width) of the track nearest ``center`` within the gate, else nominal."""
        best, dist = None, self.cfg.gate_m
        for track in self.tracks:
            d = float(np.hypot(*(track.pose[:2] - center)))
            if d < dist + 0.5 * track.size[0]:
                best, dist = track, d
        return tuple(best.size) if best is not None else tuple(self.cfg.nominal_size_m)

    # -- the cycle --------------------------------------------------------------------------
    def predict(self, t):
        """Move every track to time t (s); a track already newer is left alone."""
        for track in self.tracks:
            dt = t - track.t
            if dt <= 0:
                continue
            track.kf.F = transition(dt)
            track.kf.Q = process_noise(dt, self.line_yaw, self.cfg)
            track.kf.predict()
            track.kf.x[2, 0] = wrap_angle(track.kf.x[2, 0])
            track.t = t

    def update(self, t, observations):
        """One scan's observations at time t: predict, associate, update, birth, death.
        Returns the ids updated."""
        self.predict(t)
        self.counters['observations'] += len(observations)
        pairs = self._associate(observations)
        used_tracks, updated = set(), []
        for k, j in pairs:
            track = self.tracks[j]
            self._correct(track, observations[k], t)
            used_tracks.add(j)
            updated.append(track.track_id)
        taken = {k for k, _ in pairs}
        for k, obs in enumerate(observations):
            if k in taken:
                continue
            if self._near_any(obs.center):
                self.counters['dropped'] += 1
            elif len(self.tracks) < self.cfg.max_tracks:
                updated.append(self._birth(obs, t).track_id)
        self._prune(t)
        return updated

    def _associate(self, observations):
        if not observations or not self.tracks:
            return []
        obs = np.array([o.center for o in observations])
        pred = np.array([tr.pose[:2] for tr in self.tracks])
        dist = np.hypot(*(obs[:, None, :] - pred[None, :, :]).transpose(2, 0, 1))
        pairs, used_o, used_t = [], set(), set()
        for flat in np.argsort(dist, axis=None):
            k, j = np.unravel_index(flat, dist.shape)
            if dist[k, j] > self.cfg.gate_m:
                break
            if k in used_o or j in used_t:
                continue
            pairs.append((int(k), int(j)))
            used_o.add(k)
            used_t.add(j)
        return pairs

    def _near_any(self, center):
        return any(np.hypot(*(tr.pose[:2] - center)) < self.cfg.gate_m + 0.5 * tr.size[0]
                   for tr in self.tracks)

    def _correct(self, track, obs, t):
        kf = track.kf
        z = np.array([[obs.center[0]], [obs.center[1]],
                      [kf.x[2, 0] + wrap_angle(obs.yaw - kf.x[2, 0])]])
        kf.update(z, R=obs.cov, H=np.hstack([np.eye(3), np.zeros((3, 3))]))
        scalar_update(kf, self._h_across[0], 0.0, self.cfg.across_velocity_std_mps ** 2)
        if self.line_speed is not None and t - self.line_speed[0] <= self.cfg.line_speed_timeout_s:
            scalar_update(kf, self._h_along[0], self.line_speed[1], self.line_speed[2])
        kf.x[2, 0] = wrap_angle(kf.x[2, 0])
        self._update_size(track, obs)
        track.hits += 1
        track.last_update = t
        track.confirmed = track.confirmed or track.hits >= self.cfg.confirm_hits
        self.counters['associated'] += 1

    def _update_size(self, track, obs):
        g = self.cfg.size_gain
        for i, observed in enumerate((obs.length_obs, obs.width_obs)):
            if math.isfinite(observed):
                track.size[i] += g * (observed - track.size[i])
            elif obs.extent[i] > track.size[i] + self.cfg.extent_margin_m:
                track.size[i] += g * (obs.extent[i] - track.size[i])

    def _birth(self, obs, t):
        kf = KalmanFilter(dim_x=6, dim_z=3)
        kf.x = np.array([[obs.center[0]], [obs.center[1]], [obs.yaw], [0.0], [0.0], [0.0]])
        p = np.zeros((6, 6))
        p[:3, :3] = obs.cov
        p[3:, 3:] = np.diag([self.cfg.initial_velocity_std_mps ** 2] * 2 + [1e-4])
        kf.P = p
        track = CarTrack(track_id=self.next_id, kf=kf, t=t,
                         size=np.array(self.cfg.nominal_size_m, dtype=float),
                         last_update=t, confirmed=self.cfg.confirm_hits <= 1)
        self.next_id += 1
        self.tracks.append(track)
        self.counters['born'] += 1
        return track

    def _prune(self, t):
        keep = []
        for track in self.tracks:
            limit = self.cfg.timeout_s if track.confirmed else self.cfg.tentative_timeout_s
            if t - track.last_update <= limit:
                keep.append(track)
            else:
                self.counters['died'] += 1
        self.tracks = keep

    def estimates(self, t=None, confirmed_only=True):
        """CarEstimates of the tracks, predicted to ``t`` when given (without changing them)."""
        out = []
        for track in self.tracks:
            if confirmed_only and not track.confirmed:
                continue
            x, p = track.kf.x[:, 0], track.kf.P
            if t is not None and t > track.t:
                f = transition(t - track.t)
                x = f @ x
                p = f @ p @ f.T + process_noise(t - track.t, self.line_yaw, self.cfg)
            out.append(CarEstimate(track.track_id, track.t if t is None else max(t, track.t),
                                   x[:3].copy(), x[3:].copy(), p.copy(), track.size.copy(),
                                   track.hits, track.confirmed))
        return out
