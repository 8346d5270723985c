"""The one check of a refused start-up configuration, shared by the unit tests.

Every node reads its parameters through ``ros.params`` and refuses a bad one with a
:class:`~assembly_line_nav.ros.params.ConfigError` whose message is one line naming the
parameter (the node prints it and exits with status 2). A test module imports this module as
``from . import refusals`` and binds what it reads, e.g.::

    def assert_refused(self, values, *fragments):
        return refusals.assert_refused(self, lambda: read_config(ParamReader(values)),
                                       *fragments)
"""
from assembly_line_nav.ros.params import ConfigError


def assert_refused(test, read, *fragments):
    """``read()`` must raise ConfigError with a one-line message that contains every one of
    ``fragments`` (the parameter's name, e.g. ``'~limits/max_linear_speed'``, and what the
    message must say about it); returns the message.

    :param test: the running unittest.TestCase, whose assertions report a failure.
    :param read: a callable without arguments that reads the configuration.
    """
    with test.assertRaises(ConfigError, msg=f'not refused (expected {fragments!r})') as ctx:
        read()
    message = str(ctx.exception)
    test.assertNotIn('\n', message, 'a refusal is one line')
    for fragment in fragments:
        test.assertIn(fragment, message)
    return message
