"""~realtime_priority: its reading and SCHED_FIFO on every thread of a process (ros/scheduling.py;
no master). The real-OS case runs in a child process, so that the test runner itself stays under
the normal scheduler."""

import os
import subprocess
import sys
import textwrap
import unittest

from assembly_line_nav.ros.params import ConfigError, ParamReader
from assembly_line_nav.ros.scheduling import (
    apply_realtime_priority,
    read_realtime_priority,
    set_fifo_scheduling,
    set_normal_scheduling,
    split_realtime_priority,
)

SRC = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'src')


class FakeTasks:
    """A /proc/self/task whose threads come and go while they are being set."""

    def __init__(self, listings, refuse=(), ended=()):
        self.listings, self.refuse, self.ended = list(listings), set(refuse), set(ended)
        self.calls = []
        self.dir = None

    def listdir(self, _path):
        return [str(t) for t in (self.listings.pop(0) if len(self.listings) > 1
                                 else self.listings[0])]

    def setter(self, tid, policy, param):
        if tid in self.refuse:
            raise PermissionError(1, 'Operation not permitted')
        if tid in self.ended:
            raise ProcessLookupError(3, 'No such process')
        self.calls.append((tid, policy, param.sched_priority))


class ReadTest(unittest.TestCase):
    def test_default_is_the_normal_scheduler(self):
        self.assertEqual(read_realtime_priority(ParamReader({})), 0)
        self.assertEqual(read_realtime_priority(ParamReader({'realtime_priority': 20})), 20)

    def test_bad_values_name_the_parameter_and_the_range(self):
        for bad in (-1, 100, 1.5, True, '20', None):
            with self.subTest(bad=bad), self.assertRaises(ConfigError) as cm:
                read_realtime_priority(ParamReader({'realtime_priority': bad}))
            self.assertIn('~realtime_priority must be', str(cm.exception))
        with self.assertRaises(ConfigError) as cm:
            read_realtime_priority(ParamReader({'realtime_priority': 100}))
        self.assertIn('in [0, 99]', str(cm.exception))

    def test_split_leaves_the_other_parameters_for_their_own_readers(self):
        params = {'realtime_priority': 30, 'port': '/dev/ttyACM0', 'optic_fl': {'port': 'x'}}
        priority, rest = split_realtime_priority(params)
        self.assertEqual(priority, 30)
        self.assertEqual(rest, {'port': '/dev/ttyACM0', 'optic_fl': {'port': 'x'}})
        self.assertIn('realtime_priority', params)   # the caller's dict is left alone
        self.assertEqual(split_realtime_priority({'seed': 1}), (0, {'seed': 1}))
        with self.assertRaises(ConfigError):
            split_realtime_priority({'realtime_priority': 0.5})


class SetTest(unittest.TestCase):
    def run_set(self, tasks, priority=20):
        from unittest import mock
        with mock.patch('assembly_line_nav.ros.scheduling.os.listdir', tasks.listdir):
            return set_fifo_scheduling(priority, setter=tasks.setter)

    def test_every_thread_including_one_started_meanwhile(self):
        tasks = FakeTasks([[10, 11], [10, 11, 12], [10, 11, 12]])
        self.assertEqual(self.run_set(tasks), 3)
        self.assertEqual(tasks.calls, [(10, os.SCHED_FIFO, 20), (11, os.SCHED_FIFO, 20),
                                       (12, os.SCHED_FIFO, 20)])

    def test_a_thread_that_ended_is_skipped(self):
        tasks = FakeTasks([[10, 11, 12]], ended={11})
        self.assertEqual(self.run_set(tasks), 3)
        self.assertEqual([c[0] for c in tasks.calls], [10, 12])

    def test_back_to_the_normal_scheduler(self):
        from unittest import mock
        tasks = FakeTasks([[10, 11]])
        with mock.patch('assembly_line_nav.ros.scheduling.os.listdir', tasks.listdir):
            self.assertEqual(set_normal_scheduling(setter=tasks.setter), 2)
        self.assertEqual(tasks.calls, [(10, os.SCHED_OTHER, 0), (11, os.SCHED_OTHER, 0)])

    def test_a_refusal_is_raised(self):
        with self.assertRaises(PermissionError):
            self.run_set(FakeTasks([[10, 11]], refuse={10, 11}))

    def test_priority_out_of_range(self):
        for bad in (0, 100):
            with self.assertRaises(ValueError):
                set_fifo_scheduling(bad, setter=None)

    def test_apply_logs_what_it_did(self):
        infos, warns = [], []
        self.assertFalse(apply_realtime_priority(0, 'odometry', infos.append, warns.append))
        self.assertEqual((infos, warns), ([], []))
        from unittest import mock
        with mock.patch('assembly_line_nav.ros.scheduling.set_fifo_scheduling',
                        side_effect=PermissionError(1, 'Operation not permitted')):
            self.assertFalse(apply_realtime_priority(20, 'odometry', infos.append,
                                                     warns.append))
        self.assertEqual(len(warns), 1)
        self.assertIn('odometry: ~realtime_priority 20 refused by the OS', warns[0])
        self.assertIn('running under the normal scheduler', warns[0])
        with mock.patch('assembly_line_nav.ros.scheduling.set_fifo_scheduling', return_value=7):
            self.assertTrue(apply_realtime_priority(20, 'odometry', infos.append, warns.append))
        self.assertEqual(infos, ['odometry: SCHED_FIFO priority 20 on its 7 threads '
                                 '(~realtime_priority)'])


CHILD = textwrap.dedent('''
    import os, sys, threading
    from assembly_line_nav.ros.scheduling import set_fifo_scheduling, set_normal_scheduling

    def policies():
        out = {}
        for t in os.listdir('/proc/self/task'):
            tid = int(t)
            try:
                out[tid] = (os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority)
            except ProcessLookupError:   # a thread that has just ended
                pass
        return out

    stop = threading.Event()
    workers = [threading.Thread(target=stop.wait, daemon=True) for _ in range(3)]
    for w in workers:
        w.start()
    before = len(os.listdir('/proc/self/task'))
    try:
        n = set_fifo_scheduling(7)
    except PermissionError:
        print('refused')
        sys.exit(0)
    late = []
    def started_later():
        late.append((os.sched_getscheduler(0), os.sched_getparam(0).sched_priority))
    w = threading.Thread(target=started_later)
    w.start()
    w.join()
    now = policies()
    set_normal_scheduling()
    after = policies()
    stop.set()
    print(n, before, sorted(set(now.values())), late, os.SCHED_FIFO, sorted(set(after.values())))
''')


class RealProcessTest(unittest.TestCase):
    def test_a_process_with_threads(self):
        env = dict(os.environ, PYTHONPATH=os.path.abspath(SRC))
        out = subprocess.run([sys.executable, '-c', CHILD], env=env, capture_output=True,
                             text=True, timeout=30, check=True).stdout.split('\n')[0]
        if out == 'refused':
            self.skipTest('SCHED_FIFO is not permitted here (not root, no CAP_SYS_NICE)')
        n, before, rest = out.split(' ', 2)
        # the main thread, the three workers (and any the interpreter runs itself), each set
        # once; the thread started later inherited it
        self.assertGreaterEqual(int(before), 4)
        self.assertEqual(int(n), int(before))
        fifo = os.SCHED_FIFO
        other = os.SCHED_OTHER
        self.assertEqual(rest, f'[({fifo}, 7)] [({fifo}, 7)] {fifo} [({other}, 0)]')


if __name__ == '__main__':
    unittest.main()
