"""What every node's entry point shares."""
import functools
import time

import rospy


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


def spin_until_stopped(step, close, stop):
    """Call ``step()`` until ``stop.requested`` (SIGINT/SIGTERM, see sensing.stop_request) or a
    ROS shutdown, then ``close()`` (so a port is never closed under a running read) and shut
    rospy down. A publish on a topic already closed by the shutdown ends the loop quietly."""
    try:
        while not (stop.requested or rospy.is_shutdown()):
            step()
    except rospy.ROSException:
        if not rospy.is_shutdown():
            raise
    finally:
        close()
        rospy.signal_shutdown(stop.signal_name or 'ROS shutdown')
