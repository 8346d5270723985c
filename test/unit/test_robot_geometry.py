"""The robot description: numbers, frames, and the generated URDF kept in step with the xacro."""
import math
import os
import shutil
import subprocess
import tempfile
import unittest

import numpy as np

from assembly_line_nav.common.robot_geometry import (
    GeometryError,
    default_urdf_path,
    load_urdf,
    parse_urdf,
)

URDF = default_urdf_path()
XACRO = URDF + '.xacro'
G = load_urdf(URDF)


class TestRobWork3Numbers(unittest.TestCase):
    def test_steering_axes_and_wheels(self):
        np.testing.assert_allclose(G.steer_axes_xy, [[0.368, 0.184], [-0.368, 0.134],
                                                     [-0.368, -0.184], [0.368, -0.134]])
        self.assertEqual(G.steer_joints[0], 'fl_caster_rotation_joint')
        self.assertEqual(G.drive_joints[3], 'fr_caster_r_wheel_joint')
        self.assertAlmostEqual(G.wheel_radius, 0.080)
        self.assertAlmostEqual(G.wheel_offset, 0.0)

    def test_body_and_mass(self):
        self.assertAlmostEqual(G.total_mass, 120.0)
        self.assertAlmostEqual(G.body_size[0], 1.03)
        self.assertAlmostEqual(G.body_size[1], 0.57)
        top = G.body_center[2] + G.body_size[2] / 2
        self.assertAlmostEqual(top, 0.40)

    def test_optic_frames_at_planform_corners_looking_down(self):
        xy = G.optic_positions_xy()
        np.testing.assert_allclose(np.abs(xy), [[0.515, 0.285]] * 4)
        for name in ('optic_fl', 'optic_bl', 'optic_br', 'optic_fr'):
            f = G.frame(name)
            self.assertAlmostEqual(f.xyz[2], 0.184)
            np.testing.assert_allclose(f.rotation @ [0, 0, 1], [0, 0, -1], atol=1e-12)
            np.testing.assert_allclose(f.rotation @ [1, 0, 0], [1, 0, 0], atol=1e-12)

    def test_lasers_upside_down_on_opposite_corners(self):
        front, rear = G.frame('base_laser_front_link'), G.frame('base_laser_rear_link')
        np.testing.assert_allclose(front.xyz, [0.465, -0.232, 0.178], atol=1e-12)
        np.testing.assert_allclose(rear.xyz, [-0.465, 0.232, 0.178], atol=1e-12)
        np.testing.assert_allclose(front.rotation @ [0, 0, 1], [0, 0, -1], atol=1e-12)
        # Upside down: a beam at +angle in the scan points at yaw - angle in the base.
        beam = front.rotation @ [math.cos(0.3), math.sin(0.3), 0]
        self.assertAlmostEqual(math.atan2(beam[1], beam[0]), -math.pi / 4 - 0.3)


class TestParsingErrors(unittest.TestCase):
    def test_missing_joint_is_named(self):
        with open(URDF, encoding='utf-8') as f:
            text = f.read().replace('bl_caster_rotation_joint', 'bl_steer')
        with self.assertRaisesRegex(GeometryError, 'bl_caster_rotation_joint'):
            parse_urdf(text)

    def test_not_xml(self):
        with self.assertRaisesRegex(GeometryError, 'XML'):
            parse_urdf('<robot')


class TestGeneratedUrdfIsCurrent(unittest.TestCase):
    def test_urdf_matches_xacro(self):
        xacro = shutil.which('xacro')
        if xacro is None:
            self.fail('xacro (PyPI, requirements-dev.txt) is not installed')
        with tempfile.TemporaryDirectory() as tmp:
            out = os.path.join(tmp, 'robot.urdf')
            subprocess.run([xacro, XACRO, '-o', out], check=True, cwd=os.path.dirname(URDF))
            fresh = load_urdf(out)
        for name, pose in fresh.frames.items():
            np.testing.assert_allclose(G.frame(name).transform, pose.transform, atol=1e-12,
                                       err_msg=f'{name}: run `make urdf`')
        self.assertEqual(set(fresh.frames), set(G.frames), 'run `make urdf`')
        self.assertEqual(fresh.total_mass, G.total_mass)


if __name__ == '__main__':
    unittest.main()
