"""Line-aware stand-still halt of the real Rob@Work 3's drives (in place of cob's halt_detector
stop rule, which halts a robot holding its position on a moving line; issue 11).

Runs in the controller manager's namespace (/base). The decisions are control.halt_policy's:
halt only a robot that is quiet on a floor known to be static for ``~stop_timeout_s``; recover at
once when a twist, a moving line or doubt about the floor appears, then switch the controllers of
``~controllers_after_recover`` on (ours, never cob's twist_controller). It is also the watchdog
below the wheel command bridge: once commands have reached our velocity controller, a gap of
``~command_timeout_s`` halts the drives (the controller would hold its last command for ever).

:ROS Parameters (config/cob/stand_still_halt.yaml):
  ``~stop_threshold`` (float, 0.001): a twist component above it is motion, m/s or rad/s.
  ``~stop_timeout_s`` (float, 10.0): quiet on a static floor this long -> halt, s.
  ``~surface_timeout_s`` (float, 0.5): older surface velocity = floor unknown (no halt), s.
  ``~retry_s`` (float, 2.0): a failed service call is retried after this, s.
  ``~controllers_after_recover`` (list of str): started by switch_controller after a recover.
  ``~command_timeout_s`` (float, 0.5): no wheel command for this long -> halt, s (the bridge
  sends at least every 0.05 s while it runs).
  ``~period_s`` (float, 0.1): decision period, s (ROS time).
  A bad value or an unknown name stops the node with one line (exit status 2).
:ROS Subscribers:
  ``twist_controller/command`` (geometry_msgs/Twist): the commanded twist.
  ``surface_velocity`` (assembly_line_nav/SurfaceVelocityArray): line state per wheel.
  ``wheel_velocity_controller/command`` (any type; std_msgs/Float64MultiArray from the bridge):
  the commands that reach the drives; only their arrival counts.
:ROS Service clients:
  ``driver/halt``, ``driver/recover`` (std_srvs/Trigger, an assumption: config/cob/facts.yaml);
  ``controller_manager/switch_controller`` (ros/controller_services.py).

Threads and locks: the two callbacks and the timer share the policy; ``self.lock`` guards it.
Service calls happen outside the lock, in the timer thread only.
"""
import threading

import rospy
from geometry_msgs.msg import Twist
from std_srvs.srv import Trigger

from assembly_line_nav.control.halt_policy import HALT, HaltPolicy
from assembly_line_nav.msg import SurfaceVelocityArray
from assembly_line_nav.ros.controller_services import service_types
from assembly_line_nav.ros.node import node_main
from assembly_line_nav.ros.params import ConfigError, ParamReader, exit_on_config_error


def read_config(params):
    """(HaltPolicy keyword arguments, controllers to start after a recover, period s)."""
    positive = {'low': 0.0, 'low_inclusive': False}
    policy = {
        'stop_threshold': params.get('stop_threshold', 0.001, float, unit='m/s or rad/s',
                                     **positive),
        'stop_timeout_s': params.get('stop_timeout_s', 10.0, float, unit='s', **positive),
        'surface_timeout_s': params.get('surface_timeout_s', 0.5, float, unit='s', **positive),
        'retry_s': params.get('retry_s', 2.0, float, unit='s', **positive),
        'command_timeout_s': params.get('command_timeout_s', 0.5, float, unit='s', **positive),
    }
    controllers = params.get('controllers_after_recover',
                             ['joint_state_controller', 'wheel_velocity_controller'], list)
    if not controllers or not all(isinstance(c, str) and c for c in controllers):
        raise ConfigError('~controllers_after_recover must be a non-empty list of controller '
                          f'names, got {controllers!r}')
    if 'twist_controller' in controllers:
        raise ConfigError("~controllers_after_recover must not start cob's twist_controller, "
                          f'got {controllers!r}')
    period = params.get('period_s', 0.1, float, low=0.0, low_inclusive=False, high=1.0, unit='s')
    params.check_unknown()
    return policy, controllers, period


class StandStillHalt:
    def __init__(self, policy, controllers, period):
        self.lock = threading.Lock()
        self.policy = HaltPolicy(**policy)
        self.controllers = controllers
        self.halt = rospy.ServiceProxy('driver/halt', Trigger)
        self.recover = rospy.ServiceProxy('driver/recover', Trigger)
        switch_type = service_types()[1]
        self.switch_request = switch_type._request_class
        self.switch = rospy.ServiceProxy('controller_manager/switch_controller', switch_type)
        rospy.Subscriber('twist_controller/command', Twist, self.on_twist, queue_size=10)
        rospy.Subscriber('surface_velocity', SurfaceVelocityArray, self.on_surface, queue_size=5)
        rospy.Subscriber('wheel_velocity_controller/command', rospy.AnyMsg,
                         self.on_wheel_command, queue_size=1)
        rospy.Timer(rospy.Duration(period), self.on_timer)

    def on_twist(self, msg):
        components = (msg.linear.x, msg.linear.y, msg.linear.z,
                      msg.angular.x, msg.angular.y, msg.angular.z)
        with self.lock:
            self.policy.on_twist(rospy.get_time(), components)

    def on_surface(self, msg):
        moving = [w.line_moving for w in msg.wheels]
        stale = [w.stale for w in msg.wheels]
        with self.lock:
            self.policy.on_surface(rospy.get_time(), moving, stale)

    def on_wheel_command(self, _msg):
        with self.lock:
            self.policy.on_wheel_command(rospy.get_time())

    def on_timer(self, _event):
        now = rospy.get_time()
        with self.lock:
            action = self.policy.decide(now)
            reason = self.policy.reason
        if action is None:
            return
        ok, why = self.halt_drives() if action == HALT else self.recover_drives()
        with self.lock:
            if ok:
                self.policy.applied(action, now)
            else:
                self.policy.failed(now)
        if ok:
            log = rospy.logerr if reason == 'wheel commands lost' else rospy.loginfo
            log(f'stand_still_halt: {action} ({reason}) done ({why})')
        else:
            rospy.logerr(f'stand_still_halt: {action} ({reason}) failed, retrying: {why}')

    def _call(self, proxy, request=None):
        try:
            response = proxy() if request is None else proxy(request)
        except (rospy.ServiceException, rospy.ROSException) as exc:
            return False, f'{proxy.resolved_name}: {exc}'
        message = getattr(response, 'message', '')
        return bool(getattr(response, 'success', getattr(response, 'ok', False))), \
            f'{proxy.resolved_name}: {message or "ok"}'

    def halt_drives(self):
        return self._call(self.halt)

    def recover_drives(self):
        ok, why = self._call(self.recover)
        if not ok:
            return ok, why
        request = self.switch_request(start_controllers=self.controllers, stop_controllers=[],
                                      strictness=self.switch_request.STRICT)
        return self._call(self.switch, request)


@node_main
def main():
    rospy.init_node('stand_still_halt')
    try:
        StandStillHalt(*read_config(ParamReader.from_ros()))
    except ConfigError as exc:
        exit_on_config_error(exc)
    rospy.spin()
