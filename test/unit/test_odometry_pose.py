"""ros.odometry_pose: the planar pose read from a serialized nav_msgs/Odometry, against genpy."""
import io
import math
import unittest

from nav_msgs.msg import Odometry

from assembly_line_nav.common.se2 import quaternion_from_yaw
from assembly_line_nav.ros.odometry_pose import OdometryBytesError, planar_odometry


def serialized(x=1.25, y=-3.5, yaw=2.5, frame='odom', child='base_footprint', secs=1797469540,
               nsecs=123456789):
    msg = Odometry()
    msg.header.seq = 77
    msg.header.stamp.secs, msg.header.stamp.nsecs = secs, nsecs
    msg.header.frame_id, msg.child_frame_id = frame, child
    msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z = x, y, 0.4
    q = msg.pose.pose.orientation
    q.x, q.y, q.z, q.w = quaternion_from_yaw(yaw)
    msg.pose.covariance = [0.01 * k for k in range(36)]
    msg.twist.twist.linear.x, msg.twist.twist.angular.z = 0.3, -0.2
    msg.twist.covariance = [-1.0] * 36
    buf = io.BytesIO()
    msg.serialize(buf)
    return buf.getvalue()


class TestPlanarOdometry(unittest.TestCase):
    def test_reads_what_genpy_wrote(self):
        for yaw in (2.5, -3.1, 0.0, math.pi / 2):
            t, frame, child, x, y, got = planar_odometry(serialized(yaw=yaw))
            self.assertEqual((frame, child), ('odom', 'base_footprint'))
            self.assertAlmostEqual(t, 1797469540.123456789, places=6)
            self.assertEqual((x, y), (1.25, -3.5))
            self.assertAlmostEqual(math.remainder(got - yaw, 2 * math.pi), 0.0, places=12)

    def test_frame_ids_of_any_length(self):
        _, frame, child, x, _, _ = planar_odometry(serialized(frame='', child='robot/base_link_2'))
        self.assertEqual((frame, child, x), ('', 'robot/base_link_2', 1.25))

    def test_truncated_bytes_are_refused_with_a_clear_error(self):
        raw = serialized()
        needed = 12 + 4 + 4 + 4 + len('base_footprint') + 7 * 8
        for cut in range(0, needed):
            with self.assertRaises(OdometryBytesError, msg=f'{cut} bytes'):
                planar_odometry(raw[:cut])
        planar_odometry(raw[:needed + 4])          # the covariances are never read
        with self.assertRaisesRegex(OdometryBytesError, 'runs past the end'):
            planar_odometry(raw[:12] + b'\xff\xff\xff\x7f' + raw[16:])

    def test_non_finite_pose_is_refused(self):
        for bad in (dict(x=math.nan), dict(y=math.inf)):
            with self.assertRaisesRegex(OdometryBytesError, 'not finite'):
                planar_odometry(serialized(**bad))


if __name__ == '__main__':
    unittest.main()
