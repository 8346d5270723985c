"""Mapping of the controller's WheelCommands onto a ros_control joint-group command vector.

On a real Rob@Work 3 the eight joints are driven through ros_control (cob_canopen). Our
controller replaces cob's twist_controller; a ``velocity_controllers/JointGroupVelocityController``
over the eight joints takes its set-points as one Float64MultiArray in the group's joint order.
"""
import numpy as np


class DriveInterfaceError(ValueError):
    """A wheel command does not name every joint of the group, or holds a non-finite value."""


def group_velocity_vector(joint_order, steer_names, steer_velocity, drive_names,
                          drive_velocity):
    """Velocities (len(joint_order),) in the group's order, matched by joint name."""
    values = dict(zip(steer_names, steer_velocity, strict=True))
    values.update(zip(drive_names, drive_velocity, strict=True))
    missing = [j for j in joint_order if j not in values]
    if missing:
        raise DriveInterfaceError(f'wheel command lacks joints {missing}')
    out = np.array([values[j] for j in joint_order], dtype=float)
    if not np.all(np.isfinite(out)):
        raise DriveInterfaceError('wheel command holds a non-finite velocity')
    return out
