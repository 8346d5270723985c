"""A SICK S300-like planar laser scanner cast into the MuJoCo scene with ``mj_multiRay``.

Rays leave the scanner's frame (a site named like the URDF link) in that frame's *real*
orientation: the Rob@Work 3 scanners are mounted upside down (roll pi), so a beam at scan angle a
points along ``R_site @ (cos a, sin a, 0)``, which mirrors the sweep in the base frame exactly as
on the robot. Only geom group 0 (walls, obstacles, cars) is hit. Ranges follow REP 117: +Inf for
no return within ``range_max``, -Inf for a return closer than ``range_min``; white range noise.
"""
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from .mjcf_builder import LIDAR_GROUP


@dataclass(frozen=True)
class ScanSpec:
    """Scan geometry (defaults: S300, 541 beams over 270 degrees) and noise, SI units."""

    beams: int = 541
    fov: float = math.radians(270.0)
    range_min: float = 0.05
    range_max: float = 29.0
    range_noise: float = 0.01            # m, standard deviation
    rate: float = 25.0                   # Hz

    @property
    def angle_min(self):
        return -self.fov / 2

    @property
    def angle_increment(self):
        return self.fov / (self.beams - 1)

    def validate(self):
        if self.beams < 2 or not 0 < self.fov <= 2 * math.pi:
            raise ValueError(f'scan needs >= 2 beams and 0 < fov <= 2 pi, got {self}')
        if not 0 <= self.range_min < self.range_max or self.range_noise < 0 or self.rate <= 0:
            raise ValueError(f'scan needs 0 <= range_min < range_max, noise >= 0, rate > 0: {self}')


class LaserScanner:
    """One scanner: ``scan()`` returns ranges (beams,) for the model's current kinematics."""

    def __init__(self, model, data, site_name, spec, rng):
        spec.validate()
        self.model, self.data, self.spec, self.rng = model, data, spec, rng
        self.site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site_name)
        if self.site_id < 0:
            raise ValueError(f'no frame {site_name!r} in the model for a laser scanner')
        self.frame_id = site_name
        angles = spec.angle_min + spec.angle_increment * np.arange(spec.beams)
        self._local_dirs = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], 1)
        self._geomgroup = np.zeros(6, dtype=np.uint8)
        self._geomgroup[LIDAR_GROUP] = 1
        self._geomid = np.zeros(spec.beams, dtype=np.int32)
        self._dist = np.zeros(spec.beams)

    def true_ranges(self):
        """Noise-free distances (m) to the first group-0 geom, NaN where nothing is hit."""
        origin = self.data.site_xpos[self.site_id].copy()
        rot = self.data.site_xmat[self.site_id].reshape(3, 3)
        vec = (self._local_dirs @ rot.T).reshape(-1)
        mujoco.mj_multiRay(self.model, self.data, origin, vec, self._geomgroup, 1, -1,
                           self._geomid, self._dist, None, self.spec.beams, self.spec.range_max)
        out = self._dist.copy()
        out[self._geomid < 0] = np.nan
        return out

    def scan(self):
        """Measured ranges with noise, REP 117 (+Inf no return, -Inf too close)."""
        r = self.true_ranges()
        hit = np.isfinite(r)
        if self.spec.range_noise > 0:
            r[hit] += self.rng.normal(0.0, self.spec.range_noise, int(hit.sum()))
        out = np.full_like(r, np.inf)
        out[hit] = r[hit]
        out[hit & (r > self.spec.range_max)] = np.inf
        out[hit & (r < self.spec.range_min)] = -np.inf
        return out
