"""One typed reader of a node's private parameters, one ConfigError, one exit status.

A node reads every parameter through a :class:`ParamReader` at start-up and then calls
:meth:`ParamReader.check_unknown`, so that a mistyped name (``limts/max_linear_speed``) stops the
node instead of being ignored. Values are checked strictly: a bool is only ``true``/``false``
(not ``"false"``, not 1), an int is no bool and no fraction, a float is a finite number (no
bool, no string, no NaN, no infinity unless asked for), with optional bounds and choices. Every
error is one line that names the parameter and says what is allowed.

The reader works on a plain dict (tests need no master); :meth:`ParamReader.from_ros` takes the
node's ``~`` namespace.
"""
import math
import sys

#: Exit status of every node that a bad configuration stops at start-up.
CONFIG_EXIT_STATUS = 2

#: ``default`` for a parameter that has none: leaving it out is a ConfigError.
REQUIRED = object()

#: The /diagnostics report period that diagnostic_updater reads, a private parameter of every
#: node with an updater (:func:`assembly_line_nav.ros.node.diagnostic_updater_for`).
DIAGNOSTIC_PERIOD_PARAM = 'diagnostic_period'
#: Its default, diagnostic_updater's own, s.
DEFAULT_DIAGNOSTIC_PERIOD_S = 1.0


class ConfigError(ValueError):
    """A parameter is missing, mistyped or out of range; the message says what to fix."""


def _describe(kind):
    return {bool: 'true or false', int: 'an integer', float: 'a finite number',
            str: 'a string', list: 'a list', dict: 'a mapping'}.get(kind, kind.__name__)


def coerce(name, value, kind, *, low=None, high=None, low_inclusive=True, high_inclusive=True,
           choices=None, allow_inf=False, allow_empty=False, unit=''):
    """``value`` checked as a ``kind`` parameter ``~name``; raises ConfigError."""
    def fail(what):
        raise ConfigError(f'~{name} must be {what}, got {value!r}')

    if kind is bool:
        if not isinstance(value, bool):
            fail('true or false')
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            fail('an integer')
        if isinstance(value, float) and not (math.isfinite(value) and value.is_integer()):
            fail('an integer')
        value = int(value)
    elif kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            fail('a number' + (f' ({unit})' if unit else ''))
        value = float(value)
        if math.isnan(value) or (math.isinf(value) and not allow_inf):
            fail('a finite number' + (f' ({unit})' if unit else ''))
    elif kind is str:
        if not isinstance(value, str):
            fail('a string')
        if not value and not allow_empty:
            fail('a non-empty string')
    elif not isinstance(value, kind):
        fail(_describe(kind))
    if choices is not None and value not in choices:
        fail('one of ' + ', '.join(repr(c) for c in choices))
    if low is not None or high is not None:
        below = low is not None and (value < low if low_inclusive else value <= low)
        above = high is not None and (value > high if high_inclusive else value >= high)
        if below or above:
            lo = '' if low is None else f'{"[" if low_inclusive else "("}{low}'
            hi = '' if high is None else f'{high}{"]" if high_inclusive else ")"}'
            if low is None:
                what = f'{"<=" if high_inclusive else "<"} {high}'
            elif high is None:
                what = f'{">=" if low_inclusive else ">"} {low}'
            else:
                what = f'in {lo}, {hi}'
            fail(what + (f' {unit}' if unit else ''))
    return value


def _leaves(values, prefix=''):
    """'group/key' paths of every value in a nested mapping."""
    for key, value in values.items():
        path = f'{prefix}{key}'
        if isinstance(value, dict):
            yield from _leaves(value, path + '/')   # an empty group sets nothing
        else:
            yield path


class ParamReader:
    """Typed access to one node's private parameters (a nested dict, names as 'group/key')."""

    def __init__(self, values, ignore=()):
        if not isinstance(values, dict):
            raise ConfigError(f'the private parameters must be a mapping, got {values!r}')
        self._values = values
        self._read = set()
        self._ignore = set(ignore)

    @classmethod
    def from_ros(cls, ignore=()):
        """The reader of this node's ``~`` namespace (rospy must be initialised)."""
        import rospy
        return cls(rospy.get_param('~', {}), ignore=ignore)

    def has(self, name):
        return self._lookup(name)[0]

    def _lookup(self, name):
        node = self._values
        for part in name.split('/'):
            if not isinstance(node, dict) or part not in node:
                return False, None
            node = node[part]
        return True, node

    def get(self, name, default, kind, **checks):
        """The parameter ``~name`` (``default`` when unset) checked by :func:`coerce`."""
        self._read.add(name)
        found, value = self._lookup(name)
        if not found:
            if default is REQUIRED:
                raise ConfigError(f'~{name} is required ({_describe(kind)})')
            value = default
            if value is None:
                return None
        return coerce(name, value, kind, **checks)

    def check_unknown(self):
        """ConfigError naming the parameters that were set but never read (mistyped names)."""
        unknown = []
        for path in _leaves(self._values):
            parts = path.split('/')
            prefixes = {'/'.join(parts[:i]) for i in range(1, len(parts) + 1)}
            if not prefixes & (self._read | self._ignore):
                unknown.append(path)
        if unknown:
            known = ', '.join(sorted(self._read))
            raise ConfigError(f'unknown parameter{"s" if len(unknown) > 1 else ""} '
                              + ', '.join(f'~{u}' for u in sorted(unknown))
                              + f' (known: {known})')


def read_diagnostic_period(reader):
    """``~diagnostic_period`` (float, s, > 0, default 1.0): the /diagnostics report period."""
    return reader.get(DIAGNOSTIC_PERIOD_PARAM, DEFAULT_DIAGNOSTIC_PERIOD_S, float, low=0.0,
                      low_inclusive=False, unit='s')


def exit_on_config_error(exc, log=None):
    """Log one fatal line for a bad configuration and exit with CONFIG_EXIT_STATUS."""
    message = f'bad configuration: {exc}'
    if log is None:
        import rospy
        log = rospy.logfatal
    log(message)
    sys.exit(CONFIG_EXIT_STATUS)
