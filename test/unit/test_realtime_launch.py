"""launch/realtime.launch as bringup.launch and experiment.launch include it: every
``~realtime_priority`` it sets belongs to a node the launch starts, and each node of the on-board
loop gets one (read with roslaunch's own loader, as `roslaunch --dump-params` prints it)."""
import os
import unittest

import rosgraph.names

from assembly_line_nav.common.package_paths import SOURCE_DIR

from .test_cob_contract import BRINGUP, load_launch

EXPERIMENT = os.path.join(SOURCE_DIR, 'launch', 'experiment.launch')
ONBOARD = os.path.join(SOURCE_DIR, 'experiments', 'onboard_sim.launch')
SCENARIO = os.path.join(SOURCE_DIR, 'config', 'scenarios', 'hold_on_onboard.yaml')

#: The node types of the on-board loop, each of which reads ~realtime_priority.
LOOP = {'px4flow_node', 'surface_velocity_estimator', 'scan_matcher', 'odometry',
        'localization_fusion', 'undercarriage_controller', 'wheel_command_bridge'}


def priorities(config):
    """{node name: priority} of every */realtime_priority parameter."""
    tail = '/realtime_priority'
    return {name[:-len(tail)]: p.value for name, p in config.params.items()
            if name.endswith(tail) and not name.startswith('/experiment/')}


def nodes(config):
    return {rosgraph.names.ns_join(n.namespace, n.name): n for n in config.nodes}


class RealtimeLaunchTest(unittest.TestCase):
    def test_bringup_sets_every_loop_node_and_nothing_else(self):
        for arg, want in (([], 0), (['realtime_priority:=20'], 20)):
            with self.subTest(arg=arg):
                config = load_launch(BRINGUP, *arg)
                started = nodes(config)
                got = priorities(config)
                self.assertEqual(set(got.values()), {want})
                self.assertLessEqual(set(got), set(started), 'a priority for no node')
                loop = {name for name, n in started.items() if n.type in LOOP}
                self.assertEqual(set(got), loop)
                self.assertEqual(len(loop), len(LOOP))

    def experiment(self, *args):
        return load_launch(EXPERIMENT, f'scenario:={SCENARIO}', 'duration:=1',
                           'record_file:=/tmp/unused.npz', f'extra_launch:={ONBOARD}', *args)

    def test_an_experiment_sets_the_loop_the_simulator_and_the_follower(self):
        self.assertEqual(priorities(self.experiment()), {})
        config = self.experiment('realtime_priority:=20')
        started = nodes(config)
        got = priorities(config)
        self.assertEqual(set(got.values()), {20})
        self.assertLessEqual(set(got), set(started), 'a priority for no node')
        want = {name for name, n in started.items()
                if n.type in LOOP | {'line_sim', 'path_follower'}}
        self.assertEqual(set(got), want)
        self.assertNotIn('/experiment_recorder', got)   # ground truth waits its turn
        self.assertIn('/line_sim', got)

    def test_the_onboard_scenarios_ask_for_it(self):
        import yaml
        for name in ('hold_on_onboard', 'hold_straddle_onboard', 'traverse_onboard',
                     'traverse_faults_onboard'):
            with open(os.path.join(SOURCE_DIR, 'config', 'scenarios', name + '.yaml')) as f:
                exp = yaml.safe_load(f)['experiment']
            self.assertEqual(exp['launch_args']['realtime_priority'], 20, name)
            self.assertGreater(exp['real_time_factor'], 0, name)


if __name__ == '__main__':
    unittest.main()
