"""surface_velocity_estimator start-up configuration: strict, one line per problem, no master."""
import math
import os
import tempfile
import unittest

from assembly_line_nav.common.package_paths import SOURCE_DIR
from assembly_line_nav.common.robot_geometry import OPTIC_NAMES, default_urdf_path
from assembly_line_nav.ros.params import ParamReader
from assembly_line_nav.sensing.estimator_params import (
    DEFAULT_ODOM_TOPIC,
    DEFAULT_VELOCITY_TOPIC,
    read_config,
)
from assembly_line_nav.sensing.surface_estimation import EstimatorConfig
from assembly_line_nav.sensing.surface_kalman import SurfaceFilterConfig

from . import refusals

HALL = os.path.join(SOURCE_DIR, 'config', 'worlds', 'assembly_hall.yaml')
with open(default_urdf_path(), encoding='utf-8') as _f:
    URDF = _f.read()


def read(urdf=URDF, **values):
    return read_config(ParamReader(dict({'world_file': HALL}, **values)), urdf)


class Defaults(unittest.TestCase):
    def test_defaults_are_the_core_defaults(self):
        cfg = read()
        self.assertEqual(cfg.estimator, EstimatorConfig(
            filter=SurfaceFilterConfig(), velocity_from_odom=not DEFAULT_VELOCITY_TOPIC))
        self.assertEqual(cfg.sensors, OPTIC_NAMES)
        self.assertEqual((cfg.odom_topic, cfg.velocity_topic, cfg.base_frame, cfg.rate_hz),
                         (DEFAULT_ODOM_TOPIC, DEFAULT_VELOCITY_TOPIC, 'base_footprint', 50.0))
        self.assertEqual(cfg.world.line.width, 1.5)
        self.assertEqual(cfg.geometry.wheel_names, ('fl', 'bl', 'br', 'fr'))

    def test_the_shipped_config_file_is_accepted(self):
        import yaml
        with open(os.path.join(SOURCE_DIR, 'config', 'surface_velocity_estimator.yaml'),
                  encoding='utf-8') as f:
            values = yaml.safe_load(f)
        cfg = read(**values)
        self.assertEqual(cfg.estimator.measurement_timeout_s, 0.3)

    def test_a_separate_velocity_topic_switches_eq_2b_to_it(self):
        self.assertFalse(read(velocity_topic='/scan_matcher/velocity')
                         .estimator.velocity_from_odom)
        self.assertTrue(read(velocity_topic='').estimator.velocity_from_odom)


class Refusals(unittest.TestCase):
    def assert_refused(self, name, urdf=URDF, **values):
        return refusals.assert_refused(self, lambda: read(urdf=urdf, **values), name)

    def test_unknown_top_level_keys(self):
        message = self.assert_refused('~measurement_timout_s', measurement_timout_s=0.3)
        self.assertIn('unknown', message)
        self.assert_refused('~filter/process_sigma_mps', filter={'process_sigma_mps': 0.01})

    def test_the_former_names_are_unknown(self):
        # renamed: the timeouts as every node's *_timeout_s, the quality ramp apart from
        # px4flow_node's ~min_quality gate; a file still using an old name stops the node
        for old in ('max_age_s', 'max_odom_age_s', 'max_velocity_age_s', 'min_quality',
                    'full_quality'):
            with self.subTest(name=old):
                self.assertIn('unknown', self.assert_refused(f'~{old}', **{old: 1}))

    def test_wrong_types_nan_and_bounds(self):
        for name, value in (('measurement_timeout_s', True), ('measurement_timeout_s', 'abc'),
                            ('measurement_timeout_s', math.nan),
                            ('measurement_timeout_s', 0.0), ('odom_timeout_s', -1.0),
                            ('velocity_timeout_s', 0.0),
                            ('sensor_margin_m', -0.01), ('detect_threshold', math.inf),
                            ('quality_weight_zero_below', 300),
                            ('quality_weight_full_at', 1.5), ('quality_weight_zero_below', True),
                            ('bidirectional', 'false'), ('bidirectional', 1),
                            ('process_sigma_mps', 0.0), ('measurement_sigma_mps', 'x'),
                            ('publish_rate_hz', 0.0), ('publish_rate_hz', 5000.0),
                            ('use_odom_covariance', 'true'), ('odom_topic', ''),
                            ('base_frame', 5), ('velocity_topic', None)):
            with self.subTest(name=name, value=value):
                message = self.assert_refused(f'~{name}', **{name: value})
                self.assertIn(repr(value), message)

    def test_sensors(self):
        for bad in ('optic_fl', [], ['/optic_fl'], [''], ['optic_fl', 'optic_fl'], [3]):
            with self.subTest(sensors=bad):
                self.assert_refused('~sensors', sensors=bad)
        self.assertIn("'optic_xx'", self.assert_refused('~sensors', sensors=['optic_xx']))

    def test_world_file_missing_unreadable_not_yaml_or_not_a_world(self):
        refusals.assert_refused(self, lambda: read_config(ParamReader({}), URDF), '~world_file')
        tmp = tempfile.mkdtemp()
        contents = {'broken.yaml': b'line: {center: [0, 0]\n  length: [40\n',
                    'binary.yaml': bytes(range(256)),
                    'text.yaml': b'just a sentence\n',
                    'empty.yaml': b'',
                    'noline.yaml': b'walls: []\n'}
        for name, data in contents.items():
            path = os.path.join(tmp, name)
            with open(path, 'wb') as f:
                f.write(data)
            with self.subTest(world_file=name):
                self.assertIn(repr(path), self.assert_refused('~world_file', world_file=path))
        for path in (os.path.join(tmp, 'missing.yaml'), tmp):
            with self.subTest(world_file=path):
                self.assert_refused('~world_file', world_file=path)
        self.assert_refused('~world_file', world_file='')
        self.assert_refused('~world_file', world_file=3)

    def test_robot_description_and_base_frame(self):
        self.assert_refused('robot_description', urdf=None)
        self.assert_refused('robot_description', urdf='<robot')
        self.assertIn("'base_foot'", self.assert_refused('~base_frame', base_frame='base_foot'))

    def test_the_check_comes_before_anything_is_built(self):
        # a mistyped name is reported even when the world file is also wrong
        message = self.assert_refused('~sensor_margin', sensor_margin=0.02,
                                     world_file='/nonexistent.yaml')
        self.assertIn('unknown', message)


if __name__ == '__main__':
    unittest.main()
