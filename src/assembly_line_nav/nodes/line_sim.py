"""line_sim: the MuJoCo moving-line simulator node (the paper's Gazebo stand-in), headless.

It owns simulation time. Every control period it publishes ``/clock``, the ground truth, the
ideal surface velocity and (at the scan rate) both laser scans, then ``joint_states``; it then
waits for the WheelCommands stamped with that joint_states stamp (the controller computes one
cycle per joint_states message), applies them to the motor models and steps the physics over the
next period. ``~real_time_factor`` paces the loop (0 = as fast as possible). Until the first
command arrives the wheels are held at zero. Deterministic for a given ``~seed``.

:ROS Parameters:
    ``robot_description`` (str, required): URDF; the robot is built from it (one source).
    ``~world`` (str or dict, default ``config/worlds/assembly_hall.yaml``): world file (absolute
    or relative to the package) or an inline world dictionary (line_world.World format).
    ``~line_speed`` (dict, default ``{on_speed: 0.0}``): line_world.SpeedProfile: ``on_speed``
    m/s, ``ramp_time`` s, ``schedule`` [[t_s, on|off], ...], ``variation`` (0..0.1),
    ``variation_period`` s; the variation's phase is drawn from ``~seed``.
    ``~cars`` (list, default: the world's): [x_along_m, length_m, width_m, height_m] per car.
    ``~start_pose`` ([x_m, y_m, yaw_deg], default [0, 0, 0]): robot start pose in map.
    ``~seed`` (int, default 0). ``~control_period`` (s, 0.02). ``~timestep`` (s, 0.002).
    ``~settle_time`` (s, 0.2): wheels held while the robot settles; the first stamp is this.
    ``~real_time_factor`` (float, 1.0; 0 = as fast as possible).
    ``~lockstep`` (bool, true): wait for the WheelCommands matching each joint_states stamp.
    ``~command_timeout`` (s wall, 0.5): longest wait for it; a miss is counted on /diagnostics.
    ``~max_waiting_misses`` (int, 10): after this many misses in a row, stop waiting until the
    controller catches up again.
    ``~wait_for_messages`` (list of topics, []): each cycle, joint_states waits (up to
    ``~message_timeout`` s wall, 0.2) for one new message on each, e.g. the path follower's
    twist computed from this cycle's ground-truth pose, so the controller sees it in its cycle.
    ``~command_hold_time`` (s sim, 0.1): after a miss the last command is reused this long,
    then the wheels are held.
    ``~wait_for_controller`` (bool, true) and ``~wait_for_subscribers`` ([[topic, count]], []):
    at start-up, time does not advance until the controller answers and the topics have that
    many subscribers, or ``~startup_timeout`` (s wall, 30) passes.
    ``~motors`` (dict): steer_kv, drive_kv (N m s/rad), steer_accel_limit, drive_accel_limit
    (rad/s^2), *_armature (kg m^2), *_damping (N m s/rad), friction, wheel_solref.
    Rate and torque limits come from the URDF.
    ``~encoders`` (dict): {steer,drive}_counts_per_rev, _position_noise (rad),
    _velocity_noise (rad/s), _velocity_resolution (rad/s).
    ``~scan`` (dict): rate (Hz, 25), beams (541), fov_deg (270), range_min (m, 0.05),
    range_max (m, 29), range_noise (m, 0.01).
    ``~belt`` (dict, [ADVANCED]): mass, kv, wrap, floor_gap, floor_margin, wall_height.
    ``~surface_velocity_covariance`` (m^2/s^2, 1e-6).
    ``~publish_ground_truth_tf`` (bool, true): map -> odom identity, odom -> base_footprint.
    ``~publish_markers`` (bool, true), ``~marker_rate`` (Hz sim, 10).
    ``~px4flow_devices`` / ``~encoder_device`` (bool, false): simulated serial devices under
    ``~device_dir`` (needs assembly_line_nav.sim.serial_devices); ``~texture_quality``
    (0..1, 1) and ``~texture_patches`` ([[x_min, y_min, x_max, y_max, quality], ...]).
    ``~device_faults`` ([[device, start_s, end_s, kind], ...], []): a simulated device
    misbehaves from start_s to end_s of sim time; device optic_fl .. optic_fr or
    surface_encoder; kind ``unplug`` (pty closed and its link removed, a new one made at
    end_s), ``silent`` (the port stays open, nothing is sent) or ``corrupt`` (optic_* only:
    every frame with a broken checksum).

:ROS Subscribers:
    ``base/twist_controller/wheel_commands`` (assembly_line_nav/WheelCommands)

:ROS Publishers:
    ``/clock`` (rosgraph_msgs/Clock); ``joint_states`` (sensor_msgs/JointState, encoders);
    ``base_laser_front/scan``, ``base_laser_rear/scan`` (sensor_msgs/LaserScan);
    ``ground_truth/odom`` (nav_msgs/Odometry, pose in map, twist in base_footprint);
    ``ground_truth/line_velocity`` (geometry_msgs/TwistStamped, map);
    ``ground_truth/wheel_effort`` (sensor_msgs/JointState, effort N m);
    ``ground_truth/surface_velocity`` (assembly_line_nav/SurfaceVelocityArray, base_footprint);
    ``~markers`` (visualization_msgs/MarkerArray, map): walls, obstacles and the moving cars
    (the line and the surface-velocity arrows come from rviz_markers);
    ``/tf`` (ground truth, see above); ``/diagnostics``.
"""
import math
import os
import sys
import threading
import time

import diagnostic_updater
import numpy as np
import rospkg
import rospy
import tf2_ros
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import TransformStamped, TwistStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, LaserScan
from visualization_msgs.msg import Marker, MarkerArray

from assembly_line_nav.common.line_world import SpeedProfile, World, WorldConfigError
from assembly_line_nav.common.package_paths import SOURCE_DIR
from assembly_line_nav.common.robot_geometry import OPTIC_NAMES, GeometryError
from assembly_line_nav.msg import SurfaceVelocityArray, WheelCommands, WheelSurfaceVelocity
from assembly_line_nav.ros.node import node_main
from assembly_line_nav.sim.line_simulation import LineSimulation
from assembly_line_nav.sim.motor_models import MotorCommandError
from assembly_line_nav.sim.sim_params import (
    FAULT_CORRUPT,
    FAULT_SILENT,
    FAULT_UNPLUG,
    SimParamError,
    settings_from_params,
)

try:
    from assembly_line_nav.sim import serial_devices as sim_serial_devices
except ImportError:
    sim_serial_devices = None


class MessageCounter:
    """Counts messages on topics of any type, so the loop can wait for the next one."""

    def __init__(self, topics):
        self._cond = threading.Condition()
        self.counts = dict.fromkeys(topics, 0)
        self.misses = 0
        self._subs = [rospy.Subscriber(topic, rospy.AnyMsg, self._on, callback_args=topic,
                                       queue_size=10) for topic in topics]

    def _on(self, _msg, topic):
        with self._cond:
            self.counts[topic] += 1
            self._cond.notify_all()

    def marks(self):
        with self._cond:
            return dict(self.counts)

    def wait_newer(self, marks, timeout):
        """Wait until every topic has a message newer than marks; False on timeout."""
        with self._cond:
            ok = self._cond.wait_for(
                lambda: all(self.counts[k] > v for k, v in marks.items()), timeout=timeout)
        if not ok:
            self.misses += 1
        return ok


class CommandMailbox:
    """The latest WheelCommands, handed from the subscriber thread to the simulation loop."""

    def __init__(self):
        self._cond = threading.Condition()
        self._latest = None
        self.received = 0

    def put(self, msg):
        with self._cond:
            self._latest = msg
            self.received += 1
            self._cond.notify_all()

    def latest(self):
        with self._cond:
            return self._latest

    def wait_for_stamp(self, stamp_ns, timeout):
        """The latest message if its stamp is stamp_ns (waiting up to timeout s), else None."""
        def matches():
            return (self._latest is not None
                    and self._latest.header.stamp.to_nsec() == stamp_ns)
        with self._cond:
            if self._cond.wait_for(matches, timeout=timeout):
                return self._latest
            return None


def quaternion_msg(q_wxyz, target):
    target.w, target.x, target.y, target.z = (float(v) for v in q_wxyz)


class LineSimNode:
    def __init__(self, sim, settings):
        self.sim = sim
        self.s = settings
        g = sim.geometry
        self.geometry = g
        self.mailbox = CommandMailbox()
        self.sync = MessageCounter(settings.wait_for_messages)
        self.sync_waiting = False
        self.sync_consecutive = 0
        self.misses = 0
        self.consecutive_misses = 0
        self.bad_commands = 0
        self.started_wall = None
        self.started_sim = None
        self.last_rtf = 0.0
        period = sim.control_period
        self.scan_every = max(1, round(1.0 / (settings.sim.scan.rate * period)))
        self.marker_every = max(1, round(1.0 / (settings.marker_rate * period)))
        self.cycle = 0

        self.pub_clock = rospy.Publisher('/clock', Clock, queue_size=10)
        self.pub_joints = rospy.Publisher('joint_states', JointState, queue_size=10)
        self.pub_scans = {
            'base_laser_front_link': rospy.Publisher('base_laser_front/scan', LaserScan,
                                                     queue_size=10),
            'base_laser_rear_link': rospy.Publisher('base_laser_rear/scan', LaserScan,
                                                    queue_size=10)}
        self.pub_odom = rospy.Publisher('ground_truth/odom', Odometry, queue_size=10)
        self.pub_line = rospy.Publisher('ground_truth/line_velocity', TwistStamped,
                                        queue_size=10)
        self.pub_effort = rospy.Publisher('ground_truth/wheel_effort', JointState,
                                          queue_size=10)
        self.pub_surface = rospy.Publisher('ground_truth/surface_velocity', SurfaceVelocityArray,
                                           queue_size=10)
        self.pub_markers = (rospy.Publisher('~markers', MarkerArray, queue_size=2)
                            if settings.publish_markers else None)
        self.tf = tf2_ros.TransformBroadcaster() if settings.publish_ground_truth_tf else None
        self.sub_cmd = rospy.Subscriber('base/twist_controller/wheel_commands', WheelCommands,
                                        self.mailbox.put, queue_size=5)
        self.updater = diagnostic_updater.Updater()
        self.updater.setHardwareID('line_sim')
        self.updater.add('simulation', self.diagnose)
        self.px4flows = {}
        self.encoder_device = None
        self._faults_on = [False] * len(self.s.device_faults)
        self._open_devices()
        self._scan_template = {name: self._make_scan_template(name) for name in self.pub_scans}

    # ---- devices -----------------------------------------------------------------------------
    def _open_devices(self):
        s = self.s
        if not (s.px4flow_devices or s.encoder_device):
            return
        if sim_serial_devices is None:
            rospy.logwarn('line_sim: ~px4flow_devices/~encoder_device requested but '
                          'assembly_line_nav.sim.serial_devices is not available; no devices')
            return
        os.makedirs(s.device_dir, exist_ok=True)
        if s.px4flow_devices:
            for name in OPTIC_NAMES:
                self.px4flows[name] = self._make_device(name)
                rospy.loginfo('line_sim: simulated PX4Flow %s at %s', name,
                              self.px4flows[name].link_path)
        if s.encoder_device:
            self.encoder_device = self._make_device('surface_encoder')
            rospy.loginfo('line_sim: simulated surface encoder at %s',
                          self.encoder_device.link_path)

    def _make_device(self, name):
        path = os.path.join(self.s.device_dir, name)
        if name == 'surface_encoder':
            return sim_serial_devices.SimulatedEncoderDevice(path, self.s.seed + 211)
        return sim_serial_devices.SimulatedPX4Flow(path, self.s.seed + 101
                                                   + OPTIC_NAMES.index(name))

    def _apply_faults(self, t):
        """Start and end the scheduled ~device_faults at sim time t."""
        for k, fault in enumerate(self.s.device_faults):
            on = fault.active(t)
            if on == self._faults_on[k]:
                continue
            self._faults_on[k] = on
            dev = (self.encoder_device if fault.device == 'surface_encoder'
                   else self.px4flows.get(fault.device))
            if fault.kind == FAULT_UNPLUG:
                if on and dev is not None:
                    dev.close()
                    dev = None
                elif not on:
                    dev = self._make_device(fault.device)
                if fault.device == 'surface_encoder':
                    self.encoder_device = dev
                elif dev is None:
                    self.px4flows.pop(fault.device, None)
                else:
                    self.px4flows[fault.device] = dev
            elif dev is not None and fault.kind == FAULT_SILENT:
                dev.muted = on
            elif dev is not None and fault.kind == FAULT_CORRUPT:
                dev.corrupt_all = on
            rospy.logwarn('line_sim: fault %s %s %s at %.2f s', fault.kind, fault.device,
                          'starts' if on else 'ends', t)

    def close_devices(self):
        for dev in list(self.px4flows.values()) + [self.encoder_device]:
            if dev is not None:
                try:
                    dev.close()
                except OSError as exc:
                    rospy.logwarn('line_sim: closing a simulated device failed: %s', exc)
        self.px4flows = {}
        self.encoder_device = None

    def _update_devices(self, t):
        if self.s.device_faults:
            self._apply_faults(t)
        for name, dev in self.px4flows.items():
            rel = self.sim.ground_velocity_in_frame(name)
            pos, _ = self.sim.frame_pose(name)
            dev.update(t, rel[:2].copy(), self.s.texture_quality_at(pos[0], pos[1]))
        if self.encoder_device is not None:
            self.encoder_device.update(t, self.sim.belt_speed())

    # ---- diagnostics -------------------------------------------------------------------------
    def diagnose(self, stat):
        level = DiagnosticStatus.OK
        msg = 'running'
        if self.consecutive_misses >= self.s.max_waiting_misses:
            level, msg = DiagnosticStatus.WARN, 'controller not answering: not in lockstep'
        elif self.bad_commands:
            level, msg = DiagnosticStatus.WARN, 'bad wheel commands were refused'
        stat.summary(level, msg)
        stat.add('sim time (s)', f'{self.sim.time:.3f}')
        stat.add('real-time factor (achieved)', f'{self.last_rtf:.2f}')
        stat.add('real-time factor (requested, 0 = max)', f'{self.s.real_time_factor:g}')
        stat.add('missed lockstep commands', str(self.misses))
        stat.add('refused wheel commands', str(self.bad_commands))
        stat.add('missed synchronised messages', str(self.sync.misses))
        stat.add('belt speed (m/s)', f'{self.sim.belt_speed():.4f}')
        return stat

    def wait_for_messages(self, marks):
        """Let the ~wait_for_messages topics answer this cycle's ground truth (lockstep of
        the pose-driven nodes); waits only once time runs, and not after repeated misses."""
        if not marks or not self.sync_waiting:
            return
        giving_up = self.sync_consecutive >= self.s.max_waiting_misses
        if self.sync.wait_newer(marks, 0.0 if giving_up else self.s.message_timeout):
            self.sync_consecutive = 0
            return
        self.sync_consecutive += 1
        rospy.logwarn_throttle(5.0, f'line_sim: no message on {list(marks)} within '
                               f'{self.s.message_timeout:.2f} s ({self.sync.misses} misses)')

    # ---- publishing --------------------------------------------------------------------------
    def _make_scan_template(self, frame):
        spec = self.s.sim.scan
        msg = LaserScan()
        msg.header.frame_id = frame
        msg.angle_min = spec.angle_min
        msg.angle_max = spec.angle_min + spec.angle_increment * (spec.beams - 1)
        msg.angle_increment = spec.angle_increment
        msg.scan_time = 1.0 / spec.rate
        msg.time_increment = 0.0
        msg.range_min = spec.range_min
        msg.range_max = spec.range_max
        return msg

    def publish_state(self, stamp):
        """Everything for this stamp; joint_states last (it triggers the controller's cycle),
        after the ~wait_for_messages topics (the path follower's twist) have answered."""
        sim, g = self.sim, self.geometry
        t = sim.time
        marks = self.sync.marks()
        self.pub_clock.publish(Clock(clock=stamp))
        pos, quat = sim.base_pose_3d()
        lin, ang = sim.base_twist_3d()
        odom = Odometry()
        odom.header.stamp = stamp
        odom.header.frame_id = sim.world.frame_id
        odom.child_frame_id = 'base_footprint'
        odom.pose.pose.position.x, odom.pose.pose.position.y, odom.pose.pose.position.z = (
            float(v) for v in pos)
        quaternion_msg(quat, odom.pose.pose.orientation)
        odom.twist.twist.linear.x, odom.twist.twist.linear.y, odom.twist.twist.linear.z = (
            float(v) for v in lin)
        odom.twist.twist.angular.x, odom.twist.twist.angular.y, odom.twist.twist.angular.z = (
            float(v) for v in ang)
        odom.pose.covariance = list(np.diag([1e-8] * 6).ravel())
        odom.twist.covariance = list(np.diag([1e-8] * 6).ravel())
        self.pub_odom.publish(odom)

        line = TwistStamped()
        line.header.stamp = stamp
        line.header.frame_id = sim.world.frame_id
        bv = sim.belt_velocity()
        line.twist.linear.x, line.twist.linear.y = float(bv[0]), float(bv[1])
        self.pub_line.publish(line)

        effort = JointState()
        effort.header.stamp = stamp
        effort.name = list(sim.joint_names)
        effort.effort = sim.joint_efforts().tolist()
        self.pub_effort.publish(effort)

        v_surf, on = sim.surface_velocity()
        moving = abs(sim.belt_speed()) > 1e-4
        sv = SurfaceVelocityArray()
        sv.header.stamp = stamp
        sv.header.frame_id = 'base_footprint'
        c = self.s.surface_velocity_covariance
        for k, w in enumerate(g.wheel_names):
            e = WheelSurfaceVelocity()
            e.wheel = w
            e.velocity.x, e.velocity.y = float(v_surf[k, 0]), float(v_surf[k, 1])
            e.covariance = [c, 0.0, 0.0, c]
            e.on_line = bool(on[k])
            e.line_moving = bool(on[k] and moving)
            e.stale = False
            sv.wheels.append(e)
        self.pub_surface.publish(sv)

        if self.tf is not None:
            self._send_tf(stamp, pos, quat)
        if self.cycle % self.scan_every == 0:
            for frame, pub in self.pub_scans.items():
                msg = self._scan_template[frame]
                msg.header.stamp = stamp
                msg.ranges = sim.scan(frame).tolist()
                pub.publish(msg)
        if self.pub_markers is not None and self.cycle % self.marker_every == 0:
            self.pub_markers.publish(self._markers(stamp))
        if self.px4flows or self.encoder_device is not None:
            self._update_devices(t)

        self.wait_for_messages(marks)
        p, v = sim.measured_joint_state()
        js = JointState()
        js.header.stamp = stamp
        js.name = list(sim.joint_names)
        js.position = p.tolist()
        js.velocity = v.tolist()
        self.pub_joints.publish(js)

    def _send_tf(self, stamp, pos, quat):
        frame = self.sim.world.frame_id
        a = TransformStamped()
        a.header.stamp = stamp
        a.header.frame_id = frame
        a.child_frame_id = 'odom'
        a.transform.rotation.w = 1.0
        b = TransformStamped()
        b.header.stamp = stamp
        b.header.frame_id = 'odom'
        b.child_frame_id = 'base_footprint'
        b.transform.translation.x, b.transform.translation.y, b.transform.translation.z = (
            float(v) for v in pos)
        quaternion_msg(quat, b.transform.rotation)
        self.tf.sendTransform([a, b])

    def _box_marker(self, mid, ns, frame, stamp, xy, z, size, yaw, rgba):
        m = Marker()
        m.header.frame_id = frame
        m.header.stamp = stamp
        m.ns, m.id, m.type, m.action = ns, mid, Marker.CUBE, Marker.ADD
        m.pose.position.x, m.pose.position.y, m.pose.position.z = float(xy[0]), float(xy[1]), z
        m.pose.orientation.z, m.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        m.scale.x, m.scale.y, m.scale.z = (float(v) for v in size)
        m.color.r, m.color.g, m.color.b, m.color.a = rgba
        return m

    def _markers(self, stamp):
        sim = self.sim
        w = sim.world
        frame = w.frame_id
        out = MarkerArray()
        ln = w.line
        for k, b in enumerate(tuple(w.walls) + tuple(w.obstacles)):
            out.markers.append(self._box_marker(k, 'walls', frame, stamp, b.center, 0.5,
                                                (b.size[0], b.size[1], 1.0), b.yaw,
                                                (0.6, 0.6, 0.6, 0.8)))
        for k, (_x, length, width, height) in enumerate(sim.cars):
            xy = sim.car_positions()[k]
            out.markers.append(self._box_marker(k, 'cars', frame, stamp, xy, height / 2,
                                                (length, width, height), ln.yaw,
                                                (0.2, 0.4, 0.9, 0.7)))
        return out

    # ---- commands ----------------------------------------------------------------------------
    def apply_command(self, msg):
        try:
            n = len(msg.steer_joint_names)
            if len(msg.steer_target_velocity) != n or (
                    len(msg.drive_target_velocity) != len(msg.drive_joint_names)):
                raise MotorCommandError('joint name and velocity arrays differ in length')
            self.sim.set_wheel_targets(msg.steer_joint_names, msg.steer_target_velocity,
                                       msg.drive_joint_names, msg.drive_target_velocity)
        except MotorCommandError as exc:
            self.bad_commands += 1
            self.sim.hold_wheels()
            rospy.logerr_throttle(5.0, f'line_sim: refused wheel command ({exc}); wheels held')

    def _stamp(self):
        ns = round(self.sim.time * 1e9)
        return rospy.Time(ns // 1_000_000_000, ns % 1_000_000_000), ns

    def wait_for_startup(self):
        """Hold time at t0 until the controller answers and the required subscribers exist."""
        s = self.s
        deadline = time.monotonic() + s.startup_timeout
        while not rospy.is_shutdown():
            # counted before publishing, so that every subscriber counted gets a t0 message
            subs_ok = all(self._num_subscribers(topic) >= count
                          for topic, count in s.wait_for_subscribers.items())
            stamp, ns = self._stamp()
            self.publish_state(stamp)
            got = True
            if s.wait_for_controller and s.lockstep:
                got = self.mailbox.wait_for_stamp(ns, timeout=s.command_timeout) is not None
            if got and subs_ok:
                return
            if got:
                time.sleep(0.05)    # waiting for subscribers only; the controller answered
            if time.monotonic() > deadline:
                rospy.logwarn('line_sim: start-up wait timed out after %.0f s (controller '
                              'answered: %s, subscribers present: %s); starting anyway',
                              s.startup_timeout, got, subs_ok)
                return

    def _num_subscribers(self, topic):
        resolved = rospy.resolve_name(topic)
        for pub in (self.pub_odom, self.pub_joints, self.pub_line, self.pub_effort,
                    self.pub_surface, *self.pub_scans.values()):
            if pub.resolved_name == resolved:
                return pub.get_num_connections()
        return 0

    def run(self):
        s = self.s
        self.wait_for_startup()
        self.sync_waiting = True
        self.started_wall = time.monotonic()
        self.started_sim = self.sim.time
        rtf_wall, rtf_sim = self.started_wall, self.started_sim
        first = True
        while not rospy.is_shutdown():
            stamp, ns = self._stamp()
            if not first:
                self.publish_state(stamp)
            first = False    # the start-up wait already published t0
            cmd = None
            if s.lockstep:
                waiting = self.consecutive_misses < s.max_waiting_misses
                cmd = self.mailbox.wait_for_stamp(ns, timeout=s.command_timeout if waiting
                                                  else 0.0)
            else:
                cmd = self.mailbox.latest()
                if cmd is not None and (ns - cmd.header.stamp.to_nsec()) * 1e-9 > (
                        s.command_hold_time):
                    cmd = None      # too old: hold the wheels
            if cmd is not None and (not s.lockstep or cmd.header.stamp.to_nsec() == ns):
                self.consecutive_misses = 0
                self.apply_command(cmd)
            elif not s.lockstep:
                self.sim.hold_wheels()      # no command, or too old
            else:
                self.misses += 1
                self.consecutive_misses += 1
                last = self.mailbox.latest()
                if self.consecutive_misses == s.max_waiting_misses:
                    rospy.logwarn('line_sim: %d wheel commands in a row missed; running on '
                                  'without waiting until the controller answers again',
                                  self.consecutive_misses)
                if last is not None and (ns - last.header.stamp.to_nsec()) * 1e-9 <= (
                        s.command_hold_time):
                    self.apply_command(last)
                else:
                    self.sim.hold_wheels()
            self.sim.step()
            self.cycle += 1
            self.updater.update()
            now = time.monotonic()
            if now - rtf_wall >= 2.0:
                self.last_rtf = (self.sim.time - rtf_sim) / (now - rtf_wall)
                rtf_wall, rtf_sim = now, self.sim.time
            if s.real_time_factor > 0:
                target = self.started_wall + (self.sim.time - self.started_sim) / (
                    s.real_time_factor)
                delay = target - time.monotonic()
                if delay > 0:
                    time.sleep(delay)


@node_main
def main():
    rospy.init_node('line_sim')
    params = rospy.get_param('~', {})
    try:
        package_dir = rospkg.RosPack().get_path('assembly_line_nav')
    except rospkg.ResourceNotFound:
        package_dir = SOURCE_DIR
    try:
        settings = settings_from_params(params, package_dir)
        urdf_param = params.get('robot_description_param', 'robot_description')
        if not rospy.has_param(urdf_param):
            raise SimParamError(f'parameter {rospy.resolve_name(urdf_param)} (the URDF) is not '
                                'set: load urdf/rob_work3.urdf, e.g. include description.launch')
        urdf = rospy.get_param(urdf_param)
        world = (World.load(settings.world_path) if settings.world is None
                 else World.from_dict(settings.world))
        rng = np.random.default_rng(settings.seed)
        profile = SpeedProfile.from_dict(settings.line_speed, rng)
        sim = LineSimulation(urdf, world, profile, settings.start_pose, settings.sim,
                             settings.seed, cars=settings.cars)
    except (SimParamError, WorldConfigError, GeometryError, OSError, ValueError) as exc:
        rospy.logfatal(f'line_sim: cannot start: {exc}')
        sys.exit(1)
    node = LineSimNode(sim, settings)
    rospy.on_shutdown(node.close_devices)
    rospy.loginfo('line_sim: %s, robot at (%.2f, %.2f, %.1f deg), line %.2f m/s, RTF %g',
                  settings.world_path or 'inline world', *settings.start_pose[:2],
                  math.degrees(settings.start_pose[2]), profile.on_speed,
                  settings.real_time_factor)
    try:
        node.run()
    finally:
        node.close_devices()
