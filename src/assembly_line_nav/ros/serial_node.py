"""What the two serial driver nodes (px4flow_node, ground_truth_encoder) share.

A :class:`SerialDriverNode` owns the reconnecting reader of its configured link, logs the link's
events, publishes the driver's status on ``/diagnostics`` and runs the stop-aware read loop. A
driver node subclasses it and implements :meth:`handle` (bytes in, messages out). Threads: the
read loop is the only thread that touches the reader and the driver; the diagnostics are built
in that loop too (``Updater.update``), so nothing here needs a lock.

Receive times: :meth:`SerialDriverNode.ros_time_at` is the ROS time of a read. On a real host
it is ``rospy.Time.now()`` taken right after the read; under ``/use_sim_time`` it is the
simulation time at the read's wall instant from the ``/clock`` arrivals
(:class:`~assembly_line_nav.common.sim_clock.SimClockExtrapolator`), because ``rospy``'s
simulated clock only moves in whole ``/clock`` periods and lags when a message is late.
"""
import time

import rospy
from rosgraph_msgs.msg import Clock

from assembly_line_nav.common.sim_clock import SimClockExtrapolator
from assembly_line_nav.ros.node import diagnostic_updater_for, spin_until_stopped
from assembly_line_nav.sensing.serial_link import (
    LinkMonitor,
    ReconnectingSerialReader,
    pyserial_opener,
)


class SerialDriverNode:
    def __init__(self, name, link, driver, hardware_id, status_name):
        """``link``: the config's port, baud and reconnect timing; ``driver``: the core, with
        ``reset()`` and ``status(now_s, wall_s, link_stats) -> (level, message, values)``, and
        optionally ``outgoing(wall_s) -> [bytes]``, written to the device after each read."""
        self.name = name
        self.link = link
        self.driver = driver
        self.reader = ReconnectingSerialReader(
            pyserial_opener(link.port, link.baud), backoff_min_s=link.backoff_min_s,
            backoff_max_s=link.backoff_max_s, silence_timeout_s=link.silence_timeout_s)
        self.monitor = LinkMonitor()
        self.updater = diagnostic_updater_for(hardware_id, link.diagnostic_period_s)
        self.updater.add(status_name, self.diagnose)
        self.sim_clock = None
        if rospy.get_param('/use_sim_time', False):
            self.sim_clock = SimClockExtrapolator()
            rospy.Subscriber('/clock', Clock, self._on_clock, queue_size=10)

    def _on_clock(self, msg):
        self.sim_clock.on_clock(time.monotonic(), msg.clock.to_sec())

    def ros_time_at(self, wall):
        """ROS time (s) of the read at ``wall`` (time.monotonic(), just taken)."""
        if self.sim_clock is not None:
            t = self.sim_clock.at(wall)
            if t is not None:
                return t
        return rospy.Time.now().to_sec()

    def handle(self, data, wall):
        """Turn the bytes of one read (maybe none) into messages; ``wall`` is time.monotonic()."""
        raise NotImplementedError

    def spin(self, stop):
        """Read until a stop request or a ROS shutdown, then close the port."""
        spin_until_stopped(self.step, self.reader.close, stop)

    def step(self):
        data = self.reader.read()
        self._log_link()
        wall = time.monotonic()
        self.handle(data, wall)
        outgoing = getattr(self.driver, "outgoing", None)   # commands to the device, if any
        if outgoing is not None and self.reader.connected:
            for frame in outgoing(wall):
                self.reader.write(frame)
        self.updater.update()

    def _log_link(self):
        port = self.link.port
        for event in self.monitor.events(self.reader):
            if event == "opened":
                self.driver.reset()
                rospy.loginfo("%s: opened %s", self.name, port)
            elif event == "lost":
                rospy.logwarn("%s: link to %s lost (%s); reconnecting", self.name, port,
                              self.reader.stats.last_error)
                self.updater.force_update()
            else:
                rospy.logwarn_throttle(10.0, f"{self.name}: cannot open {port} "
                                             f"({self.reader.stats.last_error}); retrying")

    def diagnose(self, stat):
        level, message, values = self.driver.status(rospy.Time.now().to_sec(), time.monotonic(),
                                                    self.reader.stats)
        stat.summary(level, message)
        stat.add("port", self.link.port)
        for key, value in values:
            stat.add(key, value)
        return stat
