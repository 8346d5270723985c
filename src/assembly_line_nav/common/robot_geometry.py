"""Rob@Work 3 geometry read from the URDF, the single source of the robot's numbers.

The URDF (``urdf/rob_work3.urdf``, generated from the xacro) holds the steering-axis positions,
the wheel radius, the joint limits, the body box and the poses of the laser and optic-flow frames.
Every other module takes a :class:`RobotGeometry` built by :func:`load_urdf` or
:func:`parse_urdf` instead of carrying numbers of its own.
"""
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

WHEEL_NAMES = ('fl', 'bl', 'br', 'fr')   # cyclic, counter-clockwise (cob convention)
OPTIC_NAMES = ('optic_fl', 'optic_bl', 'optic_br', 'optic_fr')
LASER_FRAMES = ('base_laser_front_link', 'base_laser_rear_link')


class GeometryError(ValueError):
    """The robot description lacks something the stack needs, or holds a bad value."""


def rpy_to_matrix(roll, pitch, yaw):
    """Rotation matrix of fixed-axis roll, pitch, yaw (URDF convention: R = Rz Ry Rx)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def make_transform(xyz, rpy):
    """4x4 homogeneous transform from a URDF ``<origin>``."""
    t = np.eye(4)
    t[:3, :3] = rpy_to_matrix(*rpy)
    t[:3, 3] = xyz
    return t


@dataclass(frozen=True)
class FramePose:
    """Pose of a frame in base_footprint: 4x4 transform ``T_base_frame``."""

    name: str
    transform: np.ndarray

    @property
    def xyz(self):
        return self.transform[:3, 3].copy()

    @property
    def rotation(self):
        return self.transform[:3, :3].copy()

    @property
    def yaw(self):
        """Yaw of the frame's x axis projected on the floor plane (rad)."""
        r = self.transform[:3, :3]
        return math.atan2(r[1, 0], r[0, 0])


@dataclass(frozen=True)
class RobotGeometry:
    """Everything the stack needs to know about the robot's shape, in SI units.

    Arrays are ordered like :attr:`wheel_names` (cyclic fl, bl, br, fr).
    """

    wheel_names: tuple
    steer_joints: tuple
    drive_joints: tuple
    steer_axes_xy: np.ndarray          # (N, 2) m, steering-axis positions in base_footprint
    wheel_radius: float                # m
    wheel_offset: float                # m, steering axis to wheel centre (0 on Rob@Work 3)
    steer_rate_limit: float            # rad/s
    steer_torque_limit: float          # N m
    drive_rate_limit: float            # rad/s
    drive_torque_limit: float          # N m
    body_size: np.ndarray              # (3,) m, length, width, height of the body box
    body_center: np.ndarray            # (3,) m, centre of the body box in base_footprint
    body_mass: float                   # kg, body only
    total_mass: float                  # kg, all links
    frames: dict = field(default_factory=dict)   # name -> FramePose, every link in the tree

    @property
    def num_wheels(self):
        return len(self.wheel_names)

    def frame(self, name):
        try:
            return self.frames[name]
        except KeyError:
            raise GeometryError(f'frame {name!r} is not in the robot description') from None

    def optic_positions_xy(self, names=OPTIC_NAMES):
        """(N, 2) floor-plane positions of the optic-flow sensors in base_footprint."""
        return np.array([self.frame(n).xyz[:2] for n in names])

    def footprint_polygon(self, margin=0.0):
        """(4, 2) corners of the body's planform (CCW, starting front-left), grown by margin."""
        hx = self.body_size[0] / 2 + margin
        hy = self.body_size[1] / 2 + margin
        cx, cy = self.body_center[:2]
        return np.array([[cx + hx, cy + hy], [cx - hx, cy + hy],
                         [cx - hx, cy - hy], [cx + hx, cy - hy]])


def _floats(text, n, what):
    try:
        values = [float(v) for v in (text or '').split()]
    except ValueError:
        raise GeometryError(f'{what}: cannot read numbers from {text!r}') from None
    if len(values) != n:
        raise GeometryError(f'{what}: expected {n} numbers, got {text!r}')
    return values


def _origin(joint):
    node = joint.find('origin')
    if node is None:
        return make_transform((0, 0, 0), (0, 0, 0))
    name = joint.get('name')
    xyz = _floats(node.get('xyz', '0 0 0'), 3, f'joint {name} origin xyz')
    rpy = _floats(node.get('rpy', '0 0 0'), 3, f'joint {name} origin rpy')
    return make_transform(xyz, rpy)


def parse_urdf(urdf_xml, root_frame='base_footprint', wheel_names=WHEEL_NAMES):
    """Build a :class:`RobotGeometry` from URDF text.

    Joint positions are taken at zero joint angles, which is where the steering axes and the
    sensor mounts are defined. Raises :class:`GeometryError` saying what is missing.
    """
    tree = _FrameTree(_xml_root(urdf_xml), root_frame)
    if root_frame not in tree.links:
        raise GeometryError(f'root frame {root_frame!r} is not a link of the robot description')
    for link in tree.links:
        tree.pose_of(link)
    steer_joints = tuple(f'{w}_caster_rotation_joint' for w in wheel_names)
    drive_joints = tuple(f'{w}_caster_r_wheel_joint' for w in wheel_names)
    axes, radius, offsets = _wheel_mounts(tree, steer_joints, drive_joints)
    s0, d0 = tree.joint(steer_joints[0]), tree.joint(drive_joints[0])
    body = tree.links.get('base_link')
    body_size, body_center = _body_box(tree, body)
    return RobotGeometry(
        wheel_names=tuple(wheel_names), steer_joints=steer_joints, drive_joints=drive_joints,
        steer_axes_xy=np.array(axes), wheel_radius=float(radius),
        wheel_offset=float(max(offsets)),
        steer_rate_limit=_limit(s0, 'velocity'), steer_torque_limit=_limit(s0, 'effort'),
        drive_rate_limit=_limit(d0, 'velocity'), drive_torque_limit=_limit(d0, 'effort'),
        body_size=body_size, body_center=body_center[:3], body_mass=_mass(body),
        total_mass=sum(_mass(link) for link in tree.links.values()), frames=tree.frames)


def _xml_root(urdf_xml):
    try:
        return ET.fromstring(urdf_xml)
    except ET.ParseError as exc:
        raise GeometryError(f'robot description is not valid XML: {exc}') from None


class _FrameTree:
    """The joints and links of a URDF and the poses of its links in ``root_frame``, each
    computed once, on first use, at zero joint angles."""

    def __init__(self, robot, root_frame):
        self.root_frame = root_frame
        self.joints = {j.get('name'): j for j in robot.findall('joint')}
        self.links = {link.get('name'): link for link in robot.findall('link')}
        self.parent_of = {}
        for j in self.joints.values():
            self.parent_of[j.find('child').get('link')] = j
        self.frames = {}

    def pose_of(self, link):
        """4x4 transform of ``link`` in the root frame (recorded in :attr:`frames`)."""
        if link in self.frames:
            return self.frames[link].transform
        if link == self.root_frame:
            t = np.eye(4)
        elif link not in self.parent_of:
            raise GeometryError(f'link {link!r} is not connected to {self.root_frame!r}')
        else:
            j = self.parent_of[link]
            t = self.pose_of(j.find('parent').get('link')) @ _origin(j)
        self.frames[link] = FramePose(link, t)
        return t

    def joint(self, name):
        if name not in self.joints:
            raise GeometryError(f'joint {name!r} is missing from the robot description')
        return self.joints[name]


def _limit(j, attr):
    node = j.find('limit')
    if node is None or node.get(attr) is None:
        raise GeometryError(f'joint {j.get("name")} has no <limit {attr}=...>')
    value = float(node.get(attr))
    if not value > 0:
        raise GeometryError(f'joint {j.get("name")}: limit {attr} must be > 0, got {value}')
    return value


def _wheel_mounts(tree, steer_joints, drive_joints):
    """(steering-axis positions, wheel radius, steering-axis to wheel-centre offsets)."""
    axes, radii, offsets = [], [], []
    for sj, dj in zip(steer_joints, drive_joints):
        s, d = tree.joint(sj), tree.joint(dj)
        t_steer = tree.pose_of(s.find('child').get('link'))
        axes.append(t_steer[:2, 3])
        radii.append(t_steer[2, 3])            # steering joint height = wheel radius (cob)
        offsets.append(float(np.hypot(*_origin(d)[:2, 3])))
    radius = radii[0]
    if not radius > 0 or not np.allclose(radii, radius, atol=1e-6):
        raise GeometryError(f'steering joint heights (wheel radii) must be equal and > 0: {radii}')
    return axes, radius, offsets


def _body_box(tree, body):
    """(size, homogeneous centre in the root frame) of the body's collision box."""
    box = body.find('collision/geometry/box') if body is not None else None
    if box is None:
        raise GeometryError('base_link needs a <collision> box (the body planform)')
    body_size = np.array(_floats(box.get('size'), 3, 'base_link box size'))
    body_origin = body.find('collision/origin')
    body_center = tree.pose_of('base_link') @ (
        _origin_node(body_origin) @ np.array([0.0, 0.0, 0.0, 1.0]))
    return body_size, body_center


def _mass(link):
    node = link.find('inertial/mass')
    return float(node.get('value')) if node is not None else 0.0


def _origin_node(node):
    if node is None:
        return np.eye(4)
    xyz = _floats(node.get('xyz', '0 0 0'), 3, 'origin xyz')
    rpy = _floats(node.get('rpy', '0 0 0'), 3, 'origin rpy')
    return make_transform(xyz, rpy)


def load_urdf(path, **kwargs):
    """:func:`parse_urdf` on a file."""
    with open(path, encoding='utf-8') as f:
        return parse_urdf(f.read(), **kwargs)


def default_urdf_path():
    """Path of the generated URDF in the source tree (tools and tests; nodes use the
    ``robot_description`` parameter)."""
    import os

    from assembly_line_nav.common.package_paths import SOURCE_DIR
    path = os.path.join(SOURCE_DIR, 'urdf', 'rob_work3.urdf')
    if not os.path.exists(path):
        raise GeometryError(f'{path} does not exist: run `make urdf`')
    return path
