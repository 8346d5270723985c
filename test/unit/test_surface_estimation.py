"""Surface velocity estimator core: transform, eq. 2b, on-line flags, line state, staleness."""
import math
import unittest

import numpy as np

from assembly_line_nav.common.line_world import LineGeometry
from assembly_line_nav.common.robot_geometry import OPTIC_NAMES, default_urdf_path, load_urdf
from assembly_line_nav.sensing.line_state import LineStateDetector
from assembly_line_nav.sensing.surface_estimation import (
    ACCEPTED,
    EDGE,
    FLOOR,
    INCONSISTENT,
    LOW_QUALITY,
    NO_ROBOT_STATE,
    NO_TRANSFORM,
    NOT_FINITE,
    EstimatorConfig,
    SurfaceVelocityEstimator,
    absolute_surface_velocity,
    relative_ground_velocity,
)

GEOMETRY = load_urdf(default_urdf_path())
SIGMA = 0.03
COV = np.eye(2) * SIGMA ** 2
# a belt along map +x, 1.5 m wide, centred on the origin (as config/worlds/assembly_hall.yaml)
LINE = LineGeometry(center=np.array([0.0, 0.0]), length=40.0, width=1.5, yaw=0.0)


def make_estimator(line=LINE, **kwargs):
    est = SurfaceVelocityEstimator(GEOMETRY.wheel_names, GEOMETRY.steer_axes_xy, line,
                                   EstimatorConfig(**kwargs))
    for name in OPTIC_NAMES:
        frame = GEOMETRY.frame(name)
        est.set_sensor_pose(name, frame.rotation, frame.xyz)
    return est


def sensor_reading(name, pose, twist, line, line_speed):
    """Noise-free reading (sensor frame) of the ground relative to sensor ``name``."""
    frame = GEOMETRY.frame(name)
    xy = frame.xyz[:2]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    rot = np.array([[c, -s], [s, c]])
    p_map = np.asarray(pose[:2]) + rot @ xy
    v_map = line.surface_velocity(p_map[None, :], line_speed)[0]
    v_rel_base = relative_ground_velocity(rot.T @ v_map, xy, twist)
    return (frame.rotation.T @ np.r_[v_rel_base, 0.0])[:2]


def feed(est, t, pose, twist, line_speed, rng=None, line=LINE, names=OPTIC_NAMES):
    statuses = {}
    for name in names:
        v = sensor_reading(name, pose, twist, line, line_speed)
        if rng is not None:
            v = v + rng.normal(0.0, SIGMA, 2)
        statuses[name] = est.add_measurement(name, t, v, COV, quality=200)
    return statuses


def run(est, t0, t1, pose, twist, speed_of_t, rng, rate_hz=100.0, update_hz=50.0,
        names=OPTIC_NAMES):
    """Sensors at rate_hz, odometry and updates at update_hz; returns the estimates."""
    out = []
    n = int(round((t1 - t0) * rate_hz))
    every = int(round(rate_hz / update_hz))
    for k in range(1, n + 1):
        t = t0 + k / rate_hz
        if k % every == 0:
            est.add_robot_state(t, pose, twist)
        feed(est, t, pose, twist, speed_of_t(t), rng, names=names)
        if k % every == 0:
            out.append(est.update(t))
    return out


class TestSurfaceEstimation(unittest.TestCase):
    # ---------------------------------------------------------------------------- geometry, eq. 2b
    def test_optic_frame_rotation_maps_sensor_axes_to_base_axes(self):
        """optic_xx looks down (roll pi): sensor +x = base +x, sensor +y = base -y."""
        est = make_estimator(line=LineGeometry(np.array([100.0, 100.0]), 1.0, 1.0, 0.0))
        est.add_robot_state(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        assert est.add_measurement('optic_fl', 0.0, [0.1, 0.2], COV) == FLOOR
        assert np.allclose(est.sensors['optic_fl'].last_abs_velocity, [0.1, -0.2])

    def test_eq_2b_includes_the_rotation_term(self):
        sensor = np.array([0.5, 0.3])
        twist = (0.2, -0.1, 0.5)
        v_sensor = np.array([0.2 - 0.5 * 0.3, -0.1 + 0.5 * 0.5])      # v + w x r
        v_rel = np.array([0.03, 0.04])
        assert np.allclose(absolute_surface_velocity(v_rel, sensor, twist), v_rel + v_sensor)
        assert np.allclose(relative_ground_velocity(v_rel + v_sensor, sensor, twist), v_rel)

    def test_static_floor_reads_zero_while_the_robot_drives_and_turns(self):
        est = make_estimator(line=LineGeometry(np.array([100.0, 100.0]), 1.0, 1.0, 0.0))
        pose, twist = (1.0, 2.0, 0.7), (0.3, -0.2, 0.8)
        est.add_robot_state(0.0, pose, twist)
        statuses = feed(est, 0.0, pose, twist, 0.0)
        assert set(statuses.values()) == {FLOOR}
        for name in OPTIC_NAMES:
            assert np.allclose(est.sensors[name].last_abs_velocity, 0.0, atol=1e-12)
            assert est.sensors[name].over_line is False

    def test_belt_speed_is_recovered_on_a_turning_robot_and_a_skewed_line(self):
        line = LineGeometry(center=np.array([1.0, -2.0]), length=40.0, width=4.0,
                            yaw=math.radians(30.0))
        est = make_estimator(line=line)
        pose, twist = (1.0, -2.0, 1.1), (0.25, 0.1, -0.6)
        est.add_robot_state(1.0, pose, twist)
        assert set(feed(est, 1.0, pose, twist, 0.15, line=line).values()) == {ACCEPTED}
        for name in OPTIC_NAMES:
            v_abs = est.sensors[name].last_abs_velocity
            c, s = math.cos(pose[2]), math.sin(pose[2])
            v_map = np.array([[c, -s], [s, c]]) @ v_abs
            assert np.allclose(v_map, 0.15 * line.direction, atol=1e-12), name

    # ---------------------------------------------------------------------------- filter, output
    def test_steady_state_on_the_line_at_the_belt_speed(self):
        est = make_estimator()
        rng = np.random.default_rng(3)
        pose, twist = (0.0, 0.0, 0.4), (0.0, 0.0, 0.0)
        out = run(est, 0.0, 10.0, pose, twist, lambda t: 0.2, rng)
        last = out[-1]
        assert last.on_line.all() and last.line_moving.all() and not last.stale.any()
        speeds = np.array([o.line_speed for o in out[50:]])
        err = speeds - 0.2
        assert abs(err.mean()) < 0.002
        assert np.sqrt(np.mean(err ** 2)) < 0.006          # four sensors at 100 Hz
        # the reported variance is of the order of the actual error (steady-state KF)
        assert 0.3 < np.var(err) / last.line_speed_var < 3.0
        # each wheel gets the belt velocity along the belt's direction, in base_footprint
        c, s = math.cos(-pose[2]), math.sin(-pose[2])
        d_base = np.array([c, s])
        assert np.allclose(last.line_direction, d_base)
        for i in range(4):
            assert np.allclose(last.velocity[i], last.line_speed * d_base)
            cov = last.covariance[i]
            assert math.isclose(d_base @ cov @ d_base, last.line_speed_var, rel_tol=1e-9)
            assert np.all(np.linalg.eigvalsh(cov) > 0)

    def test_straddling_uses_only_the_sensors_over_the_line(self):
        """Robot across the belt's upper edge: front wheels and sensors on it, the back ones off."""
        est = make_estimator()
        rng = np.random.default_rng(4)
        pose, twist = (0.0, 0.75, math.pi / 2), (0.0, 0.0, 0.0)   # heading +y, centre on the edge
        out = run(est, 0.0, 3.0, pose, twist, lambda t: 0.2, rng)
        last = out[-1]
        names = GEOMETRY.wheel_names
        on = dict(zip(names, last.on_line))
        assert on == {'fl': False, 'bl': True, 'br': True, 'fr': False}, on
        over = {n: est.sensors[n].over_line for n in OPTIC_NAMES}
        assert over == {'optic_fl': False, 'optic_bl': True, 'optic_br': True, 'optic_fr': False}
        assert est.sensors['optic_fl'].accepted == 0 and est.sensors['optic_fl'].floor > 0
        assert abs(last.line_speed - 0.2) < 0.02
        for i, name in enumerate(names):
            if on[name]:
                assert last.line_moving[i] and np.linalg.norm(last.velocity[i]) > 0.15
            else:
                assert not last.line_moving[i] and not last.stale[i]
                assert np.allclose(last.velocity[i], 0.0)
                assert np.allclose(last.covariance[i], np.eye(2) * 0.001 ** 2)

    def test_on_line_flags_have_hysteresis(self):
        est = make_estimator(wheel_hysteresis_m=0.04)
        # heading +x; put the fl wheel 1 cm outside the edge (y = 0.75)
        y0 = 0.75 + 0.01 - GEOMETRY.steer_axes_xy[0, 1]
        fl = GEOMETRY.wheel_names.index('fl')

        def on_at(t, y):
            est.add_robot_state(t, (0.0, y, 0.0), (0.0, 0.0, 0.0))
            return bool(est.update(t).on_line[fl])

        assert not on_at(0.0, y0)             # 1 cm outside: off
        assert not on_at(0.1, y0 - 0.025)     # 1.5 cm inside, less than half the band: still off
        assert on_at(0.2, y0 - 0.04)          # 3 cm inside: on
        assert on_at(0.3, y0 - 0.0)           # 1 cm outside: stays on (within half the band)
        assert not on_at(0.4, y0 + 0.02)      # 3 cm outside: off

    def test_a_crossing_wheel_is_flagged_ahead_by_the_lead(self):
        """Driving across the lower edge at 0.3 m/s, the fl wheel's flag turns on when the
        wheel is ``wheel_lead_s`` from the hysteresis band's inner side, not when it gets
        there; standing 1 mm outside, it stays off."""
        fl = GEOMETRY.wheel_names.index('fl')
        y_edge = -0.75 - GEOMETRY.steer_axes_xy[fl, 1]       # robot y with fl on the edge
        y0, speed = y_edge - 0.06, 0.3                        # fl 6 cm below the edge

        def flag_time(lead):
            est = make_estimator(wheel_lead_s=lead)
            for k in range(40):
                t = 0.01 * k
                est.add_robot_state(t, (0.0, y0 + speed * t, 0.0), (0.0, speed, 0.0))
                if est.update(t).on_line[fl]:
                    return t
            return math.inf

        arrival = (0.06 + 0.01) / speed                       # 1 cm inside: half the band
        assert abs(flag_time(0.0) - arrival) <= 0.011, flag_time(0.0)
        assert abs(flag_time(0.12) - (arrival - 0.12)) <= 0.011, flag_time(0.12)
        est = make_estimator(wheel_lead_s=0.12)
        for k in range(20):
            est.add_robot_state(0.01 * k, (0.0, y_edge - 0.001, 0.0), (0.0, 0.0, 0.0))
            assert not est.update(0.01 * k).on_line[fl]

    def test_line_on_and_off_detected_promptly_without_false_alarms(self):
        est = make_estimator()
        rng = np.random.default_rng(5)
        pose, twist = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)

        def speed(t):                         # rest 0-20 s, 1 s ramps, on 21-30 s, rest from 31 s
            if t < 20.0:
                return 0.0
            if t < 21.0:
                return 0.2 * (t - 20.0)
            if t < 30.0:
                return 0.2
            return max(0.0, 0.2 * (31.0 - t))

        out = run(est, 0.0, 35.0, pose, twist, speed, rng)
        t = np.array([o.stamp for o in out])
        moving = np.array([o.line_state_moving for o in out])
        assert not moving[t < 20.0].any()                      # no false alarm at rest
        t_on = t[(t >= 20.0) & moving][0]
        assert t_on - 20.0 < 0.3, t_on                         # from the start of the motion
        t_off = t[(t >= 30.0) & ~moving][0]
        assert t_off - 31.0 < 0.3, t_off                       # from the line coming to rest
        assert moving[(t > t_on) & (t < 30.0)].all()
        assert not moving[t > t_off].any()
        # while the line rests the output is exactly zero; while it moves it follows the belt
        rest = [o for o in out if o.stamp < 20.0]
        assert all(np.all(o.velocity == 0.0) for o in rest)
        on = [o for o in out if 22.0 < o.stamp < 30.0]
        assert np.sqrt(np.mean([(o.velocity[0, 0] - 0.2) ** 2 for o in on])) < 0.01

    def test_detector_is_direction_aware(self):
        det = LineStateDetector(0.05, 10.0)
        for k in range(10):
            det.update(0.01 * k, -0.2, SIGMA ** 2)
        assert det.moving and det.direction == -1
        det1 = LineStateDetector(0.05, 10.0, bidirectional=False)
        for k in range(100):
            det1.update(0.01 * k, -0.2, SIGMA ** 2)
        assert not det1.moving

    # ---------------------------------------------------------------------------- bad input, stale
    def test_wheel_on_the_line_goes_stale_when_its_sensors_go_quiet(self):
        est = make_estimator(measurement_timeout_s=0.3)
        rng = np.random.default_rng(6)
        pose, twist = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        out = run(est, 0.0, 2.0, pose, twist, lambda t: 0.2, rng)
        assert not out[-1].stale.any()
        # sensors silent, odometry still fresh
        t = 2.0
        stale_at = None
        for k in range(1, 30):
            t = 2.0 + 0.02 * k
            est.add_robot_state(t, pose, twist)
            e = est.update(t)
            if e.stale.all() and stale_at is None:
                stale_at = t
            if t - 2.0 < 0.3 - 1e-9:
                assert not e.stale.any(), t
        assert stale_at is not None and stale_at - 2.0 < 0.33
        # the variance of the coasting estimate grows while stale
        assert e.line_speed_var > out[-1].line_speed_var
        # measurements back: fresh again at once
        feed(est, t + 0.01, pose, twist, 0.2, rng)
        est.add_robot_state(t + 0.02, pose, twist)
        assert not est.update(t + 0.02).stale.any()

    def test_low_quality_only_sensors_leave_the_wheel_stale(self):
        est = make_estimator(quality_weight_zero_below=100)
        pose, twist = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        for k in range(1, 50):
            t = 0.02 * k
            est.add_robot_state(t, pose, twist)
            for name in OPTIC_NAMES:
                v = sensor_reading(name, pose, twist, LINE, 0.2)
                assert est.add_measurement(name, t, v, COV, quality=60) == LOW_QUALITY
            e = est.update(t)
        assert e.stale.all() and e.on_line.all()
        assert est.sensors['optic_fl'].rejected[LOW_QUALITY] == 49

    def test_stale_odometry_makes_every_wheel_stale(self):
        est = make_estimator(odom_timeout_s=0.2)
        pose = (0.0, 5.0, 0.0)            # well off the line: no wheel on it
        est.add_robot_state(0.0, pose, (0.0, 0.0, 0.0))
        e = est.update(0.1)
        assert not e.on_line.any() and not e.stale.any() and e.odom_fresh
        e = est.update(0.5)
        assert e.stale.all() and not e.odom_fresh
        # and measurements without a robot state near their stamp are refused
        v = sensor_reading('optic_fl', pose, (0, 0, 0), LINE, 0.0)
        assert est.add_measurement('optic_fl', 0.5, v, COV) == NO_ROBOT_STATE

    def test_bad_measurements_are_counted_and_never_used(self):
        est = make_estimator()
        pose, twist = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        est.add_robot_state(0.0, pose, twist)
        assert est.add_measurement('optic_xx', 0.0, [0.1, 0.0], COV) == NO_TRANSFORM
        assert est.add_measurement('optic_fl', 0.0, [math.nan, 0.0], COV) == NOT_FINITE
        assert est.add_measurement('optic_fl', 0.0, [0.1, 0.0], COV * math.nan) == NOT_FINITE
        # the belt cannot move sideways: 0.5 m/s across it is a broken reading
        assert est.add_measurement('optic_fl', 0.0, [0.0, 0.5], COV) == INCONSISTENT
        s = est.sensors['optic_fl']
        assert s.rejected[NOT_FINITE] == 2 and s.rejected[INCONSISTENT] == 1 and s.accepted == 0
        assert est.sensors['optic_xx'].rejected[NO_TRANSFORM] == 1
        assert math.isnan(est.update(0.01).raw_speed)
        assert est.add_robot_state(0.0, (math.nan, 0.0, 0.0), twist) is False

    def test_sensor_in_the_edge_band_is_ignored(self):
        est = make_estimator(sensor_margin_m=0.02)
        # the fl sensor (left of the centre): put it 1 cm inside the edge at y = 0.75
        pose = (0.0, 0.75 - 0.01 - GEOMETRY.frame('optic_fl').xyz[1], 0.0)
        est.add_robot_state(0.0, pose, (0.0, 0.0, 0.0))
        v = sensor_reading('optic_fl', pose, (0, 0, 0), LINE, 0.2)
        assert est.add_measurement('optic_fl', 0.0, v, COV) == EDGE

    def test_missing_covariance_uses_the_default_sigma_and_sigma_is_floored(self):
        est = make_estimator(default_measurement_sigma_mps=0.04, min_measurement_sigma_mps=0.01)
        pose, twist = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        est.add_robot_state(0.0, pose, twist)
        v = sensor_reading('optic_fl', pose, twist, LINE, 0.2)
        est.add_measurement('optic_fl', 0.0, v, None)
        assert math.isclose(est.sensors['optic_fl'].last_sigma_mps, 0.04)
        est.add_measurement('optic_fl', 0.0, v, np.eye(2) * -1.0)
        assert math.isclose(est.sensors['optic_fl'].last_sigma_mps, 0.04)
        est.add_measurement('optic_fl', 0.0, v, np.eye(2) * 1e-8)
        assert math.isclose(est.sensors['optic_fl'].last_sigma_mps, 0.01)

    def test_robot_state_is_interpolated_at_the_measurement_stamp(self):
        est = make_estimator()
        est.add_robot_state(1.0, (0.0, 0.0, 3.1), (0.1, 0.0, 0.0))
        est.add_robot_state(1.1, (0.01, 0.02, -3.1), (0.3, 0.0, 0.2))
        x, y, yaw, vx, vy, wz, _ = est.robot_state_at(1.05)
        assert math.isclose(x, 0.005) and math.isclose(y, 0.01)
        assert math.isclose(abs(yaw), math.pi, abs_tol=1e-9)       # across the wrap, not through 0
        assert math.isclose(vx, 0.2) and math.isclose(wz, 0.1)
        # briefly extrapolated past the newest sample, refused beyond odom_timeout_s
        x, y, yaw, *_ = est.robot_state_at(1.15)
        assert math.isclose(x, 0.01 + math.cos(-3.1) * 0.3 * 0.05)
        assert math.isclose(y, 0.02 + math.sin(-3.1) * 0.3 * 0.05)
        assert math.isclose(yaw, -3.1 + 0.2 * 0.05)
        assert est.robot_state_at(1.5) is None

    def test_config_is_validated(self):
        for kwargs in ({'measurement_timeout_s': 0.0}, {'detect_speed_mps': math.nan},
                       {'quality_weight_zero_below': 300}, {'sensor_margin_m': -0.1}):
            try:
                EstimatorConfig(**kwargs)
            except ValueError:
                continue
            raise AssertionError(f'accepted {kwargs}')

    def test_a_detected_start_restarts_the_filter_at_the_change_point_mean(self):
        """A step of the line: with the restart the estimate catches up sooner than the plain low
        pass (squared error over the 0.5 s after the step, summed over seeds)."""
        sq = {}
        for reset in (True, False):
            sq[reset] = 0.0
            for seed in range(5):
                est = make_estimator(reset_on_change=reset)
                rng = np.random.default_rng(8 + seed)
                out = run(est, 0.0, 2.6, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                          lambda t: 0.2 if t >= 2.0 else 0.0, rng)
                first = next(o for o in out if o.line_state_moving)
                assert first.stamp < 2.05
                sq[reset] += sum((o.line_speed - 0.2) ** 2 for o in out if 2.0 <= o.stamp <= 2.5)
        assert sq[True] < 0.6 * sq[False], sq

    # ------------------------------------------------------------- separate velocity source
    def test_separate_velocity_source_is_used_for_eq_2b_and_the_pose_for_the_wheels(self):
        """velocity_from_odom=False: eq. 2b takes the separate twist, the odometry gives the pose.

        The odometry's twist here is wrong by 0.05 m/s along the belt (as the rectified odometry
        is when the surface estimate is): with it the belt would read 0.15 m/s, with the separate
        (scan matcher) velocity it reads the true 0.20 m/s."""
        pose, true_twist = (0.0, 0.0, 0.0), (0.1, 0.0, 0.0)
        biased_twist = (0.05, 0.0, 0.0)
        results = {}
        for from_odom in (True, False):
            est = make_estimator(velocity_from_odom=from_odom)
            rng = np.random.default_rng(5)
            last = None
            for k in range(1, 301):
                t = k / 100.0
                p = (pose[0] + true_twist[0] * t, pose[1], pose[2])
                if k % 2 == 0:
                    est.add_robot_state(t, p, biased_twist)
                    est.add_robot_velocity(t - 0.16, true_twist)   # smoothed, stamped back
                feed(est, t, p, true_twist, 0.2, rng)
                if k % 2 == 0:
                    last = est.update(t)
            results[from_odom] = last
        assert abs(results[True].line_speed - 0.15) < 0.01
        assert abs(results[False].line_speed - 0.20) < 0.01
        assert results[False].on_line.all() and not results[False].stale.any()

    def test_separate_velocity_is_interpolated_and_held_only_up_to_its_age_limit(self):
        est = make_estimator(velocity_from_odom=False, velocity_timeout_s=0.3, odom_timeout_s=1.0)
        pose = (0.0, 5.0, 0.0)
        est.add_robot_state(1.0, pose, (9.0, 9.0, 9.0))       # its twist is never used for eq. 2b
        assert est.robot_state_at(1.0) is None                # no separate velocity yet
        est.add_robot_velocity(0.8, (0.1, 0.0, 0.0), np.eye(3) * 1e-4)
        est.add_robot_velocity(1.0, (0.3, 0.2, 0.1))
        state = est.robot_state_at(0.9)
        assert np.allclose(state[:3], pose)
        assert np.allclose(state[3:6], (0.2, 0.1, 0.05))
        assert np.allclose(state[6], np.eye(3) * 1e-4)        # the neighbour's covariance
        # held, not extrapolated
        assert np.allclose(est.robot_state_at(1.25)[3:6], (0.3, 0.2, 0.1))
        assert est.robot_state_at(1.35) is None
        # the output needs the pose only: off the line the floor is at rest, velocity or not
        e = est.update(1.35)
        assert e.odom_fresh and not e.on_line.any() and not e.stale.any()
        assert not est.add_robot_velocity(1.4, (math.nan, 0.0, 0.0))

    def test_flow_waits_for_the_late_velocity_and_is_paired_with_it_at_its_own_stamp(self):
        """The robot speeds up while the velocity source reports 0.16 s late: each flow measurement
        must meet the velocity of its own instant, or the speed-up reads as a belt change."""
        est = make_estimator(velocity_from_odom=False)
        lag = 0.16

        def twist_at(t):
            return (0.1 * min(max(t - 1.0, 0.0) / 0.5, 1.0), 0.0, 0.0)   # 0 -> 0.1 m/s in 0.5 s
        raws, statuses = [], set()
        for k in range(1, 301):
            t = k / 100.0
            pose = (0.0, 0.0, 0.0)
            if k % 2 == 0:
                est.add_robot_state(t, pose, twist_at(t))
                tv = round(t - lag, 2)
                if tv > 0:
                    est.add_robot_velocity(tv, twist_at(tv))
            statuses |= set(feed(est, t, pose, twist_at(t), 0.2).values())
            if k % 2 == 0:
                e = est.update(t)
                if not math.isnan(e.raw_speed):
                    raws.append(e.raw_speed)
        assert 'deferred' in statuses
        assert np.max(np.abs(np.array(raws) - 0.2)) < 1e-9       # noise-free: exactly the belt
        assert abs(e.line_speed - 0.2) < 0.01 and not e.stale.any()

    def test_waiting_flow_is_lost_and_the_wheels_stale_when_the_velocity_source_stops(self):
        est = make_estimator(velocity_from_odom=False, velocity_timeout_s=0.3)
        pose = (0.0, 0.0, 0.0)
        for k in range(1, 101):                     # 1 s with velocity, then it stops
            t = k / 100.0
            est.add_robot_state(t, pose, (0.0, 0.0, 0.0))
            est.add_robot_velocity(t, (0.0, 0.0, 0.0))
            feed(est, t, pose, (0.0, 0.0, 0.0), 0.2)
            e = est.update(t)
        assert e.on_line.all() and not e.stale.any()
        for k in range(101, 161):
            t = k / 100.0
            est.add_robot_state(t, pose, (0.0, 0.0, 0.0))
            feed(est, t, pose, (0.0, 0.0, 0.0), 0.2)
            e = est.update(t)
        assert e.stale.all() and e.odom_fresh      # the pose is fresh, the flow unusable
        lost = sum(s.rejected[NO_ROBOT_STATE] for s in est.sensors.values())
        assert lost >= 4 * 25                       # the flow older than 0.3 s behind 1.6 s


if __name__ == '__main__':
    unittest.main()
