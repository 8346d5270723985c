"""Start-up configuration of the small nodes: read from a plain dict, no master needed."""
import functools
import os
import tempfile
import unittest

from assembly_line_nav.nodes import experiment_recorder, preflight, rviz_markers
from assembly_line_nav.ros.params import ParamReader

from . import refusals


def refused(test, read, values, *fragments):
    """``read(ParamReader(values))`` is refused with one line naming the parameter."""
    return refusals.assert_refused(test, functools.partial(read, ParamReader(values)),
                                   *fragments)


class TestRvizMarkersConfig(unittest.TestCase):
    def test_defaults_and_required(self):
        self.assertEqual(rviz_markers.read_config(ParamReader({'world_file': 'w.yaml'})),
                         ('w.yaml', 3.0))
        refused(self, rviz_markers.read_config, {}, '~world_file', 'required')

    def test_unreadable_world_file_names_the_parameter(self):
        # found by the fault suite (test/fault): a non-YAML ~world_file was a traceback (exit
        # 1) and a missing one a bare OSError message that did not name the parameter
        with tempfile.TemporaryDirectory() as tmp:
            not_yaml = os.path.join(tmp, 'not_yaml.yaml')
            with open(not_yaml, 'w') as f:
                f.write('line: [unclosed, {flow\n')
            for path, words in ((not_yaml, ('~world_file', 'not valid YAML')),
                                (os.path.join(tmp, 'missing.yaml'),
                                 ('~world_file', 'cannot read'))):
                with self.subTest(path=path):
                    refusals.assert_refused(
                        self, functools.partial(rviz_markers.RvizMarkers, path, 3.0), *words)

    def test_bad_values_and_unknown_keys(self):
        for bad, words in (({'arrow_scale_s': -1.0}, ('~arrow_scale_s', '> 0')),
                           ({'arrow_scale_s': True}, ('~arrow_scale_s', 'True')),
                           ({'arow_scale_s': 2.0}, ('unknown', '~arow_scale_s'))):
            with self.subTest(bad=bad):
                refused(self, rviz_markers.read_config, dict(bad, world_file='w.yaml'), *words)


class TestPreflightConfig(unittest.TestCase):
    def test_no_joint_check_needs_no_urdf(self):
        duration, topics, frames, joints_topic, joints = preflight.read_config(
            ParamReader({'duration_s': 2, 'joint_states_topic': '',
                         'topics': [['/a', 10.0]], 'frames': [['odom', 'base_footprint']]}), '')
        self.assertEqual((duration, joints_topic, joints), (2.0, '', []))
        self.assertEqual(len(topics), 1)
        self.assertEqual(len(frames), 1)

    def test_refusals(self):
        def read(params):
            return preflight.read_config(params, '')

        for bad, words in (({'duration_s': 0.0}, ('~duration_s', '> 0')),
                           ({'duration_s': float('nan')}, ('~duration_s', 'nan')),
                           ({'duration': 3.0}, ('unknown', '~duration '))):
            with self.subTest(bad=bad):
                refused(self, read, dict(bad, joint_states_topic=''), *words)


class TestRecorderConfig(unittest.TestCase):
    def test_reads_topics_and_sensors(self):
        cfg = experiment_recorder.read_config(ParamReader(
            {'duration': 6, 'output': '/tmp/x.npz', 'optic_sensors': ['optic_fl'],
             'encoder_topic': '/enc'}))
        self.assertEqual(cfg['duration'], 6.0)
        self.assertEqual(cfg['topics']['encoder'], '/enc')
        self.assertEqual(cfg['optic_sensors'], ['optic_fl'])

    def test_refusals(self):
        for bad, words in (({}, ('~duration', 'required')),
                           ({'duration': -1}, ('~duration', '> 0')),
                           ({'duration': 6, 'optic_sensors': ['/optic_fl']},
                            ('~optic_sensors', 'leading slash')),
                           ({'duration': 6, 'wall_timout': 3}, ('unknown', '~wall_timout'))):
            with self.subTest(bad=bad):
                refused(self, experiment_recorder.read_config, dict(bad, output='/tmp/x.npz'),
                        *words)


if __name__ == '__main__':
    unittest.main()
