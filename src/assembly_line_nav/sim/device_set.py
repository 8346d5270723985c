"""line_sim's simulated serial devices and their ``~device_faults`` schedule, as plain Python.

:class:`DeviceSet` holds the devices by name (``optic_fl`` .. ``optic_fr``, ``surface_encoder``)
made by an injected factory, drives them with the simulation's truth every cycle, and runs the
fault state machine on sim time: a fault starts when ``start_s <= t`` and ends when
``t >= end_s`` (:meth:`DeviceFault.active`); ``unplug`` closes the device (pty and link gone)
and the factory makes a new one on the same link when it ends, ``silent`` mutes it (port open,
nothing sent), ``corrupt`` breaks every flow frame's checksum. A fault on a device that is
unplugged at that moment changes nothing.

:func:`device_factory` makes the real pty devices: each simulated PX4Flow gets the height of
its optic frame above the floor from the robot description (one source) and the noise sigma
from line_sim's configuration.
"""
import os
from collections import namedtuple

from assembly_line_nav.common.robot_geometry import OPTIC_NAMES

from .sim_params import FAULT_CORRUPT, FAULT_SILENT, FAULT_UNPLUG

ENCODER_NAME = 'surface_encoder'

#: One fault switching on (``on`` True) or off at sim time ``t`` (for the log).
FaultEvent = namedtuple('FaultEvent', 'fault on t')

# seed offsets of the devices' noise streams (kept: runs repeat with the same seed)
PX4FLOW_SEED_OFFSET = 101
ENCODER_SEED_OFFSET = 211


def optic_heights(geometry, names=OPTIC_NAMES):
    """{optic frame: its height above the floor (m)} from the robot description: the z of the
    frame in base_footprint, which lies on the floor."""
    return {name: float(geometry.frame(name).xyz[2]) for name in names}


def device_factory(device_dir, seed, optic_heights_m, noise_sigma_mps, devices_module=None,
                   rate_hz=None, scale_error=None, board_yaw_deg=None):
    """``make(name)``: a new simulated device at ``<device_dir>/<name>``.

    Each PX4Flow is made as booted: its firmware parameters at their defaults (BFLOW_RATE =
    ``rate_hz``), whatever a host set on the previous one is forgotten (a replug is a boot).

    :param optic_heights_m: {optic frame: mount height above the floor, m} (:func:`optic_heights`).
    :param noise_sigma_mps: the PX4Flows' velocity noise (1 sigma, m/s) at full texture.
    :param devices_module: where SimulatedPX4Flow / SimulatedEncoderDevice come from (tests).
    :param rate_hz: the PX4Flows' BFLOW_RATE at boot, Hz (None: the device's own default,
        the firmware's 10 Hz); line_sim passes ``~px4flow_rate_hz``.
    :param scale_error: {optic frame: relative scale error} (``~px4flow_scale_error``; a frame
        left out: 0).
    :param board_yaw_deg: {optic frame: board yaw about its z axis, deg}
        (``~px4flow_board_yaw_deg``; a frame left out: 0).
    """
    if devices_module is None:
        from assembly_line_nav.sim import serial_devices as devices_module
    scale_error = dict(scale_error or {})
    board_yaw_deg = dict(board_yaw_deg or {})
    extra = {} if rate_hz is None else {'rate_hz': rate_hz}

    def make(name):
        path = os.path.join(device_dir, name)
        if name == ENCODER_NAME:
            return devices_module.SimulatedEncoderDevice(path, seed + ENCODER_SEED_OFFSET)
        return devices_module.SimulatedPX4Flow(
            path, seed + PX4FLOW_SEED_OFFSET + OPTIC_NAMES.index(name),
            mount_height_m=optic_heights_m[name], noise_sigma_mps=noise_sigma_mps,
            scale_error=scale_error.get(name, 0.0), board_yaw_deg=board_yaw_deg.get(name, 0.0),
            **extra)
    return make


class DeviceSet:
    """The simulated devices by name and the fault schedule over them.

    :param names: the devices to make at start (PX4Flows first, then the encoder if any).
    :param make: ``make(name) -> device``, called for each at start and at each replug.
    :param faults: DeviceFault entries, applied in the order given.
    """

    def __init__(self, names, make, faults=()):
        self._make = make
        self.faults = tuple(faults)
        self._on = [False] * len(self.faults)
        self.devices = {}
        for name in names:
            self.devices[name] = make(name)

    def get(self, name):
        return self.devices.get(name)

    def apply_faults(self, t):
        """Start and end the faults due at sim time ``t``; the FaultEvents of those that
        switched."""
        events = []
        for k, fault in enumerate(self.faults):
            on = fault.active(t)
            if on == self._on[k]:
                continue
            self._on[k] = on
            self._switch(fault, on)
            events.append(FaultEvent(fault, on, t))
        return events

    def _switch(self, fault, on):
        dev = self.devices.get(fault.device)
        if fault.kind == FAULT_UNPLUG:
            if on:
                if dev is not None:
                    dev.close()
                self.devices.pop(fault.device, None)
            else:
                if dev is not None:     # replugged meanwhile (overlapping unplugs)
                    dev.close()
                self.devices[fault.device] = self._make(fault.device)
        elif dev is not None and fault.kind == FAULT_SILENT:
            dev.muted = on
        elif dev is not None and fault.kind == FAULT_CORRUPT:
            dev.corrupt_all = on

    def update(self, t, sim, texture_quality_at):
        """Apply the faults due at ``t``, then feed every device the truth of ``sim`` (a
        LineSimulation): each PX4Flow the floor's velocity relative to its optic frame and the
        floor texture under it, the encoder the belt speed. Returns the FaultEvents."""
        events = self.apply_faults(t) if self.faults else []
        for name, dev in self.devices.items():
            if name == ENCODER_NAME:
                dev.update(t, sim.belt_speed())
                continue
            rel = sim.ground_velocity_in_frame(name)
            pos, _ = sim.frame_pose(name)
            dev.update(t, rel[:2].copy(), texture_quality_at(pos[0], pos[1]))
        return events

    def close(self):
        """Unplug every device; the OSErrors of those that failed to close."""
        errors = []
        for dev in self.devices.values():
            try:
                dev.close()
            except OSError as exc:
                errors.append(exc)
        self.devices = {}
        return errors
