"""What the two serial driver nodes (px4flow_node, ground_truth_encoder) share.

A :class:`SerialDriverNode` owns the reconnecting reader of its configured link, logs the link's
events, publishes the driver's status on ``/diagnostics`` and runs the stop-aware read loop. A
driver node subclasses it and implements :meth:`handle` (bytes in, messages out). Threads: the
read loop is the only thread that touches the reader and the driver; the diagnostics are built
in that loop too (``Updater.update``), so nothing here needs a lock. One process may run several
driver nodes (px4flow_node with ``~sensors``): :func:`spin_drivers` gives each its own read
loop in a thread, and they share nothing but rospy and the simulation clock (which has a lock).

Receive times: :meth:`SerialDriverNode.ros_time_at` is the ROS time of a read. On a real host
it is ``rospy.Time.now()`` taken right after the read; under ``/use_sim_time`` it is the
simulation time at the read's wall instant from the ``/clock`` arrivals
(:class:`~assembly_line_nav.common.sim_clock.SimClockExtrapolator`), because ``rospy``'s
simulated clock only moves in whole ``/clock`` periods and lags when a message is late.
"""
import threading
import time

import rospy
from rosgraph_msgs.msg import Clock

from assembly_line_nav.common.sim_clock import SimClockExtrapolator
from assembly_line_nav.ros.node import diagnostic_updater_for
from assembly_line_nav.sensing.serial_link import (
    LinkMonitor,
    ReconnectingSerialReader,
    pyserial_opener,
)


def subscribe_sim_clock():
    """Under ``/use_sim_time``: a SimClockExtrapolator fed by a ``/clock`` subscriber (one per
    process: the sensors of one process share it); None on a real host."""
    if not rospy.get_param('/use_sim_time', False):
        return None
    sim_clock = SimClockExtrapolator()

    def on_clock(msg):
        sim_clock.on_clock(time.monotonic(), msg.clock.to_sec())

    rospy.Subscriber('/clock', Clock, on_clock, queue_size=10)
    return sim_clock


class SerialDriverNode:
    def __init__(self, name, link, driver, hardware_id, status_name, sim_clock=None):
        """``link``: the config's port, baud and reconnect timing; ``driver``: the core, with
        ``reset()`` and ``status(now_s, wall_s, link_stats) -> (level, message, values)``, and
        optionally ``outgoing(wall_s) -> [bytes]``, written to the device after each read.
        ``sim_clock``: the process's :func:`subscribe_sim_clock` (None: this node subscribes
        its own under ``/use_sim_time``)."""
        self.name = name
        self.link = link
        self.driver = driver
        self.reader = ReconnectingSerialReader(
            pyserial_opener(link.port, link.baud), backoff_min_s=link.backoff_min_s,
            backoff_max_s=link.backoff_max_s, silence_timeout_s=link.silence_timeout_s)
        self.monitor = LinkMonitor()
        self.updater = diagnostic_updater_for(hardware_id, link.diagnostic_period_s)
        self.updater.add(status_name, self.diagnose)
        self.sim_clock = sim_clock if sim_clock is not None else subscribe_sim_clock()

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
        spin_drivers([self], stop)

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


def spin_drivers(nodes, stop, poll_s=0.1):
    """Run each node's read loop (:meth:`SerialDriverNode.step`) in a thread of its own until
    ``stop.requested`` (SIGINT/SIGTERM, see sensing.stop_request) or a ROS shutdown; then close
    every port (never under a running read: the loops have ended) and shut rospy down.

    A loop that raises ends every loop: its traceback is printed (threading's excepthook), and
    the process exits with status 1 once the ports are closed, so that roslaunch sees a driver
    die instead of one sensor going silent. A publish on a topic the shutdown already closed
    ends a loop quietly."""
    ended = threading.Event()
    failed = []

    def loop(node):
        clean = False
        try:
            while not (stop.requested or ended.is_set() or rospy.is_shutdown()):
                node.step()
            clean = True
        except rospy.ROSException:
            clean = rospy.is_shutdown()
            if not clean:
                raise
        finally:
            if not clean:
                failed.append(node.name)
            ended.set()

    threads = [threading.Thread(target=loop, args=(node,), name=f'read {node.name}', daemon=True)
               for node in nodes]
    for thread in threads:
        thread.start()
    try:
        while not ended.wait(poll_s):
            if stop.requested or rospy.is_shutdown():
                ended.set()
        for thread in threads:
            thread.join()
    finally:
        for node in nodes:
            node.reader.close()
        reason = f'read loop of {", ".join(failed)} failed' if failed else None
        rospy.signal_shutdown(reason or stop.signal_name or 'ROS shutdown')
    if failed:
        raise SystemExit(1)
