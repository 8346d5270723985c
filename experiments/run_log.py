"""The recorder's .npz log of one run, as named arrays."""
import json
from dataclasses import dataclass

import numpy as np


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

    @property
    def xy(self):
        return np.stack([self.x, self.y], axis=1)

    @property
    def line_speed(self):
        return np.hypot(self.line_v[:, 0], self.line_v[:, 1])

    @classmethod
    def load(cls, path):
        d = np.load(path, allow_pickle=False)
        meta = json.loads(str(d['meta']))
        odom, line, effort, surface, cmd = (d[k] for k in ('odom', 'line', 'effort', 'surface',
                                                            'command'))
        return cls(t=odom[:, 0], x=odom[:, 1], y=odom[:, 2], yaw=odom[:, 3], twist=odom[:, 4:7],
                   line_t=line[:, 0], line_v=line[:, 1:3], effort_t=effort[:, 0],
                   effort=effort[:, 1:], effort_names=meta.get('effort_names', []),
                   surface_t=surface[:, 0], on_line=surface[:, 1:5] > 0.5,
                   command_t=cmd[:, 0], command=cmd[:, 1:4], meta=meta)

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
