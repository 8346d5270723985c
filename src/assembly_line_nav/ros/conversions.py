"""Message <-> number conversions every node shares (geometry_msgs and tf2)."""
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Quaternion

from assembly_line_nav.common.se2 import quaternion_from_yaw, quaternion_matrix, yaw_from_quaternion
from assembly_line_nav.sensing.line_edge_estimation import LEFT, RIGHT, line_from_edge_fields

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


def line_of_edges(msg, map_width, grow_sigmas=0.0):
    """The line (LineGeometry) of an assembly_line_nav/LineEdges message; ``map_width`` (m)
    stands in for an edge the message lacks. With ``grow_sigmas`` each edge is moved outwards
    by that many of its offset's standard deviations (an edge not yet learnt covers its whole
    uncertainty band). ValueError for non-finite values or crossed edges."""
    offsets = list(msg.offset_m)
    if grow_sigmas > 0 and len(msg.offset_sigma_m) == len(offsets):
        outward = {LEFT: 1.0, RIGHT: -1.0}
        offsets = [o + outward.get(name, 0.0) * grow_sigmas * sigma
                   for name, o, sigma in zip(msg.names, offsets, msg.offset_sigma_m)]
    return line_from_edge_fields((msg.line_center_x, msg.line_center_y), msg.line_yaw,
                                 msg.line_length, map_width, msg.names, offsets, msg.slope)
