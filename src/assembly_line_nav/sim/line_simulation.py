"""The stepping core of line_sim: MuJoCo physics of the hall, the belt and the Rob@Work 3.

Plain Python, no rospy: the node sets wheel targets, calls :meth:`LineSimulation.step` once per
control period and reads the sensors and the ground truth. Time is simulation time in seconds,
an exact multiple of the control period. Everything is deterministic for a given seed (MuJoCo is
bitwise deterministic; every noise source draws from its own seeded stream). A sensor's noise is
a function of the seed, the sensor and the control period alone: reading a sensor twice in one
period gives the same reading, so how often a node reads (line_sim repeats time t0 until the other
nodes are up, for as long as that takes in wall time) does not change any later reading.

Bookkeeping follows the simulator study: joints are indexed by name through ``jnt_qposadr`` and
``jnt_dofadr`` (the belt comes first in the tree); the free joint's linear velocity is in the
world frame, its angular velocity in the body frame; the belt coordinate is wrapped (the box is
uniform, so contacts do not notice) while the cars are moved by the belt's unwrapped travel;
every ``mj_*`` call must come from one thread.
"""
from dataclasses import dataclass, field

import mujoco
import numpy as np

from assembly_line_nav.common.robot_geometry import LASER_FRAMES, parse_urdf
from assembly_line_nav.common.se2 import rotation_2d, wrap_angle, yaw_from_quaternion

from .encoder_model import EncoderModel, EncoderSpec
from .lidar import LaserScanner, ScanSpec
from .mjcf_builder import BELT_ACTUATOR, BELT_JOINT, ROBOT_ROOT, ModelOptions, build_mjcf
from .motor_models import VelocityServoBank

# Encoder resolutions of the Rob@Work 3 drives (reference driver config): drive 4096 counts x
# gear 21, steering 8000 counts x belt 4, per joint revolution.
DRIVE_COUNTS_PER_REV = 4096 * 21
STEER_COUNTS_PER_REV = 8000 * 4


@dataclass(frozen=True)
class SimConfig:
    """Everything about the simulation that is not the robot or the world (SI units)."""

    control_period: float = 0.02          # s, one lockstep cycle: sensors out, commands in
    settle_time: float = 0.2              # s, wheels held while the robot settles, before t0
    steer_accel_limit: float = 200.0      # rad/s^2, steering motor slew limit
    drive_accel_limit: float = 73.0       # rad/s^2, drive profile acceleration (CiA-402)
    steer_encoder: EncoderSpec = field(default_factory=lambda: EncoderSpec(
        counts_per_rev=STEER_COUNTS_PER_REV, velocity_noise=0.002))
    drive_encoder: EncoderSpec = field(default_factory=lambda: EncoderSpec(
        counts_per_rev=DRIVE_COUNTS_PER_REV, velocity_noise=0.005))
    scan: ScanSpec = field(default_factory=ScanSpec)
    model: ModelOptions = field(default_factory=ModelOptions)

    def validate(self):
        if not self.control_period > 0:
            raise ValueError(f'control_period must be > 0, got {self.control_period}')
        ratio = self.control_period / self.model.timestep
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ValueError(f'control_period {self.control_period} must be a whole multiple '
                             f'of the physics timestep {self.model.timestep}')
        if self.settle_time < 0:
            raise ValueError('settle_time must be >= 0')
        self.steer_encoder.validate('steering')
        self.drive_encoder.validate('drive')
        self.scan.validate()
        self.model.validate()


def wrap_along(x, length):
    """Wrap a coordinate along the line into [-length/2, length/2)."""
    return (x + length / 2) % length - length / 2


class LineSimulation:
    """Physics of one hall with one robot. Build, then alternate set_wheel_targets and step."""

    def __init__(self, urdf_xml, world, speed_profile, start_pose=(0.0, 0.0, 0.0),
                 config=None, seed=0, cars=None, laser_frames=None):
        self.config = config or SimConfig()
        self.config.validate()
        self.geometry = parse_urdf(urdf_xml)
        self.world = world
        self.speed_profile = speed_profile
        self.cars = tuple(world.cars if cars is None else cars)
        xml = build_mjcf(urdf_xml, self.geometry, world, start_pose, self.config.model, self.cars)
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self._substeps = round(self.config.control_period / self.model.opt.timestep)
        self._index_model()
        n = self.geometry.num_wheels
        self.steer_servos = VelocityServoBank(self.geometry.steer_joints,
                                              [self.geometry.steer_rate_limit] * n,
                                              [self.config.steer_accel_limit] * n)
        self.drive_servos = VelocityServoBank(self.geometry.drive_joints,
                                              [self.geometry.drive_rate_limit] * n,
                                              [self.config.drive_accel_limit] * n)
        self._seed = int(seed)
        self._periods = 0
        self.steer_encoder = EncoderModel(self.config.steer_encoder, self._noise(0), wrap=True)
        self.drive_encoder = EncoderModel(self.config.drive_encoder, self._noise(1), wrap=False)
        frames = LASER_FRAMES if laser_frames is None else laser_frames
        self.scanners = {name: LaserScanner(self.model, self.data, name, self.config.scan,
                                            self._noise(2 + k))
                         for k, name in enumerate(frames)}
        self._belt_travel = 0.0
        self._site_ids = {}
        mujoco.mj_forward(self.model, self.data)
        self._update_cars()
        # Let the robot settle on its wheels with the servos holding, before time t0.
        for _ in range(round(self.config.settle_time / self.config.control_period)):
            self.step()

    def _index_model(self):
        """Joint, actuator, body and mocap indices of the named parts of the MuJoCo model."""
        m = self.model

        def jid(name):
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)

        def aid(name):
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, name)

        self.joint_names = tuple(self.geometry.steer_joints) + tuple(self.geometry.drive_joints)
        ids = [jid(n) for n in self.joint_names]
        self._jq = np.array([m.jnt_qposadr[i] for i in ids])
        self._jv = np.array([m.jnt_dofadr[i] for i in ids])
        self._act = np.array([aid(f'{n}_motor') for n in self.joint_names])
        free = jid('base_free')
        self._base_q = m.jnt_qposadr[free]
        self._base_v = m.jnt_dofadr[free]
        self._belt_q = m.jnt_qposadr[jid(BELT_JOINT)]
        self._belt_v = m.jnt_dofadr[jid(BELT_JOINT)]
        self._belt_act = aid(BELT_ACTUATOR)
        self._base_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, ROBOT_ROOT)
        self._wheel_bodies = np.array([
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f'{w}_caster_r_wheel_link')
            for w in self.geometry.wheel_names])
        if np.any(self._wheel_bodies < 0):
            raise ValueError('the robot description lacks a <wheel>_caster_r_wheel_link')
        self._car_mocap = np.array([
            m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f'car_{k}')]
            for k in range(len(self.cars))], dtype=int)

    def _noise(self, stream):
        """The generator of noise source ``stream`` for the current control period: seeded by
        (seed, stream, period), so it does not depend on how many readings came before."""
        return np.random.default_rng(np.random.SeedSequence((self._seed, stream, self._periods)))

    # ---- time and stepping -------------------------------------------------------------------
    @property
    def time(self):
        """Simulation time (s), an exact multiple of the control period."""
        return self._periods * self.config.control_period

    @property
    def control_period(self):
        return self.config.control_period

    def set_wheel_targets(self, steer_names, steer_rates, drive_names, drive_rates):
        """Joint-rate targets (rad/s) by joint name; raises MotorCommandError, changing nothing."""
        # Validate both groups before touching either, so a bad message changes nothing.
        probe_s = VelocityServoBank(self.steer_servos.joint_names, 1.0, 1.0)
        probe_d = VelocityServoBank(self.drive_servos.joint_names, 1.0, 1.0)
        probe_s.set_targets(steer_names, steer_rates)
        probe_d.set_targets(drive_names, drive_rates)
        self.steer_servos.set_targets(steer_names, steer_rates)
        self.drive_servos.set_targets(drive_names, drive_rates)

    def hold_wheels(self):
        """Zero all wheel targets (servos brake the joints)."""
        self.steer_servos.hold()
        self.drive_servos.hold()

    def step(self):
        """Advance the physics by one control period."""
        m, d = self.model, self.data
        dt = m.opt.timestep
        n = self.geometry.num_wheels
        t0 = self.time
        q_before = d.qpos[self._belt_q]
        steer = self.steer_servos.update_many(dt, self._substeps)
        drive = self.drive_servos.update_many(dt, self._substeps)
        steer_act, drive_act = self._act[:n], self._act[n:]
        for k in range(self._substeps):
            d.ctrl[steer_act] = steer[k]
            d.ctrl[drive_act] = drive[k]
            d.ctrl[self._belt_act] = self.speed_profile.speed(t0 + k * dt)
            mujoco.mj_step(m, d)
        self._belt_travel += d.qpos[self._belt_q] - q_before
        half = self.config.model.belt_wrap / 2
        if abs(d.qpos[self._belt_q]) > half:
            d.qpos[self._belt_q] = wrap_along(d.qpos[self._belt_q], 2 * half)
        self._periods += 1
        self._update_cars()
        mujoco.mj_kinematics(m, d)

    def _update_cars(self):
        line = self.world.line
        for k, (x_along, _length, _width, height) in enumerate(self.cars):
            s = wrap_along(x_along + self._belt_travel, line.length)
            xy = line.center + s * line.direction
            self.data.mocap_pos[self._car_mocap[k]] = [xy[0], xy[1], height / 2]

    # ---- ground truth ------------------------------------------------------------------------
    def base_pose(self):
        """(x, y, yaw) of base_footprint in map."""
        q = self.data.qpos[self._base_q:self._base_q + 7]
        w, x, y, z = q[3:7]         # MuJoCo's order
        return float(q[0]), float(q[1]), yaw_from_quaternion(x, y, z, w)

    def base_pose_3d(self):
        """(position (3,), quaternion (w, x, y, z)) of base_footprint in map."""
        q = self.data.qpos[self._base_q:self._base_q + 7]
        return q[:3].copy(), q[3:7].copy()

    def base_twist_3d(self):
        """(linear (3,), angular (3,)) velocity of base_footprint, both in base_footprint."""
        v = self.data.qvel[self._base_v:self._base_v + 6]
        rot = self.data.xmat[self._base_body].reshape(3, 3)
        return rot.T @ v[:3], v[3:6].copy()

    def base_twist(self):
        """Planar (vx, vy, wz) of base_footprint in base_footprint."""
        lin, ang = self.base_twist_3d()
        return float(lin[0]), float(lin[1]), float(ang[2])

    def belt_speed(self):
        """Measured belt speed (m/s) along the line's direction."""
        return float(self.data.qvel[self._belt_v])

    def belt_velocity(self):
        """(2,) belt velocity in map."""
        return self.belt_speed() * self.world.line.direction

    def car_positions(self):
        """(K, 2) centres of the cars riding on the belt, in map."""
        return self.data.mocap_pos[self._car_mocap, :2].copy()

    @property
    def belt_travel(self):
        """Unwrapped distance (m) the belt has moved since the start."""
        return self._belt_travel

    def joint_state(self):
        """True (positions, velocities) of the steering then drive joints (joint_names order);
        steering positions wrapped to [-pi, pi)."""
        p = self.data.qpos[self._jq].copy()
        v = self.data.qvel[self._jv].copy()
        n = self.geometry.num_wheels
        p[:n] = wrap_angle(p[:n])
        return p, v

    def measured_joint_state(self):
        """(positions, velocities) as the encoders report them."""
        p, v = self.joint_state()
        n = self.geometry.num_wheels
        self.steer_encoder.rng, self.drive_encoder.rng = self._noise(0), self._noise(1)
        ps, vs = self.steer_encoder.measure(p[:n], v[:n])
        pd, vd = self.drive_encoder.measure(p[n:], v[n:])
        return np.concatenate([ps, pd]), np.concatenate([vs, vd])

    def joint_efforts(self):
        """Motor torques (N m) applied over the last physics step, joint_names order."""
        return self.data.actuator_force[self._act].copy()

    def wheel_contact_points(self):
        """(N, 2) floor points under the wheel centres, in map."""
        return self.data.xpos[self._wheel_bodies, :2].copy()

    def surface_velocity(self):
        """Ideal sensing: (velocities (N, 2) in base_footprint, on_line (N,) bool).

        The absolute floor velocity under each wheel from the true line geometry and the
        *measured* belt speed (what the belt really does, not what it was told).
        """
        pts = self.wheel_contact_points()
        on = self.world.line.contains(pts)
        v_map = np.where(on[:, None], self.belt_velocity()[None, :], 0.0)
        yaw = self.base_pose()[2]
        return v_map @ rotation_2d(yaw), on

    def frame_pose(self, name):
        """(position (3,), rotation (3, 3)) of a robot frame (URDF link) in map."""
        sid = self._site_ids.get(name)
        if sid is None:
            sid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, name)
            if sid < 0:
                raise ValueError(f'no frame {name!r} in the model')
            self._site_ids[name] = sid
        return self.data.site_xpos[sid].copy(), self.data.site_xmat[sid].reshape(3, 3).copy()

    def ground_velocity_in_frame(self, name):
        """Velocity of the floor under a frame relative to that frame, in the frame's axes (3,).

        For a downward optic-flow sensor this is what it sees: floor velocity (belt or zero)
        minus the velocity of the sensor point, rotated into the sensor frame.
        """
        pos, rot = self.frame_pose(name)
        base_pos, _ = self.base_pose_3d()
        v = self.data.qvel[self._base_v:self._base_v + 6]
        base_rot = self.data.xmat[self._base_body].reshape(3, 3)
        omega_world = base_rot @ v[3:6]
        v_point = v[:3] + np.cross(omega_world, pos - base_pos)
        on = self.world.line.contains(pos[None, :2])[0]
        v_floor = np.zeros(3)
        if on:
            v_floor[:2] = self.belt_velocity()
        return rot.T @ (v_floor - v_point)

    # ---- sensors -----------------------------------------------------------------------------
    def scan(self, frame):
        """Ranges (REP 117, noisy) of the laser in ``frame`` for the current state."""
        scanner = self.scanners[frame]
        scanner.rng = self._noise(2 + list(self.scanners).index(frame))
        return scanner.scan()
