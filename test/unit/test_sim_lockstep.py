"""line_sim's lock-step core (sim.lockstep): command choice, misses, pacing, start-up."""
import threading
import unittest

from assembly_line_nav.sim.lockstep import (
    LockstepPolicy,
    MessageSync,
    RealTimePacer,
    StampedMailbox,
    StartupWait,
    TopicCounter,
    sim_time_ns,
    stamp_of_ns,
)

MS = 1_000_000   # ns
PERIOD = 20 * MS


def policy(lockstep=True, timeout=0.5, max_misses=3, hold=0.1):
    return LockstepPolicy(lockstep, timeout, max_misses, hold)


class StampTest(unittest.TestCase):
    def test_sim_time_to_integer_ns_and_back(self):
        self.assertEqual(sim_time_ns(0.2), 200 * MS)
        self.assertEqual(sim_time_ns(3 * 0.02), 60 * MS)    # 0.06000000000000001 s
        self.assertEqual(stamp_of_ns(12_345_000_000_007), (12345, 7))


class MailboxTest(unittest.TestCase):
    def test_waits_for_its_own_stamp_only(self):
        box = StampedMailbox()
        self.assertIsNone(box.wait_for_stamp(0, timeout=0.0))
        self.assertEqual(box.latest(), (None, None))
        box.put('a', 20 * MS)
        self.assertIsNone(box.wait_for_stamp(40 * MS, timeout=0.0))
        self.assertEqual(box.wait_for_stamp(20 * MS, timeout=0.0), 'a')
        self.assertEqual((box.latest(), box.received), (('a', 20 * MS), 1))

    def test_a_command_from_another_thread_ends_the_wait(self):
        box = StampedMailbox()
        timer = threading.Timer(0.05, box.put, args=('cmd', 40 * MS))
        timer.start()
        self.assertEqual(box.wait_for_stamp(40 * MS, timeout=5.0), 'cmd')
        timer.join()


class LockstepPolicyTest(unittest.TestCase):
    def test_the_cycles_own_command_is_applied(self):
        p = policy()
        d = p.decide(40 * MS, 'own', 'own', 40 * MS)
        self.assertEqual(d, ('own', False, False))
        self.assertEqual((p.misses, p.consecutive_misses), (0, 0))

    def test_a_miss_reuses_the_last_command_within_the_hold_time_then_holds(self):
        p = policy(hold=0.1)
        d = p.decide(100 * MS, None, 'old', 20 * MS)          # 80 ms old
        self.assertEqual(d, ('old', True, False))
        d = p.decide(120 * MS, None, 'old', 20 * MS)          # exactly 100 ms: still reused
        self.assertEqual(d.command, 'old')
        d = p.decide(140 * MS, None, 'old', 20 * MS)          # 120 ms: hold
        self.assertEqual(d, (None, True, True))               # and the 3rd miss in a row
        d = p.decide(160 * MS, None, None, None)              # never any command: hold
        self.assertEqual(d, (None, True, False))
        self.assertEqual((p.misses, p.consecutive_misses), (4, 4))

    def test_falls_out_of_lockstep_after_max_misses_and_back_when_answered(self):
        p = policy(timeout=0.5, max_misses=3)
        timeouts, fell = [], []
        for k in range(5):
            timeouts.append(p.wait_timeout())
            fell.append(p.decide(k * PERIOD, None, None, None).fell_out)
        self.assertEqual(timeouts, [0.5, 0.5, 0.5, 0.0, 0.0])   # stops waiting after 3
        self.assertEqual(fell, [False, False, True, False, False])   # logged once
        self.assertTrue(p.out_of_lockstep)
        p.decide(5 * PERIOD, 'own', 'own', 5 * PERIOD)          # the controller is back
        self.assertFalse(p.out_of_lockstep)
        self.assertEqual((p.wait_timeout(), p.misses), (0.5, 5))

    def test_without_lockstep_the_latest_command_unless_too_old(self):
        p = policy(lockstep=False, hold=0.1)
        self.assertEqual(p.decide(100 * MS, None, 'c', 60 * MS), ('c', False, False))
        self.assertEqual(p.decide(300 * MS, None, 'c', 60 * MS), (None, False, False))
        self.assertEqual(p.decide(300 * MS, None, None, None), (None, False, False))
        self.assertEqual(p.misses, 0)

    def test_next_command_waits_on_the_mailbox_in_lockstep_only(self):
        box = StampedMailbox()
        box.put('c', 20 * MS)
        p = policy(timeout=0.0)
        self.assertEqual(p.next_command(box, 20 * MS), ('c', False, False))
        self.assertEqual(p.next_command(box, 40 * MS), ('c', True, False))   # reused
        free = policy(lockstep=False)
        self.assertEqual(free.next_command(box, 40 * MS), ('c', False, False))


class MessageSyncTest(unittest.TestCase):
    def test_waits_only_once_active_and_gives_up_after_max_misses(self):
        counter = TopicCounter(['/a', '/b'])
        sync = MessageSync(counter, message_timeout=0.01, max_waiting_misses=2)
        marks = sync.marks()
        self.assertTrue(sync.wait(marks))            # not active yet: no wait, no miss
        self.assertTrue(sync.wait({}))
        sync.active = True
        counter.on_message('/a')
        self.assertFalse(sync.wait(marks))           # /b did not answer
        self.assertFalse(sync.wait(marks))
        self.assertEqual((sync.misses, sync.consecutive), (2, 2))
        counter.on_message('/b')
        self.assertTrue(sync.wait(marks))            # both newer than the marks
        self.assertEqual((sync.misses, sync.consecutive), (2, 0))

    def test_after_max_misses_it_does_not_wait_at_all(self):
        counter = TopicCounter(['/a'])
        sync = MessageSync(counter, message_timeout=30.0, max_waiting_misses=1)
        sync.active = True
        sync.consecutive = 1                         # already given up: a 30 s wait would hang
        self.assertFalse(sync.wait(counter.marks()))


class RealTimePacerTest(unittest.TestCase):
    def test_paces_sim_time_against_wall_time(self):
        pacer = RealTimePacer(0.5)
        pacer.start(100.0, 2.0)
        self.assertAlmostEqual(pacer.delay(100.01, 2.02), 0.03)    # 20 ms sim = 40 ms wall
        self.assertAlmostEqual(pacer.delay(100.5, 2.2), -0.1)       # behind: no sleep

    def test_as_fast_as_possible_and_the_achieved_factor(self):
        pacer = RealTimePacer(0.0, window_s=2.0)
        pacer.start(0.0, 0.0)
        self.assertEqual(pacer.delay(1.0, 5.0), 0.0)
        self.assertEqual(pacer.achieved, 0.0)                       # window not over yet
        pacer.delay(2.5, 10.0)
        self.assertAlmostEqual(pacer.achieved, 4.0)
        pacer.delay(4.5, 12.0)
        self.assertAlmostEqual(pacer.achieved, 1.0)                 # the new window only


class StartupWaitTest(unittest.TestCase):
    def test_done_sleep_retry_and_timeout(self):
        gate = StartupWait(now=10.0, timeout=5.0)
        self.assertEqual(gate.check(11.0, True, True), StartupWait.DONE)
        self.assertEqual(gate.check(11.0, True, False), StartupWait.SLEEP)
        self.assertEqual(gate.check(11.0, False, True), StartupWait.RETRY)
        self.assertEqual(gate.check(15.5, False, False), StartupWait.TIMED_OUT)
        self.assertEqual(gate.check(15.5, True, True), StartupWait.DONE)


if __name__ == '__main__':
    unittest.main()
