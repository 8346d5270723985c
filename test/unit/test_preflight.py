"""Pre-flight core: parsing of the checks, rates over the window, joints, frames, report."""
import unittest

from assembly_line_nav.ros.preflight import (
    FrameCheck,
    PreflightConfigError,
    TopicCheck,
    frame_result,
    joints_result,
    parse_frame_checks,
    parse_topic_checks,
    rate_result,
    report,
)


class TestPreflight(unittest.TestCase):
    def test_checks_are_parsed_and_bad_ones_say_what_to_fix(self):
        assert parse_topic_checks([['/joint_states', 40]]) == [TopicCheck('/joint_states', 40.0)]
        assert parse_frame_checks([['base_footprint', 'optic_fl']]) == [
            FrameCheck('base_footprint', 'optic_fl')]
        for bad in ([['/a']], [['/a', 0]], [['/a', 'fast']], [[3, 1.0]]):
            with self.assertRaisesRegex(PreflightConfigError, 'min_rate_hz'):
                parse_topic_checks(bad)
        with self.assertRaisesRegex(PreflightConfigError, 'leading slash'):
            parse_frame_checks([['/map', 'base_footprint']])

    def test_rate_counts_over_the_whole_window(self):
        check = TopicCheck('/scan', 20.0)
        steady = [k * 0.04 for k in range(75)]                 # 25 Hz for 3 s
        assert rate_result(check, steady, 3.0).ok
        # the same rate for the first second only: the span would say 25 Hz, the window 8.3 Hz
        stopped = [k * 0.04 for k in range(25)]
        result = rate_result(check, stopped, 3.0)
        assert not result.ok and result.measured == '8.3 Hz'
        assert rate_result(check, [], 3.0).measured == 'nothing received'

    def test_joints_frames_and_report(self):
        expected = ['fl_caster_rotation_joint', 'fl_caster_r_wheel_joint']
        assert joints_result('/joint_states', expected, set(expected) | {'extra'}).ok
        missing = joints_result('/joint_states', expected, {'fl_caster_rotation_joint'})
        assert not missing.ok and 'fl_caster_r_wheel_joint' in missing.measured
        assert not joints_result('/joint_states', expected, None).ok
        ok = frame_result(FrameCheck('base_footprint', 'optic_fl'), None)
        bad = frame_result(FrameCheck('map', 'base_footprint'), '"map" passed to lookupTransform '
                           'argument target_frame does not exist.\nmore')
        assert ok.ok and not bad.ok and '\n' not in bad.measured
        text = report([ok, bad, missing])
        assert text.splitlines()[-1] == 'preflight: 1 passed, 2 failed'
        assert text.count('FAIL') == 2 and text.count('PASS') == 1


if __name__ == '__main__':
    unittest.main()


class _KV:
    def __init__(self, key, value):
        self.key, self.value = key, value


class _Status:
    def __init__(self, name, values):
        self.name = name
        self.values = [_KV(k, str(v)) for k, v in values]


def _driver_values(confirm=True):
    """A px4flow_node's /diagnostics values, made by its own core (so the keys are its)."""
    from assembly_line_nav.sensing import mavlink_flow as mav
    from assembly_line_nav.sensing.optical_flow_velocity import FlowVelocityConfig
    from assembly_line_nav.sensing.px4flow_driver import Px4FlowDriver

    class Link:
        connected, opens, disconnects, open_failures, silence_reopens = True, 1, 0, 0, 0
        last_error = ''

    driver = Px4FlowDriver(FlowVelocityConfig(mount_height_m=0.2),
                           firmware_params={'BFLOW_RATE': 110.0, 'USB_SEND_VIDEO': 0.0})
    driver.params.saw_sensor(81, 50)
    driver.params.outgoing(0.0)
    if confirm:
        for name, value in (('BFLOW_RATE', 110.0), ('USB_SEND_VIDEO', 0.0)):
            driver.params.on_param_value(mav.ParamValue(name, value, 9, 46, 0), 0.5)
    return driver.status(1.0, 1.0, Link)[2]


class TestPreflightPx4Flow(unittest.TestCase):
    def setUp(self):
        from assembly_line_nav.ros.preflight import parse_px4flow_checks
        self.check = parse_px4flow_checks([['optic_fl', '/optic_fl/twist']],
                                          [0.8, 1.05])[0]

    def results(self, values, rate_hz, window_s=3.0):
        from assembly_line_nav.ros.preflight import px4flow_results
        arrivals = [k / rate_hz for k in range(int(rate_hz * window_s))]
        return px4flow_results(self.check, values, arrivals, window_s)

    def test_params_read_back_and_the_rate_against_the_configured_one(self):
        from assembly_line_nav.ros.preflight import px4flow_status_values
        status = _Status('px4flow: PX4Flow optic_fl', _driver_values())
        other = _Status('px4flow: PX4Flow optic_bl', [('x', 1)])
        values = px4flow_status_values([other, status], [self.check])['optic_fl']
        # one node per sensor (px4flow_node in the sensor's namespace) is found the same way
        alone = _Status('optic_fl/px4flow: PX4Flow optic_fl', _driver_values())
        self.assertEqual(px4flow_status_values([other, alone], [self.check]),
                         {'optic_fl': values})
        # a sensor whose name ends the same is another one
        self.assertEqual(px4flow_status_values([_Status('px4flow: PX4Flow xoptic_fl', [])],
                                               [self.check]), {})
        results = self.results(values, 100.0)
        self.assertTrue(all(r.ok for r in results), report(results))
        names = [r.name for r in results]
        self.assertIn('px4flow optic_fl BFLOW_RATE', names)
        self.assertIn('px4flow optic_fl USB_SEND_VIDEO', names)
        rate = results[-1]
        self.assertEqual((rate.expected, rate.measured), ('88-116 Hz', '100.0 Hz'))
        # a sensor left at the firmware's 10 Hz fails against the configured 110
        self.assertFalse(self.results(values, 9.76)[-1].ok)

    def test_unconfirmed_parameters_and_no_diagnostics_fail(self):
        results = self.results(dict(_driver_values(confirm=False)), 100.0)
        failed = [r for r in results if not r.ok]
        self.assertEqual(len(failed), 2, report(results))
        self.assertTrue(all(r.measured.startswith('waiting, no answer') for r in failed))
        results = self.results(None, 100.0)
        self.assertEqual([r.ok for r in results], [False, False])
        self.assertEqual(results[0].measured, 'no diagnostics')

    def test_a_node_that_sets_nothing_is_judged_at_the_boot_rate(self):
        from assembly_line_nav.ros.preflight import configured_rate_hz
        values = {'firmware params': 'none wanted', 'configured rate (Hz)': 'not set'}
        self.assertEqual(configured_rate_hz(values), 10.0)
        results = self.results(values, 9.76)
        self.assertTrue(all(r.ok for r in results), report(results))

    def test_the_calibration_must_be_a_real_one(self):
        from assembly_line_nav.ros.preflight import calibration_result
        from assembly_line_nav.sensing.optic_calibration import (
            SensorCalibration,
            diagnostic_values,
        )

        def judged(calibration):
            values = dict(_driver_values())
            values.update(diagnostic_values(calibration))
            return calibration_result(self.check, values)

        ok = judged(SensorCalibration(scale=1.0951, yaw_deg=93.1))
        self.assertTrue(ok.ok, ok)
        self.assertEqual(ok.measured, 'scale 1.0951, yaw 93.1 deg')
        identity = judged(SensorCalibration())
        self.assertFalse(identity.ok)
        self.assertIn('make calibrate', identity.measured)
        self.assertFalse(calibration_result(self.check, dict(_driver_values())).ok,
                         'a node that reports no calibration')
        self.assertFalse(calibration_result(self.check, None).ok)

    def test_bad_configuration(self):
        from assembly_line_nav.ros.preflight import parse_px4flow_checks
        for entries, ratio in (([['/optic_fl/px4flow', '/t']], [0.8, 1.0]),
                               ([['optic_fl', 't']], [0.8, 1.0]), ([['', '/t']], [0.8, 1.0]),
                               ([['/n']], [0.8, 1.0]), ([], [1.0, 0.8]), ([], [0.8])):
            with self.assertRaises(PreflightConfigError):
                parse_px4flow_checks(entries, ratio)
