"""What the simulator's rostest check nodes share: a topic recorder that waits on conditions.

A check node imports it as a sibling module (``from topic_recorder import TopicRecorder``: the
directory of the running script is on ``sys.path``). Every wait is on a condition of what was
received, with a wall-clock timeout (sim time may stall: that is a failure to report, not to wait
out) and a failure message that says what was awaited and what arrived; nothing sleeps for "long
enough". The subscriber thread notifies a :class:`threading.Condition`, so no wait polls.
"""
import collections
import threading

import rospy


def stamp_of(msg):
    """A message's header stamp in seconds."""
    return msg.header.stamp.to_sec()


class TopicRecorder:
    """The last ``keep`` messages of one topic (or what ``convert`` makes of each), and a count.

    :param convert: stores ``convert(msg)`` instead of the message (e.g. a small tuple, so that a
        long run stays small); ``stamp`` then reads the stamp from what is stored.
    :param stamp: seconds of a stored item; default its header stamp.
    """

    def __init__(self, topic, kind, keep=10000, convert=None, stamp=stamp_of, queue_size=100):
        self.topic = topic
        self.cond = threading.Condition()
        self.items = collections.deque(maxlen=keep)
        self.count = 0
        self._convert = convert
        self._stamp = stamp
        rospy.Subscriber(topic, kind, self._on, queue_size=queue_size)

    def _on(self, msg):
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

    def wait_for(self, predicate=None, timeout=20.0, what='a message', newest=False):
        """The newest stored item for which ``predicate(item)`` holds (any item if None),
        waiting up to ``timeout`` s of wall time for one to arrive; AssertionError otherwise.
        With ``newest``, only the newest item counts: waits until the predicate holds *now*."""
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
        raise AssertionError(self._timed_out(timeout, what))

    def wait_for_stamp(self, t_sim, timeout=30.0):
        """The newest item once one stamped at or after ``t_sim`` (s sim) has arrived (stamps
        rise, so only the newest item is looked at)."""
        with self.cond:
            if self.cond.wait_for(lambda: self.items and self._stamp(self.items[-1]) >= t_sim,
                                  timeout):
                return self.items[-1]
        raise AssertionError(self._timed_out(timeout, f'an item stamped >= {t_sim} s'))

    def wait_for_count(self, n, timeout=20.0):
        """Waits until ``n`` messages in all have arrived; returns the count."""
        with self.cond:
            if self.cond.wait_for(lambda: self.count >= n, timeout):
                return self.count
        raise AssertionError(self._timed_out(timeout, f'{n} messages'))

    def at(self, t_sim):
        """The stored item whose stamp is nearest ``t_sim`` (s sim)."""
        with self.cond:
            if not self.items:
                raise AssertionError(f'{self.topic}: nothing received')
            return min(self.items, key=lambda m: abs(self._stamp(m) - t_sim))

    def _timed_out(self, timeout, what):
        with self.cond:
            n, last = self.count, (self.items[-1] if self.items else None)
        seen = 'nothing received' if last is None else \
            f'{n} received, the last stamped {self._stamp(last):.3f} s'
        return f'{self.topic}: timed out after {timeout} s (wall) waiting for {what}; {seen}'

