#!/usr/bin/env python3
"""Print catkin_test_results for a results folder and end with ``N passed, N failed``.

Exit status is non-zero when anything failed or when no test ran at all, so that
``make test`` cannot pass by running nothing. Failing test cases are listed, with the first
lines of their messages, just above the last line, so that a log cut to its tail still says
what failed.

``test_summary.py --counts DIR`` prints only ``N passed, N failed, N skipped`` for the junit files
directly in DIR (the Makefile's py38 step says so on its line) and exits 0.
"""
import pathlib
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

DETAIL_LINES = 12


def failure_details(results_dir):
    """(file, case, first lines of the message) of every failed or erroring test case."""
    out = []
    for path in sorted(pathlib.Path(results_dir).rglob('*.xml')):
        try:
            root = ET.parse(path).getroot()
        except ET.ParseError as exc:
            out.append((path.name, '(unreadable result file)', str(exc)))
            continue
        for case in root.iter('testcase'):
            for bad in list(case.findall('failure')) + list(case.findall('error')):
                text = (bad.get('message') or '') + '\n' + (bad.text or '')
                lines = [ln for ln in text.strip().splitlines() if ln.strip()]
                name = f"{case.get('classname', '')}.{case.get('name', '')}".strip('.')
                out.append((path.name, name, '\n'.join(lines[-DETAIL_LINES:])))
    return out


def counts(results_dir):
    """(passed, failed, skipped) over the testsuites of the junit files directly in a folder."""
    total = {'tests': 0, 'errors': 0, 'failures': 0, 'skipped': 0}
    for path in sorted(pathlib.Path(results_dir).glob('*.xml')):
        for suite in ET.parse(path).getroot().iter('testsuite'):
            for key in total:
                total[key] += int(suite.get(key, 0))
    failed = total['errors'] + total['failures']
    return total['tests'] - failed - total['skipped'], failed, total['skipped']


def main(results_dir):
    proc = subprocess.run(['catkin_test_results', '--verbose', '--all', results_dir],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    print(proc.stdout.rstrip())
    match = re.search(r'Summary: (\d+) tests?, (\d+) errors?, (\d+) failures?, (\d+) skipped',
                      proc.stdout)
    if not match:
        print('0 passed, 1 failed')
        return 1
    tests, errors, failures, skipped = (int(g) for g in match.groups())
    failed = errors + failures
    passed = tests - failed - skipped
    if failed:
        print('\nFailed test cases:')
        for fname, case, detail in failure_details(results_dir):
            print(f'--- {fname}: {case}')
            print('    ' + detail.replace('\n', '\n    '))
    print(f'{passed} passed, {failed} failed')
    return 0 if failed == 0 and passed > 0 and proc.returncode == 0 else 1


if __name__ == '__main__':
    if sys.argv[1] == '--counts':
        print('{} passed, {} failed, {} skipped'.format(*counts(sys.argv[2])))
        sys.exit(0)
    sys.exit(main(sys.argv[1]))
