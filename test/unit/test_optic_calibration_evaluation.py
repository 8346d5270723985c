"""The optic_calibration suite's evaluation (evaluation/optic_calibration.py) on small inputs."""
import math
import os
import tempfile
import unittest

from assembly_line_nav.evaluation import optic_calibration as ev
from assembly_line_nav.sensing import optic_calibration as oc


class TestOpticCalibrationEvaluation(unittest.TestCase):
    def test_true_errors_from_the_scenario(self):
        scenario = {'line_sim': {'px4flow_scale_error': {'optic_fl': 0.095},
                                 'px4flow_board_yaw_deg': {'optic_br': 93.0}}}
        truth = ev.true_errors(scenario)
        self.assertAlmostEqual(truth['optic_fl'].scale, 1.095)
        self.assertEqual(truth['optic_br'], oc.SensorCalibration(1.0, 93.0))
        self.assertTrue(truth['optic_bl'].identity)

    def test_score_wraps_the_yaw(self):
        s, y = ev.score(oc.SensorCalibration(1.1, -179.5), oc.SensorCalibration(1.0, 179.5))
        self.assertAlmostEqual(s, 10.0)
        self.assertAlmostEqual(y, 1.0)

    def test_a_missing_file_scores_nan_and_misses_the_targets(self):
        with tempfile.TemporaryDirectory() as tmp:
            scenario = {'experiment': {'evaluation_params': {
                'role': 'drive', 'calibration_file': os.path.join(tmp, 'none.yaml')}}}
            metrics = ev.evaluate(_EmptyLog(), scenario)
        self.assertEqual(metrics['calibration_written'], 0)
        self.assertTrue(math.isnan(metrics['max_abs_scale_error_pct']))
        self.assertTrue(math.isnan(metrics['optic_fl.yaw_error_deg']))

    def test_scores_the_written_file(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, 'cal.yaml')
            with open(path, 'w') as f:
                f.write('sensors:\n' + ''.join(
                    f'  {n}: {{scale: 1.1, yaw_deg: {93.5 if n == "optic_br" else 0.0}}}\n'
                    for n in ('optic_fl', 'optic_bl', 'optic_br', 'optic_fr')))
            scenario = {'experiment': {'evaluation_params': {'role': 'drive',
                                                             'calibration_file': path}},
                        'line_sim': {'px4flow_scale_error': {'optic_br': 0.1},
                                     'px4flow_board_yaw_deg': {'optic_br': 93.0}}}
            metrics = ev.evaluate(_EmptyLog(), scenario)
        self.assertEqual(metrics['calibration_written'], 1)
        self.assertAlmostEqual(metrics['optic_br.scale_error_pct'], 0.0)
        self.assertAlmostEqual(metrics['optic_br.yaw_error_deg'], 0.5)
        self.assertAlmostEqual(metrics['max_abs_scale_error_pct'], 10.0)
        self.assertAlmostEqual(metrics['max_abs_yaw_error_deg'], 0.5)

    def test_unknown_role(self):
        with self.assertRaisesRegex(ValueError, 'role'):
            ev.evaluate(_EmptyLog(), {'experiment': {'evaluation_params': {'role': 'x'}}})


class _EmptyLog:
    import numpy as _np
    t = _np.zeros(0)
    optic_t = _np.zeros(0)


if __name__ == '__main__':
    unittest.main()
