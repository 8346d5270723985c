"""Start-up configuration of the localization nodes, read from a plain dict (no master):
defaults, refusals with one line naming the parameter, unknown names at any depth."""
import os
import tempfile
import unittest

import yaml

from assembly_line_nav.common.package_paths import SOURCE_DIR
from assembly_line_nav.localization.correlative_search import RecoveryConfig
from assembly_line_nav.localization.pose_fusion import FusionConfig
from assembly_line_nav.localization.rectified_odometry import OdometryConfig
from assembly_line_nav.localization.scan_matcher_config import read_config as read_matcher
from assembly_line_nav.localization.scan_matching import MatcherConfig
from assembly_line_nav.localization.startup_files import load_saved_map, load_world
from assembly_line_nav.nodes import localization_fusion, localization_recorder, odometry
from assembly_line_nav.ros.params import ParamReader

from . import refusals


class RefusalCase(unittest.TestCase):
    def assert_refused(self, read, values, *words):
        return refusals.assert_refused(self, lambda: read(ParamReader(values)), *words)


class TestOdometryConfig(RefusalCase):
    def test_defaults(self):
        node, cfg = odometry.read_config(ParamReader({}))
        self.assertEqual(node, dict(odom_frame='odom', base_frame='base_footprint',
                                    publish_tf=True))
        self.assertEqual(cfg, OdometryConfig())

    def test_refusals(self):
        read = odometry.read_config
        self.assert_refused(read, {'surface_timeout_s': float('nan')}, '~surface_timeout_s')
        self.assert_refused(read, {'unrectified_std_mps': 0.0}, '~unrectified_std_mps', '> 0')
        self.assert_refused(read, {'publish_tf': 'false'}, '~publish_tf', 'true or false')
        self.assert_refused(read, {'encoder_velocity_std_mps': True}, '~encoder_velocity_std_mps')
        self.assert_refused(read, {'odom_frame': ''}, '~odom_frame')
        self.assert_refused(read, {'surface_timeout': 0.3}, 'unknown', '~surface_timeout')


class TestFusionConfig(RefusalCase):
    def test_defaults_and_group(self):
        world, map_frame, base, cfg, edges = localization_fusion.read_config(ParamReader(
            {'world_file': 'w.yaml', 'fusion': {'gate_chi2': 30.0, 'max_rejections': 4}}))
        self.assertEqual((world, map_frame, base, edges), ('w.yaml', 'map', 'base_footprint', ''))
        self.assertEqual(localization_fusion.read_config(ParamReader(
            {'world_file': 'w.yaml', 'line_edges_topic': '/line_edges'}))[4], '/line_edges')
        self.assertEqual(cfg.gate_chi2, 30.0)
        self.assertEqual(cfg.max_rejections, 4)
        self.assertEqual(cfg.history_s, FusionConfig().history_s)

    def test_refusals(self):
        read = localization_fusion.read_config
        self.assert_refused(read, {}, '~world_file', 'required')
        self.assert_refused(read, {'world_file': 'w', 'fusion': {'gate_chi2': -1.0}},
                           '~fusion/gate_chi2')
        self.assert_refused(read, {'world_file': 'w', 'fusion': {'max_rejections': 2.5}},
                           '~fusion/max_rejections')
        self.assert_refused(read, {'world_file': 'w', 'fusion': {'histroy_s': 1.0}},
                           '~fusion/histroy_s')
        self.assert_refused(read, {'world_file': 'w', 'line_edges_topic': 5},
                           '~line_edges_topic')
        self.assert_refused(read, {'world_file': 'w', 'unrectified_twist_var': 0.01},
                           '~unrectified_twist_var')     # the old covariance flag is gone


def matcher_yaml():
    """config/scan_matcher.yaml as the launch file loads it (plus a map file)."""
    with open(os.path.join(SOURCE_DIR, 'config', 'scan_matcher.yaml'), encoding='utf-8') as f:
        values = yaml.safe_load(f)
    values['map_file'] = 'maps/assembly_hall.yaml'
    return values


class TestScanMatcherConfig(RefusalCase):
    def test_shipped_config_reads_with_its_documented_values(self):
        cfg = read_matcher(ParamReader(matcher_yaml()))
        self.assertEqual(cfg.mode, 'localization')
        self.assertEqual(cfg.scan_topics, ('scan_front', 'scan_rear'))
        self.assertEqual(cfg.scan_wait_s, 0.06)
        self.assertEqual(cfg.matcher, MatcherConfig())
        self.assertEqual(cfg.grid_shape.levels, 3)
        self.assertEqual(cfg.velocity_filter['max_rejections'], 5)
        self.assertEqual(cfg.initial_pose.tolist(), [0.0, 0.0, 0.0])
        self.assertEqual(cfg.recovery, RecoveryConfig())      # the yaml restates the defaults
        self.assertEqual(cfg.start_after_s, 0.0)
        self.assertEqual((cfg.line_edges_topic, cfg.line_edges_sigmas), ('', 3.0))

    def test_line_edges_need_the_world(self):
        values = dict(matcher_yaml(), line_edges_topic='/line_edges')
        self.assert_refused(read_matcher, values, '~line_edges_topic', '~world_file')
        cfg = read_matcher(ParamReader(dict(values, world_file='w.yaml')))
        self.assertEqual(cfg.line_edges_topic, '/line_edges')
        self.assert_refused(read_matcher, dict(values, world_file='w.yaml',
                                               line_edges_sigmas=-1.0), '~line_edges_sigmas')

    def test_mapping_needs_no_map_file(self):
        cfg = read_matcher(ParamReader({'mode': 'mapping', 'initial_pose': [1, 2.5, 0.1],
                                        'matcher': {'iterations': [3, 5]}}))
        self.assertEqual(cfg.initial_pose.tolist(), [1.0, 2.5, 0.1])
        self.assertEqual(cfg.matcher.iterations, (3, 5))

    def test_refusals_name_the_parameter(self):
        def bad(**values):
            return dict(matcher_yaml(), **values)
        self.assert_refused(read_matcher, bad(initial_pose=5), '~initial_pose', '5')
        self.assert_refused(read_matcher, bad(initial_pose=[0, 0]), '~initial_pose')
        self.assert_refused(read_matcher, bad(initial_pose=[0, float('nan'), 0]),
                            '~initial_pose')
        self.assert_refused(read_matcher, bad(scan_wait_s='x'), '~scan_wait_s', "'x'")
        self.assert_refused(read_matcher, bad(scan_wait_s=0.0), '~scan_wait_s')
        self.assert_refused(read_matcher, bad(mode='slam'), '~mode', 'mapping')
        self.assert_refused(read_matcher, bad(map_file=''), '~map_file')
        self.assert_refused(read_matcher, bad(scan_topics=[]), '~scan_topics')
        self.assert_refused(read_matcher, bad(publish_map_odom_tf=1), '~publish_map_odom_tf')
        self.assert_refused(read_matcher, bad(scan_wiat_s=0.1), 'unknown', '~scan_wiat_s')
        self.assert_refused(read_matcher, bad(matcher={'max_stp_m': 0.1}), '~matcher/max_stp_m')
        self.assert_refused(read_matcher, bad(matcher={'robust_loss': 'l2'}), '~matcher')
        self.assert_refused(read_matcher, bad(matcher={'iterations': [4, 0.5]}),
                            '~matcher/iterations[1]')
        self.assert_refused(read_matcher, bad(grid={'p_free': 0.7}), '~grid', 'p_free')
        self.assert_refused(read_matcher, bad(map={'size_xy': [32.0]}), '~map/size_xy')
        self.assert_refused(read_matcher, bad(map={'levels': 9}), '~map', 'levels')
        self.assert_refused(read_matcher, bad(velocity_filter={'gate_chi2': float('inf')}),
                            '~velocity_filter/gate_chi2')
        self.assert_refused(read_matcher, bad(velocity_filter={'smoothing_lag_s': 5.0}),
                            '~velocity_filter', 'smoothing_lag_s')
        self.assert_refused(read_matcher, bad(recovery={'window_m': -0.5}), '~recovery',
                            'window_m')
        self.assert_refused(read_matcher, bad(recovery={'enabled': 'false'}),
                            '~recovery/enabled', 'true or false')
        self.assert_refused(read_matcher, bad(recovery={'candidates': 2.5}),
                            '~recovery/candidates')
        self.assert_refused(read_matcher, bad(recovery={'windw_m': 0.5}), '~recovery/windw_m')
        self.assert_refused(read_matcher, bad(start_after_s=-1.0), '~start_after_s')


class TestRecorderConfig(RefusalCase):
    def test_output_next_to_the_main_log(self):
        self.assertEqual(localization_recorder.read_config(ParamReader({}), '/tmp/run.npz'),
                         '/tmp/run_localization.npz')

    def test_refusals(self):
        self.assert_refused(lambda p: localization_recorder.read_config(p, ''), {},
                            '/experiment_recorder/output')
        self.assert_refused(lambda p: localization_recorder.read_config(p, '/tmp/run.npz'),
                            {'output': '/tmp/x.npz'}, 'unknown', '~output')


class TestStartupFiles(RefusalCase):
    def test_missing_and_malformed_files_name_the_parameter(self):
        with tempfile.TemporaryDirectory() as d:
            bad_yaml = os.path.join(d, 'bad.yaml')
            with open(bad_yaml, 'w', encoding='utf-8') as f:
                f.write('a: [1, 2\n')
            not_a_world = os.path.join(d, 'list.yaml')
            with open(not_a_world, 'w', encoding='utf-8') as f:
                f.write('[1, 2]\n')
            for path in (os.path.join(d, 'missing.yaml'), bad_yaml, not_a_world):
                self.assert_refused(lambda _p, path=path: load_world('world_file', path), {},
                                   '~world_file', path)
            self.assert_refused(lambda _p: load_saved_map('map_file', bad_yaml), {},
                               '~map_file')


if __name__ == '__main__':
    unittest.main()


class TestLineOfEdges(unittest.TestCase):
    """ros.conversions.line_of_edges: the rejected line of the matcher and the fusion."""

    @staticmethod
    def message(left, right, sigma):
        from types import SimpleNamespace
        return SimpleNamespace(line_center_x=1.0, line_center_y=0.0, line_yaw=0.0,
                               line_length=20.0, names=['left', 'right'],
                               offset_m=[left, right], offset_sigma_m=[sigma, sigma],
                               slope=[0.0, 0.0])

    def test_edges_and_their_growth(self):
        from assembly_line_nav.ros.conversions import line_of_edges
        msg = self.message(0.70, -0.80, 0.01)
        line = line_of_edges(msg, 1.5)
        self.assertAlmostEqual(line.width, 1.50, places=9)
        self.assertAlmostEqual(float(line.center[1]), -0.05, places=9)
        grown = line_of_edges(msg, 1.5, grow_sigmas=3.0)
        self.assertAlmostEqual(grown.width, 1.56, places=9)          # 3 sigma out on each side
        self.assertAlmostEqual(float(grown.center[1]), -0.05, places=9)
        with self.assertRaises(ValueError):
            line_of_edges(self.message(float('nan'), -0.8, 0.01), 1.5)
