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
    ``~controllers`` ({namespace, running, not_running}, default unset): through the
    controller manager's list_controllers in ``namespace`` (/base on a Rob@Work 3), each of
    ``running`` must run and none of ``not_running`` (cob's twist_controller, issue 11).
    ``~single_parent_frames`` (list of str, default []): each must have exactly one tf parent
    over the window (/tf and /tf_static), e.g. base_footprint (not odom and odom_combined).
    ``~px4flow_sensors`` (list of [sensor frame id, twist_topic], default []): for each PX4Flow,
    from its last ``/diagnostics`` status (``<node>: PX4Flow <frame id>``, whichever
    px4flow_node drives it): every firmware parameter the node sets must be read back
    as set (``param NAME`` confirmed), and its twist topic must arrive at the rate it
    configured (``configured rate (Hz)``, BFLOW_RATE; the firmware's 10 Hz if it sets none)
    times ``~px4flow_rate_ratio``.
    ``~px4flow_rate_ratio`` ([low, high], default [0.8, 1.05]): the measured twist rate over
    the configured rate must lie in it (the firmware sends on the first camera frame after
    1/BFLOW_RATE: BFLOW_RATE 110 gives 100 Hz at 400 frames/s).
    ``~px4flow_require_calibration`` (bool, default false; true in config/cob/preflight.yaml,
    the robot): each sensor's px4flow_node must apply an optic calibration that is not the identity
    (``calibration scale`` / ``calibration yaw (deg)`` on its /diagnostics; ``make calibrate``).

:ROS Subscribers:
    every ``~topics`` topic and every ``~px4flow_sensors`` twist topic (rospy.AnyMsg:
    counted, not deserialised); ``~joint_states_topic`` (sensor_msgs/JointState); ``/tf``,
    ``/tf_static``; ``/diagnostics`` (diagnostic_msgs/DiagnosticArray) with
    ``~px4flow_sensors``.
:ROS Service clients:
    ``<~controllers/namespace>/controller_manager/list_controllers``.
"""
import sys
import threading
import time

import rospy
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage

from assembly_line_nav.common.robot_geometry import GeometryError, parse_urdf
from assembly_line_nav.ros.controller_services import service_types
from assembly_line_nav.ros.conversions import TF_ERRORS
from assembly_line_nav.ros.node import node_main
from assembly_line_nav.ros.params import ConfigError, ParamReader, exit_on_config_error
from assembly_line_nav.ros.preflight import (
    PreflightConfigError,
    calibration_result,
    controller_results,
    frame_result,
    joints_result,
    parse_controller_check,
    parse_frame_checks,
    parse_px4flow_checks,
    parse_single_parent_frames,
    parse_topic_checks,
    px4flow_results,
    px4flow_status_values,
    rate_result,
    report,
    single_parent_result,
)


class PreflightConfig(tuple):
    """(duration s, topic checks, frame checks, joint-states topic, joint names), and the
    ``controllers`` check (or None), the ``single_parent`` frames, the ``px4flow`` checks and
    ``px4flow_calibration`` (whether each must apply a real calibration) as attributes."""

    controllers = None
    single_parent = ()
    px4flow = ()
    px4flow_calibration = False


def read_config(params, urdf):
    """PreflightConfig from a ParamReader and the URDF text; raises ConfigError,
    PreflightConfigError or GeometryError."""
    duration = params.get('duration_s', 3.0, float, low=0.0, low_inclusive=False, unit='s')
    joints_topic = params.get('joint_states_topic', '/joint_states', str, allow_empty=True)
    topics = parse_topic_checks(params.get('topics', [], list))
    frames = parse_frame_checks(params.get('frames', [], list))
    controllers = parse_controller_check(params)
    single_parent = parse_single_parent_frames(params.get('single_parent_frames', [], list))
    px4flow = parse_px4flow_checks(params.get('px4flow_sensors', [], list),
                                   params.get('px4flow_rate_ratio', [0.8, 1.05], list))
    require_calibration = params.get('px4flow_require_calibration', False, bool)
    params.check_unknown()
    joints = []
    if joints_topic:
        if not urdf:
            raise PreflightConfigError('robot_description is not set (launch/description.launch)'
                                       ' and ~joint_states_topic asks for the joints')
        geometry = parse_urdf(urdf)
        joints = list(geometry.steer_joints) + list(geometry.drive_joints)
    config = PreflightConfig((duration, topics, frames, joints_topic, joints))
    config.controllers, config.single_parent = controllers, single_parent
    config.px4flow = tuple(px4flow)
    config.px4flow_calibration = require_calibration
    return config


def list_controllers(check):
    """({name: state}, None) from the controller manager of ``check``, or (None, error)."""
    service = f'{check.namespace}/controller_manager/list_controllers'
    try:
        rospy.wait_for_service(service, timeout=2.0)
        answer = rospy.ServiceProxy(service, service_types()[2])()
    except (rospy.ServiceException, rospy.ROSException) as exc:
        return None, str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return {c.name: c.state for c in answer.controller}, None


def cob_results(config, parents):
    """Results of the controller and single-parent checks (``parents``: frame -> set)."""
    results = []
    if config.controllers is not None:
        states, error = list_controllers(config.controllers)
        results += controller_results(config.controllers, states, error)
    results += [single_parent_result(f, parents.get(f, set())) for f in config.single_parent]
    return results


def frame_results(buffer, frames):
    results = []
    for c in frames:
        try:
            buffer.lookup_transform(c.parent, c.child, rospy.Time(0))
            error = None
        except TF_ERRORS as exc:
            error = str(exc) or type(exc).__name__
        results.append(frame_result(c, error))
    return results


class Px4FlowWatch:
    """The PX4Flow sensors' last /diagnostics values and their twist arrivals (thread-safe)."""

    def __init__(self, checks, lock, require_calibration=False):
        self.checks = checks
        self.lock = lock
        self.require_calibration = require_calibration
        self.values = {}
        self.arrivals = {c.topic: [] for c in checks}
        self.subs = []
        if checks:
            self.subs.append(rospy.Subscriber('/diagnostics', DiagnosticArray, self.on_diag,
                                              queue_size=50))

    def on_diag(self, msg):
        found = px4flow_status_values(msg.status, self.checks)
        with self.lock:
            self.values.update(found)

    def results(self, window_s):
        with self.lock:
            results = [r for c in self.checks for r in
                       px4flow_results(c, self.values.get(c.sensor), self.arrivals[c.topic],
                                       window_s)]
            if self.require_calibration:
                results += [calibration_result(c, self.values.get(c.sensor)) for c in self.checks]
        return results


@node_main
def main():
    rospy.init_node('preflight')
    try:
        config = read_config(ParamReader.from_ros(), rospy.get_param('robot_description', ''))
    except (ConfigError, PreflightConfigError, GeometryError) as exc:
        exit_on_config_error(exc)
    duration, topics, frames, joints_topic, joints = config
    lock = threading.Lock()
    px4flow = Px4FlowWatch(config.px4flow, lock, config.px4flow_calibration)
    arrivals = {c.topic: [] for c in topics}
    arrivals.update(px4flow.arrivals)      # the same lists: px4flow's twists are counted here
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
    wanted = set(arrivals) | ({joints_topic} if joints_topic else set())
    subs = [rospy.Subscriber(t, JointState if t == joints_topic else rospy.AnyMsg, on_msg,
                             callback_args=t, queue_size=200) for t in sorted(wanted)]
    parents = {f: set() for f in config.single_parent}

    def on_tf(msg):
        with lock:
            for t in msg.transforms:
                if t.child_frame_id.lstrip('/') in parents:   # /tf_static is latched
                    parents[t.child_frame_id.lstrip('/')].add(t.header.frame_id.lstrip('/'))

    if parents:
        subs += [rospy.Subscriber(t, TFMessage, on_tf, queue_size=100)
                 for t in ('/tf', '/tf_static')]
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
    results += frame_results(buffer, frames)
    with lock:
        seen = {f: set(p) for f, p in parents.items()}
    results += cob_results(config, seen)
    results += px4flow.results(duration)
    for s in subs + px4flow.subs:
        s.unregister()
    print(report(results), flush=True)
    sys.exit(0 if all(r.ok for r in results) else 1)
