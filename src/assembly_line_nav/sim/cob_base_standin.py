"""Stand-ins for cob's controller manager (ros_canopen in /base) and halt_detector, from facts.

cob and ros_canopen are not installable here. These cores behave as config/cob/facts.yaml says
(issue 11 and the reference study); test/rostest/standin_cob_base wires them to ROS services and
topics for test/rostest/cob_bringup.test. Plain Python, time passed in.
"""
import math


def load_facts(path=None):
    """config/cob/facts.yaml as a dict."""
    import os

    import yaml

    from assembly_line_nav.common.package_paths import SOURCE_DIR
    path = path or os.path.join(SOURCE_DIR, 'config', 'cob', 'facts.yaml')
    with open(path) as f:
        return yaml.safe_load(f)


class ControllerManagerStandin:
    """load/switch/list of a ros_canopen controller manager, with the driver's halt/recover.

    ``params(name)`` returns the parameters of controller ``name`` in the manager's namespace
    (None when unset). Loading needs a ``type``; switching a controller on needs it loaded and,
    unless it is the joint_state_controller (no command interface), ``required_drive_mode``
    (issue 11: ros_canopen refuses to switch without it). A halted driver runs no controller.
    """

    def __init__(self, params, known_types, required_drive_mode=3):
        self.params = params
        self.known_types = set(known_types)
        self.required_drive_mode = required_drive_mode
        self.loaded = {}            # name -> type
        self.running = set()
        self.halted = False
        self.log = []               # (what, detail) of every call, in order

    def load(self, name):
        params = self.params(name)
        ok = (name not in self.loaded and isinstance(params, dict)
              and params.get('type') in self.known_types)
        if ok:
            self.loaded[name] = params['type']
        self.log.append(('load', name, ok))
        return ok

    def _may_start(self, name):
        if name not in self.loaded or self.halted:
            return False
        if self.loaded[name].startswith('joint_state_controller/'):
            return True
        return (self.params(name) or {}).get('required_drive_mode') == self.required_drive_mode

    def switch(self, start, stop, strict=True):
        can = [n for n in start if self._may_start(n)]
        ok = len(can) == len(start) and all(n in self.loaded for n in stop)
        if ok or not strict:
            self.running.difference_update(stop)
            self.running.update(can)
        self.log.append(('switch', (tuple(start), tuple(stop)), ok))
        return ok

    def states(self):
        """[(name, 'running' or 'stopped', type)] of the loaded controllers."""
        return [(n, 'running' if n in self.running else 'stopped', t)
                for n, t in sorted(self.loaded.items())]

    def halt(self):
        self.halted = True
        self.running.clear()
        self.log.append(('halt', '', True))
        return True

    def recover(self):
        self.halted = False
        self.log.append(('recover', '', True))
        return True


class HaltDetectorRule:
    """cob's halt_detector rules (issue 11; ref 2.4): HALT once no twist component has been above
    ``stop_threshold`` for ``stop_timeout``, or a wheel's steer_target_error has stayed above
    ``stuck_threshold`` for ``stuck_time``; after a halt, a twist above the threshold RECOVERs
    (driver/recover, then cob's switch of joint_state_controller and twist_controller)."""

    def __init__(self, stop_threshold, stop_timeout, stuck_threshold, stuck_time):
        self.stop_threshold = stop_threshold
        self.stop_timeout = stop_timeout
        self.stuck_threshold = stuck_threshold
        self.stuck_time = stuck_time
        self.halted = False
        self._last_motion = None
        self._stuck_since = None
        self._motion_after_halt = False

    def on_twist(self, now, components):
        if self._last_motion is None:
            self._last_motion = now
        if any(abs(c) > self.stop_threshold for c in components):
            self._last_motion = now
            self._motion_after_halt = self.halted

    def on_steer_errors(self, now, errors):
        if any(math.fabs(e) > self.stuck_threshold for e in errors):
            self._stuck_since = now if self._stuck_since is None else self._stuck_since
        else:
            self._stuck_since = None

    def decide(self, now):
        """'halt', 'recover' or None (the state changes with the decision)."""
        if self.halted:
            if self._motion_after_halt:
                self.halted, self._motion_after_halt = False, False
                return 'recover'
            return None
        stopped = self._last_motion is not None and now - self._last_motion >= self.stop_timeout
        stuck = self._stuck_since is not None and now - self._stuck_since >= self.stuck_time
        if stopped or stuck:
            self.halted = True
            return 'halt'
        return None
