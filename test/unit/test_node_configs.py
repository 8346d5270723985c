"""Start-up configuration of the small nodes: read from a plain dict, no master needed."""
import unittest

from assembly_line_nav.nodes import experiment_recorder, preflight, rviz_markers
from assembly_line_nav.ros.params import ConfigError, ParamReader


class TestRvizMarkersConfig(unittest.TestCase):
    def test_defaults_and_required(self):
        self.assertEqual(rviz_markers.read_config(ParamReader({'world_file': 'w.yaml'})),
                         ('w.yaml', 3.0))
        with self.assertRaises(ConfigError):
            rviz_markers.read_config(ParamReader({}))

    def test_bad_values_and_unknown_keys(self):
        for bad in ({'world_file': 'w.yaml', 'arrow_scale_s': -1.0},
                    {'world_file': 'w.yaml', 'arrow_scale_s': True},
                    {'world_file': 'w.yaml', 'arow_scale_s': 2.0}):
            with self.assertRaises(ConfigError):
                rviz_markers.read_config(ParamReader(bad))


class TestPreflightConfig(unittest.TestCase):
    def test_no_joint_check_needs_no_urdf(self):
        duration, topics, frames, joints_topic, joints = preflight.read_config(
            ParamReader({'duration_s': 2, 'joint_states_topic': '',
                         'topics': [['/a', 10.0]], 'frames': [['odom', 'base_footprint']]}), '')
        self.assertEqual((duration, joints_topic, joints), (2.0, '', []))
        self.assertEqual(len(topics), 1)
        self.assertEqual(len(frames), 1)

    def test_refusals(self):
        for bad in ({'duration_s': 0.0, 'joint_states_topic': ''},
                    {'duration_s': float('nan'), 'joint_states_topic': ''},
                    {'duration': 3.0, 'joint_states_topic': ''}):
            with self.assertRaises(ConfigError):
                preflight.read_config(ParamReader(bad), '')


class TestRecorderConfig(unittest.TestCase):
    def test_reads_topics_and_sensors(self):
        cfg = experiment_recorder.read_config(ParamReader(
            {'duration': 6, 'output': '/tmp/x.npz', 'optic_sensors': ['optic_fl'],
             'encoder_topic': '/enc'}))
        self.assertEqual(cfg['duration'], 6.0)
        self.assertEqual(cfg['topics']['encoder'], '/enc')
        self.assertEqual(cfg['optic_sensors'], ['optic_fl'])

    def test_refusals(self):
        for bad in ({'output': '/tmp/x.npz'},
                    {'duration': -1, 'output': '/tmp/x.npz'},
                    {'duration': 6, 'output': '/tmp/x.npz', 'optic_sensors': ['/optic_fl']},
                    {'duration': 6, 'output': '/tmp/x.npz', 'wall_timout': 3}):
            with self.assertRaises(ConfigError):
                experiment_recorder.read_config(ParamReader(bad))


if __name__ == '__main__':
    unittest.main()
