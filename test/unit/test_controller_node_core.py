"""The controller node's decisions without ROS: the lock-step wait policy, the joint-state
watchdog and the conversion of its inputs by name."""
import unittest

import numpy as np

from assembly_line_nav.control.controller_inputs import (
    InputError,
    JointStateWatchdog,
    SteeringAngles,
    surface_arrays,
)
from assembly_line_nav.control.lockstep import LockstepConfig, LockstepGate

MS = 1_000_000


class TestLockstepGate(unittest.TestCase):
    def test_off_by_default_and_without_compensation_no_surface_wait(self):
        self.assertFalse(LockstepGate(LockstepConfig()).active)
        gate = LockstepGate(LockstepConfig(surface=True), compensate=False)
        self.assertFalse(gate.active)
        self.assertTrue(gate.arrived(5 * MS))

    def test_waits_for_each_input_stamped_like_the_cycle(self):
        gate = LockstepGate(LockstepConfig(command=True, surface=True, timeout=0.3))
        self.assertTrue(gate.active)
        self.assertEqual(gate.timeout, 0.3)
        self.assertFalse(gate.arrived(20 * MS))
        gate.command_in(20 * MS)
        self.assertFalse(gate.arrived(20 * MS))
        gate.surface_in(20 * MS)
        self.assertTrue(gate.arrived(20 * MS))
        self.assertFalse(gate.arrived(40 * MS))
        gate.command_in(10 * MS)                 # a late older one does not go back
        self.assertEqual(gate.command_stamp_ns, 20 * MS)

    def test_first_stamp_is_no_miss_later_ones_are(self):
        gate = LockstepGate(LockstepConfig(command=True))
        gate.begin(0)
        self.assertFalse(gate.timed_out(0))      # t0 repeated while the nodes come up
        gate.begin(0)
        self.assertFalse(gate.timed_out(0))
        gate.begin(20 * MS)
        self.assertTrue(gate.timed_out(20 * MS))
        self.assertEqual(gate.misses, 1)
        self.assertEqual(gate.first_stamp_ns, 0)


class TestJointStateWatchdog(unittest.TestCase):
    def test_resets_once_per_silence_and_zeroes_while_silent(self):
        dog = JointStateWatchdog(0.2)
        self.assertEqual(dog.check(10.0), (False, False))   # nothing yet: not silent
        dog.feed(1.0)
        self.assertEqual(dog.check(1.2), (False, False))
        self.assertEqual(dog.check(1.25), (True, True))
        self.assertEqual(dog.check(1.30), (True, False))
        dog.feed(1.35)
        self.assertEqual(dog.check(1.4), (False, False))
        self.assertEqual(dog.check(1.6), (True, True))


class TestInputs(unittest.TestCase):
    WHEELS = ['fl', 'bl', 'br', 'fr']

    def test_steering_angles_by_name_whatever_the_order(self):
        angles = SteeringAngles(['s0', 's1'])
        np.testing.assert_array_equal(angles(['d0', 's1', 's0'], [9.0, 2.0, 1.0]), [1.0, 2.0])
        # the same number of names in another order is looked up again
        np.testing.assert_array_equal(angles(['s1', 's0', 'd0'], [2.0, 1.0, 9.0]), [1.0, 2.0])
        with self.assertRaisesRegex(InputError, 'lacks steering joints'):
            angles(['s0', 'd0'], [1.0, 2.0])
        with self.assertRaisesRegex(InputError, 'fewer positions'):
            angles(['s0', 's1'], [1.0])

    def test_surface_by_wheel_name(self):
        entries = [('fr', 0.4, 0.0, True, False), ('fl', 0.1, 0.2, True, False),
                   ('bl', 0.0, 0.0, False, True), ('br', 0.0, 0.0, False, False),
                   ('xx', 5.0, 5.0, True, False)]
        velocity, on_line, stale, unknown = surface_arrays(self.WHEELS, entries)
        np.testing.assert_array_equal(velocity, [[0.1, 0.2], [0, 0], [0, 0], [0.4, 0.0]])
        np.testing.assert_array_equal(on_line, [True, False, False, True])
        np.testing.assert_array_equal(stale, [False, True, False, False])
        self.assertEqual(unknown, ['xx'])

    def test_missing_wheel_refuses_the_message(self):
        with self.assertRaisesRegex(InputError, r"lacks wheels \['br'\]"):
            surface_arrays(self.WHEELS, [(w, 0.0, 0.0, False, False)
                                         for w in ('fl', 'bl', 'fr')])


if __name__ == '__main__':
    unittest.main()
