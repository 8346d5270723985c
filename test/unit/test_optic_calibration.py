"""The optic-flow calibration core (sensing/optic_calibration.py) on synthetic drives with a known
scale, board yaw, lag, noise and outliers; its refusals; the calibration file."""
import math
import os
import tempfile
import unittest

import numpy as np

from assembly_line_nav.common.robot_geometry import rpy_to_matrix
from assembly_line_nav.sensing import optic_calibration as oc

#: a corner mount like the robot's (not its numbers: any point and the looking-down rotation)
POSITION = (0.4, 0.3)
DOWN = rpy_to_matrix(math.pi, 0.0, 0.0)


def drive(duration_s=40.0, dt=0.02, vx=0.3, vy=0.25, wz=0.5, speedup=1.0):
    """Reference twists of a drive: forward, sideways and turning, each a slow sine."""
    t = np.arange(0.0, duration_s, dt)
    w = 2 * np.pi * speedup
    v = np.column_stack([vx * np.sin(w * t / 10.0), vy * np.sin(w * t / 7.0 + 1.0),
                         wz * np.sin(w * t / 13.0)])
    return t, v


def sensor(t, v, error, period_s=0.1, lag_s=0.06, sigma=0.03, outlier_every=0, seed=0,
           position=POSITION, rot=DOWN):
    """(stamps, measured (N, 2)) of a sensor averaging over its period, stamped lag_s after the
    middle of each period."""
    rng = np.random.default_rng(seed)
    ends = np.arange(t[0] + 1.0, t[-1] - 1.0, period_s)
    true = oc.window_mean(t, oc.reference_flow(v, position, rot), ends - period_s, ends)
    m = error.measure(true) + rng.normal(0.0, sigma, true.shape)
    if outlier_every:
        m[::outlier_every] += rng.normal(0.0, 0.5, m[::outlier_every].shape)
    return ends - 0.5 * period_s + lag_s, m


class TestModel(unittest.TestCase):
    def test_correct_undoes_measure(self):
        cal = oc.SensorCalibration(1.095, 93.0)
        r = np.array([[0.2, -0.1], [0.0, 0.3]])
        m = cal.measure(r)
        for (mx, my), (rx, ry) in zip(m, r):
            np.testing.assert_allclose(cal.correct(mx, my), (rx, ry), atol=1e-12)
        self.assertAlmostEqual(cal.correct_variance(1.0), 1.0 / 1.095 ** 2)

    def test_board_turned_90_reports_the_x_flow_on_its_y_axis_reversed(self):
        # board x axis along optic +y: a flow along optic +x reads as -y on the board
        m = oc.SensorCalibration(1.0, 90.0).measure(np.array([1.0, 0.0]))
        np.testing.assert_allclose(m, [0.0, -1.0], atol=1e-12)

    def test_composition(self):
        applied = oc.SensorCalibration(1.05, 88.0)
        whole = oc.SensorCalibration(1.095, 93.0)
        r = np.array([[0.3, 0.1]])
        published = np.array([applied.correct(*whole.measure(r)[0])])
        a = oc.similarity_fit(r, published)
        residual = oc.SensorCalibration(abs(a), -math.degrees(math.atan2(a.imag, a.real)))
        got = applied.then(residual)
        self.assertAlmostEqual(got.scale, 1.095)
        self.assertAlmostEqual(got.yaw_deg, 93.0)

    def test_reference_flow_matches_the_simulators_rule(self):
        # ground relative to the sensor point = -(v + w x p), in the optic frame (y, z flipped)
        v = np.array([[0.2, 0.1, 0.5]])
        got = oc.reference_flow(v, POSITION, DOWN)
        point = np.array([0.2 - 0.5 * POSITION[1], 0.1 + 0.5 * POSITION[0]])
        np.testing.assert_allclose(got[0], [-point[0], point[1]])

    def test_window_mean_of_a_ramp_is_its_midpoint(self):
        t = np.array([0.0, 1.0, 2.0])
        values = np.array([[0.0], [1.0], [4.0]])
        np.testing.assert_allclose(oc.window_mean(t, values, np.array([0.5]),
                                                  np.array([1.5]))[0, 0],
                                   0.5 * 0.75 + 0.5 * 1.75)   # the means of both halves
        self.assertTrue(np.isnan(oc.window_mean(t, values, np.array([-0.1]),
                                                np.array([0.5]))[0, 0]))


class TestFit(unittest.TestCase):
    def check(self, error, fit, scale_tol=0.01, yaw_tol_deg=1.0):
        self.assertLess(abs(fit.calibration.scale / error.scale - 1.0), scale_tol, fit)
        self.assertLess(abs(oc.wrap_deg(fit.calibration.yaw_deg - error.yaw_deg)),
                        yaw_tol_deg, fit)

    def test_noiseless_fit_is_exact(self):
        t, v = drive()
        error = oc.SensorCalibration(1.095, 3.0)
        for lag in (0.05, 0.0, -0.12):     # a stamp late, at the middle, early
            with self.subTest(lag=lag):
                tm, m = sensor(t, v, error, sigma=0.0, lag_s=lag)
                fit = oc.calibrate_sensor('s', tm, m, t, v, POSITION, DOWN)
                self.check(error, fit, 1e-4, 0.01)
                self.assertAlmostEqual(fit.lag_s, lag, delta=0.002)

    def test_scale_yaw_lag_noise_and_outliers(self):
        t, v = drive(60.0)
        for yaw in (0.0, 93.0, -87.0, 180.0, 45.0):
            with self.subTest(yaw=yaw):
                error = oc.SensorCalibration(1.095, yaw)
                tm, m = sensor(t, v, error, period_s=0.05, lag_s=0.08, outlier_every=13,
                               seed=int(yaw) % 7)
                fit = oc.calibrate_sensor('s', tm, m, t, v, POSITION, DOWN)
                self.check(error, fit)
                self.assertAlmostEqual(fit.lag_s, 0.08, delta=0.03)   # a slow drive
                self.assertLess(fit.inliers, fit.samples)   # the outliers were dropped

    def test_without_the_lag_search_the_scale_is_biased(self):
        # the lag matters: fitting at lag 0 on a 0.15 s late sensor misses by more than 1 %
        # on a drive whose speed changes within a few seconds
        t, v = drive(speedup=4.0)
        error = oc.SensorCalibration(1.095, 0.0)
        tm, m = sensor(t, v, error, sigma=0.0, lag_s=0.15)
        ok = oc.CalibrationSettings(min_lag_s=-0.2, max_lag_s=0.3)
        self.check(error, oc.calibrate_sensor('s', tm, m, t, v, POSITION, DOWN, ok), 1e-3)
        r = oc.window_mean(t, oc.reference_flow(v, POSITION, DOWN), tm - 0.05, tm + 0.05)
        good = np.isfinite(r[:, 0])
        a = oc.similarity_fit(r[good], m[good])
        self.assertGreater(abs(abs(a) / 1.095 - 1.0), 0.01)

    def test_a_drifting_lag_is_followed_window_by_window(self):
        # stamps that move by 0.1 s over the drive (a clock filter settling) while the robot
        # turns one way first, then the other: one lag for the whole drive biases the yaw
        t, v = drive(60.0, speedup=2.0)
        v[:, 2] = 0.5 * np.sign(np.sin(2 * np.pi * t / 60.0))
        error = oc.SensorCalibration(1.095, 93.0)
        tm, m = sensor(t, v, error, period_s=0.02, lag_s=0.0, sigma=0.01)
        drift = -0.12 + 0.1 * (tm - tm[0]) / (tm[-1] - tm[0])
        tm = tm + drift
        one = oc.calibrate_sensor('s', tm, m, t, v, POSITION, DOWN,
                                  oc.CalibrationSettings(lag_window_s=0.0))
        windowed = oc.calibrate_sensor('s', tm, m, t, v, POSITION, DOWN,
                                       oc.CalibrationSettings(lag_window_s=8.0))
        self.check(error, windowed, 0.005, 0.3)
        self.assertLess(windowed.info['lag_min_s'], -0.09)
        self.assertGreater(windowed.info['lag_max_s'], -0.05)
        self.assertGreater(abs(oc.wrap_deg(one.calibration.yaw_deg - 93.0)),
                           2 * abs(oc.wrap_deg(windowed.calibration.yaw_deg - 93.0)))

    def test_the_sensor_clock_replaces_drifting_stamps(self):
        t, v = drive(60.0, speedup=2.0)
        v[:, 2] = 0.5 * np.sign(np.sin(2 * np.pi * t / 60.0))
        error = oc.SensorCalibration(1.095, 93.0)
        tm, m = sensor(t, v, error, period_s=0.02, lag_s=0.0, sigma=0.01)
        device = tm - tm[0] + 4000.0                      # the sensor's clock, s since boot
        stamps = tm - 0.12 + 0.1 * (tm - tm[0]) / (tm[-1] - tm[0])   # a settling filter
        clock = {'s': (stamps, device)}
        fits = oc.calibrate({'s': (stamps, m)}, t, v, {'s': (POSITION, DOWN)}, clocks=clock)
        self.check(error, fits['s'], 0.002, 0.1)

    def test_sensor_clock_stamps_wrap_reboot_and_unmatched(self):
        wrap = 2 ** 32 * 1e-6
        host = np.arange(0.0, 10.0, 0.01)
        device = (host + wrap - 3.0) % wrap                 # wraps 3 s in
        device[600:] = host[600:] - host[600] + 0.5          # rebooted at 6 s
        stamps = host + 0.02 * np.sin(host)                  # a wandering stamp filter
        twists = np.concatenate([stamps[::2], [123.0]])      # one without its raw message
        out = oc.sensor_clock_stamps(twists, stamps, device)
        self.assertTrue(np.isnan(out[-1]))
        np.testing.assert_allclose(np.diff(out[:-1][:299]), 0.02, atol=1e-9)   # across the wrap
        np.testing.assert_allclose(out[:-1] - host[::2], np.median(out[:-1] - host[::2]),
                                   atol=0.03)                # steady, each boot its offset

    def test_calibrate_all_sensors_and_the_file(self):
        t, v = drive()
        frames = {'a': (POSITION, DOWN), 'b': ((-0.4, -0.3), DOWN)}
        errors = {'a': oc.SensorCalibration(1.095, 0.0), 'b': oc.SensorCalibration(1.095, 93.0)}
        meas = {n: sensor(t, v, errors[n], position=frames[n][0], seed=k)
                for k, n in enumerate(frames)}
        fits = oc.calibrate(meas, t, v, frames)
        for name in frames:
            self.check(errors[name], fits[name])
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, 'cal.yaml')
            with open(path, 'w') as f:
                f.write(oc.calibration_yaml(fits, 'a test\nsecond line'))
            table = oc.load_calibration(path)
            self.assertEqual(set(table), {'a', 'b'})
            self.assertAlmostEqual(table['b'].yaw_deg, fits['b'].calibration.yaw_deg, 2)
            self.assertEqual(oc.sensor_calibration(path, 'a'), table['a'])
            self.assertIs(oc.sensor_calibration('', 'a'), oc.IDENTITY)
            with self.assertRaisesRegex(oc.CalibrationFileError, 'no calibration of c'):
                oc.sensor_calibration(path, 'c')

    def test_applied_calibration_is_composed(self):
        t, v = drive()
        error = oc.SensorCalibration(1.095, 93.0)
        applied = oc.SensorCalibration(1.0, 90.0)
        tm, m = sensor(t, v, error, sigma=0.0)
        published = np.array([applied.correct(*row) for row in m])
        fit = oc.calibrate_sensor('s', tm, published, t, v, POSITION, DOWN, applied=applied)
        self.check(error, fit, 1e-3, 0.05)
        self.assertAlmostEqual(fit.residual.yaw_deg, 3.0, delta=0.05)


class TestRefusals(unittest.TestCase):
    def refused(self, words, t, v, tm, m, **kwargs):
        with self.assertRaises(oc.CalibrationRefusedError) as ctx:
            oc.calibrate_sensor('optic_x', tm, m, t, v, POSITION, DOWN, **kwargs)
        for word in words:
            self.assertIn(word, str(ctx.exception))

    def test_one_axis_only(self):
        t, v = drive(vy=0.0, wz=0.0)
        tm, m = sensor(t, v, oc.IDENTITY)
        self.refused(['optic_x', 'one axis', 'sideways'], t, v, tm, m)

    def test_no_turn(self):
        t, v = drive(wz=0.0)
        tm, m = sensor(t, v, oc.IDENTITY)
        self.refused(['hardly turned', 'wrong port'], t, v, tm, m)

    def test_too_few_samples(self):
        t, v = drive(5.0)
        tm, m = sensor(t, v, oc.IDENTITY, period_s=0.1)
        self.refused(['only', 'twists recorded'], t, v, tm, m)

    def test_wrong_port_fits_badly(self):
        # the measurements of the diagonally opposite sensor: the turns give it away
        t, v = drive()
        tm, m = sensor(t, v, oc.IDENTITY, position=(-POSITION[0], -POSITION[1]))
        self.refused(['residual', 'wrong port'], t, v, tm, m)

    def test_lag_outside_the_search(self):
        t, v = drive()
        tm, m = sensor(t, v, oc.IDENTITY, lag_s=0.6, sigma=0.0)   # the range ends at 0.3
        self.refused(['end of the search range'], t, v, tm, m)

    def test_all_or_nothing_names_every_refused_sensor(self):
        t, v = drive(wz=0.0)
        meas = {n: sensor(t, v, oc.IDENTITY) for n in ('a', 'b')}
        frames = {n: (POSITION, DOWN) for n in meas}
        with self.assertRaisesRegex(oc.CalibrationRefusedError, 'a: .*; b: '):
            oc.calibrate(meas, t, v, frames)

    def test_bad_files(self):
        with tempfile.TemporaryDirectory() as tmp:
            for text, words in (('sensors: [1, 2]\n', 'expected a mapping'),
                                ('sensors: {a: {scale: 1.0}}\n', 'exactly scale and yaw_deg'),
                                ('sensors: {a: {scale: -1.0, yaw_deg: 0}}\n', 'scale must be'),
                                ('sensors: {a: {scale: true, yaw_deg: 0}}\n', 'numbers'),
                                ('version: 9\nsensors: {}\n', 'version'),
                                ('sensors: {a: [unclosed\n', 'not valid YAML')):
                with self.subTest(text=text):
                    path = os.path.join(tmp, 'c.yaml')
                    with open(path, 'w') as f:
                        f.write(text)
                    with self.assertRaisesRegex(oc.CalibrationFileError, words):
                        oc.load_calibration(path)
            with self.assertRaisesRegex(oc.CalibrationFileError, 'cannot read'):
                oc.load_calibration(os.path.join(tmp, 'missing.yaml'))

    def test_node_calibration_refusal_names_the_parameter(self):
        from assembly_line_nav.ros.params import ConfigError
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, 'c.yaml')
            with open(path, 'w') as f:
                f.write('sensors: {optic_fl: {scale: 1.1, yaw_deg: 3.0}}\n')
            self.assertEqual(oc.read_node_calibration(path, 'optic_fl'),
                             oc.SensorCalibration(1.1, 3.0))
            self.assertIn('scale 1.1000, yaw 3.00 deg', oc.describe(
                oc.read_node_calibration(path, 'optic_fl'), path))
            with self.assertRaisesRegex(ConfigError, '~calibration_file: .*no calibration'):
                oc.read_node_calibration(path, 'optic_bl')
        self.assertIs(oc.read_node_calibration('', 'optic_fl'), oc.IDENTITY)
        self.assertIn('uncalibrated', oc.describe(oc.IDENTITY, ''))

    def test_settings_are_checked(self):
        for bad in ({'min_lag_s': 0.5}, {'outlier_k': 0.5}, {'max_scale': 0.9},
                    {'lag_step_s': 0.2},
                    {'min_samples': 3}):
            with self.subTest(bad=bad), self.assertRaises(ValueError):
                oc.CalibrationSettings(**bad)


if __name__ == '__main__':
    unittest.main()
