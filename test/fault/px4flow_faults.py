"""Fault suite part 3: the real px4flow_node on a pseudo-terminal, with device faults.

The device is this module's own: a thread writes OPTICAL_FLOW frames encoded by pymavlink (its
MAVLink 1 dialect, as the PX4Flow firmware sends; OPTICAL_FLOW only and no parameters, as an
older firmware, so the node runs with ``~configure_firmware`` false) at 100 Hz on a pty whose
symlink is the node's ``~port``, with a 1 Hz HEARTBEAT, for a known ground velocity (flow =
10 f v T / h deci-pixels, rounded per frame, ``time_usec`` on the nominal 10 ms grid). Phases,
in order, on one node (``~mount_height_m`` given, so the expected velocity does not depend on
the URDF):

* **stream**: every 10th flow frame lost on the wire and a HEARTBEAT sent in its place (issue
  10 item 1): every twist must carry the velocity sent (a halved one is a wrong twist);
* **unplug**: the pty is closed and its link removed, then a new pty is made at the link; the
  link must be reported down (ERROR), no twist may arrive while unplugged, and the first twist
  after the replug must come within the node's largest reconnect backoff plus a margin;
* **hang**: the device stays silent with its port open: twists stop, ``/diagnostics`` goes
  WARN or ERROR within the stale timeout plus a margin, the node reopens the silent port
  (``~silence_timeout_s``), and twists come back when the device talks again;
* **stuck seq**: the sequence number never advances and every 10th frame is lost: the node
  must give right twists from the sensor's own ``time_usec`` or say WARN/ERROR, and no wrong one
  (issue 10 item 3);
* **sigint**: the node above and then fresh nodes on a streaming device are stopped with SIGINT
  while they publish: each must exit 0 without a traceback within the stop limit (issue 10
  item 4).
"""

import os
import random
import signal
import subprocess
import sys
import threading
import time

from fault_common import PtyPort
from pymavlink.dialects.v10 import common as mavlink1

COLUMNS = ('phase', 'frames', 'twists', 'wrong', 'diag', 'time (s)', 'limit (s)', 'exit codes')
HEIGHT_M = 0.2
FOCAL_PX = 666.67
VELOCITY = (0.2, -0.1)
PERIOD_S = 0.01
#: a twist further than this from the velocity sent is wrong (rounding to deci-pixels gives
#: at most 1.5 mm/s at 0.2 m/s; a halved or doubled velocity is 100 mm/s off)
TOLERANCE_MPS = 0.005
BACKOFF_MIN_S = 0.05
BACKOFF_MAX_S = 0.4
SILENCE_TIMEOUT_S = 1.0
STALE_TIMEOUT_S = 0.5
DIAG_PERIOD_S = 0.2
#: scheduling slack on a loaded 2-core machine, added to every time limit
SLACK_S = 0.6
STOP_LIMIT_S = 10.0
#: twists of the frames sent in a phase are counted this much later than the frames (a frame
#: reaches the suite as a twist within milliseconds; 0.1 s covers a loaded machine)
LAG_S = 0.1
OK, WARN, ERROR = 0, 1, 2
LEVEL_NAMES = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}


class FlowDevice:
    """A PX4Flow on a pty: pymavlink frames from a thread, with faults switched by the suite."""

    def __init__(self, link, seed):
        self.port = PtyPort(link)
        self.rng = random.Random(seed)
        self.mav = mavlink1.MAVLink(None, srcSystem=81, srcComponent=50)
        self.lock = threading.Lock()
        self.silent = False
        self.stuck_seq = None     # a fixed sequence number, or None
        self.lose_every = 0       # every n-th flow frame is lost on the wire (0: none)
        self.seq = 0
        self.frame = 0
        self.sent = 0
        self.lost = 0
        self.running = True
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _pack(self, msg):
        self.mav.seq = self.stuck_seq if self.stuck_seq is not None else self.seq & 0xFF
        self.seq += 1
        return msg.pack(self.mav)

    def _flow_frame(self):
        scale = 10.0 * FOCAL_PX * PERIOD_S / HEIGHT_M
        fx, fy = (round(v * scale) for v in VELOCITY)
        msg = mavlink1.MAVLink_optical_flow_message(
            time_usec=1_000_000 + self.frame * round(PERIOD_S * 1e6), sensor_id=0,
            flow_x=fx, flow_y=fy, flow_comp_m_x=0.0, flow_comp_m_y=0.0, quality=200,
            ground_distance=0.0)
        return self._pack(msg)

    def _run(self):
        start = time.monotonic()
        while self.running:
            self.frame += 1
            with self.lock:
                if not self.silent and self.port.plugged:
                    lose = self.lose_every and self.frame % self.lose_every == 0
                    data = self._flow_frame()
                    if lose:
                        self.lost += 1
                        data = self._pack(mavlink1.MAVLink_heartbeat_message(
                            type=0, autopilot=0, base_mode=0, custom_mode=0, system_status=4,
                            mavlink_version=3))
                    else:
                        self.sent += 1
                        if self.frame % 100 == 50:
                            data += self._pack(mavlink1.MAVLink_heartbeat_message(
                                type=0, autopilot=0, base_mode=0, custom_mode=0,
                                system_status=4, mavlink_version=3))
                    self.port.write(data)
            delay = start + self.frame * PERIOD_S - time.monotonic()
            if delay > 0:
                time.sleep(delay)

    def counts(self):
        with self.lock:
            return self.sent, self.lost

    def unplug(self):
        with self.lock:
            self.port.unplug()

    def replug(self):
        with self.lock:
            self.port.plug()

    def close(self):
        self.running = False
        self.thread.join(2.0)
        self.port.close()


class Listener:
    """The suite's own rospy node: twists and diagnostics of the nodes under test."""

    def __init__(self, env):
        os.environ.update({k: env[k] for k in ('ROS_MASTER_URI', 'ROS_LOG_DIR', 'ROS_HOME',
                                               'ROS_IP')})
        import rospy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import TwistWithCovarianceStamped
        self.rospy = rospy
        rospy.init_node('fault_suite', anonymous=True, disable_signals=True)
        self.lock = threading.Lock()
        self.twists = {}     # topic -> [(receive monotonic, vx, vy, latency s)]
        self.diags = []      # (receive monotonic, name, level, message, values)
        self.subs = [rospy.Subscriber('/diagnostics', DiagnosticArray, self._on_diag,
                                      queue_size=50)]
        self._twist_type = TwistWithCovarianceStamped

    def watch(self, topic):
        with self.lock:
            self.twists.setdefault(topic, [])
        self.subs.append(self.rospy.Subscriber(topic, self._twist_type, self._on_twist,
                                               callback_args=topic, queue_size=500))

    def _on_twist(self, msg, topic):
        now = time.monotonic()
        latency = self.rospy.get_time() - msg.header.stamp.to_sec()
        with self.lock:
            self.twists[topic].append((now, msg.twist.twist.linear.x, msg.twist.twist.linear.y,
                                       latency))

    def _on_diag(self, msg):
        now = time.monotonic()
        with self.lock:
            for s in msg.status:
                self.diags.append((now, s.name, s.level, s.message,
                                   {kv.key: kv.value for kv in s.values}))

    def twists_between(self, topic, t0, t1=float('inf')):
        with self.lock:
            return [t for t in self.twists[topic] if t0 <= t[0] < t1]

    def diags_between(self, name, t0, t1=float('inf')):
        with self.lock:
            return [d for d in self.diags if name in d[1] and t0 <= d[0] < t1]

    def close(self):
        for sub in self.subs:
            sub.unregister()
        self.rospy.signal_shutdown('fault suite done')


def wait_until(predicate, timeout):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.01)
    return predicate()


def wrong(twists):
    return sum(1 for _, vx, vy, _ in twists
               if abs(vx - VELOCITY[0]) > TOLERANCE_MPS or abs(vy - VELOCITY[1]) > TOLERANCE_MPS)


def start_node(root, env, ns, link, frame_id, log_path):
    args = [sys.executable, os.path.join(root, 'scripts', 'px4flow_node'), '__name:=px4flow',
            f'__ns:={ns}', f'_port:={link}', f'_frame_id:={frame_id}',
            f'_mount_height_m:={HEIGHT_M}', f'_focal_length_px:={FOCAL_PX}',
            f'_reconnect_backoff_min_s:={BACKOFF_MIN_S}',
            f'_reconnect_backoff_max_s:={BACKOFF_MAX_S}',
            f'_silence_timeout_s:={SILENCE_TIMEOUT_S}', f'_stale_timeout_s:={STALE_TIMEOUT_S}',
            f'_diagnostic_period:={DIAG_PERIOD_S}',
            # this device is an OPTICAL_FLOW-only sensor that answers no PARAM_SET (older
            # firmware): the node leaves it as it is (the firmware model is tested elsewhere)
            '_configure_firmware:=false']
    log = open(log_path, 'w')  # noqa: SIM115 - closed by stop_node
    proc = subprocess.Popen(args, env=env, stdout=log, stderr=subprocess.STDOUT)
    proc.log = log
    return proc


def stop_node(proc, limit_s):
    """SIGINT ``proc``: (exit code or 'hang', traceback in its output, seconds to exit)."""
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(limit_s)
        rc = proc.returncode
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        rc = 'hang'
    elapsed = time.monotonic() - t0
    proc.log.close()
    with open(proc.log.name) as f:
        out = f.read()
    return rc, 'Traceback' in out, elapsed, out


def level_text(diag, width=44):
    if diag is None:
        return 'none'
    text = f'{LEVEL_NAMES.get(diag[2], diag[2])}: {diag[3]}'
    return text if len(text) <= width else text[:width - 3] + '...'


class Run:
    def __init__(self, part, listener, device, topic, name):
        self.part, self.listener, self.device = part, listener, device
        self.topic, self.name = topic, name

    def phase_stream(self, seconds):
        part, device = self.part, self.device
        device.lose_every = 10
        time.sleep(0.3)
        t0 = time.monotonic()
        s0, l0 = device.counts()
        time.sleep(seconds)
        t1 = time.monotonic()
        s1, l1 = device.counts()
        device.lose_every = 0
        time.sleep(LAG_S)
        twists = self.listener.twists_between(self.topic, t0 + LAG_S, t1 + LAG_S)
        diag = self.last_diag(t0)
        sent = s1 - s0
        bad = wrong(twists)
        latency = max((t[3] for t in twists), default=float('nan'))
        part.add_row(phase=f'stream (1 in 10 lost, {l1 - l0} heartbeats in their place)',
                     frames=sent, twists=len(twists), wrong=bad, diag=level_text(diag),
                     **{'time (s)': f'{latency:.3f} max latency', 'limit (s)': '',
                        'exit codes': ''})
        part.check(bad == 0, f'stream: {bad} twists with a wrong velocity (a lost frame '
                   'before a heartbeat)')
        part.check(len(twists) >= 0.9 * sent, f'stream: {len(twists)} twists of {sent} frames')
        part.check(diag is not None and diag[2] == OK, f'stream: diagnostics {level_text(diag)}')

    def last_diag(self, t0):
        diags = self.listener.diags_between(self.name, t0)
        return diags[-1] if diags else None

    def phase_unplug(self, cycle, down_s):
        part, device, listener = self.part, self.device, self.listener
        limit = BACKOFF_MAX_S + SLACK_S
        t_unplug = time.monotonic()
        device.unplug()
        error = wait_until(lambda: any(d[2] == ERROR for d in
                                       listener.diags_between(self.name, t_unplug)), 3.0)
        t_error = time.monotonic() - t_unplug
        time.sleep(max(0.0, down_s - (time.monotonic() - t_unplug)))
        during = listener.twists_between(self.topic, t_unplug + 0.1)
        t_replug = time.monotonic()
        device.replug()
        back = wait_until(lambda: listener.twists_between(self.topic, t_replug), 5.0)
        twists = listener.twists_between(self.topic, t_replug)
        reconnect = twists[0][0] - t_replug if back else float('inf')
        time.sleep(0.5)
        after = listener.twists_between(self.topic, t_replug)
        part.add_row(phase=f'unplug {cycle} ({down_s:.1f} s)', frames='', twists=len(during),
                     wrong=wrong(after), diag=f'ERROR after {t_error:.2f} s' if error
                     else 'no ERROR', **{'time (s)': f'{reconnect:.3f} reconnect',
                                         'limit (s)': f'{limit:.2f}', 'exit codes': ''})
        part.check(error, f'unplug {cycle}: the link was never reported down (ERROR)')
        part.check(not during, f'unplug {cycle}: {len(during)} twists while unplugged')
        part.check(reconnect <= limit, f'unplug {cycle}: reconnected after {reconnect:.2f} s, '
                   f'the backoff allows {BACKOFF_MAX_S} s (+{SLACK_S} s slack)')
        part.check(wrong(after) == 0, f'unplug {cycle}: wrong twists after the replug')
        return reconnect

    def phase_hang(self, silent_s):
        part, device, listener = self.part, self.device, self.listener
        limit = STALE_TIMEOUT_S + DIAG_PERIOD_S + SLACK_S
        reopens0 = self.diag_value('silence reopens')
        t_hang = time.monotonic()
        device.silent = True
        warned = wait_until(lambda: any(d[2] in (WARN, ERROR) for d in
                                        listener.diags_between(self.name, t_hang)), 3.0)
        warn_diag = next((d for d in listener.diags_between(self.name, t_hang)
                          if d[2] in (WARN, ERROR)), None)
        t_warn = warn_diag[0] - t_hang if warn_diag else float('inf')
        time.sleep(max(0.0, silent_s - (time.monotonic() - t_hang)))
        during = listener.twists_between(self.topic, t_hang + 0.1)
        reopens = self.diag_value('silence reopens')
        t_resume = time.monotonic()
        device.silent = False
        back = wait_until(lambda: listener.twists_between(self.topic, t_resume), 5.0)
        twists = listener.twists_between(self.topic, t_resume)
        resume = twists[0][0] - t_resume if back else float('inf')
        reopened = (reopens is not None and reopens0 is not None
                    and int(reopens) > int(reopens0))
        part.add_row(phase=f'hang ({silent_s:.1f} s silent, port open)', frames='',
                     twists=len(during), wrong=wrong(twists), diag=level_text(warn_diag)
                     + f' after {t_warn:.2f} s' + ('; reopened' if reopened else ''),
                     **{'time (s)': f'{resume:.3f} resume', 'limit (s)': f'{limit:.2f}',
                        'exit codes': ''})
        part.check(warned and t_warn <= limit, f'hang: no WARN/ERROR within {limit:.2f} s '
                   f'({level_text(warn_diag)} after {t_warn:.2f} s)')
        part.check(not during, f'hang: {len(during)} twists while the device was silent')
        part.check(reopened, f'hang: the silent port was not reopened after '
                   f'{SILENCE_TIMEOUT_S} s (silence reopens {reopens0} -> {reopens})')
        part.check(resume <= BACKOFF_MAX_S + SLACK_S, f'hang: twists back after {resume:.2f} s')

    def diag_value(self, key):
        diags = self.listener.diags_between(self.name, 0.0)
        return diags[-1][4].get(key) if diags else None

    def phase_stuck(self, seconds):
        part, device = self.part, self.device
        device.stuck_seq = 42
        device.lose_every = 10
        time.sleep(0.5)
        t0 = time.monotonic()
        s0, _ = device.counts()
        time.sleep(seconds)
        t1 = time.monotonic()
        s1, _ = device.counts()
        device.stuck_seq = None
        device.lose_every = 0
        time.sleep(LAG_S)
        twists = self.listener.twists_between(self.topic, t0 + LAG_S, t1 + LAG_S)
        diags = self.listener.diags_between(self.name, t0 + 0.5, t1)
        flagged = [d for d in diags if d[2] in (WARN, ERROR)]
        sent = s1 - s0
        bad = wrong(twists)
        good_twists = len(twists) >= 0.8 * sent and bad == 0
        part.add_row(phase='stuck seq (always 42, 1 in 10 lost)', frames=sent,
                     twists=len(twists), wrong=bad, diag=level_text(flagged[-1] if flagged
                                                                    else self.last_diag(t0)),
                     **{'time (s)': '', 'limit (s)': '', 'exit codes': ''})
        part.check(bad == 0, f'stuck seq: {bad} twists with a wrong velocity')
        part.check(good_twists or flagged, 'stuck seq: neither twists from time_usec nor '
                   'WARN/ERROR on /diagnostics')


def run(part, root, env, listener, cycles, unplugs, tmp):
    link = os.path.join(tmp, 'px4flow_fault')
    topic = '/fault_flow/twist'
    listener.watch(topic)
    listener.watch('/fault_sigint/twist')
    device = FlowDevice(link, seed=1)
    outcomes = []
    proc = None
    try:
        proc = start_node(root, env, '/fault_flow', link, 'optic_fl',
                          os.path.join(tmp, 'px4flow_main.log'))
        if not wait_until(lambda: len(listener.twists_between(topic, 0.0)) > 20, 30.0):
            rc, _, _, out = stop_node(proc, STOP_LIMIT_S)
            proc = None
            part.check(False, f'px4flow_node never streamed (exit {rc}): {out[-800:]}')
            return
        run_ = Run(part, listener, device, topic, 'optic_fl')
        run_.phase_stream(3.0)
        reconnects = [run_.phase_unplug(i + 1, 1.0 + 0.5 * (i % 3)) for i in range(unplugs)]
        run_.phase_hang(SILENCE_TIMEOUT_S + 1.0)
        run_.phase_stuck(3.0)
        outcomes.append(stop_node(proc, STOP_LIMIT_S)[:3])
        proc = None
        part.note(f'reconnect times (s): {", ".join(f"{r:.3f}" for r in reconnects)}')
    finally:
        if proc is not None:   # the part failed under it: do not leave it running
            stop_node(proc, STOP_LIMIT_S)
        device.close()
    sigint_cycles(part, root, env, listener, cycles - 1, tmp, outcomes)


def sigint_cycles(part, root, env, listener, n, tmp, outcomes):
    link = os.path.join(tmp, 'px4flow_sigint')
    topic = '/fault_sigint/twist'
    device = FlowDevice(link, seed=2)
    rng = random.Random(5)
    never = 0
    proc = None
    try:
        for i in range(n):
            t0 = time.monotonic()
            proc = start_node(root, env, '/fault_sigint', link, 'optic_fr',
                              os.path.join(tmp, f'px4flow_sigint_{i}.log'))
            if not wait_until(lambda t0=t0: len(listener.twists_between(topic, t0)) >= 5, 30.0):
                never += 1
            time.sleep(rng.uniform(0.0, 0.3))
            outcomes.append(stop_node(proc, STOP_LIMIT_S)[:3])
            proc = None
    finally:
        if proc is not None:
            stop_node(proc, STOP_LIMIT_S)
        device.close()
    codes = {}
    for rc, _, _ in outcomes:
        codes[rc] = codes.get(rc, 0) + 1
    tracebacks = sum(1 for _, trace, _ in outcomes if trace)
    slowest = max((t for _, _, t in outcomes), default=float('nan'))
    clean = sum(1 for rc, trace, _ in outcomes if rc == 0 and not trace)
    part.add_row(phase=f'sigint x{len(outcomes)} while streaming', frames='',
                 twists='', wrong='', diag=f'{tracebacks} tracebacks',
                 **{'time (s)': f'{slowest:.2f} slowest stop', 'limit (s)': f'{STOP_LIMIT_S}',
                    'exit codes': ', '.join(f'{k}: {v}' for k, v in sorted(
                        codes.items(), key=lambda kv: str(kv[0])))})
    part.check(clean == len(outcomes), f'sigint: {clean} of {len(outcomes)} stops clean '
               f'(exit 0, no traceback, within {STOP_LIMIT_S} s): {codes}')
    part.check(never == 0, f'sigint: {never} nodes never streamed before the SIGINT')
