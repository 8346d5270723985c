"""Files the localization nodes read at start-up, with errors that name the parameter.

A missing or malformed file named by a parameter is a bad configuration: the node stops with
one line naming the parameter, the path and what is wrong (ros.params.ConfigError).
"""
import yaml

from assembly_line_nav.common.line_world import World, WorldConfigError
from assembly_line_nav.localization.map_io import MapFormatError, load_map
from assembly_line_nav.ros.params import ConfigError


def load_world(param, path):
    """line_world.World from ``path``, given by the parameter ``~param``; ConfigError."""
    try:
        return World.load(path)
    except OSError as exc:
        raise ConfigError(f'~{param}: cannot read {path!r}: {exc.strerror or exc}') from None
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(f'~{param}: {path!r} is not valid YAML ({first})') from None
    except WorldConfigError as exc:
        raise ConfigError(f'~{param}: {path!r} is not a hall description: {exc}') from None


def load_saved_map(param, path):
    """map_io.LoadedMap from the map_server YAML ``path`` given by ``~param``; ConfigError."""
    try:
        return load_map(path)
    except MapFormatError as exc:
        raise ConfigError(f'~{param}: {" ".join(str(exc).split())}') from None
