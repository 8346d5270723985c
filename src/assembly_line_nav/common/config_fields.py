"""Building a parameter dataclass from a ROS parameter dictionary, with errors that say what to
fix: unknown keys (typos) are named next to the known ones, non-numbers are refused."""
from dataclasses import fields


def numeric_dataclass_from_dict(cls, values, error_cls, what):
    """``cls(**values)`` with every value converted to float.

    :param cls: a dataclass whose fields are all numbers
    :param values: dict from the parameter server
    :param error_cls: the exception class to raise (a ValueError subclass)
    :param what: the parameters' owner, for the message (e.g. ``'controller'``)
    """
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise error_cls(f'unknown {what} parameters {unknown}; known: {sorted(known)}')
    try:
        return cls(**{k: float(v) for k, v in values.items()})
    except (TypeError, ValueError) as exc:
        raise error_cls(f'{what} parameters must be numbers: {exc}') from None
