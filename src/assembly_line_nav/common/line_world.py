"""The factory around the robot: the moving line's geometry, its speed profile and the hall.

One YAML file (``config/worlds/*.yaml``) describes the hall; the simulator builds it, the
surface velocity estimator asks which wheels stand on the line, and the scan matcher rejects laser
points over it. Coordinates are in the ``map`` frame, SI units.
"""
import math
from dataclasses import dataclass, field

import numpy as np
import yaml


class WorldConfigError(ValueError):
    """The world or speed-profile configuration is malformed; the message says what to fix."""


@dataclass(frozen=True)
class LineGeometry:
    """A rectangular moving line whose surface moves along its length (its local +x)."""

    center: np.ndarray     # (2,) m
    length: float          # m
    width: float           # m
    yaw: float             # rad, direction of motion in map

    @property
    def direction(self):
        """Unit vector of the surface's motion in map."""
        return np.array([math.cos(self.yaw), math.sin(self.yaw)])

    @property
    def normal(self):
        """Unit vector across the line (left of the direction of motion)."""
        return np.array([-math.sin(self.yaw), math.cos(self.yaw)])

    def to_local(self, points_xy):
        """Map points (N, 2) into line coordinates: along the motion, across it."""
        d = np.asarray(points_xy, dtype=float) - self.center
        return np.stack([d @ self.direction, d @ self.normal], axis=-1)

    def contains(self, points_xy, margin=0.0):
        """Boolean mask of points (N, 2) over the line; ``margin`` > 0 grows it."""
        local = self.to_local(np.atleast_2d(points_xy))
        return ((np.abs(local[:, 0]) <= self.length / 2 + margin)
                & (np.abs(local[:, 1]) <= self.width / 2 + margin))

    def polygon(self):
        """(4, 2) corners of the line in map, CCW."""
        hl, hw = self.length / 2, self.width / 2
        corners = np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])
        return self.center + corners[:, :1] * self.direction + corners[:, 1:] * self.normal

    def surface_velocity(self, points_xy, speed):
        """(N, 2) absolute floor velocity in map at each point: ``speed`` on the line, else 0."""
        on = self.contains(points_xy)
        return np.where(on[:, None], speed * self.direction, 0.0)


@dataclass(frozen=True)
class SpeedProfile:
    """The line's speed over time: on/off switches with linear ramps and a slow variation.

    ``schedule`` is a list of ``(t_s, on)`` switch times in ascending order; before the first
    the line is off. While on, the speed is
    ``on_speed * (1 + variation * sin(2 pi t / period + phase))``.
    """

    on_speed: float
    ramp_time: float = 1.0
    schedule: tuple = ((0.0, True),)
    variation: float = 0.0
    variation_period: float = 30.0
    variation_phase: float = 0.0

    def __post_init__(self):
        if not 0.0 <= self.variation <= 0.1:
            raise WorldConfigError(f'line variation must be within 0..0.1, got {self.variation}')
        if self.ramp_time < 0:
            raise WorldConfigError(f'ramp_time must be >= 0, got {self.ramp_time}')
        times = [t for t, _ in self.schedule]
        if times != sorted(times):
            raise WorldConfigError(f'schedule times must ascend: {times}')
        if self.variation_period <= 0:
            raise WorldConfigError('variation_period must be > 0')

    def _level(self, t):
        """Nominal on-fraction in [0, 1] at time t, ramps included."""
        level = 0.0
        last_switch, last_level = -math.inf, 0.0
        for ts, on in self.schedule:
            if t < ts:
                break
            last_switch, last_level = ts, level
            level = 1.0 if on else 0.0
        if self.ramp_time > 0 and t - last_switch < self.ramp_time:
            frac = (t - last_switch) / self.ramp_time
            return last_level + (level - last_level) * frac
        return level

    def speed(self, t):
        """Line speed (m/s, >= 0) at time t (s)."""
        wobble = 1.0 + self.variation * math.sin(
            2 * math.pi * t / self.variation_period + self.variation_phase)
        return self.on_speed * self._level(t) * wobble

    def is_on(self, t):
        """True while the schedule has the line on (ramps count as on)."""
        state = False
        for ts, on in self.schedule:
            if t < ts:
                break
            state = on
        return state

    @classmethod
    def from_dict(cls, cfg, rng=None):
        try:
            switches = cfg.get('schedule', [[0.0, 'on']])
            schedule = tuple((float(t), _parse_on(s)) for t, s in switches)
            phase = float(rng.uniform(0, 2 * math.pi)) if rng is not None else 0.0
            return cls(on_speed=float(cfg['on_speed']),
                       ramp_time=float(cfg.get('ramp_time', 1.0)),
                       schedule=schedule,
                       variation=float(cfg.get('variation', 0.0)),
                       variation_period=float(cfg.get('variation_period', 30.0)),
                       variation_phase=phase)
        except (KeyError, TypeError, ValueError) as exc:
            raise WorldConfigError(f'line_speed: {exc!r}; expected on_speed, ramp_time, '
                                   'schedule [[t, on|off], ...], variation') from None


def _parse_on(value):
    if isinstance(value, bool):
        return value
    if str(value).lower() in ('on', 'true', '1'):
        return True
    if str(value).lower() in ('off', 'false', '0'):
        return False
    raise ValueError(f'line state must be on or off, got {value!r}')


@dataclass(frozen=True)
class Box2D:
    """An upright box obstacle: centre, size and yaw in map."""

    center: np.ndarray
    size: np.ndarray
    yaw: float
    height: float = 1.0


@dataclass(frozen=True)
class World:
    """The hall: the line, walls and fixed obstacles, and cars riding on the line."""

    line: LineGeometry
    walls: tuple = ()
    obstacles: tuple = ()
    cars: tuple = field(default_factory=tuple)   # (x_along, length, width, height)
    frame_id: str = 'map'

    @classmethod
    def from_dict(cls, cfg):
        try:
            ln = cfg['line']
            line = LineGeometry(center=np.array(ln['center'], dtype=float).reshape(2),
                                length=float(ln['length']), width=float(ln['width']),
                                yaw=math.radians(float(ln.get('yaw_deg', 0.0))))
            if line.length <= 0 or line.width <= 0:
                raise ValueError('line length and width must be > 0')

            def boxes(key):
                out = []
                for b in cfg.get(key, []) or []:
                    cx, cy, sx, sy, yaw = (float(v) for v in b)
                    out.append(Box2D(np.array([cx, cy]), np.array([sx, sy]), math.radians(yaw)))
                return tuple(out)

            cars = tuple(tuple(float(v) for v in c) for c in cfg.get('cars', []) or [])
            for c in cars:
                if len(c) != 4:
                    raise ValueError(f'a car is [x_along, length, width, height], got {c}')
            return cls(line=line, walls=boxes('walls'), obstacles=boxes('obstacles'),
                       cars=cars, frame_id=str(cfg.get('frame_id', 'map')))
        except (KeyError, TypeError, ValueError) as exc:
            raise WorldConfigError(f'world config: {exc}') from None

    @classmethod
    def load(cls, path):
        with open(path, encoding='utf-8') as f:
            return cls.from_dict(yaml.safe_load(f))
