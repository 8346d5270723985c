"""WheelCommands -> joint-group vector, matched by name."""
import unittest

import numpy as np

from assembly_line_nav.control.drive_interface import DriveInterfaceError, group_velocity_vector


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
        with self.assertRaises(ValueError):
            group_velocity_vector(['s0'], ['s0'], [1.0, 2.0], [], [])


if __name__ == '__main__':
    unittest.main()
