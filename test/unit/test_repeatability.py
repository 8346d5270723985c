"""experiments/repeatability.py's comparison of two runs: exact, row by row, meta included."""

import unittest

import numpy as np

from assembly_line_nav.evaluation.repeatability import (
    compare_logs,
    compare_metrics,
    lockstep_misses,
)


def make_log(diag_rtf='2.0'):
    t = np.arange(5) * 0.02
    return {'odom': np.column_stack([t, np.sin(t), np.cos(t)]),
            'command': np.column_stack([t[:-1], np.full(4, np.nan)]),
            'optic': np.zeros((0, 6)),
            'meta': {'complete': True, 'duration': 0.08,
                     'diagnostics': {'line_sim: simulation': {
                         'real-time factor (achieved)': diag_rtf,
                         'missed lockstep commands': '0'}}}}


class TestRepeatability(unittest.TestCase):
    def test_equal_logs_have_no_differences_nan_equals_nan_and_diagnostics_are_ignored(self):
        assert compare_logs(make_log('2.0'), make_log('3.5')) == []

    def test_one_bit_in_one_row_is_a_difference_naming_the_row_and_time(self):
        a, b = make_log(), make_log()
        b['odom'][3, 1] = np.nextafter(b['odom'][3, 1], 1.0)
        diffs = compare_logs(a, b)
        self.assertEqual(len(diffs), 1)
        self.assertTrue(diffs[0].startswith('odom: 1 of 5 rows differ, the first at row 3'))
        assert '(t 0.060 s)' in diffs[0]

    def test_a_missing_row_a_missing_array_and_other_meta_are_differences(self):
        a, b = make_log(), make_log()
        b['command'] = b['command'][:-1]
        del b['optic']
        b['meta']['complete'] = False
        diffs = compare_logs(a, b)
        assert any(d.startswith('command: shape (4, 2) != (3, 2)') for d in diffs)
        assert 'optic: only in run 1' in diffs
        assert "meta differs in ['complete']" in diffs

    def test_metrics_compared_exactly(self):
        a = {'max_deviation_m': 0.0065, 'time_to_goal_s': None, 'x': float('nan')}
        assert compare_metrics(a, dict(a)) == []
        assert compare_metrics(a, dict(a, max_deviation_m=0.0065 + 1e-15)) == ['max_deviation_m']

    def test_lockstep_misses_read_from_the_diagnostics(self):
        log = make_log()
        assert lockstep_misses(log) == (0, None)
        log['meta']['diagnostics']['base: undercarriage controller'] = {
            'lock-stepped input misses': '3'}
        assert lockstep_misses(log) == (0, 3)


if __name__ == '__main__':
    unittest.main()
