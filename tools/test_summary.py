#!/usr/bin/env python3
"""Print catkin_test_results for a results folder and end with ``N passed, N failed``.

Exit status is non-zero when anything failed or when no test ran at all, so that
``make test`` cannot pass by running nothing. Failing test cases are listed, with the first
lines of their messages, just above the last line, so that a log cut to its tail still says
what failed.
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
    sys.exit(main(sys.argv[1]))
