"""A tf listener that takes in only the transforms a node looks up.

``tf2_ros.TransformListener`` deserializes every /tf message in Python. On the Rob@Work 3 that is
robot_state_publisher's eight wheel joints at 50 Hz, the odometry and whatever else runs: for
the scan matcher about 1 ms of CPU per pair of scans, for transforms it never reads. This
listener receives /tf as raw bytes (``rospy.AnyMsg``), looks for the serialized child frame ids
it wants (a uint32 length and the name, as ROS serializes strings) and deserializes a message
only when one is there; it feeds the wanted transforms to a ``tf2_ros.Buffer``, which answers
lookups as usual. /tf_static (latched, a few messages per publisher) is taken whole.

Like tf2_ros's listener it clears the buffer when ROS time jumps back (a bag replayed again,
a simulation restarted).

A node that publishes /tf itself (the scan matcher's map -> odom) would receive each of its own
messages back over a TCP connection to itself (rospy has no intra-process path): a writer
thread's wake-up and send, then a read and a callback here, for transforms it never reads.
``ignore_own_publications`` keeps rospy from making that connection (the node still publishes
to every other subscriber, and still receives /tf from every other publisher).
"""
import struct

import rospy
from tf2_msgs.msg import TFMessage


def frame_needle(frame):
    """The bytes of ``frame`` as ROS serializes a string: uint32 length, then the name."""
    return struct.pack('<I', len(frame)) + frame.encode()


def may_carry(raw, needles):
    """True if the serialized TFMessage ``raw`` may carry a frame of ``needles`` (a frame id
    equal to one of them is certain to match; a match is confirmed after deserializing)."""
    return any(needle in raw for needle in needles)


def skip_own_publisher(subscriber):
    """Keep rospy from connecting ``subscriber``'s topic to this node's own publisher of it.

    rospy connects a subscription to each publisher the master lists, this node's own included,
    unless the subscription reports a connection to that publisher already
    (``_SubscriberImpl.has_connection``, asked only before connecting): the topic's
    subscription is made to report one for the node's own URI. Its publishers are unaffected.
    Must be called before the node publishes the topic (an existing connection stays)."""
    impl = subscriber.impl
    own_uri = rospy.core.get_node_uri()
    connected = impl.has_connection

    def has_connection(endpoint_id):
        return endpoint_id == own_uri or connected(endpoint_id)

    impl.has_connection = has_connection


class SelectiveTransformListener:
    """Feed ``buffer`` (tf2_ros.Buffer) from /tf with the transforms whose child frame is in
    ``child_frames``, and from /tf_static with all.

    :param on_transform: called (no arguments, in the /tf thread) after wanted transforms were
        added, e.g. to publish what was waiting for them.
    :param ignore_own_publications: never connect to this node's own /tf publisher (for a node
        that wants none of the transforms it broadcasts; it applies to every /tf subscriber of
        the process, which share one rospy connection per publisher).
    :param dynamic: subscribe /tf (False: /tf_static alone, for a node whose moving transform
        comes from elsewhere, e.g. an odometry topic).
    """

    AUTHORITY = 'selective_tf'

    def __init__(self, buffer, child_frames, on_transform=None, ignore_own_publications=False,
                 dynamic=True):
        self.buffer = buffer
        self.child_frames = frozenset(f.lstrip('/') for f in child_frames)
        self._needles = tuple(frame_needle(f) for f in sorted(self.child_frames))
        self.on_transform = on_transform
        self.taken = 0          # /tf messages deserialized
        self.skipped = 0        # /tf messages without a wanted frame (never deserialized)
        self._last_now = None
        if dynamic:
            sub = rospy.Subscriber('/tf', rospy.AnyMsg, self._on_tf, queue_size=100,
                                   tcp_nodelay=True)
            if ignore_own_publications:
                skip_own_publisher(sub)
        rospy.Subscriber('/tf_static', TFMessage, self._on_static, queue_size=100)

    def _check_time_jump(self):
        now = rospy.Time.now()
        if self._last_now is not None and now < self._last_now:
            rospy.logwarn('tf: ROS time jumped back %.3f s; transforms cleared',
                          (self._last_now - now).to_sec())
            self.buffer.clear()
        self._last_now = now

    def _on_tf(self, msg):
        self._check_time_jump()
        raw = msg._buff
        if not may_carry(raw, self._needles):
            self.skipped += 1
            return
        tf = TFMessage()
        tf.deserialize(raw)
        added = False
        for t in tf.transforms:
            if t.child_frame_id.lstrip('/') in self.child_frames:
                self.buffer.set_transform(t, self.AUTHORITY)
                added = True
        self.taken += 1
        if added and self.on_transform is not None:
            self.on_transform()

    def _on_static(self, msg):
        self._check_time_jump()
        for t in msg.transforms:
            self.buffer.set_transform_static(t, self.AUTHORITY)
