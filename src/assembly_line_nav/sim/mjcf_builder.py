"""MJCF text for the moving-line world and the Rob@Work 3, built from the URDF and the world map.

The robot is not re-typed: its bodies, joints, collision shapes, masses and inertias are walked
out of the URDF (the same file robot_state_publisher serves), with the URDF's joint and link
names, and the motor limits come from
:class:`~assembly_line_nav.common.robot_geometry.RobotGeometry`.
Links fixed to their parent (base_link, the laser and optic-flow mounts) are fused into the
parent body; every link keeps a site of its own name, so sensors find their frames by name.

The hall follows the measured recipe of the simulator study: the belt is a box on a slide joint
along the line's direction driven by a stiff velocity actuator (a mocap belt carries nothing);
the static floor is two boxes beside the belt, never a plane under it; wheels are spheres;
environment geoms collide only with robot geoms (contype/conaffinity), and the lidar sees
geom group 0 only (walls, obstacles, cars), never the robot (group 1) or the floor (group 2).
Cars are mocap boxes that the simulation moves with the belt; they are seen by the lasers but
have no contacts.
"""
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from assembly_line_nav.common.robot_geometry import GeometryError, make_transform

LIDAR_GROUP = 0          # walls, obstacles, cars: what the S300s see
ROBOT_GROUP = 1
FLOOR_GROUP = 2
BELT_JOINT = 'belt'
BELT_ACTUATOR = 'belt_motor'
ROBOT_ROOT = 'base_footprint'


@dataclass(frozen=True)
class ModelOptions:
    """Simulation-only properties of the model (SI units); the robot's geometry is not here.

    ``steer_kv`` / ``drive_kv`` are the velocity-servo gains (N m s/rad) of the motor models;
    their torque limits come from the URDF.
    """

    timestep: float = 0.002              # s, physics step
    steer_kv: float = 30.0               # N m s/rad
    drive_kv: float = 40.0               # N m s/rad
    steer_armature: float = 0.05         # kg m^2, reflected rotor inertia of the steering motor
    drive_armature: float = 0.02         # kg m^2
    steer_damping: float = 0.1           # N m s/rad, joint friction
    drive_damping: float = 0.01          # N m s/rad
    friction: float = 1.0                # wheel-floor sliding friction coefficient
    wheel_solref: tuple = (0.005, 1.0)   # stiff wheel contacts: smaller rolling-radius loss
    belt_mass: float = 2000.0            # kg
    belt_kv: float = 1.0e6               # N s/m, stiff belt speed servo
    belt_wrap: float = 2.0               # m, the belt coordinate is wrapped into +-belt_wrap/2
    belt_thickness: float = 0.1          # m
    floor_gap: float = 0.005             # m, gap between the belt and the static floor
    floor_margin: float = 5.0            # m, the floor reaches this far beyond walls and line
    wall_height: float = 1.0             # m

    def validate(self):
        for name in ('timestep', 'steer_kv', 'drive_kv', 'belt_mass', 'belt_kv', 'belt_wrap',
                     'belt_thickness', 'floor_margin', 'wall_height', 'friction'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'model option {name} must be a finite number > 0, got {value}')
        if len(self.wheel_solref) != 2 or self.wheel_solref[0] < 2 * self.timestep:
            raise ValueError('wheel_solref must be [time_constant, damping_ratio] with '
                             f'time_constant >= 2 * timestep, got {self.wheel_solref}')


def _fmt(values):
    return ' '.join(f'{float(v):.10g}' for v in np.ravel(values))


def _quat_wxyz(rot):
    """Unit quaternion (w, x, y, z) of a rotation matrix."""
    m = np.asarray(rot, dtype=float)
    tr = np.trace(m)
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    return q / np.linalg.norm(q)


def yaw_quat(yaw):
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def _origin_of(node):
    """4x4 transform of a URDF ``<origin>`` element (identity if absent)."""
    if node is None:
        return np.eye(4)
    xyz = [float(v) for v in node.get('xyz', '0 0 0').split()]
    rpy = [float(v) for v in node.get('rpy', '0 0 0').split()]
    return make_transform(xyz, rpy)


@dataclass
class _Inertial:
    mass: float
    com: np.ndarray       # (3,) in the body frame
    inertia: np.ndarray   # (3, 3) about the com, body axes


def _link_inertial(link, t_body_link):
    node = link.find('inertial')
    if node is None or node.find('mass') is None:
        return None
    mass = float(node.find('mass').get('value'))
    t = t_body_link @ _origin_of(node.find('origin'))
    i = node.find('inertia')
    names = ('ixx', 'ixy', 'ixz', 'iyy', 'iyz', 'izz')
    v = {n: float(i.get(n, 0.0)) for n in names} if i is not None else dict.fromkeys(names, 0.0)
    local = np.array([[v['ixx'], v['ixy'], v['ixz']],
                      [v['ixy'], v['iyy'], v['iyz']],
                      [v['ixz'], v['iyz'], v['izz']]])
    r = t[:3, :3]
    return _Inertial(mass, t[:3, 3].copy(), r @ local @ r.T)


def _combine(inertials):
    """One inertial of rigidly joined parts (parallel-axis theorem)."""
    parts = [p for p in inertials if p is not None and p.mass > 0]
    if not parts:
        return None
    mass = sum(p.mass for p in parts)
    com = sum(p.mass * p.com for p in parts) / mass
    inertia = np.zeros((3, 3))
    for p in parts:
        d = p.com - com
        inertia += p.inertia + p.mass * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
    return _Inertial(mass, com, inertia)


class _UrdfTree:
    def __init__(self, urdf_xml):
        try:
            self.robot = ET.fromstring(urdf_xml)
        except ET.ParseError as exc:
            raise GeometryError(f'robot description is not valid XML: {exc}') from None
        self.links = {link.get('name'): link for link in self.robot.findall('link')}
        self.children = {}
        for j in self.robot.findall('joint'):
            self.children.setdefault(j.find('parent').get('link'), []).append(j)


def _geom_xml(parent, geom_node, t, name, attrs):
    """Append a MuJoCo geom for a URDF ``<geometry>`` at transform t; returns False if skipped."""
    shape = next(iter(geom_node), None) if geom_node is not None else None
    if shape is None:
        return False
    g = ET.SubElement(parent, 'geom', name=name)
    if shape.tag == 'box':
        size = np.array([float(v) for v in shape.get('size').split()])
        g.set('type', 'box')
        g.set('size', _fmt(size / 2))
    elif shape.tag == 'sphere':
        g.set('type', 'sphere')
        g.set('size', _fmt([float(shape.get('radius'))]))
    elif shape.tag == 'cylinder':
        g.set('type', 'cylinder')
        g.set('size', _fmt([float(shape.get('radius')), float(shape.get('length')) / 2]))
    else:
        parent.remove(g)
        return False
    g.set('pos', _fmt(t[:3, 3]))
    g.set('quat', _fmt(_quat_wxyz(t[:3, :3])))
    for k, v in attrs.items():
        g.set(k, v)
    return True


def _robot_xml(worldbody, tree, geometry, options, start_pose):
    """The robot subtree, mirroring the URDF; returns the list of (joint, kind) for actuators."""
    if ROBOT_ROOT not in tree.links:
        raise GeometryError(f'the robot description has no {ROBOT_ROOT!r} link')
    x, y, yaw = start_pose
    root = ET.SubElement(worldbody, 'body', name=ROBOT_ROOT,
                         pos=_fmt([x, y, 0.0]), quat=_fmt(yaw_quat(yaw)))
    ET.SubElement(root, 'freejoint', name='base_free')
    steer = set(geometry.steer_joints)
    drive = set(geometry.drive_joints)
    actuated = []
    wheel_links = {}
    for j in tree.robot.findall('joint'):
        if j.get('name') in drive:
            wheel_links[j.find('child').get('link')] = j.get('name')

    def add_link(body, link_name, t_body_link):
        """Put link_name (pose t_body_link in body) into body, then recurse over its joints."""
        link = tree.links[link_name]
        ET.SubElement(body, 'site', name=link_name, pos=_fmt(t_body_link[:3, 3]),
                      quat=_fmt(_quat_wxyz(t_body_link[:3, :3])), size='0.01', group='4')
        inertials = [_link_inertial(link, t_body_link)]
        for k, col in enumerate(link.findall('collision')):
            t = t_body_link @ _origin_of(col.find('origin'))
            attrs = {'contype': '0', 'conaffinity': '1', 'group': str(ROBOT_GROUP)}
            if link_name in wheel_links:
                attrs['friction'] = f'{options.friction:g} 0.005 0.0001'
                attrs['solref'] = _fmt(options.wheel_solref)
            _geom_xml(body, col.find('geometry'), t, f'{link_name}_collision_{k}', attrs)
        for j in tree.children.get(link_name, []):
            child = j.find('child').get('link')
            t_child = t_body_link @ _origin_of(j.find('origin'))
            kind = j.get('type')
            if kind == 'fixed':
                inertials.extend(add_link(body, child, t_child))
                continue
            if kind not in ('continuous', 'revolute', 'prismatic'):
                raise GeometryError(f'joint {j.get("name")}: type {kind!r} is not supported')
            child_body = ET.SubElement(body, 'body', name=child, pos=_fmt(t_child[:3, 3]),
                                       quat=_fmt(_quat_wxyz(t_child[:3, :3])))
            jattrs, role = _joint_attrs(j, kind, steer, drive, options)
            if role is not None:
                actuated.append((j.get('name'), role))
            ET.SubElement(child_body, 'joint', **jattrs)
            _set_inertial(child_body, _combine(add_link(child_body, child, np.eye(4))), child)
        return inertials

    _set_inertial(root, _combine(add_link(root, ROBOT_ROOT, np.eye(4))), ROBOT_ROOT)
    missing = (steer | drive) - {name for name, _ in actuated}
    if missing:
        raise GeometryError(f'joints {sorted(missing)} are not below {ROBOT_ROOT!r}')
    return actuated


def _joint_attrs(j, kind, steer, drive, options):
    """(MJCF <joint> attributes, 'steer' / 'drive' / None) of a moving URDF joint."""
    axis_node = j.find('axis')
    axis = axis_node.get('xyz', '1 0 0') if axis_node is not None else '1 0 0'
    attrs = {'name': j.get('name'), 'axis': axis,
             'type': 'slide' if kind == 'prismatic' else 'hinge'}
    role = None
    if j.get('name') in steer:
        attrs.update(armature=f'{options.steer_armature:g}', damping=f'{options.steer_damping:g}')
        role = 'steer'
    elif j.get('name') in drive:
        attrs.update(armature=f'{options.drive_armature:g}', damping=f'{options.drive_damping:g}')
        role = 'drive'
    if kind == 'revolute':
        lim = j.find('limit')
        attrs.update(limited='true', range=f'{lim.get("lower")} {lim.get("upper")}')
    return attrs, role


def _set_inertial(body, inertial, name):
    if inertial is None:
        raise GeometryError(f'link {name!r} (with the links fixed to it) has no mass')
    i = inertial.inertia
    # MuJoCo puts the inertial element first among a body's children.
    node = ET.Element('inertial', pos=_fmt(inertial.com), mass=f'{inertial.mass:.10g}',
                      fullinertia=_fmt([i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]))
    body.insert(0, node)


def _box(parent, name, center_xy, z_center, half, yaw, group, **extra):
    return ET.SubElement(parent, 'geom', name=name, type='box',
                         pos=_fmt([center_xy[0], center_xy[1], z_center]),
                         size=_fmt(half), quat=_fmt(yaw_quat(yaw)),
                         contype='1', conaffinity='0', group=str(group), **extra)


def hall_half_extent(world, margin):
    """Half-size (across the line) of the floor: covers every wall and obstacle plus margin."""
    reach = world.line.width / 2
    for b in tuple(world.walls) + tuple(world.obstacles):
        corners = np.abs(world.line.to_local(b.center[None, :])[0]) + np.hypot(*b.size) / 2
        reach = max(reach, float(corners[1]))
    return reach + margin


def _world_xml(worldbody, world, options):
    line = world.line
    yaw = line.yaw
    d, n = line.direction, line.normal
    hw = line.width / 2
    along = line.length / 2 + options.belt_wrap
    across = hall_half_extent(world, options.floor_margin)
    t = options.belt_thickness
    # Static floor, both sides of the belt (top at z = 0), reaching a bit past the belt's ends.
    strip = across - hw - options.floor_gap
    for side, sign in (('left', 1.0), ('right', -1.0)):
        c = line.center + sign * (hw + options.floor_gap + strip / 2) * n
        _box(worldbody, f'floor_{side}', c, -t / 2, [along + options.floor_margin, strip / 2,
                                                      t / 2], yaw, FLOOR_GROUP)
    # Floor beyond the belt's ends (outside the belt's travel, so they never overlap it).
    for end, sign in (('upstream', -1.0), ('downstream', 1.0)):
        c = line.center + sign * (along + options.floor_gap + options.floor_margin / 2) * d
        half = [options.floor_margin / 2, hw + options.floor_gap, t / 2]
        _box(worldbody, f'floor_{end}', c, -t / 2, half, yaw, FLOOR_GROUP)
    h = options.wall_height
    for k, b in enumerate(world.walls):
        _box(worldbody, f'wall_{k}', b.center, h / 2, [b.size[0] / 2, b.size[1] / 2, h / 2],
             b.yaw, LIDAR_GROUP)
    for k, b in enumerate(world.obstacles):
        _box(worldbody, f'obstacle_{k}', b.center, b.height / 2,
             [b.size[0] / 2, b.size[1] / 2, b.height / 2], b.yaw, LIDAR_GROUP)
    # The belt: a box on a slide joint along the line, its top flush with the floor. It is
    # longer than the line by the wrap period so it always covers the line.
    belt = ET.SubElement(worldbody, 'body', name='belt', quat=_fmt(yaw_quat(yaw)),
                         pos=_fmt([line.center[0], line.center[1], -t / 2]))
    ET.SubElement(belt, 'joint', name=BELT_JOINT, type='slide', axis='1 0 0', damping='0')
    ET.SubElement(belt, 'geom', name='belt_surface', type='box',
                  size=_fmt([line.length / 2 + options.belt_wrap, hw, t / 2]),
                  mass=f'{options.belt_mass:g}', contype='1', conaffinity='0',
                  group=str(FLOOR_GROUP))


def _cars_xml(worldbody, cars, line):
    """Cars ride on the belt: mocap boxes, moved by the simulation with the belt's travel."""
    for k, (x_along, length, width, height) in enumerate(cars):
        if not (length > 0 and width > 0 and height > 0):
            raise ValueError(f'car {k}: length, width and height must be > 0')
        c = line.center + x_along * line.direction
        body = ET.SubElement(worldbody, 'body', name=f'car_{k}', mocap='true',
                             pos=_fmt([c[0], c[1], height / 2]), quat=_fmt(yaw_quat(line.yaw)))
        ET.SubElement(body, 'geom', name=f'car_{k}_body', type='box',
                      size=_fmt([length / 2, width / 2, height / 2]), contype='0',
                      conaffinity='0', group=str(LIDAR_GROUP))


def build_mjcf(urdf_xml, geometry, world, start_pose, options=None, cars=None):
    """MJCF text of the hall, the belt and the robot standing at ``start_pose`` (x, y, yaw).

    :param urdf_xml: URDF text (the ``robot_description``)
    :param geometry: RobotGeometry parsed from the same URDF (limits, joint names)
    :param world: line_world.World
    :param cars: list of (x_along, length, width, height); defaults to ``world.cars``
    """
    options = options or ModelOptions()
    options.validate()
    tree = _UrdfTree(urdf_xml)
    mj = ET.Element('mujoco', model='assembly_line')
    ET.SubElement(mj, 'compiler', angle='radian', autolimits='true')
    ET.SubElement(mj, 'option', timestep=f'{options.timestep:g}', integrator='implicitfast',
                  cone='elliptic')
    ET.SubElement(mj, 'size', memory='20M')
    worldbody = ET.SubElement(mj, 'worldbody')
    _world_xml(worldbody, world, options)
    _cars_xml(worldbody, world.cars if cars is None else cars, world.line)
    actuated = _robot_xml(worldbody, tree, geometry, options, start_pose)
    act = ET.SubElement(mj, 'actuator')
    ET.SubElement(act, 'velocity', name=BELT_ACTUATOR, joint=BELT_JOINT,
                  kv=f'{options.belt_kv:g}')
    for name, kind in actuated:
        kv = options.steer_kv if kind == 'steer' else options.drive_kv
        limit = geometry.steer_torque_limit if kind == 'steer' else geometry.drive_torque_limit
        ET.SubElement(act, 'velocity', name=f'{name}_motor', joint=name, kv=f'{kv:g}',
                      forcerange=f'{-limit:g} {limit:g}')
    return ET.tostring(mj, encoding='unicode')
