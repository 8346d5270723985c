"""The flow_vs_truth evaluation's metric definitions on synthetic logs with known answers:
detection latencies, false detections, RMSE while on, the optic-flow conversion, the chain lag,
and cases that must miss a target."""
import math
import os
import unittest

import numpy as np

from assembly_line_nav.common.line_world import World
from assembly_line_nav.common.robot_geometry import default_urdf_path, load_urdf
from assembly_line_nav.evaluation import flow_vs_truth as fvt
from assembly_line_nav.evaluation.report import check_targets
from assembly_line_nav.evaluation.run_log import RunLog
from assembly_line_nav.sensing.surface_estimation import relative_ground_velocity

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..'))
DIRECTION = World.load(os.path.join(ROOT, 'config', 'worlds', 'assembly_hall.yaml')).line.direction
DT = 0.02                                   # estimator output period, s
T_ON, T_OFF, RAMP = 5.0, 15.0, 1.0          # one motion; the line rests from 16 s
TARGETS = {'rmse_on_mps': 0.010, 'on_detect_latency_s': 0.3, 'off_detect_latency_s': 0.3,
           'false_detections': 0}


def scenario(schedule=((T_ON, 'on'), (T_OFF, 'off')), start_s=1.0):
    return {'experiment': {'evaluation_params': {'start_s': start_s}, 'targets': TARGETS},
            'line_sim': {'world': 'config/worlds/assembly_hall.yaml',
                         'line_speed': {'on_speed': 0.2, 'ramp_time': RAMP,
                                        'schedule': [list(s) for s in schedule]}},
            'path_follower': {'waypoints': [[2.0, 0.0, 0.0]]}}


def true_speed(t):
    up = np.clip((t - T_ON) / RAMP, 0.0, 1.0)
    down = np.clip((t - T_OFF) / RAMP, 0.0, 1.0)
    return 0.2 * (up - down)


def synthetic_log(flag, estimate, t_end=40.0, extra=None):
    """A hold on the line; the estimator's flag and filtered speed given as functions of t."""
    t = np.arange(0.0, t_end, DT)
    n = len(t)
    speed = true_speed(t)
    moving = np.array([bool(flag(x)) for x in t])
    on = np.ones((n, 4), dtype=bool)
    fields = dict(
        t=t, x=np.full(n, 2.0), y=np.zeros(n), yaw=np.zeros(n), twist=np.zeros((n, 3)),
        line_t=t, line_v=np.outer(speed, DIRECTION), effort_t=t, effort=np.zeros((n, 8)),
        effort_names=[], surface_t=t, on_line=on, command_t=t, command=np.zeros((n, 3)),
        meta={'complete': True, 'diagnostics': {}},
        est_t=t, est_on_line=on, est_line_moving=on & moving[:, None],
        est_stale=np.zeros((n, 4), dtype=bool),
        est_velocity=np.zeros((n, 4, 2)),
        line_est_t=t, line_est_v=np.outer(estimate(t), DIRECTION), line_est_var=np.zeros(n))
    fields.update(extra or {})
    return RunLog(**fields)


def good_flag(t):
    return T_ON + 0.24 <= t < T_OFF + RAMP + 0.10


class TestFlowVsTruthEvaluation(unittest.TestCase):
    def test_motion_intervals_follow_the_schedule_and_ramp(self):
        s = scenario(schedule=((2.0, 'on'), (10.0, 'off'), (12.0, 'off'), (18.0, 'on'),
                               (19.0, 'on')))
        assert fvt.motion_intervals(s) == [(2.0, 10.0, 11.0), (18.0, math.inf, math.inf)]
        t = np.array([1.99, 2.0, 10.5, 11.0, 17.0, 30.0])
        assert fvt.truly_moving(t, fvt.motion_intervals(s)).tolist() == [
            False, True, True, False, False, True]

    def test_latencies_are_measured_from_the_switch_and_from_rest(self):
        m = fvt.evaluate(synthetic_log(good_flag, true_speed), scenario())
        assert abs(m['on_detect_latency_s'] - 0.24) < 1e-6
        assert abs(m['off_detect_latency_s'] - 0.10) < 1e-6           # from t_rest = 16 s
        assert abs(m['off_detect_from_switch_s'][0] - 1.10) < 1e-6    # from t_off = 15 s
        assert m['false_detections'] == 0 and m['false_rest_detections'] == 0
        assert m['rmse_on_mps'] < 1e-12
        assert m['line_motions'] == 1
        assert all(t['met'] for t in check_targets(m, TARGETS).values())

    def test_an_early_off_detection_is_a_negative_latency(self):
        m = fvt.evaluate(synthetic_log(lambda t: T_ON + 0.2 <= t < T_OFF + 0.9, true_speed),
                         scenario())
        assert abs(m['off_detect_latency_s'] + 0.10) < 1e-6

    def test_false_detections_count_rising_edges_at_rest_only(self):
        def flag(t):
            return (good_flag(t) or 0.4 <= t < 0.6             # before start_s: ignored
                    or 25.0 <= t < 25.2 or 30.0 <= t < 31.0)   # two at rest
        def dropout(t):
            return flag(t) and not 9.0 <= t < 9.1   # a drop while on: its re-rise is no false one
        m = fvt.evaluate(synthetic_log(dropout, true_speed), scenario())
        assert m['false_detections'] == 2
        assert m['false_rest_detections'] == 1
        assert abs(m['on_detect_latency_s'] - 0.24) < 1e-6
        # rest observed: the output intervals inside [1, 5) and [16, 40) (one DT short each)
        assert abs(m['rest_observed_s'] - (4.0 - DT + 24.0 - DT)) < 1e-6
        assert abs(m['longest_rest_s'] - (24.0 - DT)) < 1e-6
        assert not check_targets(m, TARGETS)['false_detections']['met']

    def test_a_flag_already_set_at_the_start_of_the_window_is_a_false_detection(self):
        m = fvt.evaluate(synthetic_log(lambda t: t < 1.5 or good_flag(t), true_speed), scenario())
        assert m['false_detections'] == 1

    def test_rmse_counts_only_while_the_line_moves(self):
        def estimate(t):
            moving = (t >= T_ON) & (t < T_OFF + RAMP)
            return true_speed(t) + np.where(moving, 0.004, 0.05)   # the 5 cm/s at rest is ignored
        m = fvt.evaluate(synthetic_log(good_flag, estimate), scenario())
        assert abs(m['rmse_on_mps'] - 0.004) < 1e-9
        assert abs(m['rmse_on_steady_mps'] - 0.004) < 1e-9

    def test_steady_rmse_leaves_out_the_ramps(self):
        def estimate(t):
            ramp = ((t >= T_ON) & (t < T_ON + RAMP)) | ((t >= T_OFF) & (t < T_OFF + RAMP))
            return true_speed(t) + np.where(ramp, 0.03, 0.0)
        m = fvt.evaluate(synthetic_log(good_flag, estimate), scenario())
        assert m['rmse_on_steady_mps'] < 1e-12
        # 2 s of the 11 s moving carry 3 cm/s: sqrt(2/11) x 0.03
        assert abs(m['rmse_on_mps'] - 0.03 * math.sqrt(2.0 / 11.0)) < 5e-4
        assert not check_targets(m, TARGETS)['rmse_on_mps']['met']

    def test_late_and_missed_detections_miss_their_targets(self):
        late = fvt.evaluate(synthetic_log(lambda t: T_ON + 0.5 <= t < T_OFF + RAMP + 0.5,
                                          true_speed), scenario())
        assert abs(late['on_detect_latency_s'] - 0.5) < 1e-6
        assert abs(late['off_detect_latency_s'] - 0.5) < 1e-6
        checked = check_targets(late, TARGETS)
        assert not checked['on_detect_latency_s']['met']
        assert not checked['off_detect_latency_s']['met']
        assert checked['false_detections']['met'] and checked['rmse_on_mps']['met']
        never = fvt.evaluate(synthetic_log(lambda t: False, true_speed), scenario())
        assert never['on_detect_latency_s'] == math.inf
        assert not check_targets(never, TARGETS)['on_detect_latency_s']['met']
        stuck = fvt.evaluate(synthetic_log(lambda t: t >= T_ON + 0.2, true_speed), scenario())
        assert stuck['off_detect_latency_s'] == math.inf

    def test_latency_is_the_worst_of_several_motions(self):
        sched = ((5.0, 'on'), (15.0, 'off'), (20.0, 'on'), (25.0, 'off'))
        def flag(t):
            return 5.2 <= t < 16.1 or 20.4 <= t < 26.0
        m = fvt.evaluate(synthetic_log(flag, lambda t: 0 * t), scenario(schedule=sched))
        assert np.allclose(m['on_detect_latencies_s'], [0.2, 0.4])
        assert np.allclose(m['off_detect_latencies_s'], [0.1, 0.0], atol=1e-6)
        assert abs(m['on_detect_latency_s'] - 0.4) < 1e-6

    def test_optic_flow_is_made_absolute_with_the_robot_motion(self):
        geometry = load_urdf(default_urdf_path())
        names = ['optic_fl', 'optic_br']
        t = np.arange(0.0, 10.0, 0.01)
        n = len(t)
        yaw = 0.3 + 0.05 * t                                      # turning at 0.05 rad/s
        twist = np.tile([0.01, -0.02, 0.05], (n, 1))
        belt = 0.2 * np.ones(n)
        rows_t, rows_i, rows_v = [], [], []
        for i, name in enumerate(names):
            f = geometry.frame(name)
            for k in range(n):
                c, s = math.cos(yaw[k]), math.sin(yaw[k])
                v_base = np.array([[c, s], [-s, c]]) @ (belt[k] * DIRECTION)
                v_rel = relative_ground_velocity(v_base, f.xyz[:2], twist[k])
                rows_t.append(t[k])
                rows_i.append(i)
                rows_v.append((f.rotation.T @ np.r_[v_rel, 0.0])[:2])
        log = RunLog(t=t, x=np.zeros(n), y=np.zeros(n), yaw=yaw, twist=twist, line_t=t,
                     line_v=np.outer(belt, DIRECTION), effort_t=t, effort=np.zeros((n, 0)),
                     effort_names=[], surface_t=t, on_line=np.ones((n, 4), bool), command_t=t,
                     command=np.zeros((n, 3)), meta={'optic_sensors': names},
                     optic_t=np.array(rows_t), optic_index=np.array(rows_i),
                     optic_v=np.array(rows_v), optic_var=np.zeros((len(rows_t), 2)))
        _, idx, along = fvt.optic_absolute_along(log, DIRECTION, geometry)
        assert set(idx.tolist()) == {0, 1}
        assert np.max(np.abs(along - 0.2)) < 1e-3               # interpolation of yaw only
        # the robot's own motion matters: ignoring it is off by about 1 cm/s
        log.twist = np.zeros((n, 3))
        _, _, naive = fvt.optic_absolute_along(log, DIRECTION, geometry)
        assert np.max(np.abs(naive - 0.2)) > 0.01

    def test_chain_lag_is_relative_to_each_sensors_fast_frames(self):
        n = 1000
        device = np.arange(n) * 0.01
        lag = np.full(n, 0.004)
        lag[500] = 0.104                                         # one frame 100 ms late
        raw = dict(optic_raw_t=np.r_[device + 7.0 + lag, device - 3.0 + 0.004],
                   optic_raw_index=np.r_[np.zeros(n, int), np.ones(n, int)],
                   optic_device_t=np.r_[device, device], optic_quality=np.full(2 * n, 255.0))
        log = synthetic_log(good_flag, true_speed, extra=raw)
        median, p99, worst = fvt.chain_lag(log)
        assert abs(median) < 1e-9 and abs(p99) < 1e-9
        assert abs(worst - 0.1) < 1e-9


if __name__ == '__main__':
    unittest.main()
