"""Surface-aware undercarriage controller node (stand-in for cob_undercarriage_ctrl).

Runs one control cycle per ``joint_states`` message (read, update, write, as ros_control does)
and stamps its wheel commands with that message's stamp, so a lock-stepped simulator can wait
for them. A watchdog timer sends zero commands when joint states stop.

In a lock-stepped simulation (``~lockstep``) the cycle for the joint_states stamped t first waits
for the inputs stamped t: the path follower's twist computed from the pose at t and line_sim's
surface velocity at t. Each input comes over a connection of its own, served by a thread of its
own, so without the wait a cycle uses this period's input or the last one as the threads happen
to run, and two runs of one scenario differ.

:ROS Parameters:
  All read by control.controller_params.read_config (types, units and bounds there and in
  config/undercarriage_controller.yaml); a wrong type, a value out of bounds or an unknown name
  at any depth stops the node with one line naming it (exit status 2).
  ``~compensate`` (bool, true): Algorithm 1; false = nominal controller, surface not subscribed.
  ``~steer_ctrl/{spring,damp,virt_mass,d_phi_max,dd_phi_max,steer_feedforward_max,
  flip_weight_measured,flip_weight_previous}``: steering loop.
  ``~limits/*``: twist and wheel limits; ``~safety/cmd_timeout_s`` (s, 0.5),
  ``~safety/surface_timeout_s`` (s, 0.25), ``~safety/stale_hold_s`` (s, 0.5: a stale surface
  velocity stops the base on the last trustworthy one this long, then the wheels brake),
  ``~safety/joint_state_timeout_s`` (s, 0.2),
  ``~safety/max_dt`` (s, 0.1).
  ``robot_description`` (str, required, searched upwards): the URDF, source of the geometry
  and of the motor limits.
  ``~lockstep/command`` (bool, false): take the twist from ``~command_stamped`` instead of
  ``~command`` and wait for the one stamped like each joint_states message.
  ``~lockstep/surface`` (bool, false): wait for the surface velocity stamped like it (ideal
  sensing: line_sim stamps it so).
  ``~lockstep/timeout`` (s wall, 0.3): longest wait; a miss runs the cycle on the newest inputs
  and is counted on /diagnostics (not at the first stamp, which the simulator repeats while the
  nodes come up). With either wait on, the joint-state watchdog measures ROS
  (sim) time, in which the simulator never lets time pass without joint states.
  ``~realtime_priority`` (int, 0..99, default 0): SCHED_FIFO priority of every thread of the
  node, 0 = the normal scheduler (ros/scheduling.py; launch/realtime.launch sets it).
:ROS Subscribers:
  ``~command`` (geometry_msgs/Twist): desired twist of base_footprint (not with
  ``~lockstep/command``).
  ``~command_stamped`` (geometry_msgs/TwistStamped): the same, stamped with the time of the
  pose it was computed from (only with ``~lockstep/command``).
  ``joint_states`` (sensor_msgs/JointState): steering angles (and drive rates), by joint name.
  ``surface_velocity`` (assembly_line_nav/SurfaceVelocityArray): absolute surface velocity at
  each wheel in base_footprint (only with ~compensate).
:ROS Publishers:
  ``~wheel_commands`` (assembly_line_nav/WheelCommands): steering and drive set-points.
  ``/diagnostics`` (diagnostic_msgs/DiagnosticArray): state, refused inputs, timeouts.

Threads and locks: the command, surface velocity and joint_states callbacks and the watchdog
and diagnostics timers each run in a thread of their own. ``self.lock`` (a condition variable)
guards everything they share: the core, the lock-step gate, the joint-state watchdog, the
last status and the cycle statistics; the inputs' callbacks notify a cycle waiting for them
(``wait_for_inputs`` waits with the lock held and releases it while it waits). Messages are
converted before the lock is taken and published after it is released; the diagnostics timer
copies what it reports under the lock.
"""
import threading
import time

import numpy as np
import rospy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist, TwistStamped
from sensor_msgs.msg import JointState

from assembly_line_nav.common.robot_geometry import GeometryError, parse_urdf
from assembly_line_nav.control.controller_inputs import (
    InputError,
    JointStateWatchdog,
    SteeringAngles,
    surface_arrays,
)
from assembly_line_nav.control.controller_params import read_config
from assembly_line_nav.control.lockstep import LockstepGate
from assembly_line_nav.control.undercarriage_controller import UndercarriageController
from assembly_line_nav.msg import SurfaceVelocityArray, WheelCommands
from assembly_line_nav.ros.node import node_main, set_realtime_priority
from assembly_line_nav.ros.params import ConfigError, ParamReader, exit_on_config_error
from assembly_line_nav.ros.scheduling import read_realtime_priority

STATUS_LEVEL = {0: DiagnosticStatus.OK, 1: DiagnosticStatus.WARN, 2: DiagnosticStatus.ERROR}


def load_geometry():
    """The robot's geometry from ``robot_description`` (searched upwards from the node)."""
    key = rospy.search_param('robot_description')
    if key is None:
        raise GeometryError('parameter robot_description is not set: load the URDF '
                            '(launch/description.launch)')
    return parse_urdf(rospy.get_param(key))


class UndercarriageControllerNode:
    def __init__(self, node_config, geometry):
        self.geometry = geometry
        self.compensate = node_config.compensate
        self.core = UndercarriageController(
            geometry.steer_axes_xy, geometry.wheel_radius, geometry.steer_rate_limit,
            geometry.drive_rate_limit, node_config.controller, compensate=self.compensate)
        self.gate = LockstepGate(node_config.lockstep, self.compensate)
        self.watchdog = JointStateWatchdog(node_config.joint_state_timeout_s)
        # no joint states for a while: wall time, or sim time when lock-stepped
        self.watchdog_clock = rospy.get_time if self.gate.active else time.monotonic
        self.steering_angles = SteeringAngles(geometry.steer_joints)
        self.lock = threading.Condition()
        self.last_status = (DiagnosticStatus.WARN, 'waiting for joint states')
        self.cycles = 0
        self.cycle_time_sum = 0.0

        self.pub = rospy.Publisher('~wheel_commands', WheelCommands, queue_size=1)
        self.diag_pub = rospy.Publisher('/diagnostics', DiagnosticArray, queue_size=10)
        if self.gate.wait_command:
            rospy.Subscriber('~command_stamped', TwistStamped, self.on_command_stamped,
                             queue_size=1, tcp_nodelay=True)
        else:
            rospy.Subscriber('~command', Twist, self.on_command, queue_size=1)
        rospy.Subscriber('joint_states', JointState, self.on_joint_states, queue_size=1,
                         tcp_nodelay=True)
        if self.compensate:
            rospy.Subscriber('surface_velocity', SurfaceVelocityArray, self.on_surface,
                             queue_size=1, tcp_nodelay=True)
        rospy.Timer(rospy.Duration(0.05), self.on_watchdog)
        rospy.Timer(rospy.Duration(1.0), self.publish_diagnostics)
        rospy.on_shutdown(self.on_shutdown)
        rospy.loginfo('undercarriage controller up: %d wheels, compensate=%s, lock-stepped '
                      'command=%s surface=%s', geometry.num_wheels, self.compensate,
                      self.gate.wait_command, self.gate.wait_surface)

    # ----- inputs -------------------------------------------------------------------------
    def on_command(self, msg):
        with self.lock:
            ok = self.core.set_command(rospy.get_time(), msg.linear.x, msg.linear.y,
                                       msg.angular.z)
        if not ok:
            rospy.logerr_throttle(1.0, 'refused a non-finite twist command '
                                  f'({msg.linear.x}, {msg.linear.y}, {msg.angular.z})')

    def on_command_stamped(self, msg):
        v, w = msg.twist.linear, msg.twist.angular
        with self.lock:
            ok = self.core.set_command(msg.header.stamp.to_sec(), v.x, v.y, w.z)
            self.gate.command_in(msg.header.stamp.to_nsec())
            self.lock.notify_all()
        if not ok:
            rospy.logerr_throttle(1.0, f'refused a non-finite twist command ({v.x}, {v.y}, {w.z})')

    def on_surface(self, msg):
        try:
            velocity, on_line, stale, unknown = surface_arrays(
                self.geometry.wheel_names,
                [(w.wheel, w.velocity.x, w.velocity.y, w.on_line, w.stale) for w in msg.wheels])
        except InputError as exc:
            rospy.logerr_throttle(5.0, str(exc))
            return
        if unknown:
            rospy.logerr_throttle(5.0, f'surface velocity for unknown wheels {unknown}')
        stamp = msg.header.stamp.to_sec() or rospy.get_time()
        with self.lock:
            ok = self.core.set_surface_velocity(stamp, velocity, on_line, stale)
            self.gate.surface_in(msg.header.stamp.to_nsec())
            self.lock.notify_all()
        if not ok:
            rospy.logerr_throttle(
                1.0, 'refused a surface velocity message: non-finite, or faster than '
                f'~limits/max_surface_speed ({self.core.config.max_surface_speed} m/s) at a '
                f'wheel: {np.round(velocity, 3).tolist()}')

    def on_joint_states(self, msg):
        try:
            angles = self.steering_angles(msg.name, msg.position)
        except InputError as exc:
            rospy.logerr_throttle(5.0, str(exc))
            return
        stamp = msg.header.stamp if not msg.header.stamp.is_zero() else rospy.Time.now()
        with self.lock:
            self.wait_for_inputs(stamp.to_nsec())
            start = time.perf_counter()
            out = self.core.update(stamp.to_sec(), angles)
            self.watchdog.feed(self.watchdog_clock())
            self.cycle_time_sum += time.perf_counter() - start
            self.cycles += 1
            self.last_status = (STATUS_LEVEL[out.status], out.message)
        if out.status != 0:   # WARN: stopping on the last trustworthy surface; ERROR: braking
            rospy.logwarn_throttle(2.0, out.message)
        self.publish(stamp, out.steer_position, out.steer_velocity, out.steer_error,
                     out.drive_velocity)

    def wait_for_inputs(self, stamp_ns):
        """Lock-stepped: wait (self.lock held) until the inputs stamped stamp_ns are in."""
        gate = self.gate
        if not gate.active:
            return
        gate.begin(stamp_ns)
        arrived = self.lock.wait_for(lambda: gate.arrived(stamp_ns), timeout=gate.timeout)
        if not arrived and gate.timed_out(stamp_ns):
            rospy.logwarn_throttle(5.0, f'lock-stepped inputs for {stamp_ns * 1e-9:.3f} s '
                                   f'not in within {gate.timeout:.2f} s ({gate.misses} '
                                   'misses): cycle run on the newest inputs')

    # ----- outputs ------------------------------------------------------------------------
    def publish(self, stamp, steer_pos, steer_vel, steer_err, drive_vel):
        msg = WheelCommands()
        msg.header.stamp = stamp
        msg.header.frame_id = 'base_footprint'
        msg.steer_joint_names = list(self.geometry.steer_joints)
        msg.drive_joint_names = list(self.geometry.drive_joints)
        msg.steer_target_position = [float(v) for v in steer_pos]
        msg.steer_target_velocity = [float(v) for v in steer_vel]
        msg.steer_target_error = [float(v) for v in steer_err]
        msg.drive_target_velocity = [float(v) for v in drive_vel]
        self.pub.publish(msg)

    def publish_zero(self):
        zeros = np.zeros(self.geometry.num_wheels)
        self.publish(rospy.Time.now(), zeros, zeros, zeros, zeros)

    def on_watchdog(self, _event):
        if rospy.is_shutdown():
            return          # on_shutdown sends the last zeros
        with self.lock:
            silent, newly = self.watchdog.check(self.watchdog_clock())
            if newly:
                self.core.reset()
            if silent:
                self.last_status = (DiagnosticStatus.ERROR, 'joint states stopped: wheels stopped')
        if silent:
            rospy.logerr_throttle(2.0, f'no joint states for {self.watchdog.timeout:.2f} s: '
                                  'sending zero commands')
            self.publish_zero()

    def diagnostic_values(self):
        """(level, message, values) of the controller; call with self.lock held."""
        level, message = self.last_status
        mean_ms = 1e3 * self.cycle_time_sum / self.cycles if self.cycles else 0.0
        values = {'compensate': self.compensate, 'cycles': self.cycles,
                  'mean cycle time ms': f'{mean_ms:.3f}',
                  'refused commands': self.core.refused_commands,
                  'refused surface messages': self.core.refused_surface,
                  'implausible surface messages': self.core.implausible_surface,
                  'command timeouts': self.core.timeouts,
                  'stops on a stale surface (last trustworthy one)': self.core.stale_holds,
                  'lock-stepped input misses': self.gate.misses}
        return level, message, values

    def publish_diagnostics(self, _event=None):
        with self.lock:
            level, message, values = self.diagnostic_values()
        status = DiagnosticStatus(level=level, name='base: undercarriage controller',
                                  message=message, hardware_id='rob_work3')
        status.values = [KeyValue(k, str(v)) for k, v in values.items()]
        array = DiagnosticArray()
        array.header.stamp = rospy.Time.now()
        array.status = [status]
        self.diag_pub.publish(array)

    def on_shutdown(self):
        rospy.loginfo('undercarriage controller shutting down: zero wheel commands')
        self.publish_zero()


@node_main
def main():
    rospy.init_node('twist_controller')
    try:
        params = ParamReader.from_ros()
        priority = read_realtime_priority(params)
        node_config = read_config(params)
        geometry = load_geometry()
        set_realtime_priority(priority)
        UndercarriageControllerNode(node_config, geometry)
    except (ConfigError, GeometryError) as exc:
        exit_on_config_error(exc)
    rospy.spin()
