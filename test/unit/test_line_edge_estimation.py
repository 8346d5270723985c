"""Belt-edge estimation (sensing/line_edge_estimation) on synthetic crossings."""
import math

import numpy as np
import pytest

from assembly_line_nav.common.line_world import LineGeometry
from assembly_line_nav.sensing.line_edge_estimation import (
    ACCEPTED,
    BELT,
    FAR,
    FLOOR,
    GATED,
    LEFT,
    NOT_FINITE,
    RIGHT,
    SLOW,
    EdgeEstimatorConfig,
    EdgeFilter,
    FlowSample,
    LineEdgeEstimator,
    SwitchDetector,
    line_from_edge_fields,
    line_from_edges,
)

MAP_LINE = LineGeometry(center=np.array([0.0, 0.0]), length=40.0, width=1.5, yaw=0.0)
# sensors at the corners of a planform (made-up numbers, not the robot's), looking down
MOUNTS = {'s_fl': (0.5, 0.3), 's_bl': (-0.5, 0.3), 's_br': (-0.5, -0.3), 's_fr': (0.5, -0.3)}
DOWN = np.diag([1.0, -1.0, -1.0])      # roll 180 deg: x forward, y right, z down


def true_line(left_shift=0.05, right_shift=0.05):
    """The belt: the map's edges moved by these amounts along the normal (+: to the left)."""
    return line_from_edges(MAP_LINE, 0.75 + left_shift, -0.75 + right_shift)


def crossing(estimator, line, speed=0.10, robot_speed=0.3, y0=-1.6, y1=1.6, x=0.0, rng=None,
             flow_sigma=0.03, pose_sigma=0.003, rate=100.0, t0=0.0, line_speed=None):
    """Drive a robot facing +y (yaw 90 deg) from y0 to y1 across ``line``; feed the estimator
    flow at ``rate`` Hz (each frame integrates the ground under the sensor over its period),
    poses at 50 Hz with ``pose_sigma`` noise and the velocity at 25 Hz. Returns the end time."""
    rng = rng or np.random.default_rng(0)
    yaw = math.pi / 2
    duration = (y1 - y0) / robot_speed
    line_speed = speed if line_speed is None else line_speed
    for k in range(int(duration * 50) + 1):
        t = t0 + k / 50.0
        y = y0 + robot_speed * (t - t0)
        noisy = (x + rng.normal(0, pose_sigma), y + rng.normal(0, pose_sigma), yaw)
        estimator.add_pose(t, noisy, np.diag([pose_sigma ** 2] * 2 + [1e-6]))
        if k % 2 == 0:
            estimator.add_velocity(t, (robot_speed, 0.0, 0.0), np.diag([1e-4, 1e-4, 1e-6]))
            estimator.add_line_speed(t, line_speed, 1e-5)
    period = 1.0 / rate
    for k in range(1, int(duration * rate)):
        t = t0 + k * period
        for name, (bx, _by) in MOUNTS.items():
            # robot x axis is map +y: sensor at map (x - by, y + bx)
            ya = y0 + robot_speed * (t - period - t0) + bx      # the frame's ground, map y
            yb = ya + robot_speed * period
            lo, hi = line.center[1] - line.width / 2, line.center[1] + line.width / 2
            share = max(0.0, min(yb, hi) - max(ya, lo)) / (yb - ya)
            ground_map = np.array([speed * share, 0.0])       # floor velocity, map
            rel_map = ground_map - np.array([0.0, robot_speed])
            rel_base = np.array([rel_map[1], -rel_map[0]])        # map -> base (yaw 90)
            reading = DOWN[:2, :2] @ rel_base + rng.normal(0, flow_sigma, 2)
            estimator.add_flow(name, t, reading, np.eye(2) * flow_sigma ** 2)
        if k % 5 == 0:
            estimator.process()
    estimator.process()
    return t0 + duration


def make_estimator(**kw):
    est = LineEdgeEstimator(MAP_LINE, EdgeEstimatorConfig(**kw))
    for name, xy in MOUNTS.items():
        est.set_sensor_mount(name, DOWN, (*xy, 0.18))
    return est


def test_converges_within_1cm_after_one_crossing():
    for seed in range(5):
        est = make_estimator()
        crossing(est, true_line(), rng=np.random.default_rng(seed))
        edges = est.estimate()
        assert abs(edges[LEFT].offset - 0.80) < 0.01, (seed, edges[LEFT])
        assert abs(edges[RIGHT].offset - (-0.70)) < 0.01, (seed, edges[RIGHT])
        assert edges[LEFT].observations >= 2 and edges[RIGHT].observations >= 2
        assert edges[LEFT].sigma < 0.01 and edges[RIGHT].sigma < 0.01
        # the map was 5 cm off: the estimate moved, its sigma is honest
        assert abs(edges[LEFT].offset - 0.80) < 4 * edges[LEFT].sigma + 0.003


def test_a_wider_belt_and_the_line_geometry():
    est = make_estimator()
    line = true_line(left_shift=0.05, right_shift=-0.05)      # both edges out
    crossing(est, line, rng=np.random.default_rng(7))
    got = est.line()
    assert got.width == pytest.approx(1.6, abs=0.015)
    assert got.center[1] == pytest.approx(0.0, abs=0.01)
    assert got.yaw == pytest.approx(0.0, abs=0.02)


def test_without_the_edge_moved_the_estimate_stays_at_the_map():
    est = make_estimator()
    crossing(est, MAP_LINE, rng=np.random.default_rng(3))
    edges = est.estimate()
    assert abs(edges[LEFT].offset - 0.75) < 0.01
    assert abs(edges[RIGHT].offset + 0.75) < 0.01


def test_line_stopped_gives_no_observations():
    est = make_estimator()
    crossing(est, true_line(), speed=0.0, line_speed=0.0, rng=np.random.default_rng(1))
    edges = est.estimate()
    assert edges[LEFT].observations == 0 and edges[RIGHT].observations == 0
    assert edges[LEFT].offset == 0.75 and edges[RIGHT].offset == -0.75
    assert sum(c.switches for c in est.counts.values()) == 0


def test_line_known_at_rest_gates_observations_even_if_the_flow_changed():
    est = make_estimator()
    crossing(est, true_line(), line_speed=0.0, rng=np.random.default_rng(1))
    assert est.estimate()[LEFT].observations == 0
    assert est.unassigned['line_at_rest'] > 0


def test_refuses_nan():
    est = make_estimator()
    assert est.add_flow('s_fl', 1.0, (math.nan, 0.0)) == NOT_FINITE
    assert est.add_flow('s_fl', math.nan, (0.0, 0.0)) == NOT_FINITE
    assert est.add_flow('s_fl', 1.0, (0.0, 0.0), np.full((2, 2), math.nan)) == NOT_FINITE
    assert est.add_pose(1.0, (0.0, math.nan, 0.0)) is False
    assert est.add_velocity(math.inf, (0.0, 0.0, 0.0)) is False
    assert est.add_line_speed(1.0, math.nan, 0.0) is False
    assert est.counts['s_fl'].dropped == 3
    assert est.process() == []


def test_outlier_is_rejected_by_the_gate():
    est = make_estimator()
    end = crossing(est, true_line(), rng=np.random.default_rng(2))
    before = est.estimate()[LEFT]
    ok, nis = est.edges[LEFT].update(end + 1.0, 0.0, before.offset + 0.15, 0.003 ** 2)
    assert not ok and nis > 16
    after = est.estimate()[LEFT]
    assert after.offset == before.offset and after.rejected == before.rejected + 1


def test_outlier_crossing_is_gated():
    """A crossing of a belt that looks 7 cm off after the estimate has converged."""
    est = make_estimator()
    end = crossing(est, true_line(), rng=np.random.default_rng(4))
    converged = est.estimate()[LEFT].offset
    crossing(est, true_line(left_shift=0.12), t0=end + 1.0, y0=0.0, y1=2.0,
             rng=np.random.default_rng(5))
    outcomes = [o.outcome for o in est.history if o.edge == LEFT and o.t > end + 1.0]
    assert outcomes and all(o == GATED for o in outcomes)
    assert est.estimate()[LEFT].offset == pytest.approx(converged, abs=1e-9)


def test_standing_still_while_the_line_starts_is_no_edge():
    """A sensor on the belt sees the line start; it crossed no edge (SLOW)."""
    cfg = EdgeEstimatorConfig()
    est = make_estimator()
    rng = np.random.default_rng(0)
    for k in range(300):
        t = k / 100.0
        est.add_pose(t, (0.0, 0.27, math.pi / 2))     # the front sensors near the left edge
        est.add_velocity(t, (0.0, 0.0, 0.0))
        speed = 0.0 if t < 1.5 else 0.1
        for name in MOUNTS:
            est.add_flow(name, t, (rng.normal(0, 0.03), speed + rng.normal(0, 0.03)))
        est.process()
    assert sum(c.switches for c in est.counts.values()) >= 3
    assert est.estimate()[LEFT].observations == 0 and est.estimate()[RIGHT].observations == 0
    assert est.unassigned[SLOW] >= 2 and est.unassigned[SLOW] + est.unassigned[FAR] >= 3
    assert cfg.min_crossing_speed_mps > 0


def test_switch_detector_localizes_the_step_within_a_frame():
    cfg = EdgeEstimatorConfig()
    rng = np.random.default_rng(9)
    errors = []
    for _trial in range(50):
        det = SwitchDetector('s', cfg)
        t_switch = 1.0 + 0.01 * rng.uniform()
        found = None
        for k in range(1, 300):
            t = 0.01 * k
            share = min(1.0, max(0.0, (t - t_switch) / 0.01))   # share of the frame on the belt
            z = 0.1 * share + rng.normal(0, 0.03)
            sw = det.feed(FlowSample(t, z, 0.03 ** 2, 1 / 0.03 ** 2))
            if sw is not None:
                found = found or sw
        assert found is not None and found.entering and det.state == BELT
        errors.append(found.t - t_switch)
    assert np.max(np.abs(errors)) < 0.015
    assert abs(np.mean(errors)) < 0.003


def test_switch_detector_floor_only_never_switches():
    det = SwitchDetector('s', EdgeEstimatorConfig())
    rng = np.random.default_rng(11)
    for k in range(1, 6000):   # 60 s of floor with a 1 cm/s bias
        assert det.feed(FlowSample(0.01 * k, 0.01 + rng.normal(0, 0.03), 0.03 ** 2,
                                   1 / 0.03 ** 2)) is None
    assert det.state == FLOOR


def test_edge_filter_slope_from_two_along_positions():
    f = EdgeFilter(LEFT, 0.75, EdgeEstimatorConfig(prior_slope_sigma=0.05))
    for along, z in ((-1.0, 0.76), (1.0, 0.78)) * 5:
        assert f.update(0.0, along, z, 0.002 ** 2)[0]
    assert f.x[0] == pytest.approx(0.77, abs=0.002)
    assert f.x[1] == pytest.approx(0.01, abs=0.002)


def test_config_refuses_bad_values():
    with pytest.raises(ValueError, match='gate_sigma'):
        EdgeEstimatorConfig(gate_sigma=0.0)
    with pytest.raises(ValueError, match='prior_sigma_m'):
        EdgeEstimatorConfig(prior_sigma_m=math.nan)
    with pytest.raises(ValueError, match='min_state_samples'):
        EdgeEstimatorConfig(min_state_samples=1.5)


def test_line_from_edges_refuses_crossed_edges():
    with pytest.raises(ValueError, match='cross'):
        line_from_edges(MAP_LINE, -0.1, 0.1)
    moved = line_from_edges(MAP_LINE, 0.80, -0.70)
    assert moved.width == pytest.approx(1.5) and moved.center[1] == pytest.approx(0.05)
    assert ACCEPTED and RIGHT


def test_line_from_edge_fields_as_the_message_carries_them():
    line = line_from_edge_fields((0.0, 0.0), 0.0, 40.0, 1.5, ['left', 'right'], [0.80, -0.70],
                                 [0.0, 0.0])
    assert line.center[1] == pytest.approx(0.05) and line.width == pytest.approx(1.5)
    only_left = line_from_edge_fields((0.0, 0.0), 0.0, 40.0, 1.5, ['left'], [0.85], [0.0])
    assert only_left.width == pytest.approx(1.6) and only_left.center[1] == pytest.approx(0.05)
    with pytest.raises(ValueError, match='finite'):
        line_from_edge_fields((0.0, 0.0), 0.0, 40.0, 1.5, ['left'], [math.nan], [0.0])


def test_the_surface_estimator_takes_the_estimated_line():
    """A wheel 3 cm inside the map's right edge but 2 cm outside the true one: on the line
    with the map, off it once the estimated edges are set."""
    from assembly_line_nav.sensing.surface_estimation import SurfaceVelocityEstimator
    core = SurfaceVelocityEstimator(('w',), [[0.0, 0.0]], MAP_LINE)
    core.add_robot_state(0.0, (0.0, -0.72, 0.0), (0.0, 0.0, 0.0))
    assert core.update(0.0).on_line[0]
    core.set_line(line_from_edges(MAP_LINE, 0.80, -0.70))
    core.add_robot_state(0.02, (0.0, -0.72, 0.0), (0.0, 0.0, 0.0))
    assert not core.update(0.02).on_line[0]
