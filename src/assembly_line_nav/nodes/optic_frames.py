"""The optic frames as static transforms, for a robot whose description lacks them.

cob's raw3 description has no optic_fl/bl/br/fr frames, and its robot_state_publisher must stay
the only one. This node publishes the four mounts of ``config/optic_mounts.yaml`` (the same
numbers urdf/optic_flow_sensors.urdf.xacro puts in a description) on ``/tf_static``, in one
latched message, and then only keeps it latched. Started by ``launch/optic_frames.launch``
(``bringup.launch optic_frames:=true``).

:ROS Parameters:
  ``~parent`` (str, required): the frame the mounts are given in (base_link).
  ``~mounts`` (dict, required): {optic_xx: {xyz: [m, m, m], rpy_deg: [deg, deg, deg]}}.
  A bad value or an unknown name stops the node with one line (exit status 2).
:ROS Publishers:
  ``/tf_static`` (tf2_msgs/TFMessage, latched): parent -> optic_fl, optic_bl, optic_br, optic_fr.
"""
import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped

from assembly_line_nav.common.robot_geometry import (
    OPTIC_NAMES,
    GeometryError,
    optic_mounts,
    quaternion_from_rpy,
)
from assembly_line_nav.ros.node import node_main
from assembly_line_nav.ros.params import (
    REQUIRED,
    ConfigError,
    ParamReader,
    coerce,
    exit_on_config_error,
)


def _triple(params, name):
    """``~name``: a list of three finite numbers."""
    values = params.get(name, REQUIRED, list)
    if len(values) != 3:
        raise ConfigError(f'~{name} must be a list of three numbers, got {values!r}')
    return [coerce(f'{name}[{k}]', v, float) for k, v in enumerate(values)]


def read_config(params):
    """(parent, {name: (xyz, rpy)}) from the node's private parameters; ConfigError."""
    parent = params.get('parent', REQUIRED, str)
    mounts = {name: {'xyz': _triple(params, f'mounts/{name}/xyz'),
                     'rpy_deg': _triple(params, f'mounts/{name}/rpy_deg')}
              for name in OPTIC_NAMES}
    params.check_unknown()
    try:
        return optic_mounts({'parent': parent, 'mounts': mounts})
    except GeometryError as exc:
        raise ConfigError(str(exc)) from None


def transforms(parent, mounts, stamp):
    """One TransformStamped per mount."""
    out = []
    for name, (xyz, rpy) in mounts.items():
        t = TransformStamped()
        t.header.stamp = stamp
        t.header.frame_id = parent
        t.child_frame_id = name
        t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = xyz
        q = quaternion_from_rpy(*rpy)
        (t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
         t.transform.rotation.w) = q
        out.append(t)
    return out


@node_main
def main():
    rospy.init_node('optic_frames')
    try:
        parent, mounts = read_config(ParamReader.from_ros())
    except ConfigError as exc:
        exit_on_config_error(exc)
    broadcaster = tf2_ros.StaticTransformBroadcaster()
    broadcaster.sendTransform(transforms(parent, mounts, rospy.Time.now()))
    rospy.loginfo('optic frames %s on /tf_static, in %s', ', '.join(mounts), parent)
    rospy.spin()
