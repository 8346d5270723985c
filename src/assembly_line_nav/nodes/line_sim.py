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
    ``~diagnostic_period`` (s, 1.0): period of the /diagnostics report (sim time).
    ``~realtime_priority`` (int, 0..99, default 0): SCHED_FIFO priority of every thread of
    the node, 0 = the normal scheduler (ros/scheduling.py; experiment.launch sets it). Only
    with ``~real_time_factor`` > 0: flat out, the simulator would hold a core.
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
    ``~device_dir`` (assembly_line_nav.sim.serial_devices); each PX4Flow sits at the height of
    its optic frame in the robot description; ``~px4flow_noise_sigma_mps`` (m/s, 0.03, the
    paper's measurement sigma): their velocity noise at full texture; ``~texture_quality``
    (0..1, 1) and ``~texture_patches`` ([[x_min, y_min, x_max, y_max, quality], ...]).
    ``~robot_description_param`` (str, ``robot_description``): where the URDF is.
    ``~device_faults`` ([[device, start_s, end_s, kind], ...], []): a simulated device
    misbehaves from start_s to end_s of sim time; device optic_fl .. optic_fr or
    surface_encoder; kind ``unplug`` (pty closed and its link removed, a new one made at
    end_s), ``silent`` (the port stays open, nothing is sent) or ``corrupt`` (optic_* only:
    every frame with a broken checksum).

Every parameter is read through one strict ParamReader (sim.sim_params): a mistyped name at any
depth, a wrong type (a bool for a number, a number for a bool), NaN or infinity, a bad world file
or URDF stops the node at start-up with one line naming the parameter (exit status 2).

:ROS Subscribers:
    ``base/twist_controller/wheel_commands`` (assembly_line_nav/WheelCommands)

:ROS Publishers:
    ``/clock`` (rosgraph_msgs/Clock); ``joint_states`` (sensor_msgs/JointState, encoders);
    ``base_laser_front/scan``, ``base_laser_rear/scan`` (sensor_msgs/LaserScan);
    ``ground_truth/odom`` (nav_msgs/Odometry, pose in map, twist in base_footprint);
    ``ground_truth/line_velocity`` (geometry_msgs/TwistStamped, map);
    ``ground_truth/wheel_effort`` (sensor_msgs/JointState, effort N m);
    ``ground_truth/surface_velocity`` (assembly_line_nav/SurfaceVelocityArray, base_footprint);
    ``ground_truth/cars`` (geometry_msgs/PoseArray, map: each car's centre and heading, in the
    order of ``~cars``; only with cars, evaluation only);
    ``~markers`` (visualization_msgs/MarkerArray, map): walls, obstacles and the moving cars
    (the line and the surface-velocity arrows come from rviz_markers);
    ``/tf`` (ground truth, see above); ``/diagnostics``.
"""
import math
import os
import time

import numpy as np
import rospkg
import rospy
import tf2_ros
import yaml
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Pose, PoseArray, Quaternion, TransformStamped, TwistStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, LaserScan
from visualization_msgs.msg import Marker, MarkerArray

from assembly_line_nav.common.line_world import SpeedProfile, World, WorldConfigError
from assembly_line_nav.common.package_paths import SOURCE_DIR
from assembly_line_nav.common.robot_geometry import OPTIC_NAMES, GeometryError
from assembly_line_nav.msg import SurfaceVelocityArray, WheelCommands, WheelSurfaceVelocity
from assembly_line_nav.ros.conversions import quaternion_msg
from assembly_line_nav.ros.node import diagnostic_updater_for, node_main, set_realtime_priority
from assembly_line_nav.ros.params import ConfigError, exit_on_config_error
from assembly_line_nav.ros.scheduling import split_realtime_priority
from assembly_line_nav.sim.device_set import ENCODER_NAME, DeviceSet, device_factory, optic_heights
from assembly_line_nav.sim.line_simulation import LineSimulation
from assembly_line_nav.sim.lockstep import (
    LockstepPolicy,
    MessageSync,
    RealTimePacer,
    StampedMailbox,
    StartupWait,
    TopicCounter,
    sim_time_ns,
    stamp_of_ns,
)
from assembly_line_nav.sim.motor_models import MotorCommandError
from assembly_line_nav.sim.sim_params import settings_from_params

#: Diagonal of the ground truth's pose and twist covariances (it is exact).
GROUND_TRUTH_VARIANCE = 1e-8


def quaternion_from_wxyz(q):
    """geometry_msgs/Quaternion of a MuJoCo (w, x, y, z) quaternion: the whole 3-D rotation,
    copied in the message's (x, y, z, w) order."""
    w, x, y, z = (float(v) for v in q)
    return Quaternion(x=x, y=y, z=z, w=w)


class LineSimNode:
    """ROS wiring of the simulation: topics, tf, diagnostics; decisions are in sim.lockstep
    and sim.device_set. Lock discipline: the mailbox and the message counter are the only
    state shared with subscriber threads (each under its own condition); the rest, MuJoCo
    included, is touched by the loop thread only."""

    def __init__(self, sim, settings):
        self.sim = sim
        self.s = settings
        self.geometry = sim.geometry
        self.mailbox = StampedMailbox()
        self.policy = LockstepPolicy(settings.lockstep, settings.command_timeout,
                                     settings.max_waiting_misses, settings.command_hold_time)
        counter = TopicCounter(settings.wait_for_messages)
        self._sync_subs = [rospy.Subscriber(t, rospy.AnyMsg, lambda _m, t=t: counter.on_message(t),
                                            queue_size=10) for t in settings.wait_for_messages]
        self.sync = MessageSync(counter, settings.message_timeout, settings.max_waiting_misses)
        self.pacer = RealTimePacer(settings.real_time_factor)
        self.bad_commands = 0
        period = sim.control_period
        self.scan_every = max(1, round(1.0 / (settings.sim.scan.rate * period)))
        self.marker_every = max(1, round(1.0 / (settings.marker_rate * period)))
        self.cycle = 0
        self._make_publishers(settings)
        self.sub_cmd = rospy.Subscriber('base/twist_controller/wheel_commands', WheelCommands,
                                        self._on_command, queue_size=5)
        self.updater = diagnostic_updater_for('line_sim', self.s.diagnostic_period_s)
        self.updater.add('simulation', self.diagnose)
        self.devices = self._open_devices()
        self._scan_template = {name: self._make_scan_template(name) for name in self.pub_scans}

    def _make_publishers(self, settings):
        def pub(topic, kind, size=10):
            return rospy.Publisher(topic, kind, queue_size=size)
        self.pub_clock = pub('/clock', Clock)
        self.pub_joints = pub('joint_states', JointState)
        self.pub_scans = {'base_laser_front_link': pub('base_laser_front/scan', LaserScan),
                          'base_laser_rear_link': pub('base_laser_rear/scan', LaserScan)}
        self.pub_odom = pub('ground_truth/odom', Odometry)
        self.pub_line = pub('ground_truth/line_velocity', TwistStamped)
        self.pub_effort = pub('ground_truth/wheel_effort', JointState)
        self.pub_surface = pub('ground_truth/surface_velocity', SurfaceVelocityArray)
        self.pub_cars = pub('ground_truth/cars', PoseArray) if self.sim.cars else None
        self.pub_markers = pub('~markers', MarkerArray, 2) if settings.publish_markers else None
        self.tf = tf2_ros.TransformBroadcaster() if settings.publish_ground_truth_tf else None

    def _on_command(self, msg):
        self.mailbox.put(msg, msg.header.stamp.to_nsec())

    # ---- devices -----------------------------------------------------------------------------
    def _open_devices(self):
        """The simulated serial devices (None if none were asked for)."""
        s = self.s
        names = (list(OPTIC_NAMES) if s.px4flow_devices else []) + (
            [ENCODER_NAME] if s.encoder_device else [])
        if not names:
            return None
        os.makedirs(s.device_dir, exist_ok=True)
        make = device_factory(s.device_dir, s.seed, optic_heights(self.geometry),
                              s.px4flow_noise_sigma_mps, rate_hz=s.px4flow_rate_hz,
                              scale_error=s.px4flow_scale_error,
                              board_yaw_deg=s.px4flow_board_yaw_deg)
        devices = DeviceSet(names, make, s.device_faults)
        for name, dev in devices.devices.items():
            rospy.loginfo('line_sim: simulated %s at %s',
                          'surface encoder' if name == ENCODER_NAME else f'PX4Flow {name}',
                          dev.link_path)
        return devices

    def close_devices(self):
        if self.devices is None:
            return
        for exc in self.devices.close():
            rospy.logwarn('line_sim: closing a simulated device failed: %s', exc)

    def _update_devices(self, t):
        for event in self.devices.update(t, self.sim, self.s.texture_quality_at):
            rospy.logwarn('line_sim: fault %s %s %s at %.2f s', event.fault.kind,
                          event.fault.device, 'starts' if event.on else 'ends', event.t)

    # ---- diagnostics -------------------------------------------------------------------------
    def diagnose(self, stat):
        level = DiagnosticStatus.OK
        msg = 'running'
        if self.policy.out_of_lockstep:
            level, msg = DiagnosticStatus.WARN, 'controller not answering: not in lockstep'
        elif self.bad_commands:
            level, msg = DiagnosticStatus.WARN, 'bad wheel commands were refused'
        stat.summary(level, msg)
        stat.add('sim time (s)', f'{self.sim.time:.3f}')
        stat.add('real-time factor (achieved)', f'{self.pacer.achieved:.2f}')
        stat.add('real-time factor (requested, 0 = max)', f'{self.s.real_time_factor:g}')
        stat.add('missed lockstep commands', str(self.policy.misses))
        stat.add('refused wheel commands', str(self.bad_commands))
        stat.add('missed synchronised messages', str(self.sync.misses))
        stat.add('belt speed (m/s)', f'{self.sim.belt_speed():.4f}')
        return stat

    def wait_for_messages(self, marks):
        """Let the ~wait_for_messages topics answer this cycle's ground truth (lockstep of
        the pose-driven nodes); the rule is MessageSync's."""
        if not self.sync.wait(marks):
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
        marks = self.sync.marks()
        self.pub_clock.publish(Clock(clock=stamp))
        pos, quat = self.sim.base_pose_3d()
        self._publish_odom(stamp, pos, quat)
        self._publish_line(stamp)
        self._publish_effort(stamp)
        self._publish_surface(stamp)
        if self.pub_cars is not None:
            self._publish_cars(stamp)
        if self.tf is not None:
            self._send_tf(stamp, pos, quat)
        if self.cycle % self.scan_every == 0:
            self._publish_scans(stamp)
        if self.pub_markers is not None and self.cycle % self.marker_every == 0:
            self.pub_markers.publish(self._markers(stamp))
        if self.devices is not None:
            self._update_devices(self.sim.time)
        self.wait_for_messages(marks)
        self._publish_joints(stamp)

    def _publish_odom(self, stamp, pos, quat):
        lin, ang = self.sim.base_twist_3d()
        odom = Odometry()
        odom.header.stamp = stamp
        odom.header.frame_id = self.sim.world.frame_id
        odom.child_frame_id = 'base_footprint'
        p, t = odom.pose.pose.position, odom.twist.twist
        p.x, p.y, p.z = (float(v) for v in pos)
        odom.pose.pose.orientation = quaternion_from_wxyz(quat)
        t.linear.x, t.linear.y, t.linear.z = (float(v) for v in lin)
        t.angular.x, t.angular.y, t.angular.z = (float(v) for v in ang)
        odom.pose.covariance = list(np.diag([GROUND_TRUTH_VARIANCE] * 6).ravel())
        odom.twist.covariance = list(np.diag([GROUND_TRUTH_VARIANCE] * 6).ravel())
        self.pub_odom.publish(odom)

    def _publish_line(self, stamp):
        line = TwistStamped()
        line.header.stamp = stamp
        line.header.frame_id = self.sim.world.frame_id
        bv = self.sim.belt_velocity()
        line.twist.linear.x, line.twist.linear.y = float(bv[0]), float(bv[1])
        self.pub_line.publish(line)

    def _publish_effort(self, stamp):
        effort = JointState()
        effort.header.stamp = stamp
        effort.name = list(self.sim.joint_names)
        effort.effort = self.sim.joint_efforts().tolist()
        self.pub_effort.publish(effort)

    def _publish_surface(self, stamp):
        v_surf, on = self.sim.surface_velocity()
        moving = abs(self.sim.belt_speed()) > 1e-4
        sv = SurfaceVelocityArray()
        sv.header.stamp = stamp
        sv.header.frame_id = 'base_footprint'
        c = self.s.surface_velocity_covariance
        for k, w in enumerate(self.geometry.wheel_names):
            e = WheelSurfaceVelocity()
            e.wheel = w
            e.velocity.x, e.velocity.y = float(v_surf[k, 0]), float(v_surf[k, 1])
            e.covariance = [c, 0.0, 0.0, c]
            e.on_line = bool(on[k])
            e.line_moving = bool(on[k] and moving)
            e.stale = False
            sv.wheels.append(e)
        self.pub_surface.publish(sv)

    def _publish_cars(self, stamp):
        out = PoseArray()
        out.header.stamp, out.header.frame_id = stamp, self.sim.world.frame_id
        orientation = quaternion_msg(self.sim.world.line.yaw)
        for xy in self.sim.car_positions():
            p = Pose()
            p.position.x, p.position.y = float(xy[0]), float(xy[1])
            p.orientation = orientation
            out.poses.append(p)
        self.pub_cars.publish(out)

    def _publish_scans(self, stamp):
        for frame, pub in self.pub_scans.items():
            msg = self._scan_template[frame]
            msg.header.stamp = stamp
            msg.ranges = self.sim.scan(frame).tolist()
            pub.publish(msg)

    def _publish_joints(self, stamp):
        p, v = self.sim.measured_joint_state()
        js = JointState()
        js.header.stamp = stamp
        js.name = list(self.sim.joint_names)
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
        b.transform.rotation = quaternion_from_wxyz(quat)
        self.tf.sendTransform([a, b])

    def _box_marker(self, mid, ns, frame, stamp, xy, z, size, yaw, rgba):
        m = Marker()
        m.header.frame_id = frame
        m.header.stamp = stamp
        m.ns, m.id, m.type, m.action = ns, mid, Marker.CUBE, Marker.ADD
        m.pose.position.x, m.pose.position.y, m.pose.position.z = float(xy[0]), float(xy[1]), z
        m.pose.orientation = quaternion_msg(yaw)
        m.scale.x, m.scale.y, m.scale.z = (float(v) for v in size)
        m.color.r, m.color.g, m.color.b, m.color.a = rgba
        return m

    def _markers(self, stamp):
        sim = self.sim
        w = sim.world
        frame = w.frame_id
        out = MarkerArray()
        for k, b in enumerate(tuple(w.walls) + tuple(w.obstacles)):
            out.markers.append(self._box_marker(k, 'walls', frame, stamp, b.center, 0.5,
                                                (b.size[0], b.size[1], 1.0), b.yaw,
                                                (0.6, 0.6, 0.6, 0.8)))
        positions = sim.car_positions()
        for k, (_x, length, width, height) in enumerate(sim.cars):
            out.markers.append(self._box_marker(k, 'cars', frame, stamp, positions[k],
                                                height / 2, (length, width, height), w.line.yaw,
                                                (0.2, 0.4, 0.9, 0.7)))
        return out

    # ---- commands and the loop ---------------------------------------------------------------
    def apply_command(self, msg):
        """Set the wheel targets of a WheelCommands; a bad one is refused (counted) and the
        wheels are held."""
        try:
            self.sim.set_wheel_targets(msg.steer_joint_names, msg.steer_target_velocity,
                                       msg.drive_joint_names, msg.drive_target_velocity)
        except MotorCommandError as exc:
            self.bad_commands += 1
            self.sim.hold_wheels()
            rospy.logerr_throttle(5.0, f'line_sim: refused wheel command ({exc}); wheels held')

    def _stamp(self):
        ns = sim_time_ns(self.sim.time)
        return rospy.Time(*stamp_of_ns(ns)), ns

    def wait_for_startup(self):
        """Hold time at t0 until the controller answers and the required subscribers exist."""
        s = self.s
        gate = StartupWait(time.monotonic(), s.startup_timeout)
        while not rospy.is_shutdown():
            # counted before publishing, so that every subscriber counted gets a t0 message
            subs_ok = all(self._num_subscribers(topic) >= count
                          for topic, count in s.wait_for_subscribers.items())
            stamp, ns = self._stamp()
            self.publish_state(stamp)
            got = True
            if s.wait_for_controller and s.lockstep:
                got = self.mailbox.wait_for_stamp(ns, timeout=s.command_timeout) is not None
            action = gate.check(time.monotonic(), got, subs_ok)
            if action == StartupWait.DONE:
                return
            if action == StartupWait.TIMED_OUT:
                rospy.logwarn('line_sim: start-up wait timed out after %.0f s (controller '
                              'answered: %s, subscribers present: %s); starting anyway',
                              s.startup_timeout, got, subs_ok)
                return
            if action == StartupWait.SLEEP:
                time.sleep(0.05)

    def _num_subscribers(self, topic):
        resolved = rospy.resolve_name(topic)
        for pub in (self.pub_odom, self.pub_joints, self.pub_line, self.pub_effort,
                    self.pub_surface, *self.pub_scans.values()):
            if pub.resolved_name == resolved:
                return pub.get_num_connections()
        return 0

    def _drive_wheels(self, ns):
        """Apply the command LockstepPolicy picks for the cycle at ``ns``, or hold the wheels."""
        decision = self.policy.next_command(self.mailbox, ns)
        if decision.fell_out:
            rospy.logwarn('line_sim: %d wheel commands in a row missed; running on without '
                          'waiting until the controller answers again',
                          self.policy.consecutive_misses)
        if decision.command is None:
            self.sim.hold_wheels()
        else:
            self.apply_command(decision.command)

    def run(self):
        self.wait_for_startup()
        self.sync.active = True
        self.pacer.start(time.monotonic(), self.sim.time)
        first = True
        while not rospy.is_shutdown():
            stamp, ns = self._stamp()
            if not first:
                self.publish_state(stamp)
            first = False    # the start-up wait already published t0
            self._drive_wheels(ns)
            self.sim.step()
            self.cycle += 1
            self.updater.update()
            delay = self.pacer.delay(time.monotonic(), self.sim.time)
            if delay > 0:
                time.sleep(delay)


def _package_dir():
    try:
        return rospkg.RosPack().get_path('assembly_line_nav')
    except rospkg.ResourceNotFound:
        return SOURCE_DIR


def _load_world(settings):
    """The World of ~world (a file or an inline dictionary); ConfigError naming ~world."""
    where = settings.world_path or 'inline world'
    try:
        if settings.world is not None:
            return World.from_dict(settings.world)
        return World.load(settings.world_path)
    except (WorldConfigError, OSError, yaml.YAMLError) as exc:
        first_line = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(f'~world ({where}): {first_line}') from None


def build_simulation(settings):
    """The LineSimulation of the settings and the URDF on the parameter server."""
    urdf_param = settings.robot_description_param
    if not rospy.has_param(urdf_param):
        raise ConfigError(f'parameter {rospy.resolve_name(urdf_param)} (the URDF) is not set: '
                          'load urdf/rob_work3.urdf, e.g. include description.launch')
    urdf = rospy.get_param(urdf_param)
    world = _load_world(settings)
    try:
        profile = SpeedProfile.from_dict(settings.line_speed,
                                         np.random.default_rng(settings.seed))
    except WorldConfigError as exc:
        raise ConfigError(f'~line_speed: {exc}') from None
    try:
        sim = LineSimulation(urdf, world, profile, settings.start_pose, settings.sim,
                             settings.seed, cars=settings.cars)
    except (GeometryError, ValueError) as exc:
        raise ConfigError(f'{rospy.resolve_name(urdf_param)} (the URDF) or the world do not '
                          f'make a simulation: {exc}') from None
    return sim, profile


@node_main
def main():
    rospy.init_node('line_sim')
    try:
        # every ~parameter through one ParamReader, ending with its check_unknown()
        priority, params = split_realtime_priority(rospy.get_param('~', {}))
        settings = settings_from_params(params, _package_dir())
        sim, profile = build_simulation(settings)
    except ConfigError as exc:
        exit_on_config_error(exc)
    set_realtime_priority(priority)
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
