"""Our launch/config against cob's raw3 bringup, whose facts are data in config/cob/facts.yaml.

The launch files are read with roslaunch's own loader (what `roslaunch --dump-params`/`--nodes`
print), so the check sees the parameters and remappings the robot would get.
"""
import os
import sys
import unittest
from unittest import mock

import rosgraph.names
import roslaunch.config
import yaml

from assembly_line_nav.common.package_paths import SOURCE_DIR
from assembly_line_nav.nodes.stand_still_halt import read_config as read_halt_config
from assembly_line_nav.ros.params import ParamReader
from assembly_line_nav.sim.cob_base_standin import (
    ControllerManagerStandin,
    HaltDetectorRule,
    load_facts,
)

FACTS = load_facts()
BRINGUP = os.path.join(SOURCE_DIR, 'launch', 'bringup.launch')


def load_launch(path, *args):
    with mock.patch.object(sys, 'argv', ['roslaunch', *args]):
        return roslaunch.config.load_config_default([path], None, verbose=False)


def resolve(node, name):
    """The global name ``name`` of ``node`` resolves to, after its remappings."""
    caller = rosgraph.names.ns_join(node.namespace, node.name)
    mappings = {rosgraph.names.resolve_name(k, caller): rosgraph.names.resolve_name(v, caller)
                for k, v in node.remap_args}
    resolved = rosgraph.names.resolve_name(name, caller)
    return mappings.get(resolved, resolved)


def read_yaml(*parts):
    with open(os.path.join(SOURCE_DIR, *parts)) as f:
        return yaml.safe_load(f)


class TestBringupAgainstCob(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.config = load_launch(BRINGUP)
        cls.nodes = {rosgraph.names.ns_join(n.namespace, n.name): n for n in cls.config.nodes}

    def param(self, name):
        return self.config.params[name].value

    def test_our_controller_is_loaded_in_cobs_controller_manager_namespace(self):
        ns = FACTS['controller_manager']['config_namespace']
        self.assertEqual(self.param(f'{ns}/wheel_velocity_controller/type'),
                         'velocity_controllers/JointGroupVelocityController')
        self.assertEqual(self.param(f'{ns}/wheel_velocity_controller/required_drive_mode'),
                         FACTS['controller_manager']['required_drive_mode_velocity'])

    def test_spawn_list_is_joint_state_controller_and_ours_never_cobs(self):
        spawners = [n for n in self.config.nodes if n.type == 'spawner']
        self.assertEqual(len(spawners), 1)
        spawner = spawners[0]
        self.assertEqual(spawner.namespace.rstrip('/'), FACTS['controller_manager']['namespace'])
        spawned = spawner.args.split()
        self.assertEqual(spawned, ['joint_state_controller', 'wheel_velocity_controller'])
        for name in FACTS['controller_manager']['must_not_run']:
            self.assertNotIn(name, spawned)
            self.assertNotIn(f'/base/{name}/type', self.config.params)
        halt = self.nodes['/base/stand_still_halt']
        policy, controllers, _ = read_halt_config(ParamReader(self.node_params(halt)))
        self.assertEqual(controllers, ['joint_state_controller', 'wheel_velocity_controller'])

    def node_params(self, node):
        prefix = rosgraph.names.ns_join(node.namespace, node.name) + '/'
        out = {}
        for name, p in self.config.params.items():
            if name.startswith(prefix):
                parts = name[len(prefix):].split('/')
                d = out
                for part in parts[:-1]:
                    d = d.setdefault(part, {})
                d[parts[-1]] = p.value
        return out

    def test_twist_in_stays_cobs_wheel_commands_move_off_cobs_topic(self):
        controller = self.nodes['/base/twist_controller']
        self.assertEqual(resolve(controller, '~command'), FACTS['topics']['twist_command']['name'])
        ours = resolve(controller, '~wheel_commands')
        self.assertNotEqual(ours, FACTS['topics']['cob_wheel_commands']['name'])
        self.assertEqual(resolve(self.nodes['/base/wheel_command_bridge'], 'wheel_commands'), ours)
        self.assertEqual(resolve(self.nodes['/base/wheel_command_bridge'], 'command'),
                         '/base/wheel_velocity_controller/command')
        self.assertEqual(self.param('/base/wheel_command_bridge/joints_param'),
                         '/base/wheel_velocity_controller/joints')
        for node in self.config.nodes:
            for _, target in node.remap_args:
                self.assertNotEqual(target, FACTS['topics']['cob_wheel_commands']['name'],
                                    f'{node.name} uses cob\'s WheelCommands topic')

    def test_joint_states_from_the_drivers(self):
        topic = FACTS['topics']['driver_joint_states']['name']
        for name in ('/base/twist_controller', '/odometry'):
            self.assertEqual(resolve(self.nodes[name], 'joint_states'), topic, name)

    def test_one_odometry_parent_with_the_frame_as_an_argument(self):
        self.assertEqual(self.param('/odometry/odom_frame'), 'odom')
        self.assertTrue(self.param('/odometry/publish_tf'))
        cob = load_launch(BRINGUP, 'odom_frame:=' + FACTS['tf']['cob_odometry_parent'])
        for node in ('odometry', 'scan_matcher'):
            self.assertEqual(cob.params[f'/{node}/odom_frame'].value, 'odom_combined')
        self.assertEqual(cob.params['/odometry/base_frame'].value, FACTS['tf']['base_frame'])

    def test_no_second_robot_state_publisher(self):
        self.assertNotIn(FACTS['robot_description']['state_publisher_node'], self.nodes)
        self.assertNotIn('robot_state_publisher', {n.type for n in self.config.nodes})
        self.assertNotIn('/robot_description', self.config.params)


class TestHaltHandling(unittest.TestCase):
    HOLD_S = 8 * 3600.0      # a shift holding still on a moving line

    def rule(self, params):
        h = FACTS['halt_detector']
        return HaltDetectorRule(params.get('stop_threshold', h['stop_threshold']),
                                params.get('stop_timeout', h['stop_timeout_s']),
                                params.get('stuck_threshold', h['stuck_threshold_rad']),
                                h['stuck_time_s'])

    def hold(self, rule, seconds, dt=1.0):
        for i in range(int(seconds / dt)):
            rule.on_twist(i * dt, (0.0, 0.0, 0.0))
            rule.on_steer_errors(i * dt, [3.14159, 0.0, 0.0, 0.0])
            if rule.decide(i * dt) == 'halt':
                return i * dt
        return None

    def test_raw3s_halt_detector_halts_a_hold(self):
        """The issue's failure, reproduced by the stand-in rule with raw3's values."""
        self.assertEqual(self.hold(self.rule({}), 60.0), 2.0, 'stuck rule first')
        rule = self.rule({'stuck_threshold': 10.0})
        self.assertEqual(self.hold(rule, 60.0), FACTS['halt_detector']['stop_timeout_s'])

    def test_the_off_config_never_halts_a_hold(self):
        off = read_yaml('config', 'cob', 'halt_detector_off.yaml')
        self.assertEqual(set(off), {'stop_threshold', 'stop_timeout', 'stuck_threshold'})
        for key, value in off.items():
            self.assertIsInstance(value, float, f'{key}: {value!r} (YAML 1.1 needs 1.0e+9)')
        self.assertIsNone(self.hold(self.rule(off), self.HOLD_S, dt=60.0))

    def test_our_stand_still_halt_keeps_raws3_stop_rule_values(self):
        policy, controllers, _ = read_halt_config(ParamReader(
            read_yaml('config', 'cob', 'stand_still_halt.yaml')))
        self.assertEqual(policy['stop_threshold'], FACTS['halt_detector']['stop_threshold'])
        self.assertEqual(policy['stop_timeout_s'], FACTS['halt_detector']['stop_timeout_s'])
        self.assertNotIn('twist_controller', controllers)

    def test_stand_still_halt_refuses_to_start_cobs_controller(self):
        with self.assertRaisesRegex(Exception, 'twist_controller'):
            read_halt_config(ParamReader({'controllers_after_recover': ['twist_controller']}))
        with self.assertRaisesRegex(Exception, '~stop_timout_s'):
            read_halt_config(ParamReader({'stop_timout_s': 1.0}))


class TestControllerManagerStandin(unittest.TestCase):
    def manager(self, extra=None):
        params = {'joint_state_controller': {'type': 'joint_state_controller/JointStateController'}}
        params.update(read_yaml('config', 'hardware.yaml'))
        params.update(extra or {})
        return ControllerManagerStandin(params.get, ['joint_state_controller/JointStateController',
                                                     'velocity_controllers/JointGroupVelocityController'])

    def test_our_sequence_loads_and_switches(self):
        cm = self.manager()
        self.assertTrue(cm.load('joint_state_controller'))
        self.assertTrue(cm.load('wheel_velocity_controller'))
        self.assertTrue(cm.switch(['joint_state_controller', 'wheel_velocity_controller'], []))
        self.assertEqual({n for n, s, _ in cm.states() if s == 'running'},
                         {'joint_state_controller', 'wheel_velocity_controller'})

    def test_no_drive_mode_no_switch_and_unset_controllers_do_not_load(self):
        cm = self.manager({'wheel_velocity_controller': {
            'type': 'velocity_controllers/JointGroupVelocityController', 'joints': ['a']}})
        self.assertTrue(cm.load('wheel_velocity_controller'))
        self.assertFalse(cm.switch(['wheel_velocity_controller'], []))
        self.assertFalse(cm.load('twist_controller'))

    def test_halt_stops_everything_until_recovered(self):
        cm = self.manager()
        cm.load('wheel_velocity_controller')
        cm.switch(['wheel_velocity_controller'], [])
        cm.halt()
        self.assertEqual(cm.running, set())
        self.assertFalse(cm.switch(['wheel_velocity_controller'], []))
        cm.recover()
        self.assertTrue(cm.switch(['wheel_velocity_controller'], []))


if __name__ == '__main__':
    unittest.main()
