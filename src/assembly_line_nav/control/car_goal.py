"""A goal relative to a tracked car: approach it, then ride along with the car.

The goal is an offset (x, y, yaw) in the car's frame (its centre, +x its heading). When the
goal is first active (a pose at or after the start time and the car tracked), the follower
plans a straight path *in the car's frame* from the robot's pose relative to the car to the
offset, and follows it with control.path_following.PathFollower on the robot's pose relative
to the car, the car's pose predicted to the pose's time with its velocity and acceleration. The
follower's twist is relative to the car's frame; the car frame's own motion at the robot (its
velocity plus its yaw rate times the lever arm) is fed forward, so the robot crosses static
floor and the line towards where the goal is now, then holds the offset while the car moves,
stops and starts again (the follower's goal hold is a P loop in the car's frame, with an
integral term within ``integral_zone_m`` of the goal for what the base does not achieve of its
command).

The feed-forward is the car's velocity *when the twist takes effect*: the tracker's velocity is
that of its newest scan (tens of ms before the pose) and the base needs ``lead_s`` to follow a
new twist (the control cycle and the drives), so while the line ramps up or down the car's
velocity is carried forward with its acceleration by (pose time - car time + ``lead_s``). The
acceleration is the slope of a least-squares line through the tracker's velocities of the last
``accel_window_s`` (nothing assumed about the line's ramp), bounded by ``max_accel``; without
that, the P loop alone takes the lag, a centimetre or two at each start and stop.

Which car: an id, or ``nearest`` (the car nearest the robot when the goal becomes active, then
kept by its id). A car not seen for ``car_timeout_s`` ends the goal's twists (None: the node
then commands a standstill). Time is passed in; pure numpy.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from assembly_line_nav.common.se2 import wrap_angle
from assembly_line_nav.control.path_following import Path, PathError, PathFollower

NEAREST = 'nearest'


@dataclass(frozen=True)
class CarGoal:
    """Which car and where relative to it (m, m, rad in the car's frame)."""

    car: str                  # a track id as text, or NEAREST
    x: float
    y: float
    yaw: float

    def __post_init__(self):
        if self.car != NEAREST and not str(self.car).isdigit():
            raise PathError(f'a car goal names a car id or {NEAREST!r}, got {self.car!r}')
        if not all(math.isfinite(v) for v in (self.x, self.y, self.yaw)):
            raise PathError('a car goal offset must be finite')


@dataclass(frozen=True)
class CarState:
    """A tracked car at time ``t`` (map frame)."""

    car_id: int
    t: float
    pose: tuple               # x m, y m, yaw rad
    velocity: tuple           # vx m/s, vy m/s, wz rad/s

    def predicted(self, t):
        """The car's pose at time t with its velocity (constant over the gap)."""
        dt = t - self.t
        x, y, yaw = self.pose
        vx, vy, wz = self.velocity
        return np.array([x + vx * dt, y + vy * dt, wrap_angle(yaw + wz * dt)])


def relative_pose(car, robot):
    """The robot's pose (x, y, yaw) in the frame of the car's pose."""
    c, s = math.cos(car[2]), math.sin(car[2])
    dx, dy = robot[0] - car[0], robot[1] - car[1]
    return np.array([c * dx + s * dy, -s * dx + c * dy, wrap_angle(robot[2] - car[2])])


def compose(car, offset):
    """The map pose of ``offset`` (x, y, yaw) given in the frame of ``car``."""
    c, s = math.cos(car[2]), math.sin(car[2])
    return np.array([car[0] + c * offset[0] - s * offset[1],
                     car[1] + s * offset[0] + c * offset[1], wrap_angle(car[2] + offset[2])])


def frame_velocity_at(car_pose, car_velocity, point):
    """Velocity (2,) in map of the car's frame at ``point`` (2,): v + wz x (point - centre)."""
    vx, vy, wz = car_velocity
    rx, ry = point[0] - car_pose[0], point[1] - car_pose[1]
    return np.array([vx - wz * ry, vy + wz * rx])


def velocity_slope(samples, max_accel):
    """(ax, ay) m/s^2: the least-squares slope of the velocities ``samples`` [(t, vx, vy)]
    over their times, its norm bounded by ``max_accel``; zero for fewer than 3 samples."""
    if len(samples) < 3:
        return np.zeros(2)
    a = np.asarray(samples, dtype=float)
    dt = a[:, 0] - a[:, 0].mean()
    den = float(dt @ dt)
    if den <= 0:
        return np.zeros(2)
    slope = dt @ (a[:, 1:3] - a[:, 1:3].mean(axis=0)) / den
    norm = float(np.hypot(*slope))
    return slope * (max_accel / norm) if norm > max_accel else slope


def select_car(cars, goal, robot_xy, locked_id=None):
    """The CarState the goal refers to among ``cars`` (CarStates), or None: the locked id when
    there is one, else the goal's id, else (``nearest``) the car nearest ``robot_xy``."""
    if not cars:
        return None
    wanted = locked_id if locked_id is not None else (
        None if goal.car == NEAREST else int(goal.car))
    if wanted is not None:
        return next((c for c in cars if c.car_id == wanted), None)
    return min(cars, key=lambda c: math.hypot(c.pose[0] - robot_xy[0], c.pose[1] - robot_xy[1]))


class CarGoalFollower:
    """Approach a car goal and ride along (see the module docstring)."""

    def __init__(self, goal, config, start_time=0.0, car_timeout_s=1.0, k_integral=0.0,
                 integral_zone_m=0.05, integral_max_mps=0.05, lead_s=0.0, accel_window_s=0.2,
                 max_accel=1.0):
        self.lead_s = float(lead_s)                    # s
        self.accel_window_s = float(accel_window_s)    # s
        self.max_accel = float(max_accel)              # m/s^2
        self.velocities = deque()                      # (t, vx, vy) of the car, newest last
        self.k_integral = float(k_integral)            # 1/s^2
        self.integral_zone_m = float(integral_zone_m)
        self.integral_max_mps = float(integral_max_mps)
        self.integral = np.zeros(2)                    # m/s, in the car's frame
        self.last_t = None
        self.goal = goal
        self.config = config
        self.start_time = float(start_time)
        self.car_timeout_s = float(car_timeout_s)
        self.car_id = None
        self.car = None           # the newest CarState of the goal's car
        self.follower = None
        self.path = None          # the approach in the car's frame
        self.last = None

    def set_cars(self, cars, robot_xy):
        """The tracker's newest cars (CarStates); keeps the goal's car."""
        car = select_car(cars, self.goal, robot_xy, self.car_id)
        if car is None:
            return
        if self.car is not None and car.car_id != self.car.car_id:
            self.velocities.clear()
        if not self.velocities or car.t > self.velocities[-1][0]:
            self.velocities.append((car.t, car.velocity[0], car.velocity[1]))
        while self.velocities[0][0] < car.t - self.accel_window_s:
            self.velocities.popleft()
        self.car = car
        if self.follower is not None:
            self.car_id = car.car_id

    def car_acceleration(self):
        """(ax, ay) m/s^2 in map: the slope of the car's tracked velocity (module docstring)."""
        return velocity_slope(self.velocities, self.max_accel)

    def update(self, t, pose):
        """Body twist (vx, vy, wz) for the robot's pose at t, or None (no car yet, the car
        lost for ``car_timeout_s``, or before the start time)."""
        if self.car is None or t - self.car.t > self.car_timeout_s or t < self.start_time:
            return None
        car_pose, car_velocity = self._car_motion(t)
        rel = relative_pose(car_pose, pose)
        if self.follower is None:
            self.car_id = self.car.car_id
            self.path = Path([rel, [self.goal.x, self.goal.y, self.goal.yaw]])
            self.follower = PathFollower(self.path, self.config, t)
        out = self.follower.update(t, rel)
        self.last = out
        ff = frame_velocity_at(car_pose, car_velocity, pose[:2])
        c, s = math.cos(pose[2]), math.sin(pose[2])
        ix, iy = self._integrate(t, rel)
        cr, sr = math.cos(rel[2]), math.sin(rel[2])
        vx, vy, wz = out.twist
        return (vx + c * ff[0] + s * ff[1] + cr * ix + sr * iy,
                vy - s * ff[0] + c * ff[1] - sr * ix + cr * iy, wz + car_velocity[2])

    def _car_motion(self, t):
        """(the car's pose at t, its velocity when the twist computed at t acts, t + lead_s):
        its acceleration carried over at most ``accel_window_s`` past its newest state."""
        accel = self.car_acceleration()
        gap = t - self.car.t
        bounded = min(max(gap, -self.accel_window_s), self.accel_window_s)
        pose = self.car.predicted(t)
        pose[:2] += 0.5 * accel * bounded * bounded
        ahead = bounded + self.lead_s
        vx, vy, wz = self.car.velocity
        return pose, (vx + accel[0] * ahead, vy + accel[1] * ahead, wz)

    def _integrate(self, t, rel):
        """The integral term (car frame, m/s) of the relative position error near the goal:
        what the P loop leaves while riding (the base's own speed error, latency)."""
        dt = 0.0 if self.last_t is None else min(max(t - self.last_t, 0.0), 0.1)
        self.last_t = t
        err = np.array([self.goal.x - rel[0], self.goal.y - rel[1]])
        if self.k_integral > 0 and float(np.hypot(*err)) < self.integral_zone_m:
            self.integral += self.k_integral * err * dt
            norm = float(np.hypot(*self.integral))
            if norm > self.integral_max_mps:
                self.integral *= self.integral_max_mps / norm
        return float(self.integral[0]), float(self.integral[1])

    def goal_in_map(self, t):
        """The goal's pose in map at t (the car predicted), or None."""
        if self.car is None:
            return None
        return compose(self._car_motion(t)[0], (self.goal.x, self.goal.y, self.goal.yaw))
