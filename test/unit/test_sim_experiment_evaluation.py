"""The experiment evaluations on synthetic logs with known answers."""
import math
import unittest

import numpy as np

from assembly_line_nav.evaluation import crossing, hold
from assembly_line_nav.evaluation.run_log import RunLog

NAMES = [f'{w}_caster_rotation_joint' for w in ('fl', 'bl', 'br', 'fr')] + \
        [f'{w}_caster_r_wheel_joint' for w in ('fl', 'bl', 'br', 'fr')]


def synthetic_log(t, x, y, yaw, line_speed, torque):
    n = len(t)
    effort = np.zeros((n, 8))
    effort[:, 5] = torque
    return RunLog(t=t, x=x, y=y, yaw=yaw, twist=np.zeros((n, 3)), line_t=t,
                  line_v=np.stack([line_speed, np.zeros(n)], 1), effort_t=t, effort=effort,
                  effort_names=NAMES, surface_t=t, on_line=np.zeros((n, 4), dtype=bool),
                  command_t=t, command=np.zeros((n, 3)), meta={'complete': True})


class TestSimExperimentEvaluation(unittest.TestCase):
    def test_crossing_deviation_is_the_distance_to_the_desired_path(self):
        t = np.arange(0.0, 20.0, 0.02)
        y = np.clip(-2.5 + 0.3 * (t - 2.0), -2.5, 2.5)
        bump = 0.015 * np.exp(-((t - 8.0) / 0.3) ** 2)         # 1.5 cm sideways at t = 8 s
        before = 0.2 * (t < 2.0)                                 # ignored: before start_s
        log = synthetic_log(t, bump + before, y, np.full_like(t, math.pi / 2), 0.1 + 0 * t,
                            -12.0 * (t > 5.0))
        scenario = {'path_follower': {'waypoints': [[0, -2.5, 90], [0, 2.5, 90]],
                                      'start_time': 2.0},
                    'experiment': {'evaluation_params': {'start_s': 2.0}}}
        m = crossing.evaluate(log, scenario)
        assert abs(m['max_deviation_m'] - 0.015) < 1e-4
        assert abs(m['time_of_max_deviation_s'] - 8.0) < 0.03
        assert m['rms_deviation_m'] < m['max_deviation_m']
        assert m['final_error_m'] < 1e-9
        assert m['peak_wheel_torque_nm'] == 12.0 and m['peak_drive_torque_nm'] == 12.0
        assert m['peak_steer_torque_nm'] == 0.0

    def test_hold_drift_and_line_switches(self):
        t = np.arange(0.0, 30.0, 0.02)
        on = ((t > 2) & (t < 10)) | ((t > 18) & (t < 26))
        speed = 0.2 * on
        x = 2.0 + 0.004 * on                                     # 4 mm pushed while on
        yaw = np.radians(0.3) * on
        log = synthetic_log(t, x, np.zeros_like(t), yaw, speed, 0.0 * t)
        scenario = {'path_follower': {'waypoints': [[2.0, 0.0, 0.0]]},
                    'experiment': {'evaluation_params': {'start_s': 0.5}}}
        m = hold.evaluate(log, scenario)
        assert abs(m['max_drift_m'] - 0.004) < 1e-9
        assert abs(m['max_heading_drift_deg'] - 0.3) < 1e-9
        assert m['line_switches'] == 4
        assert m['final_drift_m'] < 1e-12


if __name__ == '__main__':
    unittest.main()
