"""What the rostest check nodes share: a topic recorder that waits on conditions.

A check node imports it as a sibling module (``from topic_recorder import TopicRecorder``: the
directory of the running script is on ``sys.path``). Every wait is on a condition of what was
received, with a wall-clock timeout (sim time may stall: that is a failure to report, not to wait
out) and a failure message that says what was awaited and what arrived; nothing sleeps for "long
enough". The subscriber thread notifies a :class:`threading.Condition`, so no wait polls.

A test that must not depend on the others calls :meth:`TopicRecorder.clear` in its ``setUp``
and then judges only what arrived during the test (:meth:`~TopicRecorder.next_items`,
:meth:`~TopicRecorder.since`). :func:`wait_until` is for the few conditions that no message
announces (a publisher's connections, a frame in tf): it polls, on the wall clock.
"""
import collections
import threading
import time

import rospy


def wait_until(condition, timeout, what, poll_s=0.02):
    """Wait until ``condition()`` is true, polling every ``poll_s`` s; AssertionError naming
    ``what`` after ``timeout`` s of wall time (sim time may be stalled) or at ROS shutdown.

    For conditions that no message announces; a condition on received messages waits on its
    :class:`TopicRecorder` instead, which is notified."""
    deadline = time.monotonic() + timeout
    while not condition():
        if rospy.is_shutdown() or time.monotonic() > deadline:
            raise AssertionError(f'timed out after {timeout} s (wall) waiting for {what}')
        time.sleep(poll_s)   # polling: nothing notifies this condition


def stamp_of(msg):
    """A message's header stamp in seconds."""
    return msg.header.stamp.to_sec()


class TopicRecorder:
    """The last ``keep`` messages of one topic (or what ``convert`` makes of each), and a count.

    :param convert: stores ``convert(msg)`` instead of the message (e.g. a small tuple, so that a
        long run stays small); ``stamp`` then reads the stamp from what is stored.
    :param stamp: seconds of a stored item; default its header stamp.
    :param select: only messages for which ``select(msg)`` holds are stored and counted (e.g.
        the ``/diagnostics`` arrays of one node); default all.
    """

    def __init__(self, topic, kind, keep=10000, convert=None, stamp=stamp_of, queue_size=100,
                 select=None):
        self.topic = topic
        self.cond = threading.Condition()
        self.items = collections.deque(maxlen=keep)
        self.count = 0
        self._convert = convert
        self._stamp = stamp
        self._select = select
        rospy.Subscriber(topic, kind, self._on, queue_size=queue_size)

    def _on(self, msg):
        if self._select is not None and not self._select(msg):
            return
        item = msg if self._convert is None else self._convert(msg)
        with self.cond:
            self.items.append(item)
            self.count += 1
            self.cond.notify_all()

    def snapshot(self):
        """(the stored items as a list, the number received so far)."""
        with self.cond:
            return list(self.items), self.count

    def latest(self):
        with self.cond:
            return self.items[-1] if self.items else None

    def clear(self):
        """Forget everything received so far (items and count): a test's own record starts."""
        with self.cond:
            self.items.clear()
            self.count = 0

    def since(self, count0):
        """The items received after the count was ``count0``, oldest first (AssertionError if
        some of them are no longer stored: ``keep`` is too small for the test)."""
        with self.cond:
            new = self.count - count0
            if new > len(self.items):
                raise AssertionError(f'{self.topic}: {new} items since count {count0}, only '
                                     f'the last {len(self.items)} kept')
            return list(self.items)[len(self.items) - new:] if new > 0 else []

    def next_items(self, n, timeout=20.0, what=None):
        """Waits for the next ``n`` messages (counted from the call) and returns them, oldest
        first."""
        with self.cond:
            count0 = self.count
        self.wait_for_count(count0 + n, timeout, what or f'{n} more messages')
        return self.since(count0)[:n]

    def wait_for(self, predicate=None, timeout=20.0, what='a message', newest=False,
                 explain=None):
        """The newest stored item for which ``predicate(item)`` holds (any item if None),
        waiting up to ``timeout`` s of wall time for one to arrive; AssertionError otherwise.
        With ``newest``, only the newest item counts: waits until the predicate holds *now*.
        ``explain(newest item)``, if given, adds to the failure message why it does not do."""
        found = []

        def ready():
            for item in reversed(self.items):
                if predicate is None or predicate(item):
                    found.append(item)
                    return True
                if newest:
                    return False
            return False

        with self.cond:
            if self.cond.wait_for(ready, timeout):
                return found[0]
        raise AssertionError(self._timed_out(timeout, what, explain))

    def wait_for_record(self, predicate, timeout=20.0, what='a condition on the record'):
        """Waits until ``predicate(items)`` holds for the stored items (a list, oldest first),
        e.g. a condition on two successive messages; returns the items."""
        with self.cond:
            if self.cond.wait_for(lambda: predicate(list(self.items)), timeout):
                return list(self.items)
        raise AssertionError(self._timed_out(timeout, what))

    def wait_for_stamp(self, t_sim, timeout=30.0):
        """The newest item once one stamped at or after ``t_sim`` (s sim) has arrived (stamps
        rise, so only the newest item is looked at)."""
        with self.cond:
            if self.cond.wait_for(lambda: self.items and self._stamp(self.items[-1]) >= t_sim,
                                  timeout):
                return self.items[-1]
        raise AssertionError(self._timed_out(timeout, f'an item stamped >= {t_sim} s'))

    def wait_for_count(self, n, timeout=20.0, what=None):
        """Waits until ``n`` messages in all have arrived; returns the count."""
        with self.cond:
            if self.cond.wait_for(lambda: self.count >= n, timeout):
                return self.count
        raise AssertionError(self._timed_out(timeout, what or f'{n} messages'))

    def at(self, t_sim):
        """The stored item whose stamp is nearest ``t_sim`` (s sim)."""
        with self.cond:
            if not self.items:
                raise AssertionError(f'{self.topic}: nothing received')
            return min(self.items, key=lambda m: abs(self._stamp(m) - t_sim))

    def _timed_out(self, timeout, what, explain=None):
        with self.cond:
            n, last = self.count, (self.items[-1] if self.items else None)
        if last is None:
            seen = 'nothing received'
        else:
            try:
                seen = f'{n} received, the last stamped {self._stamp(last):.3f} s'
            except (AttributeError, TypeError, IndexError):   # an item without a stamp
                seen = f'{n} received, the last {last!r:.300}'
            if explain is not None:
                seen += f'; the last: {explain(last)}'
        return f'{self.topic}: timed out after {timeout} s (wall) waiting for {what}; {seen}'

