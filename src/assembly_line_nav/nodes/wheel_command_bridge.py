"""Hardware bridge: WheelCommands -> a ros_control JointGroupVelocityController.

For a real Rob@Work 3 whose cob_canopen driver exposes the eight joints through ros_control:
load ``velocity_controllers/JointGroupVelocityController`` over them (config/hardware.yaml) in
place of cob's twist_controller, and run this node next to the undercarriage controller.
A watchdog sends zeros when wheel commands stop; zeros are sent on shutdown.

:ROS Parameters:
  ``~joints`` (list of str): the group controller's joint order; or
  ``~joints_param`` (str): the name of the parameter that holds it, e.g.
  ``/base/wheel_velocity_controller/joints`` (the controller's own definition, loaded into
  the controller manager's namespace /base by launch/cob_base.launch). Exactly one of the two.
  ``~timeout_s`` (float, 0.2): no wheel command for this long -> zero velocities, s (> 0).
  ``~realtime_priority`` (int, 0..99, default 0): SCHED_FIFO priority of every thread of the
  node, 0 = the normal scheduler (ros/scheduling.py; launch/realtime.launch sets it).
  A wrong type, an empty or repeated joint list, both or neither of ``~joints`` and
  ``~joints_param``, an unset ``~joints_param`` target or an unknown name stops the node
  with one line naming it (exit status 2).
:ROS Subscribers:
  ``wheel_commands`` (assembly_line_nav/WheelCommands): from the undercarriage controller.
:ROS Publishers:
  ``command`` (std_msgs/Float64MultiArray): joint velocities, rad/s, in ``~joints`` order.

Threads and locks: the command callback and the watchdog timer share the watchdog;
``self.lock`` guards it. Publishing happens outside the lock.
"""
import threading
import time

import rospy
from std_msgs.msg import Float64MultiArray

from assembly_line_nav.control.drive_interface import (
    CommandWatchdog,
    DriveInterfaceError,
    group_velocity_vector,
    joint_order,
)
from assembly_line_nav.msg import WheelCommands
from assembly_line_nav.ros.node import node_main, set_realtime_priority
from assembly_line_nav.ros.params import ConfigError, ParamReader, exit_on_config_error
from assembly_line_nav.ros.scheduling import read_realtime_priority


def read_config(params, lookup):
    """(joint order, timeout s) from the node's parameters; ``lookup(name)`` reads the global
    parameter ``~joints_param`` names (KeyError when unset)."""
    joints = params.get('joints', None, list)
    joints_param = params.get('joints_param', None, str)
    timeout = params.get('timeout_s', 0.2, float, low=0.0, low_inclusive=False, unit='s')
    params.check_unknown()
    if joints is not None and joints_param is not None:
        raise ConfigError(f'set ~joints or ~joints_param, not both (got ~joints {joints!r} and '
                          f'~joints_param {joints_param!r})')
    if joints is not None:
        return joint_order(joints, '~joints'), timeout
    if joints_param is None:
        raise ConfigError('set ~joints (the joint order) or ~joints_param (the parameter '
                          'that holds it)')
    try:
        value = lookup(joints_param)
    except KeyError:
        raise ConfigError(f'~joints_param names {joints_param!r}, which is not set') from None
    return joint_order(value, joints_param), timeout


class WheelCommandBridge:
    def __init__(self, joints, timeout):
        self.joints = joints
        self.lock = threading.Lock()
        self.watchdog = CommandWatchdog(timeout)
        self.pub = rospy.Publisher('command', Float64MultiArray, queue_size=1)
        rospy.Subscriber('wheel_commands', WheelCommands, self.on_command, queue_size=1,
                         tcp_nodelay=True)
        rospy.Timer(rospy.Duration(0.05), self.on_watchdog)
        rospy.on_shutdown(self.send_zero)

    def on_command(self, msg):
        try:
            values = group_velocity_vector(self.joints, msg.steer_joint_names,
                                           msg.steer_target_velocity, msg.drive_joint_names,
                                           msg.drive_target_velocity)
        except DriveInterfaceError as exc:
            rospy.logerr_throttle(2.0, f'wheel command refused, sending zeros: {exc}')
            self.send_zero()
            return
        with self.lock:
            self.watchdog.feed(time.monotonic())
        self.pub.publish(Float64MultiArray(data=values.tolist()))

    def on_watchdog(self, _event):
        with self.lock:
            expired = self.watchdog.expired(time.monotonic())
        if expired:
            rospy.logwarn_throttle(2.0, 'wheel commands stopped: zero joint velocities')
            self.send_zero()

    def send_zero(self):
        self.pub.publish(Float64MultiArray(data=[0.0] * len(self.joints)))


@node_main
def main():
    rospy.init_node('wheel_command_bridge')
    try:
        params = ParamReader.from_ros()
        priority = read_realtime_priority(params)
        config = read_config(params, rospy.get_param)
        set_realtime_priority(priority)
        WheelCommandBridge(*config)
    except ConfigError as exc:
        exit_on_config_error(exc)
    rospy.spin()
