"""evaluation.localization: the convergence time of a matcher that starts off the robot; each
run evaluated against its own localization log."""
import math
import os
import tempfile
import unittest

import numpy as np

from assembly_line_nav.evaluation.localization import convergence_time, find_localization_log
from assembly_line_nav.evaluation.run_log import RunLog


class TestConvergenceTime(unittest.TestCase):
    def test_first_sample_after_which_every_error_is_within_the_bound(self):
        t = 1.0 + 0.04 * np.arange(10)
        d = np.array([0.5, 0.3, 0.01, 0.03, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01])
        self.assertAlmostEqual(convergence_time(t, d, 0.02), 0.16)

    def test_converged_from_the_start_and_never(self):
        t = 0.04 * np.arange(5)
        self.assertEqual(convergence_time(t, np.full(5, 0.01), 0.02), 0.0)
        self.assertTrue(math.isinf(convergence_time(t, [0.0, 0.0, 0.0, 0.0, 0.3], 0.02)))


class TestLocalizationLog(unittest.TestCase):
    def test_two_runs_with_the_same_ground_truth_each_read_their_own_log(self):
        """Two scenarios that differ only in the matcher's start have the same ground truth:
        each run must be evaluated with the log beside its own, not the first that matches."""
        t = 0.04 * np.arange(100)
        truth = np.stack([t, 0.2 * t, np.zeros_like(t), np.zeros_like(t)], axis=1)
        with tempfile.TemporaryDirectory() as root:
            logs = []
            for k, name in enumerate(('a_run', 'b_run')):
                os.makedirs(os.path.join(root, name))
                main = os.path.join(root, name, 'log_nominal.npz')
                np.savez(os.path.splitext(main)[0] + '_localization.npz', truth=truth,
                         scan_pose=np.full((3, 8), float(k)))
                log = RunLog(t=t, x=truth[:, 1], y=truth[:, 2], yaw=truth[:, 3],
                             twist=np.zeros((len(t), 3)), line_t=t, line_v=np.zeros((len(t), 2)),
                             effort_t=t, effort=np.zeros((len(t), 0)), effort_names=[],
                             surface_t=t, on_line=np.zeros((len(t), 4), dtype=bool),
                             command_t=t, command=np.zeros((len(t), 3)), meta={}, path=main)
                logs.append(log)
            for k, log in enumerate(logs):
                self.assertEqual(find_localization_log(log, {})['scan_pose'][0, 0], float(k))
            os.remove(os.path.join(root, 'b_run', 'log_nominal_localization.npz'))
            with self.assertRaises(FileNotFoundError):
                find_localization_log(logs[1], {})


if __name__ == '__main__':
    unittest.main()
