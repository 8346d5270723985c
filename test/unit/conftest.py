"""pytest only (nose does not read this file): the unit tests on an interpreter without ROS.

`make test` runs test/unit a second time under Noetic's Python 3.8 (numpy 1.17.4, scipy 1.3.3;
requirements-py38.txt) with pytest, so that a construct newer than Python 3.8 or those versions
fails there. Debian's ROS 1 modules (rospy, genpy, the message packages, the package's own
generated messages) are built for python3.11 and the simulator's mujoco-core has no Python 3.8
build, so under that interpreter a test module that imports one of them, directly or through
src/, cannot be collected. Such a module is skipped, with the module it needs as the reason.

The rule is narrow on purpose: it applies only when this interpreter has no rospy at all, and
only to a test module whose import ends in ModuleNotFoundError for one of those modules. Any other
import error (a missing pip package, a TypeError or AttributeError from a newer-only construct,
a SyntaxError) is a collection error, counted as failed.
"""
import importlib.util
import re

import pytest

# Top-level modules that come from ROS 1 (Debian's python3-* ROS packages, or catkin's devel
# space for this package's messages) and are never installed into the Python 3.8 venv.
ROS_MODULE = re.compile(r'(ros\w*|gen(py|msg)|catkin\w*|tf|tf2_\w+|\w+_msgs|\w+_srvs'
                        r'|diagnostic_updater|message_filters|actionlib\w*|dynamic_reconfigure'
                        r'|assembly_line_nav\.(msg|srv))(\..*)?')
# Not ROS, but not installable under Python 3.8 either: used by the simulator only.
SIMULATOR_MODULE = re.compile(r'mujoco(\..*)?')

WITHOUT_ROS = importlib.util.find_spec('rospy') is None


def unavailable_reason(name):
    """Why module `name` cannot be imported on this interpreter, or None if it should be."""
    if not WITHOUT_ROS or not name:
        return None
    if ROS_MODULE.fullmatch(name):
        return (f'needs ROS module {name} (Debian builds ROS 1 for python3.11; '
                'not importable on this interpreter)')
    if SIMULATOR_MODULE.fullmatch(name):
        return f'needs {name} (the simulator\'s mujoco-core has no build for this interpreter)'
    return None


class _RosFreeModule(pytest.Module):
    def collect(self):
        try:
            return super().collect()
        except self.CollectError as error:
            missing = error.__cause__
            if isinstance(missing, ModuleNotFoundError):
                reason = unavailable_reason(missing.name)
                if reason:
                    pytest.skip(f'{self.path.name} {reason}', allow_module_level=True)
            raise


def pytest_pycollect_makemodule(module_path, parent):
    if WITHOUT_ROS:
        return _RosFreeModule.from_parent(parent, path=module_path)
    return None
