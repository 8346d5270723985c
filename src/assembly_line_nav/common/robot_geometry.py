"""Rob@Work 3 geometry read from the URDF, the single source of the robot's numbers.

The URDF (``urdf/rob_work3.urdf``, generated from the xacro, or the robot's own description as
cob's robot_state_publisher publishes it) holds the steering-axis positions, the wheel radius, the
joint limits, the body box and the poses of the laser and optic-flow frames. Every other module
takes a :class:`RobotGeometry` built by :func:`load_urdf` or :func:`parse_urdf` instead of carrying
numbers of its own.

The body's planform (the footprint polygon in base_footprint) has one of three sources, in this
order: a ``<collision><box>`` of base_link; a ``footprint`` polygon given by the caller (the ROS
navigation convention: a list of [x, y] in m, e.g. the ``footprint`` parameter); the wheel joints
(the convex hull of the steering axes grown by the wheel radius plus
:data:`WHEEL_PLANFORM_MARGIN_M`). cob's raw3 description has a mesh collision on base_link, so
there it is one of the other two; :attr:`RobotGeometry.planform_source` says which.

Optic frames that the description lacks (cob's has none) come from tf, published from
``config/optic_mounts.yaml`` by ``launch/optic_frames.launch``: :meth:`RobotGeometry.with_frames`
adds them.
"""
from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

WHEEL_NAMES = ('fl', 'bl', 'br', 'fr')   # cyclic, counter-clockwise (cob convention)
OPTIC_NAMES = ('optic_fl', 'optic_bl', 'optic_br', 'optic_fr')
LASER_FRAMES = ('base_laser_front_link', 'base_laser_rear_link')
#: m, growth of the steering axes' hull beyond the wheel radius for a planform from the wheels
WHEEL_PLANFORM_MARGIN_M = 0.05
PLANFORM_FROM_BOX = 'base_link collision box'
PLANFORM_FROM_PARAMETER = 'footprint parameter'
PLANFORM_FROM_WHEELS = 'wheel joints (steering axes grown by the wheel radius and margin)'


#: How to provide optic frames a robot's description lacks (one line, for refusals).
OPTIC_FRAMES_HINT = ('include urdf/optic_flow_sensors.urdf.xacro in the robot\'s description, '
                     'or publish them with launch/optic_frames.launch (bringup.launch '
                     'optic_frames:=true), with the robot\'s robot_state_publisher running '
                     '(base_footprint -> base_link)')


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
    body_size: np.ndarray | None       # (3,) m, length, width, height of the body box, or None
    body_center: np.ndarray | None     # (3,) m, centre of the body box in base_footprint
    body_mass: float                   # kg, body only
    total_mass: float                  # kg, all links
    frames: dict = field(default_factory=dict)   # name -> FramePose, every link in the tree
    planform: np.ndarray | None = None  # (M, 2) m, convex CCW body planform in base_footprint
    planform_source: str = PLANFORM_FROM_BOX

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
        """(M, 2) corners of the body's planform (CCW; a box's start front-left), each edge
        moved out by margin."""
        return grow_convex_polygon(self.planform, margin)

    def with_frames(self, frames):
        """A copy with ``frames`` ({name: FramePose} in base_footprint, e.g. from tf) added."""
        merged = dict(self.frames)
        merged.update(frames)
        return dataclasses.replace(self, frames=merged)


def grow_convex_polygon(polygon, margin):
    """``polygon`` (M, 2), convex and CCW, with every edge moved out by ``margin`` (mitred
    corners: the result contains the polygon's Minkowski sum with a disc of that radius)."""
    p = np.asarray(polygon, dtype=float)
    if margin == 0.0:
        return p.copy()
    edges = np.roll(p, -1, axis=0) - p
    normals = np.column_stack([edges[:, 1], -edges[:, 0]]) / np.hypot(*edges.T)[:, None]
    out = []
    for i in range(len(p)):            # corner i joins edge i-1 and edge i
        n0, n1 = normals[i - 1], normals[i]
        out.append(p[i] + margin * (n0 + n1) / (1.0 + float(n0 @ n1)))
    return np.array(out)


def convex_hull(points):
    """CCW convex hull of (N, 2) points (Andrew's monotone chain), collinear points dropped."""
    pts = sorted(map(tuple, np.asarray(points, dtype=float)))

    def half(seq):
        h = []
        for q in seq:
            while len(h) >= 2 and _cross(h[-2], h[-1], q) <= 1e-12:
                h.pop()
            h.append(q)
        return h[:-1]
    return np.array(half(pts) + half(reversed(pts)))


def _cross(o, a, b):
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def footprint_from_param(value, what='footprint'):
    """A ``footprint`` parameter (a list of at least three [x, y] in m, base_footprint, the ROS
    navigation convention) as a (M, 2) convex CCW polygon; GeometryError if it is not one."""
    try:
        pts = np.array(value, dtype=float)
    except (TypeError, ValueError):
        pts = None
    if pts is None or pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3 \
            or not np.all(np.isfinite(pts)):
        raise GeometryError(f'{what} must be a list of at least three [x, y] points in m, '
                            f'got {value!r}')
    area = 0.5 * float(np.sum(pts[:, 0] * np.roll(pts[:, 1], -1)
                              - np.roll(pts[:, 0], -1) * pts[:, 1]))
    if area < 0:
        pts = pts[::-1]
    hull = convex_hull(pts)
    if abs(area) < 1e-6 or len(hull) != len(pts):
        raise GeometryError(f'{what} must be a convex polygon with a non-zero area, got {value!r}')
    return _front_left_first(pts)


def _front_left_first(pts):
    return np.roll(pts, -int(np.argmax(pts[:, 0] + pts[:, 1])), axis=0)   # as a box's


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


def parse_urdf(urdf_xml, root_frame='base_footprint', wheel_names=WHEEL_NAMES, footprint=None,
               wheel_planform_margin=WHEEL_PLANFORM_MARGIN_M):
    """Build a :class:`RobotGeometry` from URDF text.

    Joint positions are taken at zero joint angles, which is where the steering axes and the
    sensor mounts are defined. The planform: base_link's collision box, else ``footprint`` (see
    :func:`footprint_from_param`), else the wheel joints (module docstring). Raises
    :class:`GeometryError` saying what is missing.
    """
    tree = _FrameTree(_xml_root(urdf_xml), root_frame)
    if root_frame not in tree.links:
        raise GeometryError(f'root frame {root_frame!r} is not a link of the robot description')
    for link in tree.links:
        tree.pose_of(link)
    steer_joints = tuple(f'{w}_caster_rotation_joint' for w in wheel_names)
    drive_joints = tuple(f'{w}_caster_r_wheel_joint' for w in wheel_names)
    body = tree.links.get('base_link')
    body_size, body_center = _body_box(tree, body)
    try:
        axes, radius, offsets = _wheel_mounts(tree, steer_joints, drive_joints)
    except GeometryError as exc:
        if body_size is None and footprint is None:
            raise GeometryError(f'{exc}; and base_link has no <collision> box and no '
                                f'footprint parameter is given, so there is no body planform '
                                f'either') from None
        raise
    s0, d0 = tree.joint(steer_joints[0]), tree.joint(drive_joints[0])
    if body_size is not None:
        planform, source = _box_planform(body_size, body_center), PLANFORM_FROM_BOX
    elif footprint is not None:
        planform, source = footprint_from_param(footprint), PLANFORM_FROM_PARAMETER
    else:
        planform = _front_left_first(
            grow_convex_polygon(convex_hull(axes), radius + wheel_planform_margin))
        source = PLANFORM_FROM_WHEELS
    return RobotGeometry(
        wheel_names=tuple(wheel_names), steer_joints=steer_joints, drive_joints=drive_joints,
        steer_axes_xy=np.array(axes), wheel_radius=float(radius),
        wheel_offset=float(max(offsets)),
        steer_rate_limit=_limit(s0, 'velocity'), steer_torque_limit=_limit(s0, 'effort'),
        drive_rate_limit=_limit(d0, 'velocity'), drive_torque_limit=_limit(d0, 'effort'),
        body_size=body_size, body_center=None if body_center is None else body_center[:3],
        body_mass=_mass(body) if body is not None else 0.0,
        total_mass=sum(_mass(link) for link in tree.links.values()), frames=tree.frames,
        planform=planform, planform_source=source)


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
    """(size, homogeneous centre in the root frame) of the body's collision box; (None, None)
    when base_link has none (a mesh, as cob's raw3 description)."""
    box = body.find('collision/geometry/box') if body is not None else None
    if box is None:
        return None, None
    body_size = np.array(_floats(box.get('size'), 3, 'base_link box size'))
    body_origin = body.find('collision/origin')
    body_center = tree.pose_of('base_link') @ (
        _origin_node(body_origin) @ np.array([0.0, 0.0, 0.0, 1.0]))
    return body_size, body_center


def _box_planform(size, center):
    """(4, 2) CCW corners of a box planform, starting front-left."""
    hx, hy = size[0] / 2, size[1] / 2
    cx, cy = center[:2]
    return np.array([[cx + hx, cy + hy], [cx - hx, cy + hy],
                     [cx - hx, cy - hy], [cx + hx, cy - hy]])


def frame_pose_from_transform(name, xyz, quaternion_xyzw):
    """FramePose of a frame from a translation and a unit quaternion (x, y, z, w), e.g. a tf
    lookup of base_footprint -> name."""
    x, y, z, w = (float(v) for v in quaternion_xyzw)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not n > 0:
        raise GeometryError(f'frame {name!r}: zero quaternion')
    x, y, z, w = x / n, y / n, z / n, w / n
    t = np.eye(4)
    t[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    t[:3, 3] = [float(v) for v in xyz]
    return FramePose(name, t)


def quaternion_from_rpy(roll, pitch, yaw):
    """(x, y, z, w) of fixed-axis roll, pitch, yaw (URDF convention, as :func:`rpy_to_matrix`)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def optic_mounts(config, names=OPTIC_NAMES):
    """(parent frame, {name: (xyz, rpy rad)}) of ``config/optic_mounts.yaml`` (``parent``,
    ``mounts: {name: {xyz: [m]*3, rpy_deg: [deg]*3}}``); GeometryError naming what is wrong."""
    what = 'optic mounts (config/optic_mounts.yaml)'
    if not isinstance(config, dict) or not isinstance(config.get('parent'), str) \
            or not isinstance(config.get('mounts'), dict):
        raise GeometryError(f'{what}: needs `parent` (a frame) and `mounts` (a mapping)')
    mounts = config['mounts']
    if set(mounts) != set(names):
        raise GeometryError(f'{what}: mounts must be exactly {list(names)}, got {list(mounts)}')
    out = {}
    for name in names:
        m = mounts[name]
        try:
            xyz = [float(v) for v in m['xyz']]
            rpy = [math.radians(float(v)) for v in m['rpy_deg']]
        except (TypeError, KeyError, ValueError):
            raise GeometryError(f'{what}: {name} needs xyz and rpy_deg, three numbers each, '
                                f'got {m!r}') from None
        if len(xyz) != 3 or len(rpy) != 3 or not all(map(math.isfinite, xyz + rpy)):
            raise GeometryError(f'{what}: {name} needs xyz and rpy_deg, three finite numbers '
                                f'each, got {m!r}')
        out[name] = (tuple(xyz), tuple(rpy))
    return config['parent'], out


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
