"""The controller node's parameters: every one typed and bounded, mistyped names refused."""
import os
import unittest

import yaml

from assembly_line_nav.common.package_paths import SOURCE_DIR
from assembly_line_nav.control.controller_params import CONTROLLER_PARAMS, read_config
from assembly_line_nav.control.undercarriage_controller import ControllerConfig
from assembly_line_nav.ros.params import ParamReader

from . import refusals


def shipped_config():
    with open(os.path.join(SOURCE_DIR, 'config', 'undercarriage_controller.yaml'),
              encoding='utf-8') as f:
        return yaml.safe_load(f)


class TestReadConfig(unittest.TestCase):
    def assert_refused(self, values, *fragments):
        return refusals.assert_refused(self, lambda: read_config(ParamReader(values)),
                                       *fragments)

    def test_defaults_and_shipped_file_agree(self):
        self.assertEqual(read_config(ParamReader({})), read_config(ParamReader(shipped_config())))
        config = read_config(ParamReader({}))
        self.assertEqual(config.controller, ControllerConfig())
        self.assertTrue(config.compensate)
        self.assertEqual(config.joint_state_timeout_s, 0.2)
        self.assertFalse(config.lockstep.command or config.lockstep.surface)
        self.assertEqual(config.lockstep.timeout, 0.3)

    def test_values_are_read_from_their_groups(self):
        config = read_config(ParamReader({
            'compensate': False, 'steer_ctrl': {'spring': 9.5}, 'limits': {'max_linear_speed': 0.3},
            'safety': {'joint_state_timeout_s': 0.5, 'max_dt': 0.2},
            'lockstep': {'command': True, 'timeout': 1}}))
        self.assertFalse(config.compensate)
        self.assertEqual(config.controller.spring, 9.5)
        self.assertEqual(config.controller.max_linear_speed, 0.3)
        self.assertEqual(config.controller.max_dt, 0.2)
        self.assertEqual(config.joint_state_timeout_s, 0.5)
        self.assertTrue(config.lockstep.command)
        self.assertEqual(config.lockstep.timeout, 1.0)

    def test_mistyped_group_stops_the_node(self):
        # issue 10 item 5: silently ignored before, the robot kept 1.2 m/s
        self.assert_refused({'limts': {'max_linear_speed': 0.3}}, '~limts/max_linear_speed',
                           'unknown')
        self.assert_refused({'limits': {'max_linear_sped': 0.3}}, '~limits/max_linear_sped')
        self.assert_refused({'lockstep': {'comand': True}}, '~lockstep/comand')
        self.assert_refused({'spring': 15.0}, '~spring')          # a field outside its group

    def test_wrong_types_are_named(self):
        self.assert_refused({'compensate': 'false'}, '~compensate', 'true or false', "'false'")
        self.assert_refused({'compensate': 1}, '~compensate')
        self.assert_refused({'limits': {'max_linear_speed': 'fast'}},
                           '~limits/max_linear_speed', 'm/s', "'fast'")
        self.assert_refused({'safety': {'joint_state_timeout_s': 'abc'}},
                           '~safety/joint_state_timeout_s', "'abc'")
        self.assert_refused({'steer_ctrl': {'spring': True}}, '~steer_ctrl/spring')
        self.assert_refused({'lockstep': {'surface': 'yes'}}, '~lockstep/surface')

    def test_bounds_are_named(self):
        self.assert_refused({'steer_ctrl': {'spring': -1.0}}, '~steer_ctrl/spring', '> 0')
        self.assert_refused({'safety': {'joint_state_timeout_s': 0.0}},
                           '~safety/joint_state_timeout_s', '> 0.0 s')
        self.assert_refused({'safety': {'cmd_timeout_s': float('nan')}}, '~safety/cmd_timeout_s')
        self.assert_refused({'limits': {'max_angular_speed': float('inf')}},
                           '~limits/max_angular_speed')
        self.assert_refused({'limits': {'wheel_deadband': -0.1}}, '~limits/wheel_deadband')
        self.assert_refused({'lockstep': {'timeout': 0}}, '~lockstep/timeout')
        self.assert_refused({'limits': {'align_zero_speed_error': 4.0}},
                           '~limits/align_zero_speed_error')
        self.assert_refused({'limits': {'align_full_speed_error': 1.3}},
                           '~limits/align_full_speed_error', '~limits/align_zero_speed_error')

    def test_every_field_has_a_group(self):
        self.assertEqual(set(CONTROLLER_PARAMS), set(ControllerConfig.__dataclass_fields__))


if __name__ == '__main__':
    unittest.main()
