"""Path follower core: geometry of the polyline, convergence onto a path, holding a goal."""
import math

import numpy as np
import pytest

from assembly_line_nav.control.path_following import FollowerConfig, Path, PathError, PathFollower


def integrate(follower, pose, t_end, dt=0.02, disturbance=(0.0, 0.0)):
    """Ideal holonomic base: the commanded body twist happens, plus a map-frame drift."""
    x, y, yaw = pose
    t = 0.0
    trace = []
    while t < t_end:
        out = follower.update(t, (x, y, yaw))
        vx, vy, wz = out.twist
        c, s = math.cos(yaw), math.sin(yaw)
        x += (c * vx - s * vy + disturbance[0]) * dt
        y += (s * vx + c * vy + disturbance[1]) * dt
        yaw += wz * dt
        t += dt
        trace.append((t, x, y, yaw, out))
    return trace


def test_path_geometry():
    path = Path([[0, 0, 0], [2, 0, 0], [2, 1, math.pi / 2]])
    assert path.length == pytest.approx(3.0)
    np.testing.assert_allclose(path.point_at(2.5), [2.0, 0.5])
    np.testing.assert_allclose(path.tangent_at(0.5), [1.0, 0.0])
    assert path.yaw_at(2.5)[0] == pytest.approx(math.pi / 4)
    np.testing.assert_allclose(path.distance([[1.0, 0.3], [2.4, 0.5], [-1.0, 0.0]]),
                               [0.3, 0.4, 1.0])
    s, p = path.project([1.0, -0.2])
    assert s == pytest.approx(1.0)
    np.testing.assert_allclose(p, [1.0, 0.0])


def test_yaw_interpolates_the_short_way():
    path = Path([[0, 0, math.radians(170)], [1, 0, math.radians(-170)]])
    assert math.degrees(path.yaw_at(0.5)[0]) == pytest.approx(180.0, abs=1e-6) or \
        math.degrees(path.yaw_at(0.5)[0]) == pytest.approx(-180.0, abs=1e-6)


def test_bad_paths_and_gains_are_refused():
    with pytest.raises(PathError):
        Path([[0, 0]])
    with pytest.raises(PathError):
        Path([[0, 0, float('nan')]])
    with pytest.raises(PathError):
        FollowerConfig.from_dict({'k_positon': 1.0})
    with pytest.raises(PathError):
        FollowerConfig.from_dict({'speed': -0.1})
    with pytest.raises(PathError):
        PathFollower(Path([[0, 0, 0]])).update(0.0, (float('nan'), 0, 0))


def test_converges_onto_the_path_from_an_offset_start():
    path = Path([[0, 0, math.pi / 2], [0, 6, math.pi / 2]])
    follower = PathFollower(path, FollowerConfig(speed=0.3), start_time=0.0)
    trace = integrate(follower, (0.25, 0.0, math.pi / 2 + 0.2), 30.0)
    xy = np.array([[x, y] for _, x, y, _, _ in trace])
    dev = path.distance(xy)
    assert dev[0] > 0.2
    # Exponential decay of the cross-track error at k_position = 1.5 1/s: below 1 mm in 5 s.
    t = np.array([tr[0] for tr in trace])
    assert np.all(dev[t > 5.0] < 1e-3)
    assert abs(trace[-1][1]) < 1e-3 and trace[-1][2] == pytest.approx(6.0, abs=1e-3)
    assert trace[-1][3] == pytest.approx(math.pi / 2, abs=1e-3)
    assert trace[-1][4].goal_reached


def test_cruises_at_the_configured_speed():
    path = Path([[0, 0, 0], [10, 0, 0]])
    follower = PathFollower(path, FollowerConfig(speed=0.4, max_accel=0.5))
    trace = integrate(follower, (0.0, 0.0, 0.0), 6.0)
    x = np.array([tr[1] for tr in trace])
    t = np.array([tr[0] for tr in trace])
    mid = (t > 2.0) & (t < 6.0)
    speed = np.diff(x[mid]) / 0.02
    np.testing.assert_allclose(speed, 0.4, atol=1e-6)


def test_holds_a_goal_against_a_steady_drift():
    """A one-waypoint path is a P hold: a drift d gives a bounded offset d / k_position."""
    k = 2.0
    follower = PathFollower(Path([[1.0, 2.0, 0.3]]), FollowerConfig(k_position=k))
    trace = integrate(follower, (1.0, 2.0, 0.3), 20.0, disturbance=(0.1, 0.0))
    x_err = trace[-1][1] - 1.0
    assert x_err == pytest.approx(0.1 / k, rel=1e-2)   # pushed downstream, held back
    assert abs(trace[-1][2] - 2.0) < 1e-6


def test_waits_for_start_time_and_follows_corners_in_order():
    path = Path([[0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0]])
    follower = PathFollower(path, FollowerConfig(speed=0.5), start_time=2.0)
    trace = integrate(follower, (0.0, 0.0, 0.0), 20.0)
    before = [tr for tr in trace if tr[0] < 2.0]
    assert all(abs(x) < 1e-9 and abs(y) < 1e-9 for _, x, y, _, _ in before)
    # It rounds each corner within the lookahead, in order, never short-cutting the U.
    xy = np.array([[x, y] for _, x, y, _, _ in trace])
    assert np.max(path.distance(xy)) <= follower.config.lookahead
    first_at = [int(np.argmin(np.hypot(*(xy - c).T))) for c in ([2, 0], [2, 2], [0, 2])]
    assert first_at == sorted(first_at)
    assert np.hypot(*(xy[-1] - [0, 2])) < 1e-3
