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
