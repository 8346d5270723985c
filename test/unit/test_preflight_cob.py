"""preflight's checks for cob's base: the controllers in /base and a single tf parent."""
import unittest

import yaml

from assembly_line_nav.common.package_paths import SOURCE_DIR
from assembly_line_nav.nodes.preflight import read_config
from assembly_line_nav.ros.params import ConfigError, ParamReader
from assembly_line_nav.ros.preflight import (
    ControllerCheck,
    PreflightConfigError,
    controller_results,
    parse_controller_check,
    single_parent_result,
)

from . import refusals

CHECK = ControllerCheck('/base', ('joint_state_controller', 'wheel_velocity_controller'),
                        ('twist_controller', 'odometry_controller'))


class TestControllerChecks(unittest.TestCase):
    def test_ours_running_cobs_not(self):
        results = controller_results(CHECK, {'joint_state_controller': 'running',
                                             'wheel_velocity_controller': 'running',
                                             'twist_controller': 'stopped'})
        self.assertEqual([r.ok for r in results], [True] * 4)
        self.assertEqual(results[3].measured, 'not loaded')

    def test_cobs_twist_controller_running_fails(self):
        results = controller_results(CHECK, {'joint_state_controller': 'running',
                                             'wheel_velocity_controller': 'stopped',
                                             'twist_controller': 'running'})
        failed = [r.name for r in results if not r.ok]
        self.assertEqual(failed, ['controller wheel_velocity_controller (/base/controller_manager)',
                                  'controller twist_controller (/base/controller_manager)'])

    def test_no_controller_manager_fails_once(self):
        (result,) = controller_results(CHECK, None, 'timeout exceeded while waiting')
        self.assertFalse(result.ok)
        self.assertIn('timeout', result.measured)

    def test_parsing(self):
        self.assertIsNone(parse_controller_check(ParamReader({})))
        check = parse_controller_check(ParamReader({'controllers': {
            'namespace': '/base/', 'running': ['a'], 'not_running': ['b']}}))
        self.assertEqual(check, ControllerCheck('/base', ('a',), ('b',)))
        for bad in ({'namespace': 'base'}, {'running': ['a']},
                    {'namespace': '/base', 'running': ['a'], 'not_running': ['a']},
                    {'namespace': '/base', 'running': 'a'}):
            with self.assertRaises((PreflightConfigError, ConfigError)):
                parse_controller_check(ParamReader({'controllers': bad}))


class TestSingleParent(unittest.TestCase):
    def test_exactly_one_parent(self):
        self.assertTrue(single_parent_result('base_footprint', {'odom'}).ok)
        two = single_parent_result('base_footprint', {'odom_combined', 'odom'})
        self.assertFalse(two.ok)
        self.assertEqual(two.measured, 'odom, odom_combined')
        self.assertFalse(single_parent_result('base_footprint', set()).ok)


class TestConfig(unittest.TestCase):
    def test_the_calibration_check_is_asked_for_on_the_robot_only(self):
        base = {'joint_states_topic': ''}
        self.assertFalse(read_config(ParamReader(dict(base)), '').px4flow_calibration)
        with open(f'{SOURCE_DIR}/config/cob/preflight.yaml', encoding='utf-8') as f:
            robot = yaml.safe_load(f)
        self.assertIs(robot['px4flow_require_calibration'], True)
        config = read_config(ParamReader(dict(base, px4flow_require_calibration=True)), '')
        self.assertTrue(config.px4flow_calibration)
        refusals.assert_refused(
            self, lambda: read_config(ParamReader(dict(base, px4flow_require_calibration=1)),
                                      ''), '~px4flow_require_calibration')

    def test_read_config_keeps_its_five_values_and_adds_the_cob_checks(self):
        config = read_config(ParamReader({
            'joint_states_topic': '', 'single_parent_frames': ['base_footprint'],
            'controllers': {'namespace': '/base', 'running': ['x'], 'not_running': ['y']}}), '')
        duration, topics, frames, joints_topic, joints = config
        self.assertEqual(config.single_parent, ('base_footprint',))
        self.assertEqual(config.controllers.namespace, '/base')
        refusals.assert_refused(
            self, lambda: read_config(ParamReader({'joint_states_topic': '',
                                                   'controlers': {'namespace': '/base'}}), ''),
            'unknown', '~controlers/namespace')
        with self.assertRaises(PreflightConfigError):
            read_config(ParamReader({'joint_states_topic': '',
                                     'single_parent_frames': ['/base_footprint']}), '')


if __name__ == '__main__':
    unittest.main()
