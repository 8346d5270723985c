"""line_sim's lock-step with the controller and its pacing, as plain Python (no rospy).

Each control cycle line_sim publishes joint_states stamped with the sim time ``t`` and then
wants the WheelCommands stamped ``t`` (the controller computes one cycle per joint_states). The
decisions of that exchange live here, with stamps (integer ns of sim time) and wall times passed
in, so that they are unit-tested without a master:

* :class:`StampedMailbox` hands the latest command from the subscriber thread to the loop;
* :class:`LockstepPolicy` decides which command drives the wheels for the cycle (or none: hold)
  and counts the misses; after ``max_waiting_misses`` misses in a row it stops waiting (falls
  out of lockstep) until a command with the current stamp arrives again;
* :class:`TopicCounter` and :class:`MessageSync` let the ``~wait_for_messages`` topics answer
  each cycle's ground truth before joint_states goes out, with the same give-up rule;
* :class:`RealTimePacer` paces the loop at ``~real_time_factor`` and measures the achieved one;
* :class:`StartupWait` holds time at t0 until the controller answers and the subscribers exist.

Threads: the mailbox and the counter are written by subscriber threads and read by the loop,
under their own condition variable; everything else is used by the loop thread only.
"""
import threading
from collections import namedtuple

NS_PER_S = 1_000_000_000

#: What :meth:`LockstepPolicy.decide` hands back: ``command`` drives the wheels this cycle
#: (None: hold them); ``missed`` says the cycle's own command did not come; ``fell_out`` is
#: True exactly on the miss that makes the loop stop waiting (log it once).
Decision = namedtuple('Decision', 'command missed fell_out')


def stamp_of_ns(ns):
    """(secs, nsecs) of an integer ns stamp, for rospy.Time."""
    return ns // NS_PER_S, ns % NS_PER_S


def sim_time_ns(t):
    """Integer ns of a sim time in s (the stamps are exact multiples of the control period)."""
    return round(t * 1e9)


class StampedMailbox:
    """The latest message with its stamp (ns), from the subscriber thread to the loop."""

    def __init__(self):
        self._cond = threading.Condition()
        self._latest = None
        self._stamp_ns = None
        self.received = 0

    def put(self, msg, stamp_ns):
        with self._cond:
            self._latest, self._stamp_ns = msg, int(stamp_ns)
            self.received += 1
            self._cond.notify_all()

    def latest(self):
        """(message, stamp_ns) of the latest message, or (None, None)."""
        with self._cond:
            return self._latest, self._stamp_ns

    def wait_for_stamp(self, stamp_ns, timeout):
        """The latest message if it is stamped ``stamp_ns`` (waiting up to ``timeout`` s wall),
        else None."""
        with self._cond:
            if self._cond.wait_for(lambda: self._stamp_ns == stamp_ns, timeout=timeout):
                return self._latest
            return None


class LockstepPolicy:
    """Which wheel command each cycle applies, and the miss counts.

    :param lockstep: wait for the command stamped like each joint_states; if False, take the
        latest command unless it is older than ``command_hold_time``.
    :param command_timeout: s wall, the longest wait for the cycle's command.
    :param max_waiting_misses: misses in a row after which the loop stops waiting.
    :param command_hold_time: s sim, how long the last command is reused after a miss.
    """

    def __init__(self, lockstep, command_timeout, max_waiting_misses, command_hold_time):
        self.lockstep = bool(lockstep)
        self.command_timeout = float(command_timeout)
        self.max_waiting_misses = int(max_waiting_misses)
        self.command_hold_time = float(command_hold_time)
        self.misses = 0
        self.consecutive_misses = 0

    @property
    def out_of_lockstep(self):
        """True while the loop has stopped waiting for the controller."""
        return self.consecutive_misses >= self.max_waiting_misses

    def wait_timeout(self):
        """s wall to wait for the cycle's command: 0 once out of lockstep."""
        return 0.0 if self.out_of_lockstep else self.command_timeout

    def _fresh(self, stamp_ns, msg_stamp_ns):
        return msg_stamp_ns is not None and (stamp_ns - msg_stamp_ns) * 1e-9 <= (
            self.command_hold_time)

    def next_command(self, mailbox, stamp_ns):
        """:meth:`decide` on what ``mailbox`` holds for the cycle at ``stamp_ns`` (waiting for
        it in lockstep)."""
        if self.lockstep:
            own = mailbox.wait_for_stamp(stamp_ns, timeout=self.wait_timeout())
            return self.decide(stamp_ns, own, *mailbox.latest())
        return self.decide(stamp_ns, None, *mailbox.latest())

    def decide(self, stamp_ns, own, latest, latest_stamp_ns):
        """The cycle's :data:`Decision`.

        :param own: the command stamped ``stamp_ns`` if it came (lockstep), else None.
        :param latest: the latest command received (any stamp) and ``latest_stamp_ns`` its stamp.
        """
        if not self.lockstep:
            fresh = latest is not None and self._fresh(stamp_ns, latest_stamp_ns)
            if fresh:
                self.consecutive_misses = 0
            return Decision(latest if fresh else None, False, False)
        if own is not None:
            self.consecutive_misses = 0
            return Decision(own, False, False)
        self.misses += 1
        self.consecutive_misses += 1
        fell_out = self.consecutive_misses == self.max_waiting_misses
        reuse = latest if latest is not None and self._fresh(stamp_ns, latest_stamp_ns) else None
        return Decision(reuse, True, fell_out)


class TopicCounter:
    """Counts messages per topic (fed by subscriber callbacks) so the loop can wait for the
    next one on each."""

    def __init__(self, topics):
        self._cond = threading.Condition()
        self.counts = dict.fromkeys(topics, 0)

    def on_message(self, topic):
        with self._cond:
            self.counts[topic] += 1
            self._cond.notify_all()

    def marks(self):
        with self._cond:
            return dict(self.counts)

    def wait_newer(self, marks, timeout):
        """Wait until every topic has a message newer than ``marks``; False on timeout."""
        with self._cond:
            return self._cond.wait_for(
                lambda: all(self.counts[k] > v for k, v in marks.items()), timeout=timeout)


class MessageSync:
    """The ``~wait_for_messages`` rule: each cycle, wait up to ``message_timeout`` s wall for one
    new message on each topic, only once time runs (:attr:`active`), and not at all after
    ``max_waiting_misses`` misses in a row (until one arrives in time again)."""

    def __init__(self, counter, message_timeout, max_waiting_misses):
        self.counter = counter
        self.message_timeout = float(message_timeout)
        self.max_waiting_misses = int(max_waiting_misses)
        self.active = False
        self.misses = 0
        self.consecutive = 0

    def marks(self):
        return self.counter.marks()

    def wait(self, marks):
        """Wait for the topics to answer since ``marks``; False on a miss (counted)."""
        if not marks or not self.active:
            return True
        giving_up = self.consecutive >= self.max_waiting_misses
        if self.counter.wait_newer(marks, 0.0 if giving_up else self.message_timeout):
            self.consecutive = 0
            return True
        self.misses += 1
        self.consecutive += 1
        return False


class RealTimePacer:
    """Wall-time pacing of the loop at ``real_time_factor`` (0: as fast as possible) and the
    achieved factor, measured over windows of ``window_s`` s wall."""

    def __init__(self, real_time_factor, window_s=2.0):
        self.real_time_factor = float(real_time_factor)
        self.window_s = float(window_s)
        self.achieved = 0.0
        self._start = None
        self._window = None

    def start(self, wall, sim_time):
        """Time starts running: ``wall`` s (monotonic) at sim time ``sim_time`` s."""
        self._start = self._window = (wall, sim_time)

    def delay(self, wall, sim_time):
        """s wall to sleep after the step that reached ``sim_time`` at ``wall`` (<= 0: none)."""
        w0, s0 = self._window
        if wall - w0 >= self.window_s:
            self.achieved = (sim_time - s0) / (wall - w0)
            self._window = (wall, sim_time)
        if self.real_time_factor <= 0:
            return 0.0
        wall0, sim0 = self._start
        return wall0 + (sim_time - sim0) / self.real_time_factor - wall


class StartupWait:
    """Start-up: time stays at t0 until the controller answered and the subscribers exist, or
    ``timeout`` s wall passed. :meth:`check` says what the loop does next."""

    DONE, RETRY, SLEEP, TIMED_OUT = 'done', 'retry', 'sleep', 'timed out'

    def __init__(self, now, timeout):
        self.deadline = now + float(timeout)

    def check(self, now, controller_answered, subscribers_present):
        if controller_answered and subscribers_present:
            return self.DONE
        if now > self.deadline:
            return self.TIMED_OUT
        # waiting for subscribers only (the controller answered): do not spin
        return self.SLEEP if controller_answered else self.RETRY
