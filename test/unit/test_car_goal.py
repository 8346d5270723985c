"""The car-relative goal (control.car_goal) on a kinematic robot beside a car that moves,
stops and starts again."""
import math

import numpy as np
import pytest

from assembly_line_nav.control.car_goal import (
    CarGoal,
    CarGoalFollower,
    CarState,
    compose,
    relative_pose,
    select_car,
    velocity_slope,
)
from assembly_line_nav.control.path_following import FollowerConfig, PathError


def car_speed(t):
    if t < 12.0:
        return 0.15
    if t < 13.0:
        return 0.15 * (13.0 - t)
    if t < 17.0:
        return 0.0
    return 0.15 * min(1.0, t - 17.0)


def simulate(goal, t_end=30.0, dt=0.02, start=(0.0, 3.75, 0.0)):
    follower = CarGoalFollower(goal, FollowerConfig(), start_time=1.0)
    robot = np.array(start, dtype=float)
    car_x = -4.0
    rows = []
    for k in range(int(t_end / dt)):
        t = k * dt
        v = car_speed(t)
        follower.set_cars([CarState(7, t, (car_x, 0.0, 0.0), (v, 0.0, 0.0))], robot[:2])
        twist = follower.update(t, robot)
        if twist is not None:
            c, s = math.cos(robot[2]), math.sin(robot[2])
            robot += dt * np.array([c * twist[0] - s * twist[1], s * twist[0] + c * twist[1],
                                    twist[2]])
        rows.append((t, *relative_pose((car_x, 0.0, 0.0), robot)))
        car_x += v * dt
    return np.array(rows), follower


def test_approach_then_ride_with_stops():
    goal = CarGoal('nearest', 1.1, 0.8, 0.0)
    rows, follower = simulate(goal)
    assert follower.car_id == 7
    err = np.hypot(rows[:, 1] - goal.x, rows[:, 2] - goal.y)
    reached = np.flatnonzero(err < 0.01)
    assert len(reached) and rows[reached[0], 0] < 25.0
    riding = rows[:, 0] > rows[reached[0], 0] + 1.0
    assert err[riding].max() < 0.005            # kinematic: the feed-forward holds it
    assert np.degrees(np.abs(rows[riding, 3])).max() < 0.1


def test_car_lost_stops_the_twists():
    follower = CarGoalFollower(CarGoal('3', 0.0, 1.0, 0.0), FollowerConfig(), car_timeout_s=0.5)
    follower.set_cars([CarState(3, 0.0, (0.0, 0.0, 0.0), (0.1, 0.0, 0.0))], (0.0, 2.0))
    assert follower.update(0.1, np.array([0.0, 2.0, 0.0])) is not None
    assert follower.update(0.7, np.array([0.0, 2.0, 0.0])) is None


def test_select_by_id_nearest_and_locked():
    cars = [CarState(1, 0.0, (-5.0, 0.0, 0.0), (0, 0, 0)),
            CarState(2, 0.0, (2.0, 0.0, 0.0), (0, 0, 0))]
    assert select_car(cars, CarGoal('nearest', 0, 0, 0), (1.0, 2.0)).car_id == 2
    assert select_car(cars, CarGoal('1', 0, 0, 0), (1.0, 2.0)).car_id == 1
    assert select_car(cars, CarGoal('nearest', 0, 0, 0), (1.0, 2.0), locked_id=1).car_id == 1
    assert select_car(cars, CarGoal('9', 0, 0, 0), (1.0, 2.0)) is None


def test_compose_inverts_relative_pose():
    car = (1.0, -2.0, 0.7)
    robot = np.array([2.5, 0.3, -0.4])
    assert np.allclose(compose(car, relative_pose(car, robot)), robot)


def test_bad_goals_refused():
    with pytest.raises(PathError):
        CarGoal('first', 0.0, 0.0, 0.0)
    with pytest.raises(PathError):
        CarGoal('nearest', math.nan, 0.0, 0.0)


def test_integral_removes_the_lag_of_a_slow_base():
    """A base that makes only 95 % of its command: the P loop alone lags, the integral not."""
    def lag(k_integral):
        follower = CarGoalFollower(CarGoal('1', 1.1, 0.8, 0.0), FollowerConfig(),
                                   k_integral=k_integral)
        robot, car_x = np.array([-2.9, 0.8, 0.0]), -4.0
        for k in range(1500):
            t = k * 0.02
            follower.set_cars([CarState(1, t, (car_x, 0.0, 0.0), (0.2, 0.0, 0.0))], robot[:2])
            vx, vy, wz = follower.update(t, robot)
            robot += 0.02 * 0.95 * np.array([vx, vy, wz])
            car_x += 0.2 * 0.02
        return abs(relative_pose((car_x, 0.0, 0.0), robot)[0] - 1.1)
    assert lag(0.0) > 0.005
    assert lag(0.5) < 0.001


def ride_with_lags(lead_s, max_accel, delay_steps=2, dt=0.02):
    """Max relative error (m) riding a car that stops and starts (1 s ramps, 0.15 m/s) on a
    base whose twist acts ``delay_steps`` cycles after its pose, the tracker's car state one
    scan (2 cycles) old, as in simulation."""
    follower = CarGoalFollower(CarGoal('1', 1.1, 0.8, 0.0), FollowerConfig(), lead_s=lead_s,
                               max_accel=max_accel)
    robot, pending, worst = np.array([-2.9, 0.8, 0.0]), [], 0.0
    car_x = {0: -4.0}
    for k in range(int(24.0 / dt)):
        t = k * dt
        car_x[k + 1] = car_x[k] + car_speed(t) * dt
        if k % 2 == 0 and k >= 2:    # a scan stamped a cycle ago, fitted and delivered now
            follower.set_cars([CarState(1, t - dt, (car_x[k - 1], 0.0, 0.0),
                                        (car_speed(t - dt), 0.0, 0.0))], robot[:2])
        if k >= 2:
            pending.append(follower.update(t, robot.copy()))
        if len(pending) > delay_steps:
            robot += dt * np.array(pending.pop(0))
        if t > 8.0:
            worst = max(worst, abs(relative_pose((car_x[k + 1], 0.0, 0.0), robot)[0] - 1.1))
    return worst


def test_the_cars_acceleration_carried_over_the_lags():
    """The car's velocity when the twist acts (its acceleration over the tracker's age and
    the base's lag): the ramps' lag error shrinks to a fraction."""
    plain = ride_with_lags(0.0, 0.0)
    carried = ride_with_lags(0.04, 1.0)
    assert plain > 0.004
    assert carried < 0.35 * plain


def test_velocity_slope_bounded():
    samples = [(0.02 * k, 0.1 + 0.2 * 0.02 * k, -0.05 * 0.02 * k) for k in range(10)]
    assert np.allclose(velocity_slope(samples, 1.0), [0.2, -0.05])
    assert np.allclose(np.hypot(*velocity_slope(samples, 0.1)), 0.1)
    assert np.allclose(velocity_slope(samples[:2], 1.0), [0.0, 0.0])
