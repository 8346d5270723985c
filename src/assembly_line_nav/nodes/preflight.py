"""preflight: check a running stack before driving: topic rates, wheel joints and tf frames.

Listens for ``~duration_s`` of wall time, then prints a table (one line per check, PASS or
FAIL) ending ``preflight: N passed, M failed``, and exits 0 when everything passed, 1 when
something failed, 2 for a bad configuration. On a real Rob@Work 3 run it after bringup and
before the first goal: ``roslaunch assembly_line_nav preflight.launch``.

:ROS Parameters:
    ``~duration_s`` (float, default 3.0): listening window, s of wall time (> 0).
    ``~topics`` (list of [topic, min_rate_hz], default []): each must arrive at least this
    often over the window (config/preflight.yaml lists the stack's).
    ``~joint_states_topic`` (str, default ``/joint_states``): must carry every steering and
    drive joint of ``robot_description`` (empty: not checked).
    ``~frames`` (list of [parent, child], default []): tf must resolve each pair at the end of
    the window (latest data).
    ``robot_description`` (str): the URDF, for the joint names.

:ROS Subscribers:
    every ``~topics`` topic (rospy.AnyMsg: counted, not deserialised);
    ``~joint_states_topic`` (sensor_msgs/JointState); ``/tf``, ``/tf_static``.
"""
import sys
import threading
import time

import rospy
import tf2_ros
from sensor_msgs.msg import JointState

from assembly_line_nav.common.robot_geometry import GeometryError, parse_urdf
from assembly_line_nav.ros.conversions import TF_ERRORS
from assembly_line_nav.ros.node import node_main
from assembly_line_nav.ros.params import ConfigError, ParamReader, exit_on_config_error
from assembly_line_nav.ros.preflight import (
    PreflightConfigError,
    frame_result,
    joints_result,
    parse_frame_checks,
    parse_topic_checks,
    rate_result,
    report,
)


def read_config(params, urdf):
    """(duration s, topic checks, frame checks, joint-states topic, joint names) from a
    ParamReader and the URDF text; raises ConfigError, PreflightConfigError or GeometryError."""
    duration = params.get('duration_s', 3.0, float, low=0.0, low_inclusive=False, unit='s')
    joints_topic = params.get('joint_states_topic', '/joint_states', str, allow_empty=True)
    topics = parse_topic_checks(params.get('topics', [], list))
    frames = parse_frame_checks(params.get('frames', [], list))
    params.check_unknown()
    joints = []
    if joints_topic:
        if not urdf:
            raise PreflightConfigError('robot_description is not set (launch/description.launch)'
                                       ' and ~joint_states_topic asks for the joints')
        geometry = parse_urdf(urdf)
        joints = list(geometry.steer_joints) + list(geometry.drive_joints)
    return duration, topics, frames, joints_topic, joints


@node_main
def main():
    rospy.init_node('preflight')
    try:
        duration, topics, frames, joints_topic, joints = read_config(
            ParamReader.from_ros(), rospy.get_param('robot_description', ''))
    except (ConfigError, PreflightConfigError, GeometryError) as exc:
        exit_on_config_error(exc)
    lock = threading.Lock()
    arrivals = {c.topic: [] for c in topics}
    names = {'seen': None}
    listening = threading.Event()

    def on_msg(msg, topic):
        with lock:
            if listening.is_set() and topic in arrivals:
                arrivals[topic].append(time.monotonic())
            if topic == joints_topic:
                names['seen'] = set(msg.name) | (names['seen'] or set())

    # one subscriber per topic (rospy shares a topic's connection between a node's
    # subscribers, so an AnyMsg one would leave the JointState one raw bytes): the joint
    # states typed, the others counted without deserialising
    wanted = {c.topic for c in topics} | ({joints_topic} if joints_topic else set())
    subs = [rospy.Subscriber(t, JointState if t == joints_topic else rospy.AnyMsg, on_msg,
                             callback_args=t, queue_size=200) for t in sorted(wanted)]
    buffer = tf2_ros.Buffer()
    tf2_ros.TransformListener(buffer)
    time.sleep(1.0)                     # connections up before the window opens
    listening.set()
    time.sleep(duration)
    listening.clear()
    with lock:
        results = [rate_result(c, arrivals[c.topic], duration) for c in topics]
        if joints_topic:
            results.append(joints_result(joints_topic, joints, names['seen']))
    for c in frames:
        try:
            buffer.lookup_transform(c.parent, c.child, rospy.Time(0))
            error = None
        except TF_ERRORS as exc:
            error = str(exc) or type(exc).__name__
        results.append(frame_result(c, error))
    for s in subs:
        s.unregister()
    print(report(results), flush=True)
    sys.exit(0 if all(r.ok for r in results) else 1)
