#!/usr/bin/env python3
"""Print catkin_test_results for a results folder and end with ``N passed, N failed``.

Exit status is non-zero when anything failed or when no test ran at all, so that
``make test`` cannot pass by running nothing.
"""
import re
import subprocess
import sys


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
    print(f'{passed} passed, {failed} failed')
    return 0 if failed == 0 and passed > 0 and proc.returncode == 0 else 1


if __name__ == '__main__':
    sys.exit(main(sys.argv[1]))
