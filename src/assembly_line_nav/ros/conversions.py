"""Message <-> number conversions every node shares (geometry_msgs and tf2)."""
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Quaternion

from assembly_line_nav.common.se2 import quaternion_from_yaw, quaternion_matrix, yaw_from_quaternion

#: What a tf2 lookup raises when a transform is not (yet) available.
TF_ERRORS = (tf2_ros.LookupException, tf2_ros.ConnectivityException,
             tf2_ros.ExtrapolationException)


def yaw_of(q):
    """Yaw (rad) of a geometry_msgs/Quaternion."""
    return yaw_from_quaternion(q.x, q.y, q.z, q.w)


def quaternion_msg(yaw):
    """geometry_msgs/Quaternion of a rotation by ``yaw`` about z."""
    x, y, z, w = quaternion_from_yaw(yaw)
    return Quaternion(x=x, y=y, z=z, w=w)


def rotation_of(q):
    """3x3 rotation matrix of a geometry_msgs/Quaternion (normalised first)."""
    return quaternion_matrix(q.x, q.y, q.z, q.w)


def diagnostic_array(name, hardware_id, level, message, values, stamp):
    """A /diagnostics message with one status; ``values`` a mapping shown as strings."""
    status = DiagnosticStatus(name=name, hardware_id=hardware_id, level=level, message=message)
    status.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    msg = DiagnosticArray(status=[status])
    msg.header.stamp = stamp
    return msg
