"""What every node's entry point shares."""
import functools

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
