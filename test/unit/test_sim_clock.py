"""SimClockExtrapolator: simulation time at a wall instant from the /clock arrivals."""
import unittest

import numpy as np

from assembly_line_nav.common.sim_clock import SimClockExtrapolator

PERIOD = 0.02     # s sim between /clock messages (line_sim's control period)


def feed(clock, pace, n, delays, t_sim0=0.0, wall0=100.0):
    """``n`` messages of a simulation at ``pace`` (sim s per wall s), message k arriving
    ``delays[k]`` s of wall time after it was published."""
    for k in range(n):
        sim = t_sim0 + k * PERIOD
        clock.on_clock(wall0 + sim / pace + delays[k], sim)


class TestSimClockExtrapolator(unittest.TestCase):
    def test_between_messages_it_runs_at_the_simulation_pace(self):
        for pace in (1.0, 0.5, 2.5):
            clock = SimClockExtrapolator()
            feed(clock, pace, 50, np.zeros(50))
            newest = 49 * PERIOD
            wall = 100.0 + newest / pace
            for dt_sim in (0.0, 0.005, 0.013):
                self.assertAlmostEqual(clock.at(wall + dt_sim / pace), newest + dt_sim,
                                       places=9)

    def test_late_messages_do_not_pull_it_back(self):
        """The newest messages arrive up to 50 ms late: the estimate follows the prompt ones
        (rospy.Time.now() would lag by up to 50 ms plus a period)."""
        rng = np.random.default_rng(3)
        delays = np.where(rng.random(60) < 0.5, rng.uniform(0.0, 0.05, 60), 0.0)
        delays[-3:] = [0.05, 0.04, 0.03]
        clock = SimClockExtrapolator()
        feed(clock, 1.0, 60, delays)
        true_now = 59 * PERIOD + 0.035       # a read just after the newest one arrived
        wall = 100.0 + true_now
        self.assertAlmostEqual(clock.at(wall), true_now, delta=0.003)   # the pace: 1 %

    def test_a_stalled_simulation_is_not_run_past_ten_periods(self):
        clock = SimClockExtrapolator()
        feed(clock, 1.0, 30, np.zeros(30))
        newest = 29 * PERIOD
        self.assertAlmostEqual(clock.at(100.0 + newest + 5.0), newest + 10 * PERIOD, places=9)

    def test_estimates_never_go_backwards_and_a_restart_clears(self):
        clock = SimClockExtrapolator()
        self.assertIsNone(clock.at(1.0))
        feed(clock, 1.0, 30, np.zeros(30))
        late = clock.at(100.0 + 29 * PERIOD + 1.0)          # capped at newest + ten periods
        self.assertGreaterEqual(clock.at(100.0 + 29 * PERIOD), late)
        clock.on_clock(200.0, 0.0)                           # sim time reset
        self.assertEqual(clock.restarts, 1)
        self.assertEqual(clock.at(200.001), 0.0)

    def test_bad_arguments(self):
        for kwargs in ({'window_s': 0.0}, {'bound_messages': 0}, {'max_ahead_periods': -1}):
            with self.assertRaises(ValueError):
                SimClockExtrapolator(**kwargs)


if __name__ == '__main__':
    unittest.main()
