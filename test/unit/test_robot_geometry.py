"""The robot description: numbers, frames, the generated URDF kept in step with the xacro, and
a description as cob publishes it (mesh collision on base_link, no optic frames; issue 11
item 2)."""
import importlib.util
import math
import os
import re
import shutil
import subprocess
import tempfile
import unittest

import numpy as np
import yaml

from assembly_line_nav.common.robot_geometry import (
    OPTIC_FRAMES_HINT,
    OPTIC_NAMES,
    PLANFORM_FROM_BOX,
    PLANFORM_FROM_PARAMETER,
    PLANFORM_FROM_WHEELS,
    WHEEL_PLANFORM_MARGIN_M,
    GeometryError,
    default_urdf_path,
    frame_pose_from_transform,
    load_urdf,
    make_transform,
    optic_mounts,
    parse_urdf,
    quaternion_from_rpy,
)
from assembly_line_nav.ros.params import ConfigError, ParamReader

from . import refusals

#: Noetic's Python run (test/unit/conftest.py) has no ROS modules: the node-level tests skip
WITHOUT_ROSPY = importlib.util.find_spec('rospy') is None

URDF = default_urdf_path()
XACRO = URDF + '.xacro'
FRAGMENT = os.path.join(os.path.dirname(URDF), 'optic_flow_sensors.urdf.xacro')
MOUNTS_YAML = os.path.join(os.path.dirname(os.path.dirname(URDF)), 'config', 'optic_mounts.yaml')
G = load_urdf(URDF)
with open(URDF, encoding='utf-8') as _f:
    URDF_TEXT = _f.read()
with open(MOUNTS_YAML, encoding='utf-8') as _f:
    MOUNTS = yaml.safe_load(_f)


def cob_like_urdf(text=URDF_TEXT, optic_frames=False):
    """Our URDF as cob's raw3 description is: base_link's collision a mesh, and (unless
    ``optic_frames``) no optic frames."""
    body = re.search(r'<link name="base_link">.*?</link>', text, re.S)
    link = re.sub(r'(<collision>.*?)<box [^>]*/>',
                  r'\1<mesh filename="package://raw_description/meshes/base_short/base.dae"/>',
                  body.group(0), count=1, flags=re.S)
    text = text[:body.start()] + link + text[body.end():]
    if not optic_frames:
        for name in OPTIC_NAMES:
            text = re.sub(rf'<joint name="{name}_joint".*?</joint>', '', text, flags=re.S)
            text = re.sub(rf'<link name="{name}">.*?</link>', '', text, flags=re.S)
    return text


def contains(polygon, point, tol=1e-9):
    """A point inside (or on) a convex CCW polygon."""
    p = np.asarray(polygon)
    edges = np.roll(p, -1, axis=0) - p
    rel = np.asarray(point) - p
    return bool(np.all(edges[:, 0] * rel[:, 1] - edges[:, 1] * rel[:, 0] >= -tol))


def xacro_run(path, out_dir):
    xacro = shutil.which('xacro')
    if xacro is None:
        raise unittest.SkipTest('xacro (PyPI, requirements-dev.txt) is not installed')
    out = os.path.join(out_dir, 'robot.urdf')
    subprocess.run([xacro, path, '-o', out], check=True, cwd=os.path.dirname(path))
    return out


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


class TestPlanform(unittest.TestCase):
    """Box, footprint parameter, wheel joints: in this order (robot_geometry's docstring)."""

    def test_our_urdf_has_the_box(self):
        self.assertEqual(G.planform_source, PLANFORM_FROM_BOX)
        np.testing.assert_allclose(G.footprint_polygon(0.05),
                                   [[0.565, 0.335], [-0.565, 0.335], [-0.565, -0.335],
                                    [0.565, -0.335]])
        # the box wins over a footprint parameter
        g = parse_urdf(URDF_TEXT, footprint=[[1, 1], [-1, 1], [-1, -1], [1, -1]])
        self.assertEqual(g.planform_source, PLANFORM_FROM_BOX)

    def test_mesh_collision_planform_from_the_wheel_joints(self):
        g = parse_urdf(cob_like_urdf())
        self.assertEqual(g.planform_source, PLANFORM_FROM_WHEELS)
        self.assertIsNone(g.body_size)
        np.testing.assert_allclose(g.steer_axes_xy, G.steer_axes_xy)
        poly = g.footprint_polygon()
        grow = g.wheel_radius + WHEEL_PLANFORM_MARGIN_M
        for axis in g.steer_axes_xy:       # each wheel's disc, and the margin, inside
            for a in np.linspace(0, 2 * math.pi, 16, endpoint=False):
                self.assertTrue(contains(poly, axis + grow * np.array([math.cos(a), math.sin(a)])))
        self.assertFalse(contains(poly, [0.368 + 0.08 + 0.06, 0.0]))
        np.testing.assert_allclose(poly[:, 0].max(), 0.368 + 0.08 + WHEEL_PLANFORM_MARGIN_M)
        grown = g.footprint_polygon(0.05)
        self.assertTrue(all(contains(grown, q) for q in poly))
        self.assertGreater(grown[:, 0].max(), poly[:, 0].max() + 0.049)

    def test_mesh_collision_planform_from_the_footprint_parameter(self):
        clockwise = [[0.5, -0.3], [-0.5, -0.3], [-0.5, 0.3], [0.5, 0.3]]   # either order
        g = parse_urdf(cob_like_urdf(), footprint=clockwise)
        self.assertEqual(g.planform_source, PLANFORM_FROM_PARAMETER)
        np.testing.assert_allclose(g.footprint_polygon(),
                                   [[0.5, 0.3], [-0.5, 0.3], [-0.5, -0.3], [0.5, -0.3]])
        np.testing.assert_allclose(g.footprint_polygon(0.1),
                                   [[0.6, 0.4], [-0.6, 0.4], [-0.6, -0.4], [0.6, -0.4]])

    def test_a_bad_footprint_parameter_is_named(self):
        for bad in ([[0.5, 0.3], [-0.5, 0.3]], [[0, 0], [1, 0], [2, 0]], 'x', [[0, 0, 1]] * 3,
                    [[1, 1], [-1, -1], [-1, 1], [1, -1]], [[0, 0], [1, 0], [math.nan, 1]]):
            with self.assertRaisesRegex(GeometryError, 'footprint'):
                parse_urdf(cob_like_urdf(), footprint=bad)

    def test_no_box_no_parameter_no_wheels_names_all_three(self):
        text = cob_like_urdf().replace('bl_caster_rotation_joint', 'bl_steer')
        with self.assertRaises(GeometryError) as ctx:
            parse_urdf(text)
        for what in ('bl_caster_rotation_joint', '<collision> box', 'footprint parameter'):
            self.assertIn(what, str(ctx.exception))


class TestOpticMounts(unittest.TestCase):
    """config/optic_mounts.yaml, the xacro fragment and the static transforms agree."""

    def test_the_urdf_optic_frames_are_the_yaml_mounts(self):
        parent, mounts = optic_mounts(MOUNTS)
        self.assertEqual(parent, 'base_link')
        for name, (xyz, rpy) in mounts.items():
            np.testing.assert_allclose(G.frame(name).transform,
                                       G.frame(parent).transform @ make_transform(xyz, rpy),
                                       atol=1e-12, err_msg=f'{name}: run `make urdf`')

    def test_the_fragment_included_by_another_description(self):
        with tempfile.TemporaryDirectory() as tmp:
            robot = os.path.join(tmp, 'other_robot.urdf.xacro')
            with open(robot, 'w', encoding='utf-8') as f:
                f.write(f"""<robot name="other" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="{FRAGMENT}"/>
  <link name="base_footprint"/>
  <joint name="base_joint" type="fixed"><parent link="base_footprint"/><child link="base_link"/>
  </joint>
  <link name="base_link"/>
  <xacro:optic_flow_sensors/>
</robot>""")
            out = xacro_run(robot, tmp)
            with open(out, encoding='utf-8') as f:
                text = f.read()
        frames = {}
        for name in OPTIC_NAMES:
            origin = re.search(rf'<joint name="{name}_joint".*?<origin ([^>]*)/>', text, re.S)
            attrs = dict(re.findall(r'(\w+)="([^"]*)"', origin.group(1)))
            frames[name] = make_transform([float(v) for v in attrs['xyz'].split()],
                                          [float(v) for v in attrs['rpy'].split()])
            np.testing.assert_allclose(frames[name], G.frame(name).transform, atol=1e-12)

    @unittest.skipIf(WITHOUT_ROSPY, 'nodes.optic_frames needs rospy (not on this interpreter)')
    def test_the_static_transforms_are_the_yaml_mounts(self):
        from assembly_line_nav.nodes.optic_frames import read_config, transforms
        parent, mounts = read_config(ParamReader(dict(MOUNTS)))
        for t in transforms(parent, mounts, None):
            self.assertEqual(t.header.frame_id, 'base_link')
            r, q = t.transform.translation, t.transform.rotation
            pose = frame_pose_from_transform(t.child_frame_id, (r.x, r.y, r.z),
                                             (q.x, q.y, q.z, q.w))
            np.testing.assert_allclose(pose.transform, G.frame(t.child_frame_id).transform,
                                       atol=1e-12)
        self.assertEqual([t.child_frame_id for t in transforms(parent, mounts, None)],
                         list(OPTIC_NAMES))

    @unittest.skipIf(WITHOUT_ROSPY, 'nodes.optic_frames needs rospy (not on this interpreter)')
    def test_the_node_refuses_bad_mounts(self):
        from assembly_line_nav.nodes.optic_frames import read_config
        bad = {'parent': 'base_link', 'mounts': dict(MOUNTS['mounts'])}
        del bad['mounts']['optic_br']
        refusals.assert_refused(self, lambda: read_config(ParamReader(bad)), 'optic_br')
        refusals.assert_refused(self, lambda: read_config(ParamReader({})), '~parent')
        bad = dict(MOUNTS, typo=1)
        refusals.assert_refused(self, lambda: read_config(ParamReader(bad)), '~typo')
        bad = {'parent': 'base_link',
               'mounts': dict(MOUNTS['mounts'], optic_fl={'xyz': [1, 2], 'rpy_deg': [0, 0, 0]})}
        refusals.assert_refused(self, lambda: read_config(ParamReader(bad)), 'optic_fl', 'xyz')
        bad = {'parent': 'base_link', 'mounts': dict(
            MOUNTS['mounts'], optic_fl=dict(MOUNTS['mounts']['optic_fl'], typo=1))}
        refusals.assert_refused(self, lambda: read_config(ParamReader(bad)),
                                '~mounts/optic_fl/typo')
        bad = {'parent': 'base_link', 'mounts': dict(
            MOUNTS['mounts'], optic_bl={'xyz': [0, 0, 0], 'rpy_deg': [0, float('nan'), 0]})}
        refusals.assert_refused(self, lambda: read_config(ParamReader(bad)),
                                '~mounts/optic_bl/rpy_deg[1]')

    def test_quaternion_of_rpy(self):
        for rpy in ((math.pi, 0, 0), (0.1, -0.2, 0.3), (0, 0, -5 * math.pi / 4)):
            pose = frame_pose_from_transform('f', (0, 0, 0), quaternion_from_rpy(*rpy))
            np.testing.assert_allclose(pose.rotation, make_transform((0, 0, 0), rpy)[:3, :3],
                                       atol=1e-12)


class TestOpticFramesFromTf(unittest.TestCase):
    """The nodes on a description without optic frames: the mounts from tf (a lookup stands in
    for it here), else a refusal naming what is missing and how to provide it."""

    COB = cob_like_urdf()

    @staticmethod
    def lookup(names, root_frame='base_footprint'):
        return {n: G.frame(n) for n in names}

    def test_estimator_takes_the_missing_frames_from_tf(self):
        from assembly_line_nav.sensing.estimator_params import read_geometry
        g = read_geometry(self.COB, 'base_footprint', OPTIC_NAMES, self.lookup)
        for name in OPTIC_NAMES:
            np.testing.assert_allclose(g.frame(name).transform, G.frame(name).transform)
        with self.assertRaisesRegex(ConfigError, 'optic_fl'):
            read_geometry(self.COB, 'base_footprint', OPTIC_NAMES)

        def nothing(names, root_frame):
            raise GeometryError(f'frames {list(names)} are not on tf: {OPTIC_FRAMES_HINT}')
        message = refusals.assert_refused(
            self, lambda: read_geometry(self.COB, 'base_footprint', OPTIC_NAMES, nothing),
            'optic_fl', 'optic_frames.launch', 'optic_flow_sensors.urdf.xacro')
        self.assertIn('~sensors', message)

    def test_px4flow_height_from_tf(self):
        from assembly_line_nav.sensing.driver_config import read_px4flow_config
        cfg = read_px4flow_config(ParamReader({}), 'optic_fl', self.COB,
                                  lambda name: G.frame(name))
        self.assertEqual(cfg.mount_height_source, 'tf')
        self.assertAlmostEqual(cfg.flow.mount_height_m, 0.184)
        # the description wins when it has the frame
        cfg = read_px4flow_config(ParamReader({}), 'optic_fl', URDF_TEXT,
                                  lambda name: self.fail('looked up'))
        self.assertEqual(cfg.mount_height_source, 'robot_description')
        refusals.assert_refused(
            self, lambda: read_px4flow_config(ParamReader({}), 'optic_fl', self.COB), 'optic_fl')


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
