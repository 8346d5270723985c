"""Hardware bridge: WheelCommands -> a ros_control JointGroupVelocityController.

For a real Rob@Work 3 whose cob_canopen driver exposes the eight joints through ros_control:
load ``velocity_controllers/JointGroupVelocityController`` over them (config/hardware.yaml) in
place of cob's twist_controller, and run this node next to the undercarriage controller.
A watchdog sends zeros when wheel commands stop; zeros are sent on shutdown.

:ROS Parameters:
  ``~joints`` (list of str): the group controller's joint order; or
  ``~joints_param`` (str): the name of the parameter that holds it, e.g.
  ``/base/driver/wheel_velocity_controller/joints`` (the controller's own definition).
  ``~timeout_s`` (float, 0.2): no wheel command for this long -> zero velocities, s.
:ROS Subscribers:
  ``wheel_commands`` (assembly_line_nav/WheelCommands): from the undercarriage controller.
:ROS Publishers:
  ``command`` (std_msgs/Float64MultiArray): joint velocities, rad/s, in ``~joints`` order.
"""
import sys
import time

import rospy
from std_msgs.msg import Float64MultiArray

from assembly_line_nav.control.drive_interface import DriveInterfaceError, group_velocity_vector
from assembly_line_nav.msg import WheelCommands
from assembly_line_nav.ros.node import node_main


class WheelCommandBridge:
    def __init__(self):
        if rospy.has_param('~joints'):
            joints = rospy.get_param('~joints')
        else:
            joints = rospy.get_param(rospy.get_param('~joints_param'))
        if not isinstance(joints, list):
            raise ValueError(f'the joint order must be a list of joint names, got {joints!r}')
        self.joints = [str(j) for j in joints]
        self.timeout = float(rospy.get_param('~timeout_s', 0.2))
        if len(self.joints) == 0 or self.timeout <= 0:
            raise ValueError('~joints must list the joints and ~timeout_s must be > 0')
        self.pub = rospy.Publisher('command', Float64MultiArray, queue_size=1)
        self.last_wall = None
        rospy.Subscriber('wheel_commands', WheelCommands, self.on_command, queue_size=1,
                         tcp_nodelay=True)
        rospy.Timer(rospy.Duration(0.05), self.on_watchdog)
        rospy.on_shutdown(self.send_zero)

    def on_command(self, msg):
        try:
            values = group_velocity_vector(self.joints, msg.steer_joint_names,
                                           msg.steer_target_velocity, msg.drive_joint_names,
                                           msg.drive_target_velocity)
        except (DriveInterfaceError, ValueError) as exc:
            rospy.logerr_throttle(2.0, f'wheel command refused, sending zeros: {exc}')
            self.send_zero()
            return
        self.last_wall = time.monotonic()
        self.pub.publish(Float64MultiArray(data=values.tolist()))

    def on_watchdog(self, _event):
        if self.last_wall is not None and time.monotonic() - self.last_wall > self.timeout:
            rospy.logwarn_throttle(2.0, 'wheel commands stopped: zero joint velocities')
            self.send_zero()

    def send_zero(self):
        self.pub.publish(Float64MultiArray(data=[0.0] * len(self.joints)))


@node_main
def main():
    rospy.init_node('wheel_command_bridge')
    try:
        WheelCommandBridge()
    except KeyError as exc:
        rospy.logfatal(f'wheel_command_bridge: required parameter {exc} is not set')
        sys.exit(2)
    except ValueError as exc:
        rospy.logfatal(f'wheel_command_bridge: bad configuration: {exc}')
        sys.exit(2)
    rospy.spin()
