"""The planar pose in a serialized nav_msgs/Odometry, read without deserializing the rest.

A node that needs only odom -> base_frame from the odometry (the scan matcher's prior and its
map -> odom) subscribes the topic as ``rospy.AnyMsg`` and reads here the stamp, the two frame
ids and the pose's x, y and yaw at their offsets in the ROS serialization (little endian:
header seq, stamp secs and nsecs as uint32, frame_id and child_frame_id as a uint32 length and
the bytes, then pose.pose.position x, y, z and orientation x, y, z, w as float64). The two
covariances and the twist (624 of the message's 700-odd bytes) are never unpacked.
"""
import math
import struct

from assembly_line_nav.common.se2 import yaw_from_quaternion

_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<III')              # seq, secs, nsecs
_POSE = struct.Struct('<7d')                # position x, y, z; orientation x, y, z, w


class OdometryBytesError(ValueError):
    """A serialized Odometry is truncated or not an Odometry; the message says where."""


def _string(raw, offset, what):
    if offset + 4 > len(raw):
        raise OdometryBytesError(f'truncated before {what} ({len(raw)} bytes)')
    (n,) = _U32.unpack_from(raw, offset)
    end = offset + 4 + n
    if end > len(raw):
        raise OdometryBytesError(f'{what} of {n} bytes runs past the end ({len(raw)} bytes)')
    return raw[offset + 4:end].decode('utf-8', errors='replace'), end


def planar_odometry(raw):
    """``(stamp_s, frame_id, child_frame_id, x, y, yaw)`` of the serialized Odometry ``raw``
    (bytes); OdometryBytesError if it is too short for one or its pose is not finite."""
    if len(raw) < _STAMP.size:
        raise OdometryBytesError(f'truncated header ({len(raw)} bytes)')
    _, secs, nsecs = _STAMP.unpack_from(raw, 0)
    frame, offset = _string(raw, _STAMP.size, 'header.frame_id')
    child, offset = _string(raw, offset, 'child_frame_id')
    if offset + _POSE.size > len(raw):
        raise OdometryBytesError(f'truncated pose ({len(raw)} bytes)')
    x, y, _, qx, qy, qz, qw = _POSE.unpack_from(raw, offset)
    if not all(math.isfinite(v) for v in (x, y, qx, qy, qz, qw)):
        raise OdometryBytesError('pose is not finite')
    return secs + 1e-9 * nsecs, frame, child, x, y, yaw_from_quaternion(qx, qy, qz, qw)
