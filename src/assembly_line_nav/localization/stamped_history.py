"""A bounded history of stamped items with nearest-stamp lookup (time passed in, no rospy).

Messages of two topics that belong together (a joint state and the surface velocity under the
wheels, an odometry tick and its rectified twist) arrive in separate callbacks and not always
in order. Each consumer keeps the recent items of one topic here and looks up the one nearest
to the stamp it needs, within a stated gap.

Bounded twice: items older than ``max_age_s`` behind the newest are dropped, and at most
``max_items`` are kept. A stamp older than the newest means that time jumped back (a restarted
simulation or bag): the history starts over.
"""
import bisect
import math


class StampedHistory:
    """Recent ``(stamp, item)`` pairs in stamp order.

    :param max_age_s: items this much older than the newest are dropped (s, > 0).
    :param max_items: at most this many items are kept (> 0).
    """

    def __init__(self, max_age_s, max_items):
        if not (isinstance(max_age_s, (int, float)) and math.isfinite(max_age_s)
                and max_age_s > 0):
            raise ValueError(f'max_age_s must be a finite number > 0 s, got {max_age_s!r}')
        if isinstance(max_items, bool) or not isinstance(max_items, int) or max_items < 1:
            raise ValueError(f'max_items must be an integer >= 1, got {max_items!r}')
        self.max_age = float(max_age_s)
        self.max_items = max_items
        self._stamps = []
        self._items = []
        self.restarts = 0          # times the history started over because time jumped back

    def __len__(self):
        return len(self._stamps)

    @property
    def newest_stamp(self):
        return self._stamps[-1] if self._stamps else None

    def clear(self):
        self._stamps, self._items = [], []

    def add(self, stamp, item):
        """Keep ``item`` at ``stamp`` (s); ValueError if the stamp is not finite."""
        stamp = float(stamp)
        if not math.isfinite(stamp):
            raise ValueError(f'stamp must be finite, got {stamp!r}')
        if self._stamps and stamp < self._stamps[-1]:
            self.clear()
            self.restarts += 1
        self._stamps.append(stamp)
        self._items.append(item)
        cut = bisect.bisect_left(self._stamps, stamp - self.max_age)
        cut = max(cut, len(self._stamps) - self.max_items)
        if cut > 0:
            del self._stamps[:cut]
            del self._items[:cut]

    def nearest(self, stamp, max_gap_s):
        """The item whose stamp is nearest to ``stamp`` if within ``max_gap_s``, else None
        (on a tie, the older one)."""
        if not self._stamps:
            return None
        stamp = float(stamp)
        i = bisect.bisect_left(self._stamps, stamp)
        best = min((j for j in (i - 1, i) if 0 <= j < len(self._stamps)),
                   key=lambda j: abs(self._stamps[j] - stamp))
        if not abs(self._stamps[best] - stamp) <= max_gap_s:
            return None
        return self._items[best]

    def interpolated(self, stamp, interpolate):
        """``interpolate(item0, item1, a)`` between the two items whose stamps enclose
        ``stamp`` (``a`` in [0, 1] from the older), the item itself at an equal stamp, None
        before the oldest or after the newest (as a tf lookup that would extrapolate)."""
        stamps = self._stamps
        if not stamps or not stamps[0] <= stamp <= stamps[-1]:
            return None
        i = bisect.bisect_left(stamps, stamp)
        if stamps[i] == stamp:
            return self._items[i]
        t0, t1 = stamps[i - 1], stamps[i]
        return interpolate(self._items[i - 1], self._items[i], (stamp - t0) / (t1 - t0))

    def newest(self):
        """The newest item, or None."""
        return self._items[-1] if self._items else None
