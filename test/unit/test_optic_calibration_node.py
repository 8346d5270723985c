"""The optic_calibration node's start-up configuration: read from a plain dict, no master."""
import functools
import os
import tempfile
import unittest

import yaml

from assembly_line_nav.common.package_paths import SOURCE_DIR
from assembly_line_nav.common.robot_geometry import default_urdf_path
from assembly_line_nav.nodes import optic_calibration as node
from assembly_line_nav.ros.params import ParamReader

from . import refusals

with open(default_urdf_path(), encoding='utf-8') as _f:
    URDF = _f.read()
with open(os.path.join(SOURCE_DIR, 'config', 'optic_calibration_tool.yaml'),
          encoding='utf-8') as _f:
    DEFAULTS = yaml.safe_load(_f)


class TestOpticCalibrationConfig(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.out = os.path.join(self.tmp.name, 'cal.yaml')

    def tearDown(self):
        self.tmp.cleanup()

    def values(self, **changes):
        values = dict(DEFAULTS, output_file=self.out)
        values['fit'] = dict(DEFAULTS['fit'])
        values.update(changes)
        return values

    def read(self, values, description=URDF):
        return node.read_config(ParamReader(values), description)

    def refused(self, values, *fragments, description=URDF):
        return refusals.assert_refused(self, functools.partial(self.read, values, description),
                                       *fragments)

    def test_the_shipped_defaults(self):
        cfg = self.read(self.values())
        self.assertEqual(cfg['sensors'], ('optic_fl', 'optic_bl', 'optic_br', 'optic_fr'))
        self.assertEqual(cfg['reference_type'], 'twist')
        self.assertEqual(cfg['fit'].max_lag_s, 0.3)
        self.assertEqual(set(cfg['frames']), set(cfg['sensors']))
        self.assertTrue(all(c.identity for c in cfg['applied'].values()))

    def test_refusals(self):
        fit = dict(DEFAULTS['fit'])
        for bad, words in (
                ({'output_file': None}, ('~output_file', 'required')),
                ({'output_file': '/nonexistent_dir_xyz/cal.yaml'}, ('~output_file',
                                                                    'does not exist')),
                ({'record_s': 0.0}, ('~record_s', '> 0')),
                ({'record_s': '40'}, ('~record_s',)),
                ({'reference_type': 'pose'}, ('~reference_type', "'twist'")),
                ({'sensors': []}, ('~sensors',)),
                ({'sensors': ['optic_xx']}, ('~sensors', 'optic_xx')),
                ({'fit': dict(fit, min_lag_s=0.5)}, ('~fit/min_lag_s',)),
                ({'fit': dict(fit, min_samples=2.5)}, ('~fit/min_samples', 'integer')),
                ({'fit': dict(fit, max_scale=0.8)}, ('~fit/min_scale',)),
                ({'fit': dict(fit, max_lag=0.3)}, ('unknown', '~fit/max_lag')),
                ({'recrd_s': 40.0}, ('unknown', '~recrd_s')),
                ({'applied_calibration_file': '/nonexistent.yaml'},
                 ('~applied_calibration_file', 'cannot read'))):
            with self.subTest(bad=bad):
                values = self.values(**bad)
                if values.get('output_file') is None:
                    values.pop('output_file')
                self.refused(values, *words)

    def test_no_robot_description(self):
        self.refused(self.values(), 'robot_description', description=None)

    def test_applied_calibration_must_cover_every_sensor(self):
        applied = os.path.join(self.tmp.name, 'applied.yaml')
        with open(applied, 'w') as f:
            f.write('sensors: {optic_fl: {scale: 1.1, yaw_deg: 2.0}}\n')
        self.refused(self.values(applied_calibration_file=applied),
                     '~applied_calibration_file', 'no calibration of optic_bl')
        cfg = self.read(self.values(applied_calibration_file=applied, sensors=['optic_fl']))
        self.assertAlmostEqual(cfg['applied']['optic_fl'].scale, 1.1)


if __name__ == '__main__':
    unittest.main()
