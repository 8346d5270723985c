"""line_sim's physics core against ground truth: belt carry, swerve tracking, lidar, determinism."""
import math
import unittest

import mujoco
import numpy as np

from assembly_line_nav.common.line_world import SpeedProfile, World
from assembly_line_nav.common.robot_geometry import default_urdf_path, parse_urdf
from assembly_line_nav.sim.lidar import ScanSpec
from assembly_line_nav.sim.line_simulation import LineSimulation, SimConfig
from assembly_line_nav.sim.motor_models import MotorCommandError
from assembly_line_nav.sim.simple_swerve_drive import SimpleSwerveDrive

with open(default_urdf_path(), encoding='utf-8') as _f:
    URDF = _f.read()
WORLD_GEOMETRY = parse_urdf(URDF)

# A bare hall: the line along map x, 1.5 m wide, and one wall 3 m ahead of the origin.
WORLD = World.from_dict({
    'line': {'center': [0.0, 0.0], 'length': 40.0, 'width': 1.5, 'yaw_deg': 0.0},
    'walls': [[3.1, 0.0, 0.2, 20.0, 0.0]],
})
WALL_FACE_X = 3.0
WALL_HALF_LENGTH = 10.0
REL_DEFAULT = 1e-6          # the relative tolerance of a plain "approximately equal" below


def make_sim(speed=0.0, pose=(0.0, -4.0, 0.0), seed=0, world=WORLD, **kwargs):
    profile = SpeedProfile(on_speed=speed, ramp_time=0.5, schedule=((0.0, True),))
    return LineSimulation(URDF, world, profile, pose, seed=seed, **kwargs)


def run(sim, seconds, drive=None, twist=(0.0, 0.0, 0.0), compensate=False):
    n = sim.geometry.num_wheels
    for _ in range(round(seconds / sim.control_period)):
        if drive is not None:
            p, _ = sim.measured_joint_state()
            surf = sim.surface_velocity()[0] if compensate else None
            steer, rates = drive.rates(twist, p[:n], surf)
            sim.set_wheel_targets(sim.geometry.steer_joints, steer, sim.geometry.drive_joints,
                                  rates)
        sim.step()


def expected_front_laser_ranges(sim):
    """Ranges to the wall plane x = WALL_FACE_X for the robot at the origin, yaw 0, from the
    URDF's mounting (roll pi, so the scan sweeps clockwise seen from above)."""
    t = sim.geometry.frame('base_laser_front_link').transform
    spec = sim.config.scan
    a = spec.angle_min + spec.angle_increment * np.arange(spec.beams)
    dirs = t[:3, :3] @ np.stack([np.cos(a), np.sin(a), np.zeros_like(a)])
    with np.errstate(divide='ignore'):
        r = (WALL_FACE_X - t[0, 3]) / dirs[0]
    y_hit = t[1, 3] + r * dirs[1]
    r[(dirs[0] <= 1e-9) | (r > spec.range_max) | (np.abs(y_hit) > WALL_HALF_LENGTH)] = np.inf
    return r


class BeltCarryTest(unittest.TestCase):
    def test_locked_wheels_fully_on_the_line_ride_at_the_belt_speed(self):
        sim = make_sim(speed=0.2, pose=(0.0, 0.0, 0.4))
        run(sim, 1.0)                      # ramp (0.5 s) and settle
        x0, y0, yaw0 = sim.base_pose()
        t0 = sim.time
        run(sim, 4.0)
        x1, y1, yaw1 = sim.base_pose()
        vx_map = (x1 - x0) / (sim.time - t0)
        self.assertAlmostEqual(sim.belt_speed(), 0.2, delta=1e-4 * 0.2)
        self.assertAlmostEqual(vx_map, 0.2, delta=2e-3 * 0.2)
        self.assertLess(abs(y1 - y0), 1e-3)
        self.assertLess(abs(yaw1 - yaw0), 1e-3)
        # The twist is reported in base_footprint: the belt's velocity rotated by -yaw.
        vx, vy, wz = sim.base_twist()
        self.assertAlmostEqual(vx, 0.2 * math.cos(0.4), delta=1e-3)
        self.assertAlmostEqual(vy, -0.2 * math.sin(0.4), delta=1e-3)

    def test_locked_wheels_on_the_static_floor_stay_put_while_the_belt_runs(self):
        sim = make_sim(speed=0.2, pose=(0.0, -3.0, 0.0))
        x0, y0, _ = sim.base_pose()
        run(sim, 3.0)
        x1, y1, _ = sim.base_pose()
        self.assertLess(math.hypot(x1 - x0, y1 - y0), 1e-4)
        v, on = sim.surface_velocity()
        self.assertFalse(on.any(), on)
        self.assertTrue(np.allclose(v, 0.0), v)

    def test_cars_ride_with_the_belt_and_are_seen_by_the_lasers(self):
        world = World.from_dict({'line': {'center': [0, 0], 'length': 40, 'width': 1.5},
                                 'cars': [[-3.0, 4.0, 1.2, 1.2]]})
        sim = make_sim(speed=0.5, pose=(0.0, -2.0, math.pi / 2), world=world)
        start = sim.car_positions()[0].copy()
        travel0 = sim.belt_travel
        run(sim, 6.0)
        moved = sim.car_positions()[0] - start
        self.assertAlmostEqual(moved[0], sim.belt_travel - travel0, delta=1e-9)
        self.assertGreater(moved[0], 2.5)
        self.assertLess(abs(moved[1]), 1e-12)
        # The belt coordinate itself stays wrapped (the belt box never runs away).
        q = sim.data.qpos[sim.model.jnt_qposadr[sim.model.joint('belt').id]]
        self.assertLessEqual(abs(q), sim.config.model.belt_wrap / 2)
        # Facing the line from 2 m, the front laser sees the car's near side (y = -0.6).
        r = sim.scanners['base_laser_front_link'].true_ranges()
        self.assertLess(np.nanmin(r), 1.5)


class SwerveDriveTest(unittest.TestCase):
    def test_swerve_drive_tracks_a_twist_on_the_static_floor(self):
        sim = make_sim(pose=(0.0, -4.0, 0.0))
        drive = SimpleSwerveDrive(sim.geometry)
        twist = (0.4, 0.3, 0.3)
        run(sim, 3.0, drive, twist)
        measured = np.array(sim.base_twist())
        np.testing.assert_allclose(measured, twist, rtol=0.01, atol=2e-3)

    def test_compensated_hold_straddling_the_edge(self):
        """Two wheels on the running belt, commands relative to the floor under each: the robot
        holds (open loop; the residual is the soft-contact rolling-radius loss)."""
        sim = make_sim(speed=0.2, pose=(0.0, -0.75, 0.0))
        v, on = sim.surface_velocity()
        self.assertEqual(on.tolist(), [True, True, False, False])     # fl, bl on; br, fr off
        drive = SimpleSwerveDrive(sim.geometry)
        x0, y0, _ = sim.base_pose()
        run(sim, 5.0, drive, (0.0, 0.0, 0.0), compensate=True)
        x1, y1, yaw1 = sim.base_pose()
        self.assertLess(math.hypot(x1 - x0, y1 - y0), 0.01)
        self.assertLess(abs(yaw1), math.radians(0.5))

    def test_optic_frames_see_the_floor_move_against_the_robot(self):
        sim = make_sim(pose=(0.0, -4.0, 0.0))
        drive = SimpleSwerveDrive(sim.geometry)
        run(sim, 2.0, drive, (0.3, 0.0, 0.0))
        rel = sim.ground_velocity_in_frame('optic_fl')
        # optic frames: x forward, y right, z down; driving forward the floor moves backward.
        np.testing.assert_allclose(rel, [-0.3, 0.0, 0.0], atol=3e-3)
        carried = make_sim(speed=0.2, pose=(0.0, 0.0, 0.0))
        run(carried, 2.0)
        np.testing.assert_allclose(carried.ground_velocity_in_frame('optic_br'), 0.0, atol=1e-3)


class MotorLimitsTest(unittest.TestCase):
    def test_motor_limits_come_from_the_urdf(self):
        sim = make_sim(pose=(0.0, -4.0, 0.0))
        g = sim.geometry
        n = g.num_wheels
        sim.set_wheel_targets(g.steer_joints, [0.0] * n, g.drive_joints, [100.0] * n)
        peak = 0.0
        for _ in range(50):
            sim.step()
            peak = max(peak, float(np.max(np.abs(sim.joint_efforts()[n:]))))
        _, v = sim.joint_state()
        self.assertTrue(np.all(v[n:] <= g.drive_rate_limit + 1e-6), v[n:])
        self.assertTrue(np.all(v[n:] > 0.95 * g.drive_rate_limit), v[n:])
        self.assertLessEqual(peak, g.drive_torque_limit + 1e-9)
        with self.assertRaises(MotorCommandError):
            sim.set_wheel_targets(g.steer_joints, [float('nan')] * n, g.drive_joints, [0.0] * n)
        with self.assertRaises(MotorCommandError):
            sim.set_wheel_targets(['no_such_joint'], [0.0], g.drive_joints, [0.0] * n)
        # refused: nothing changed
        self.assertTrue(np.all(sim.drive_servos.targets == g.drive_rate_limit),
                        sim.drive_servos.targets)


class LaserTest(unittest.TestCase):
    def test_laser_ranges_against_a_known_wall_in_the_upside_down_frame(self):
        sim = make_sim(pose=(0.0, 0.0, 0.0))
        expected = expected_front_laser_ranges(sim)
        scanner = sim.scanners['base_laser_front_link']
        # The robot settled on soft contacts: its pose is (0, 0, 0) to well under a millimetre.
        true = scanner.true_ranges()
        hit = np.isfinite(expected)
        self.assertGreater(hit.sum(), 100)
        np.testing.assert_allclose(true[hit], expected[hit], atol=2e-3)
        self.assertTrue(np.all(np.isnan(true[~hit])))
        # A laser assumed upright would see the same wall mirrored: that must not match.
        mirrored = expected[::-1]
        both = hit & np.isfinite(mirrored)
        self.assertGreater(np.max(np.abs(true[both] - mirrored[both])), 0.5)
        ranges = sim.scan('base_laser_front_link')
        self.assertTrue(np.all(np.isposinf(ranges[~hit])))              # REP 117: no return
        noise = ranges[hit] - expected[hit]
        self.assertLess(abs(np.mean(noise)), 3e-3)
        self.assertAlmostEqual(np.std(noise), 0.01, delta=0.2 * 0.01)

    def test_laser_too_close_is_minus_inf(self):
        """A box 0.2 m in front of the front scanner, range_min 0.25 m: -Inf there (REP 117).

        (The scanner sits 7 cm inside the body's corner, so nothing outside the robot can come
        closer than the S300's 5 cm; a larger range_min exercises the same rule.)"""
        cfg = SimConfig(scan=ScanSpec(range_noise=0.0, range_min=0.25))
        t = WORLD_GEOMETRY.frame('base_laser_front_link').transform
        ahead = t[:2, 3] + 0.3 * t[:2, 0]            # near face 0.2 m from the scanner
        world = World.from_dict({'line': {'center': [0, 0], 'length': 40, 'width': 1.5},
                                 'obstacles': [[ahead[0], ahead[1], 0.2, 0.2, -45.0]]})
        sim = LineSimulation(URDF, world, SpeedProfile(on_speed=0.0), (0.0, 0.0, 0.0),
                             config=cfg)
        true = sim.scanners['base_laser_front_link'].true_ranges()
        close = np.isfinite(true) & (true < cfg.scan.range_min)
        self.assertGreaterEqual(close.sum(), 3)
        r = sim.scan('base_laser_front_link')
        np.testing.assert_array_equal(np.isneginf(r), close)


class DeterminismTest(unittest.TestCase):
    def test_same_seed_same_run_other_seed_other_noise(self):
        def trace(seed):
            sim = make_sim(speed=0.1, pose=(0.0, -0.75, 0.0), seed=seed)
            drive = SimpleSwerveDrive(sim.geometry)
            run(sim, 1.0, drive, (0.1, 0.2, 0.1))
            p, v = sim.measured_joint_state()
            return np.concatenate([sim.data.qpos, p, v, sim.scan('base_laser_rear_link')])

        a, b, c = trace(3), trace(3), trace(4)
        np.testing.assert_array_equal(a, b)
        self.assertFalse(np.array_equal(a, c))

    def test_readings_do_not_depend_on_how_often_the_sensors_are_read(self):
        # line_sim repeats t0 until the other nodes are up, for as long as that takes in wall
        # time: the number of readings before a period must not change that period's noise.
        def trace(extra_reads):
            sim = make_sim(speed=0.1, pose=(0.0, -0.75, 0.0), seed=5)
            drive = SimpleSwerveDrive(sim.geometry)
            for _ in range(extra_reads):
                sim.measured_joint_state()
                sim.scan('base_laser_front_link')
            out = []
            for _ in range(20):
                for _ in range(extra_reads):
                    sim.measured_joint_state()
                p, v = sim.measured_joint_state()
                out.append(np.concatenate([p, v, sim.scan('base_laser_front_link')]))
                run(sim, sim.control_period, drive, (0.1, 0.2, 0.1))
            return np.concatenate([sim.data.qpos, *out])

        np.testing.assert_array_equal(trace(0), trace(7))

    def test_one_period_one_reading_the_next_period_new_noise(self):
        sim = make_sim(seed=2)
        a = sim.measured_joint_state()[1], sim.scan('base_laser_rear_link')
        b = sim.measured_joint_state()[1], sim.scan('base_laser_rear_link')
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(a[1], b[1])
        sim.step()
        c = sim.scan('base_laser_rear_link')
        hit = np.isfinite(a[1]) & np.isfinite(c)
        self.assertGreater(hit.sum(), 100)
        self.assertFalse(np.array_equal(a[1][hit], c[hit]))


class ModelTest(unittest.TestCase):
    def test_model_is_built_from_the_urdf(self):
        sim = make_sim(pose=(0.0, -4.0, 0.0))
        m, g = sim.model, sim.geometry
        for name in g.steer_joints + g.drive_joints:
            with self.subTest(joint=name):
                self.assertGreaterEqual(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name), 0)
        root = m.body('base_footprint').id
        subtree = [b for b in range(m.nbody) if b == root or m.body_rootid[b] == root]
        self.assertAlmostEqual(sum(m.body_mass[b] for b in subtree), g.total_mass,
                               delta=REL_DEFAULT * g.total_mass)
        # Steering axes where the URDF puts them (relative to the base, at zero joint angles).
        base = sim.data.xpos[root]
        self.assertEqual(len(g.wheel_names), len(g.steer_axes_xy))
        for w, axis in zip(g.wheel_names, g.steer_axes_xy):
            with self.subTest(wheel=w):
                xy = sim.data.xpos[m.body(f'{w}_caster_rotation_link').id][:2] - base[:2]
                np.testing.assert_allclose(xy, axis, atol=1e-6)
                radius = m.geom_size[m.geom(f'{w}_caster_r_wheel_link_collision_0').id][0]
                self.assertAlmostEqual(radius, g.wheel_radius, delta=REL_DEFAULT * g.wheel_radius)
        for name in g.drive_joints:
            with self.subTest(drive_joint=name):
                rng = m.actuator_forcerange[m.actuator(f'{name}_motor').id]
                np.testing.assert_allclose(rng, [-g.drive_torque_limit, g.drive_torque_limit])


if __name__ == '__main__':
    unittest.main()
