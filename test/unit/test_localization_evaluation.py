"""evaluation.localization: the convergence time of a matcher that starts off the robot."""
import math
import unittest

import numpy as np

from assembly_line_nav.evaluation.localization import convergence_time


class TestConvergenceTime(unittest.TestCase):
    def test_first_sample_after_which_every_error_is_within_the_bound(self):
        t = 1.0 + 0.04 * np.arange(10)
        d = np.array([0.5, 0.3, 0.01, 0.03, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01])
        self.assertAlmostEqual(convergence_time(t, d, 0.02), 0.16)

    def test_converged_from_the_start_and_never(self):
        t = 0.04 * np.arange(5)
        self.assertEqual(convergence_time(t, np.full(5, 0.01), 0.02), 0.0)
        self.assertTrue(math.isinf(convergence_time(t, [0.0, 0.0, 0.0, 0.0, 0.3], 0.02)))


if __name__ == '__main__':
    unittest.main()
