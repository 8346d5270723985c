"""Shared helpers: SE(2) maths, message conversions, and the strict parameter reader."""
import math
import unittest

import numpy as np
from genpy import Time
from geometry_msgs.msg import Quaternion

from assembly_line_nav.common.se2 import (
    planar_covariance_3x3,
    planar_covariance_6x6,
    quaternion_from_yaw,
    quaternion_matrix,
    rotation_2d,
    wrap_angle,
    yaw_from_quaternion,
)
from assembly_line_nav.ros.conversions import diagnostic_array, quaternion_msg, rotation_of, yaw_of
from assembly_line_nav.ros.params import REQUIRED, ParamReader, coerce

from . import refusals


def rospy_time(seconds):
    return Time.from_sec(seconds)


class TestSE2(unittest.TestCase):
    def test_wrap_angle_range_and_types(self):
        self.assertAlmostEqual(wrap_angle(3 * math.pi / 2), -math.pi / 2)
        self.assertAlmostEqual(wrap_angle(math.pi), -math.pi)  # [-pi, pi)
        self.assertIsInstance(wrap_angle(0.5), float)
        out = wrap_angle(np.array([0.0, 2 * math.pi + 0.1, -7.0]))
        np.testing.assert_allclose(out, [0.0, 0.1, -7.0 + 2 * math.pi], atol=1e-12)

    def test_yaw_quaternion_round_trip(self):
        for yaw in np.linspace(-3.1, 3.1, 13):
            self.assertAlmostEqual(yaw_from_quaternion(*quaternion_from_yaw(yaw)), yaw)
            self.assertAlmostEqual(yaw_of(quaternion_msg(yaw)), yaw)

    def test_quaternion_matrix_agrees_with_rotation_2d(self):
        yaw = 0.7
        m = quaternion_matrix(*quaternion_from_yaw(yaw))
        np.testing.assert_allclose(m[:2, :2], rotation_2d(yaw), atol=1e-12)
        np.testing.assert_allclose(rotation_of(Quaternion(0, 0, 0, 2.0)), np.eye(3))  # normalised
        with self.assertRaises(ValueError):
            quaternion_matrix(0.0, 0.0, 0.0, 0.0)

    def test_diagnostic_array_has_one_status_with_string_values(self):
        msg = diagnostic_array('odometry', 'base', 1, 'no joint states yet',
                               {'ticks': 3, 'distance': '0.500'}, rospy_time(2.5))
        (st,) = msg.status
        self.assertEqual((st.name, st.hardware_id, st.level, st.message),
                         ('odometry', 'base', 1, 'no joint states yet'))
        self.assertEqual([(kv.key, kv.value) for kv in st.values],
                         [('ticks', '3'), ('distance', '0.500')])
        self.assertEqual(msg.header.stamp.to_sec(), 2.5)

    def test_planar_covariance_layout(self):
        c3 = np.array([[1.0, 0.1, 0.2], [0.1, 2.0, 0.3], [0.2, 0.3, 3.0]])
        c36 = planar_covariance_6x6(c3)
        self.assertEqual(len(c36), 36)
        self.assertEqual(c36[5 * 6 + 5], 3.0)    # yaw, yaw
        self.assertEqual(c36[0 * 6 + 5], 0.2)    # x, yaw
        np.testing.assert_array_equal(planar_covariance_3x3(c36), c3)


class TestCoerce(unittest.TestCase):
    def assert_refused(self, value, kind, **checks):
        return refusals.assert_refused(self, lambda: coerce('group/name', value, kind, **checks),
                                       '~group/name')

    def test_bool_is_strict(self):
        self.assertIs(coerce('b', False, bool), False)
        for bad in ('false', 1, 0, None):
            self.assert_refused(bad, bool)

    def test_float_refuses_bool_string_nan_inf(self):
        self.assertEqual(coerce('f', 3, float), 3.0)
        for bad in (True, 'fast', float('nan'), float('inf'), None):
            self.assert_refused(bad, float)
        self.assertEqual(coerce('f', float('inf'), float, allow_inf=True), float('inf'))

    def test_int_refuses_fraction_and_bool(self):
        self.assertEqual(coerce('i', 4.0, int), 4)
        for bad in (1.5, True, '4', float('nan')):
            self.assert_refused(bad, int)

    def test_bounds_and_choices_are_named(self):
        msg = self.assert_refused(-1.0, float, low=0.0, low_inclusive=False, unit='s')
        self.assertIn('> 0.0 s', msg)
        msg = self.assert_refused(1.5, float, low=-1.0, high=1.0)
        self.assertIn('[-1.0, 1.0]', msg)
        msg = self.assert_refused(0.5, float, choices=(-1.0, 1.0))
        self.assertIn('one of -1.0, 1.0', msg)
        self.assertEqual(coerce('d', 1.0, float, choices=(-1.0, 1.0)), 1.0)

    def test_string_not_empty_unless_allowed(self):
        self.assert_refused('', str)
        self.assert_refused(123, str)
        self.assertEqual(coerce('s', '', str, allow_empty=True), '')


class TestParamReader(unittest.TestCase):
    def test_nested_names_defaults_and_required(self):
        p = ParamReader({'limits': {'max_linear_speed': 0.3}, 'compensate': True})
        self.assertEqual(p.get('limits/max_linear_speed', 1.2, float), 0.3)
        self.assertEqual(p.get('limits/max_angular_speed', 1.5, float), 1.5)
        self.assertIs(p.get('compensate', True, bool), True)
        refusals.assert_refused(self, lambda: p.get('port', REQUIRED, str), '~port is required')
        p.check_unknown()

    def test_mistyped_group_is_unknown(self):
        p = ParamReader({'limts': {'max_linear_speed': 0.3}, 'compensate': True})
        p.get('limits/max_linear_speed', 1.2, float)
        p.get('compensate', True, bool)
        refusals.assert_refused(self, p.check_unknown, 'unknown', '~limts/max_linear_speed')

    def test_a_group_read_whole_covers_its_keys(self):
        p = ParamReader({'faults': {'a': 1, 'b': {'c': 2}}, 'empty': {}}, ignore=('extra',))
        p.get('faults', {}, dict)
        p.check_unknown()

    def test_not_a_mapping(self):
        refusals.assert_refused(self, lambda: ParamReader(5), 'mapping', '5')


if __name__ == '__main__':
    unittest.main()
