"""The recorder's .npz log of one run, as named arrays.

The first fields (ground truth, efforts, commands) are in every log. The sensing fields come from
the arrays experiments/experiment_recorder added later (``est_surface``, ``line_estimate``,
``line_raw``, ``optic``, ``optic_raw``, ``encoder``); they are empty when the run had no such
topic or the log predates them.
"""
import json
from dataclasses import dataclass, field

import numpy as np


def _empty(*shape):
    return field(default_factory=lambda: np.zeros((0, *shape)))


@dataclass
class RunLog:
    t: np.ndarray            # (T,) s, ground-truth pose times
    x: np.ndarray            # (T,) m, map
    y: np.ndarray
    yaw: np.ndarray          # rad
    twist: np.ndarray        # (T, 3) vx, vy, wz in base_footprint
    line_t: np.ndarray       # (L,) s
    line_v: np.ndarray       # (L, 2) m/s, belt velocity in map
    effort_t: np.ndarray     # (E,) s
    effort: np.ndarray       # (E, J) N m
    effort_names: list
    surface_t: np.ndarray    # (S,) s
    on_line: np.ndarray      # (S, 4) bool, per wheel (fl, bl, br, fr)
    command_t: np.ndarray    # (C,) s
    command: np.ndarray      # (C, 3) commanded body twist
    meta: dict
    # --- sensing (estimated surface velocity); empty arrays when not recorded
    est_t: np.ndarray = _empty()               # (N,) s, /base/surface_velocity stamps
    est_on_line: np.ndarray = _empty(4)        # (N, 4) bool, per wheel
    est_line_moving: np.ndarray = _empty(4)    # (N, 4) bool, the estimator's line_moving
    est_stale: np.ndarray = _empty(4)          # (N, 4) bool
    est_velocity: np.ndarray = _empty(4, 2)    # (N, 4, 2) m/s, base_footprint
    line_est_t: np.ndarray = _empty()          # (M,) s, filtered belt velocity
    line_est_v: np.ndarray = _empty(2)         # (M, 2) m/s, map
    line_est_var: np.ndarray = _empty()        # (M,) m^2/s^2, along the line
    line_raw_t: np.ndarray = _empty()          # (R,) s, fused unfiltered measurement
    line_raw_v: np.ndarray = _empty(2)         # (R, 2) m/s, map
    line_raw_var: np.ndarray = _empty()        # (R,) m^2/s^2
    optic_t: np.ndarray = _empty()             # (F,) s, px4flow_node twist stamps
    optic_index: np.ndarray = _empty()         # (F,) int, index into meta['optic_sensors']
    optic_v: np.ndarray = _empty(2)            # (F, 2) m/s, ground relative to the sensor,
    optic_var: np.ndarray = _empty(2)          # (F, 2) sensor frame; variances x, y
    optic_raw_t: np.ndarray = _empty()         # (G,) s, host receive stamps of opt_flow
    optic_raw_index: np.ndarray = _empty()     # (G,) int
    optic_device_t: np.ndarray = _empty()      # (G,) s, the sensor's own clock (time_usec)
    optic_quality: np.ndarray = _empty()       # (G,) 0..255
    encoder_t: np.ndarray = _empty()           # (K,) s
    encoder_speed: np.ndarray = _empty()       # (K,) m/s, treadmill encoder
    path: str = ''                             # the .npz it was loaded from ('' if built)

    @property
    def xy(self):
        return np.stack([self.x, self.y], axis=1)

    @property
    def line_speed(self):
        return np.hypot(self.line_v[:, 0], self.line_v[:, 1])

    @property
    def optic_sensors(self):
        return list(self.meta.get('optic_sensors', []))

    @classmethod
    def load(cls, path):
        d = np.load(path, allow_pickle=False)
        meta = json.loads(str(d['meta']))
        odom, line, effort, surface, cmd = (d[k] for k in ('odom', 'line', 'effort', 'surface',
                                                            'command'))
        extra = {}
        if 'est_surface' in d.files:
            e = d['est_surface']
            extra.update(est_t=e[:, 0], est_on_line=e[:, 1:5] > 0.5,
                         est_line_moving=e[:, 5:9] > 0.5, est_stale=e[:, 9:13] > 0.5,
                         est_velocity=e[:, 13:21].reshape(-1, 4, 2))
        for key, prefix in (('line_estimate', 'line_est'), ('line_raw', 'line_raw')):
            if key in d.files:
                a = d[key]
                extra.update({f'{prefix}_t': a[:, 0], f'{prefix}_v': a[:, 1:3],
                              f'{prefix}_var': a[:, 3]})
        if 'optic' in d.files:
            a = d['optic']
            extra.update(optic_t=a[:, 0], optic_index=a[:, 1].astype(int), optic_v=a[:, 2:4],
                         optic_var=a[:, 4:6])
        if 'optic_raw' in d.files:
            a = d['optic_raw']
            extra.update(optic_raw_t=a[:, 0], optic_raw_index=a[:, 1].astype(int),
                         optic_device_t=a[:, 2], optic_quality=a[:, 3])
        if 'encoder' in d.files:
            a = d['encoder']
            extra.update(encoder_t=a[:, 0], encoder_speed=a[:, 1])
        return cls(t=odom[:, 0], x=odom[:, 1], y=odom[:, 2], yaw=odom[:, 3], twist=odom[:, 4:7],
                   line_t=line[:, 0], line_v=line[:, 1:3], effort_t=effort[:, 0],
                   effort=effort[:, 1:], effort_names=meta.get('effort_names', []),
                   surface_t=surface[:, 0], on_line=surface[:, 1:5] > 0.5,
                   command_t=cmd[:, 0], command=cmd[:, 1:4], meta=meta, path=str(path),
                   **extra)

    def window(self, t_start, t_end=np.inf):
        """Boolean mask of pose samples in [t_start, t_end]."""
        return (self.t >= t_start) & (self.t <= t_end)

    def peak_torques(self, t_start, t_end=np.inf):
        """(peak over all wheel motors, peak steering, peak drive) |torque| in N m."""
        m = (self.effort_t >= t_start) & (self.effort_t <= t_end)
        if not m.any():
            return float('nan'), float('nan'), float('nan')
        e = np.abs(self.effort[m])
        steer = [k for k, n in enumerate(self.effort_names) if 'rotation' in n]
        drive = [k for k, n in enumerate(self.effort_names) if 'wheel' in n]
        return (float(e.max()), float(e[:, steer].max()) if steer else float('nan'),
                float(e[:, drive].max()) if drive else float('nan'))
