"""What every node's entry point shares."""
import functools
import time

import diagnostic_updater
import rospy

from assembly_line_nav.ros.params import DIAGNOSTIC_PERIOD_PARAM
from assembly_line_nav.ros.scheduling import apply_realtime_priority, set_normal_scheduling


def node_main(main):
    """Decorate a node's ``main()``: a ROS shutdown while it runs ends the node quietly.

    rospy raises :class:`rospy.ROSInterruptException` from sleeps and waits once the node is shut
    down (Ctrl-C, ``rosnode kill``); that is the normal end of a node, not an error.
    """
    @functools.wraps(main)
    def run():
        try:
            return main()
        except rospy.ROSInterruptException:
            return None
    return run


def wait_for_clock(poll_s=0.01):
    """Return once ROS time has started: under /use_sim_time it reads 0 until /clock arrives
    (a node that stamps or times anything before that works on time zero)."""
    while not rospy.is_shutdown() and rospy.Time.now().is_zero():
        time.sleep(poll_s)


def diagnostic_updater_for(hardware_id, period_s):
    """The node's diagnostic_updater.Updater, reporting every ``period_s`` (s, the node's
    ``~diagnostic_period`` as its configuration read it).

    The updater re-reads ``~diagnostic_period`` through ``rospy.get_param_cached`` every 0.25 s
    of ROS time. While that parameter is unset each read misses the cache and is an XML-RPC call
    to the master (about two a second per node, measured). So the value is written to the
    parameter server first: the first read subscribes to it, the others hit the cache.
    """
    rospy.set_param('~' + DIAGNOSTIC_PERIOD_PARAM, float(period_s))
    updater = diagnostic_updater.Updater()
    updater.setHardwareID(hardware_id)
    return updater


def set_realtime_priority(priority):
    """Put this node's process under ``~realtime_priority`` (read at start-up with the rest of
    its parameters by :func:`assembly_line_nav.ros.scheduling.read_realtime_priority`): before
    the node makes its subscribers, so that their threads inherit it. Logs what it did; 0 does
    nothing, and a refusal by the OS is a warning (ros/scheduling.py). Once set, the process
    goes back to the normal scheduler as rospy shuts down (a shutdown hook, registered before
    the node's own; see :func:`assembly_line_nav.ros.scheduling.set_normal_scheduling`)."""
    applied = apply_realtime_priority(priority, rospy.get_name(), rospy.loginfo, rospy.logwarn)
    if applied:
        rospy.on_shutdown(set_normal_scheduling)
    return applied
