"""ros.selective_tf: which serialized /tf messages the scan matcher's listener deserializes."""
import io
import unittest
from unittest import mock

from geometry_msgs.msg import TransformStamped
from tf2_msgs.msg import TFMessage

from assembly_line_nav.ros.selective_tf import frame_needle, may_carry, skip_own_publisher


def serialized(*pairs):
    msg = TFMessage()
    for parent, child in pairs:
        t = TransformStamped()
        t.header.frame_id, t.child_frame_id = parent, child
        t.transform.rotation.w = 1.0
        msg.transforms.append(t)
    buf = io.BytesIO()
    msg.serialize(buf)
    return buf.getvalue()


class TestSelectiveTf(unittest.TestCase):
    def test_only_messages_with_a_wanted_child_frame_are_taken(self):
        needles = (frame_needle('base_footprint'),)
        wheels = serialized(('fl_caster_rotation_link', 'fl_caster_r_wheel_link'),
                            ('base_link', 'fl_caster_rotation_link'))
        odom = serialized(('odom', 'base_footprint'))
        both = serialized(('base_link', 'bl_caster_rotation_link'), ('odom', 'base_footprint'))
        self.assertFalse(may_carry(wheels, needles))
        self.assertTrue(may_carry(odom, needles))
        self.assertTrue(may_carry(both, needles))
        # the length prefix: a longer name ending in the wanted one is not it
        self.assertFalse(may_carry(serialized(('odom', 'my_base_footprint')), needles))
        # the matcher's own map -> odom comes back on /tf and is skipped
        self.assertFalse(may_carry(serialized(('map', 'odom')), needles))

    def test_the_own_publisher_is_reported_connected(self):
        """skip_own_publisher: rospy asks has_connection before connecting to a publisher; the
        node's own URI is reported connected (never connected to), the others as before."""
        class Impl:
            def has_connection(self, uri):
                return uri == 'http://other:2/'

        class Sub:
            impl = Impl()

        sub = Sub()
        with mock.patch('rospy.core.get_node_uri', return_value='http://me:1/'):
            skip_own_publisher(sub)
        self.assertTrue(sub.impl.has_connection('http://me:1/'))
        self.assertTrue(sub.impl.has_connection('http://other:2/'))
        self.assertFalse(sub.impl.has_connection('http://third:3/'))

    def test_a_round_trip_keeps_the_frames(self):
        msg = TFMessage()
        msg.deserialize(serialized(('odom', 'base_footprint')))
        self.assertEqual(msg.transforms[0].child_frame_id, 'base_footprint')


if __name__ == '__main__':
    unittest.main()
