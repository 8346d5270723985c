"""Pre-flight checks of a running stack: topic rates, joints and tf frames, judged and reported.

Pure core of the ``preflight`` node: receive times and names in, a list of results and a text
report out, no rospy. A rate is the number of messages received over the window divided by
the window's length (not by the span between the first and last message, which would hide a
topic that stopped half way).
"""
import math
from dataclasses import dataclass

from assembly_line_nav.sensing.driver_config import px4flow_status_name
from assembly_line_nav.sensing.optic_calibration import DIAGNOSTIC_SCALE_KEY, DIAGNOSTIC_YAW_KEY


class PreflightConfigError(ValueError):
    """A check is malformed; the message says which and what it should be."""


@dataclass(frozen=True)
class TopicCheck:
    """``topic`` must arrive at ``min_rate_hz`` or faster."""

    topic: str
    min_rate_hz: float


@dataclass(frozen=True)
class FrameCheck:
    """tf must resolve ``child`` in ``parent``."""

    parent: str
    child: str


@dataclass(frozen=True)
class CheckResult:
    name: str
    expected: str
    measured: str
    ok: bool


def parse_topic_checks(entries):
    """``[[topic, min_rate_hz], ...]`` (a ROS parameter) to :class:`TopicCheck`."""
    out = []
    for entry in entries or []:
        ok = (isinstance(entry, (list, tuple)) and len(entry) == 2 and isinstance(entry[0], str)
              and entry[0] and isinstance(entry[1], (int, float))
              and math.isfinite(entry[1]) and entry[1] > 0)
        if not ok:
            raise PreflightConfigError(f'~topics entries are [topic, min_rate_hz > 0], '
                                       f'got {entry!r}')
        out.append(TopicCheck(entry[0], float(entry[1])))
    return out


def parse_frame_checks(entries):
    """``[[parent, child], ...]`` (a ROS parameter) to :class:`FrameCheck`."""
    out = []
    for entry in entries or []:
        ok = (isinstance(entry, (list, tuple)) and len(entry) == 2
              and all(isinstance(f, str) and f and not f.startswith('/') for f in entry))
        if not ok:
            raise PreflightConfigError(f'~frames entries are [parent, child] frame names without '
                                       f'a leading slash, got {entry!r}')
        out.append(FrameCheck(entry[0], entry[1]))
    return out


def rate_result(check, arrivals, window_s):
    """Judge one topic from the receive times (s) seen during a window of ``window_s``."""
    if not window_s > 0:
        raise ValueError(f'window_s must be > 0, got {window_s}')
    rate = len(arrivals) / window_s
    measured = 'nothing received' if not arrivals else f'{rate:.1f} Hz'
    return CheckResult(f'topic {check.topic}', f'>= {check.min_rate_hz:g} Hz', measured,
                       rate >= check.min_rate_hz)


def joints_result(topic, expected_joints, seen_names):
    """All of ``expected_joints`` must appear in the names of the ``topic`` messages."""
    if seen_names is None:
        return CheckResult(f'joints on {topic}', f'{len(expected_joints)} joints',
                           'no message', False)
    missing = [j for j in expected_joints if j not in seen_names]
    measured = 'all present' if not missing else 'missing ' + ', '.join(missing)
    return CheckResult(f'joints on {topic}', f'{len(expected_joints)} joints', measured,
                       not missing)


def frame_result(check, error):
    """``error`` is None when tf resolved the pair, else the lookup's message."""
    return CheckResult(f'tf {check.parent} <- {check.child}', 'resolves',
                       'ok' if error is None else error.splitlines()[0][:60], error is None)


def report(results):
    """A fixed-width table and a last line ``preflight: N passed, M failed``."""
    width = max([len(r.name) for r in results] + [5])
    lines = [f'{"check":<{width}}  {"expected":<14}  {"measured":<28}  result']
    for r in results:
        lines.append(f'{r.name:<{width}}  {r.expected:<14}  {r.measured:<28}  '
                     f'{"PASS" if r.ok else "FAIL"}')
    failed = sum(not r.ok for r in results)
    lines.append(f'preflight: {len(results) - failed} passed, {failed} failed')
    return '\n'.join(lines)


@dataclass(frozen=True)
class ControllerCheck:
    """In the controller manager of ``namespace``: ``running`` must run, ``not_running`` not."""

    namespace: str
    running: tuple
    not_running: tuple


def _names(value, name):
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        raise PreflightConfigError(f'~{name} must be a list of names, got {value!r}')
    return tuple(value)


def parse_controller_check(params):
    """``~controllers/{namespace,running,not_running}`` of a ParamReader; None when unset."""
    namespace = params.get('controllers/namespace', '', str, allow_empty=True)
    running = _names(params.get('controllers/running', [], list), 'controllers/running')
    not_running = _names(params.get('controllers/not_running', [], list),
                         'controllers/not_running')
    if not namespace:
        if running or not_running:
            raise PreflightConfigError('~controllers/namespace is required with '
                                       '~controllers/running or not_running')
        return None
    if not namespace.startswith('/'):
        raise PreflightConfigError(f'~controllers/namespace must be absolute, got {namespace!r}')
    if set(running) & set(not_running):
        raise PreflightConfigError('~controllers/running and not_running share '
                                   f'{sorted(set(running) & set(not_running))}')
    return ControllerCheck(namespace.rstrip('/'), running, not_running)


def controller_results(check, states, error=None):
    """Judge ``states`` ({name: state} from list_controllers; None with ``error`` when the
    service could not be called): each of ``running`` running, none of ``not_running``."""
    where = f'{check.namespace}/controller_manager'
    if states is None:
        return [CheckResult(f'controllers in {check.namespace}', 'listed',
                            (error or 'no answer')[:28], False)]
    out = []
    for name in check.running:
        state = states.get(name, 'not loaded')
        out.append(CheckResult(f'controller {name} ({where})', 'running', state,
                               state == 'running'))
    for name in check.not_running:
        state = states.get(name, 'not loaded')
        out.append(CheckResult(f'controller {name} ({where})', 'not running', state,
                               state != 'running'))
    return out


def parse_single_parent_frames(value):
    """``~single_parent_frames``: frames that must have exactly one tf parent."""
    names = _names(value, 'single_parent_frames')
    if any(n.startswith('/') for n in names):
        raise PreflightConfigError(f'~single_parent_frames without a leading slash, got {value!r}')
    return names


def single_parent_result(frame, parents):
    """``parents``: the parent frames seen on /tf and /tf_static for ``frame``."""
    parents = sorted(parents)
    measured = 'no parent seen' if not parents else ', '.join(parents)
    return CheckResult(f'tf parents of {frame}', 'exactly one', measured[:28], len(parents) == 1)


# ---- PX4Flow sensors (issue 11): the parameters read back and the rate the node set --------
#: The firmware's BFLOW_RATE at boot: what a sensor sends when nobody set another rate.
PX4FLOW_BOOT_RATE_HZ = 10.0


@dataclass(frozen=True)
class Px4FlowCheck:
    """A PX4Flow sensor (``sensor``: its frame id, e.g. ``optic_fl``) and the twist topic the
    px4flow_node publishes for it: its firmware parameters must be read back as set, and
    ``topic`` must arrive at the rate the node configured, within ``rate_ratio`` = (low, high)
    of it. The sensor's status on /diagnostics is found by its name, whichever node drives
    it (one for all four sensors, launch/px4flow.launch, or one each)."""

    sensor: str
    topic: str
    rate_ratio: tuple = (0.8, 1.05)

    def matches(self, status_name):
        """Whether a /diagnostics status (``px4flow: PX4Flow optic_fl``) is this sensor's."""
        return status_name.endswith(': ' + px4flow_status_name(self.sensor))


def parse_px4flow_checks(entries, rate_ratio):
    """``~px4flow_sensors`` ([[sensor frame id, twist topic], ...]) and
    ``~px4flow_rate_ratio`` ([low, high]: measured / configured rate) to
    :class:`Px4FlowCheck`."""
    ok = (isinstance(rate_ratio, (list, tuple)) and len(rate_ratio) == 2
          and all(isinstance(r, (int, float)) and not isinstance(r, bool) and math.isfinite(r)
                  for r in rate_ratio) and 0 < rate_ratio[0] < rate_ratio[1])
    if not ok:
        raise PreflightConfigError(f'~px4flow_rate_ratio is [low, high] with 0 < low < high, '
                                   f'got {rate_ratio!r}')
    out = []
    for entry in entries or []:
        ok = (isinstance(entry, (list, tuple)) and len(entry) == 2
              and all(isinstance(e, str) and e for e in entry)
              and not entry[0].startswith('/') and entry[1].startswith('/'))
        if not ok:
            raise PreflightConfigError(f'~px4flow_sensors entries are [sensor frame id, '
                                       f'/twist_topic], e.g. [optic_fl, /optic_fl/twist], '
                                       f'got {entry!r}')
        out.append(Px4FlowCheck(entry[0], entry[1], (float(rate_ratio[0]),
                                                      float(rate_ratio[1]))))
    return out


def px4flow_status_values(msg_status, checks):
    """{sensor: {key: value}} of the PX4Flow sensors' statuses in one DiagnosticArray's
    ``status`` list (objects with ``name`` and ``values`` of ``key``/``value``)."""
    out = {}
    for status in msg_status:
        for check in checks:
            if check.matches(status.name):
                out[check.sensor] = {kv.key: kv.value for kv in status.values}
    return out


def configured_rate_hz(values):
    """The BFLOW_RATE a px4flow_node set (its ``configured rate (Hz)``), or the firmware's
    boot rate when it sets none; None when the value cannot be read."""
    text = values.get('configured rate (Hz)')
    if text is None:
        return None
    if text == 'not set':
        return PX4FLOW_BOOT_RATE_HZ
    try:
        return float(text)
    except ValueError:
        return None


def calibration_result(check, values):
    """The optic calibration the px4flow_node applies (its ``calibration scale`` and
    ``calibration yaw (deg)`` on /diagnostics) must be a real one: not none, and not the
    identity that config/optic_calibration.yaml holds until ``make calibrate`` has run on the
    robot. ``values``: the node's last /diagnostics key/values (None: none seen)."""
    label = f'px4flow {check.sensor} calibration'
    if values is None:
        return CheckResult(label, 'loaded', 'no diagnostics', False)
    scale = _float_or_none(values.get(DIAGNOSTIC_SCALE_KEY))
    yaw = _float_or_none(values.get(DIAGNOSTIC_YAW_KEY))
    if scale is None or yaw is None:
        return CheckResult(label, 'loaded', 'not reported', False)
    if scale == 1.0 and yaw == 0.0:
        return CheckResult(label, 'loaded', 'identity: make calibrate', False)
    return CheckResult(label, 'loaded', f'scale {scale:.4f}, yaw {yaw:.1f} deg', True)


def _float_or_none(text):
    try:
        value = float(text)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def px4flow_results(check, values, arrivals, window_s):
    """Judge one sensor: each ``param NAME`` confirmed (the value read back is the one set)
    and the twist rate over the window within ``rate_ratio`` of the configured rate.
    ``values``: its last /diagnostics key/values (None: none seen)."""
    name = check.sensor
    if values is None:
        return [CheckResult(f'px4flow {name} params', 'read back', 'no diagnostics', False),
                CheckResult(f'px4flow {name} rate', 'configured', 'no diagnostics', False)]
    out = []
    params = sorted(k for k in values if k.startswith('param '))
    if not params:
        out.append(CheckResult(f'px4flow {name} params', 'read back',
                               values.get('firmware params', 'none reported')[:28],
                               values.get('firmware params') == 'none wanted'))
    for key in params:
        text = str(values[key])
        wanted = text.split('want ', 1)[-1].split(',', 1)[0] if 'want ' in text else '?'
        state = text.split(':', 1)[0]
        got = text.split(', ', 1)[-1].split(' (', 1)[0] if ', ' in text else text
        out.append(CheckResult(f'px4flow {name} {key[6:]}', f'reads {wanted}',
                               f'{state}, {got}'[:28], state == 'confirmed'))
    rate = configured_rate_hz(values)
    low, high = check.rate_ratio
    measured = len(arrivals) / window_s
    if rate is None:
        out.append(CheckResult(f'px4flow {name} rate', 'configured', 'no configured rate',
                               False))
    else:
        out.append(CheckResult(f'px4flow {name} rate {check.topic}',
                               f'{low * rate:.0f}-{high * rate:.0f} Hz', f'{measured:.1f} Hz',
                               low * rate <= measured <= high * rate))
    return out
