"""The robot's geometry in a node: ``robot_description`` (the robot's own URDF, cob's on the
robot), the ``footprint`` parameter for its planform when base_link's collision is not a box, and
the optic frames from tf when the description lacks them (``launch/optic_frames.launch``)."""
import time

import rospy

from assembly_line_nav.common.robot_geometry import (
    OPTIC_FRAMES_HINT,
    GeometryError,
    frame_pose_from_transform,
    parse_urdf,
)

#: s, how long a node waits at start-up for a frame the description lacks to appear on tf
FRAME_WAIT_S = 10.0


def load_geometry(root_frame='base_footprint'):
    """:func:`parse_urdf` of ``robot_description`` (searched upwards), with ``footprint``
    (searched upwards, optional) for the planform; logs the planform's source."""
    key = rospy.search_param('robot_description')
    if key is None:
        raise GeometryError('robot_description is not set (the robot\'s bringup, or '
                            'launch/description.launch)')
    fkey = rospy.search_param('footprint')
    footprint = rospy.get_param(fkey) if fkey else None
    geometry = parse_urdf(rospy.get_param(key), root_frame=root_frame, footprint=footprint)
    rospy.loginfo('robot planform from the %s%s', geometry.planform_source,
                  f' ({fkey})' if footprint is not None and fkey else '')
    return geometry


def lookup_frames(names, root_frame='base_footprint', wait_s=FRAME_WAIT_S):
    """{name: FramePose} of ``names`` in ``root_frame`` from tf (the newest transform, waiting
    up to ``wait_s`` of wall time, as /clock may not run yet); GeometryError naming the frames
    that did not appear."""
    import tf2_ros
    buffer = tf2_ros.Buffer()
    listener = tf2_ros.TransformListener(buffer)    # noqa: F841 (kept alive while looking up)
    deadline = time.monotonic() + wait_s
    names = list(names)
    while not rospy.is_shutdown():
        missing = [n for n in names if not buffer.can_transform(root_frame, n, rospy.Time(0))]
        if not missing or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    if missing:
        raise GeometryError(f'frames {missing} are neither in robot_description nor on tf '
                            f'({root_frame} -> frame, waited {wait_s:g} s): {OPTIC_FRAMES_HINT}')
    found = {}
    for name in names:
        t = buffer.lookup_transform(root_frame, name, rospy.Time(0)).transform
        found[name] = frame_pose_from_transform(
            name, (t.translation.x, t.translation.y, t.translation.z),
            (t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w))
    rospy.loginfo('frames %s from tf (not in robot_description)', ', '.join(found))
    return found


def lookup_frame(name, root_frame='base_footprint', wait_s=FRAME_WAIT_S):
    """The FramePose of one frame from tf (:func:`lookup_frames`)."""
    return lookup_frames([name], root_frame, wait_s)[name]
