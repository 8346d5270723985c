"""WheelCommands -> joint-group vector, matched by name."""
import functools
import unittest

import numpy as np

from assembly_line_nav.control.drive_interface import (
    CommandWatchdog,
    DriveInterfaceError,
    group_velocity_vector,
    joint_order,
)
from assembly_line_nav.nodes.wheel_command_bridge import read_config
from assembly_line_nav.ros.params import ParamReader

from . import refusals


class TestGroupVector(unittest.TestCase):
    def test_order_follows_the_group_not_the_message(self):
        out = group_velocity_vector(['d1', 's0', 's1', 'd0'], ['s1', 's0'], [1.0, 2.0],
                                    ['d0', 'd1'], [3.0, 4.0])
        np.testing.assert_array_equal(out, [4.0, 2.0, 1.0, 3.0])

    def test_missing_joint_and_nan_are_refused(self):
        with self.assertRaisesRegex(DriveInterfaceError, 'd9'):
            group_velocity_vector(['s0', 'd9'], ['s0'], [1.0], ['d0'], [1.0])
        with self.assertRaisesRegex(DriveInterfaceError, 'non-finite'):
            group_velocity_vector(['s0', 'd0'], ['s0'], [float('nan')], ['d0'], [1.0])
        with self.assertRaisesRegex(DriveInterfaceError, '1 steering joint names but 2'):
            group_velocity_vector(['s0'], ['s0'], [1.0, 2.0], [], [])


class TestWatchdog(unittest.TestCase):
    def test_expires_after_the_timeout_only_once_fed(self):
        dog = CommandWatchdog(0.2)
        self.assertFalse(dog.expired(100.0))
        dog.feed(1.0)
        self.assertFalse(dog.expired(1.2))
        self.assertTrue(dog.expired(1.21))
        dog.feed(1.3)
        self.assertFalse(dog.expired(1.4))


class TestBridgeConfig(unittest.TestCase):
    JOINTS = ['fl_caster_rotation_joint', 'fl_caster_r_wheel_joint']

    def read(self, values, globals_=None):
        return read_config(ParamReader(values), (globals_ or {}).__getitem__)

    def test_joints_directly_or_through_a_parameter(self):
        self.assertEqual(self.read({'joints': self.JOINTS}), (self.JOINTS, 0.2))
        self.assertEqual(self.read({'joints_param': '/d/joints', 'timeout_s': 0.5},
                                   {'/d/joints': self.JOINTS}), (self.JOINTS, 0.5))

    def test_bad_configs_are_named(self):
        cases = [({}, '~joints_param'),
                 ({'joints_param': '/d/joints'}, "'/d/joints', which is not set"),
                 ({'joints': []}, '~joints'),
                 ({'joints': ['a', 3]}, '~joints'),
                 ({'joints': ['a', 'a']}, 'more than once'),
                 ({'joints': self.JOINTS, 'timeout_s': 0}, '~timeout_s'),
                 ({'joints': self.JOINTS, 'timeout_s': 'abc'}, '~timeout_s'),
                 ({'joints': self.JOINTS, 'timout_s': 0.2}, '~timout_s'),
                 ({'joints': self.JOINTS, 'joints_param': '/d/joints'}, 'not both')]
        for values, fragment in cases:
            with self.subTest(values=values):
                refusals.assert_refused(self, functools.partial(self.read, values), fragment)
        refusals.assert_refused(
            self, lambda: self.read({'joints_param': '/d/joints'}, {'/d/joints': 'fl'}),
            '/d/joints must be a non-empty list')
        self.assertEqual(joint_order(['a', 'b'], '~joints'), ['a', 'b'])


if __name__ == '__main__':
    unittest.main()
