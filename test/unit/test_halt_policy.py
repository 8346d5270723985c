"""The line-aware stand-still halt: never halts a robot holding still on a moving line."""
import unittest

from assembly_line_nav.control.halt_policy import HALT, RECOVER, HaltPolicy

ZERO = (0.0, 0.0, 0.0)
STATIC = ([False] * 4, [False] * 4)
MOVING = ([False, True, True, False], [False] * 4)


def run(policy, t0, t1, surface, twist=ZERO, dt=0.1):
    """Feed 10 Hz twists and surface reports over [t0, t1); the actions decided, applied."""
    actions = []
    n = int(round((t1 - t0) / dt))
    for i in range(n):
        t = t0 + i * dt
        policy.on_twist(t, twist)
        if surface is not None:
            policy.on_surface(t, *surface)
        action = policy.decide(t)
        if action is not None:
            policy.applied(action, t)
            actions.append((round(t, 3), action))
    return actions


class TestHaltPolicy(unittest.TestCase):
    def test_quiet_on_static_floor_halts_after_the_timeout_once(self):
        policy = HaltPolicy(stop_timeout_s=10.0)
        self.assertEqual(run(policy, 0.0, 30.0, STATIC), [(10.0, HALT)])
        self.assertTrue(policy.halted)

    def test_never_halts_holding_on_a_moving_line(self):
        policy = HaltPolicy(stop_timeout_s=10.0)
        self.assertEqual(run(policy, 0.0, 60.0, MOVING), [])

    def test_stale_or_missing_surface_data_never_halts(self):
        self.assertEqual(run(HaltPolicy(), 0.0, 30.0, ([False] * 4, [True, False, False, False])),
                         [])
        self.assertEqual(run(HaltPolicy(), 0.0, 30.0, None), [])
        self.assertEqual(run(HaltPolicy(), 0.0, 30.0, ([], [])), [], 'no wheels: unknown')

    def test_the_line_starting_recovers_a_halted_robot_at_once(self):
        policy = HaltPolicy(stop_timeout_s=10.0)
        run(policy, 0.0, 12.0, STATIC)
        self.assertEqual(run(policy, 12.0, 13.0, MOVING), [(12.0, RECOVER)])
        self.assertFalse(policy.halted)
        self.assertEqual(run(policy, 13.0, 40.0, MOVING), [])

    def test_a_twist_above_the_threshold_recovers_and_resets_the_timer(self):
        policy = HaltPolicy(stop_threshold=0.001, stop_timeout_s=10.0)
        run(policy, 0.0, 12.0, STATIC)
        self.assertEqual(run(policy, 12.0, 12.5, STATIC, twist=(0.0, 0.0, 0.002)),
                         [(12.0, RECOVER)])
        self.assertEqual(run(policy, 12.5, 22.0, STATIC), [])
        (t, action), = run(policy, 22.0, 23.0, STATIC)
        self.assertEqual(action, HALT)
        self.assertAlmostEqual(t, 22.4, delta=0.11, msg='10 s after the last twist (12.4 s)')

    def test_a_twist_at_the_threshold_is_quiet(self):
        policy = HaltPolicy(stop_threshold=0.001, stop_timeout_s=1.0)
        self.assertEqual(run(policy, 0.0, 2.0, STATIC, twist=(0.001, -0.001, 0.0)), [(1.0, HALT)])

    def test_a_failed_action_is_retried_after_retry_s(self):
        policy = HaltPolicy(stop_timeout_s=1.0, retry_s=2.0)
        for i in range(11):
            policy.on_surface(i * 0.1, *STATIC)
        self.assertEqual(policy.decide(1.0), HALT)
        policy.failed(1.0)
        policy.on_surface(2.0, *STATIC)
        self.assertIsNone(policy.decide(2.0))
        policy.on_surface(3.0, *STATIC)
        self.assertEqual(policy.decide(3.0), HALT)

    def test_wheel_commands_stopping_halt_at_once_even_on_a_moving_line(self):
        policy = HaltPolicy(stop_timeout_s=10.0, command_timeout_s=0.5)
        for i in range(20):         # commands at 20 Hz for 1 s, holding on the moving line
            t = i * 0.05
            policy.on_wheel_command(t)
            policy.on_surface(t, *MOVING)
            self.assertIsNone(policy.decide(t))
        self.assertIsNone(policy.decide(1.4), 'a gap of 0.45 s is not yet a loss')
        self.assertEqual(policy.decide(1.5), HALT)
        self.assertEqual(policy.reason, 'wheel commands lost')
        policy.applied(HALT, 1.5)
        # the line still moving and twists arriving: no recovery while commands are missing
        self.assertEqual(run(policy, 1.5, 5.0, MOVING, twist=(0.1, 0.0, 0.0)), [])
        policy.on_wheel_command(5.0)
        self.assertEqual(policy.decide(5.0), RECOVER)
        self.assertEqual(policy.reason, 'wheel commands back')

    def test_no_commands_ever_seen_is_not_a_loss(self):
        policy = HaltPolicy(stop_timeout_s=10.0, command_timeout_s=0.5)
        self.assertEqual(run(policy, 0.0, 30.0, MOVING), [])

    def test_a_stand_still_halt_waits_for_commands_before_recovering(self):
        policy = HaltPolicy(stop_timeout_s=1.0, command_timeout_s=0.5)
        for i in range(16):
            policy.on_wheel_command(i * 0.1)
            policy.on_surface(i * 0.1, *STATIC)
        self.assertEqual(policy.decide(1.5), HALT)
        self.assertEqual(policy.reason, 'stand still')
        policy.applied(HALT, 1.5)
        policy.on_surface(3.0, *MOVING)     # the line starts, but the bridge has gone
        self.assertIsNone(policy.decide(3.0))
        policy.on_wheel_command(3.1)
        self.assertEqual(policy.decide(3.1), RECOVER)
        self.assertEqual(policy.reason, 'motion')

    def test_bad_settings_are_refused(self):
        for kwargs in ({'stop_timeout_s': 0.0}, {'stop_threshold': float('nan')},
                       {'surface_timeout_s': -1.0}, {'command_timeout_s': 0.0}):
            with self.assertRaises(ValueError):
                HaltPolicy(**kwargs)


if __name__ == '__main__':
    unittest.main()
