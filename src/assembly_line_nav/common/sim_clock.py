"""ROS simulation time at any wall instant, from when the ``/clock`` messages arrived.

Under ``/use_sim_time`` ``rospy.Time.now()`` is the newest ``/clock`` message received, so it
stands still between messages (line_sim publishes one per 20 ms control period) and falls
behind whenever a message is delivered late (a loaded machine). A serial driver that stamps the
arrival of its bytes with it makes the receive times of a simulated sensor step by whole clock
periods, and its clock filter, which takes the least-delayed frame as the truth, then follows
the most-delayed ``/clock``: the PX4Flow stamps came out 20-60 ms early in simulation, which a
real host clock never does.

:class:`SimClockExtrapolator` gives the simulation time at a wall (monotonic) instant instead:
each received ``(wall_i, sim_i)`` says the simulation was at least at ``sim_i`` when the message
arrived (it was published before), so the time at ``wall`` is bounded from below by
``sim_i + rate * (wall - wall_i)``; the largest of these bounds over the recent messages is the
least-delayed message's, which is the estimate. ``rate`` is the simulation's pace (simulated
seconds per wall second) over the window, and the estimate never runs more than
``max_ahead_periods`` clock periods past the newest message (the simulation may have stalled).
The bound is loose (ten periods, 0.2 s at line_sim's): a read comes right after the simulator
wrote, i.e. after it published that time's ``/clock``, so a read during a stall is rare, and a
receive time too late is harmless to a min-delay clock filter while one too early is not; the
messages of a starved ``/clock`` subscriber can be 100 ms old (measured).

No ROS: times are passed in (seconds).
"""

from __future__ import annotations

import threading
from collections import deque


class SimClockExtrapolator:
    """Simulation time (s) at a wall instant (s, monotonic).

    :param window_s: wall seconds of messages the pace is measured over, > 0.
    :param bound_messages: the newest messages whose lower bounds are compared, >= 1.
    :param max_ahead_periods: how far past the newest message the estimate may run, in clock
        periods (the median spacing of the messages' simulation times), >= 0.
    """

    def __init__(self, window_s: float = 2.0, bound_messages: int = 10,
                 max_ahead_periods: float = 10.0):
        if not (window_s > 0 and bound_messages >= 1 and max_ahead_periods >= 0):
            raise ValueError("window_s > 0, bound_messages >= 1 and max_ahead_periods >= 0 "
                             f"needed, got {window_s}, {bound_messages}, {max_ahead_periods}")
        self.window_s = window_s
        self.bound_messages = int(bound_messages)
        self.max_ahead_periods = max_ahead_periods
        self.restarts = 0
        self._lock = threading.Lock()
        self._messages: deque = deque()   # (wall, sim), sim increasing
        self._last: float | None = None   # the last estimate: they never go backwards

    def on_clock(self, wall: float, sim: float) -> None:
        """A ``/clock`` message with time ``sim`` arrived at ``wall``."""
        with self._lock:
            messages = self._messages
            if messages and sim < messages[-1][1]:   # the simulation restarted
                messages.clear()
                self._last = None
                self.restarts += 1
            if messages and sim == messages[-1][1]:
                return                               # a repeat says nothing new
            messages.append((wall, sim))
            while len(messages) > 2 and messages[0][0] < wall - self.window_s:
                messages.popleft()

    def _pace_and_period(self, recent) -> tuple[float, float]:
        """(simulated s per wall s over the window, median simulated s between the ``recent``
        messages)."""
        (w0, s0), (w1, s1) = self._messages[0], self._messages[-1]
        pace = (s1 - s0) / (w1 - w0) if w1 > w0 else 1.0
        steps = sorted(b[1] - a[1] for a, b in zip(recent, recent[1:]))
        return max(pace, 0.0), steps[len(steps) // 2]

    def at(self, wall: float) -> float | None:
        """The simulation time at ``wall`` (None before a message); successive calls never
        go backwards (until the simulation restarts)."""
        with self._lock:
            messages = self._messages
            if not messages:
                return None
            newest = messages[-1][1]
            estimate = newest
            if len(messages) >= 2:
                recent = list(messages)[-self.bound_messages - 1:]
                pace, period = self._pace_and_period(recent)
                bound = max(sim + pace * (wall - w) for w, sim in recent[-self.bound_messages:])
                estimate = min(max(bound, newest), newest + self.max_ahead_periods * period)
            if self._last is not None and estimate < self._last:
                estimate = self._last
            self._last = estimate
            return estimate
