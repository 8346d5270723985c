"""line_sim's simulated devices and their fault schedule (sim.device_set), with fake devices."""
import os
import shutil
import tempfile
import unittest

import numpy as np

from assembly_line_nav.common.robot_geometry import OPTIC_NAMES, default_urdf_path, load_urdf
from assembly_line_nav.sim.device_set import (
    ENCODER_NAME,
    DeviceSet,
    device_factory,
    optic_heights,
)
from assembly_line_nav.sim.sim_params import DeviceFault


class FakeDevice:
    def __init__(self, name, serial):
        self.name, self.serial = name, serial
        self.closed = False
        self.muted = False
        self.corrupt_all = False
        self.updates = []

    def close(self):
        self.closed = True

    def update(self, t, *args):
        self.updates.append((t, args))


class Factory:
    def __init__(self):
        self.made = []

    def __call__(self, name):
        dev = FakeDevice(name, len(self.made))
        self.made.append(dev)
        return dev


class FakeSim:
    def belt_speed(self):
        return 0.1

    def ground_velocity_in_frame(self, name):
        return np.array([1.0, 2.0, 3.0])

    def frame_pose(self, name):
        return np.array([5.0, 6.0, 0.18]), np.eye(3)


class DeviceSetTest(unittest.TestCase):
    def test_unplug_closes_the_device_and_replug_makes_a_new_one(self):
        make = Factory()
        devices = DeviceSet(['optic_fl', ENCODER_NAME], make,
                            [DeviceFault('optic_fl', 1.0, 2.5, 'unplug')])
        first = devices.get('optic_fl')
        self.assertEqual(devices.apply_faults(0.98), [])
        events = devices.apply_faults(1.0)
        self.assertEqual([(e.fault.device, e.on, e.t) for e in events], [('optic_fl', True, 1.0)])
        self.assertTrue(first.closed)
        self.assertIsNone(devices.get('optic_fl'))
        self.assertEqual(devices.apply_faults(2.0), [])            # still unplugged
        events = devices.apply_faults(2.5)
        self.assertEqual([e.on for e in events], [False])
        second = devices.get('optic_fl')
        self.assertIsNot(second, first)
        self.assertFalse(second.closed)
        self.assertEqual([d.name for d in make.made], ['optic_fl', ENCODER_NAME, 'optic_fl'])

    def test_silent_and_corrupt_switch_on_and_off(self):
        devices = DeviceSet(['optic_br', 'optic_bl'], Factory(),
                            [DeviceFault('optic_br', 1.0, 2.0, 'silent'),
                             DeviceFault('optic_bl', 1.5, 2.0, 'corrupt')])
        br, bl = devices.get('optic_br'), devices.get('optic_bl')
        devices.apply_faults(1.5)
        self.assertTrue(br.muted and bl.corrupt_all)
        devices.apply_faults(2.0)
        self.assertFalse(br.muted or bl.corrupt_all)

    def test_a_fault_on_an_unplugged_device_changes_nothing(self):
        devices = DeviceSet(['optic_fl'], Factory(),
                            [DeviceFault('optic_fl', 1.0, 3.0, 'unplug'),
                             DeviceFault('optic_fl', 1.5, 2.0, 'silent')])
        devices.apply_faults(1.0)
        events = devices.apply_faults(1.5)                      # logged, nothing to mute
        self.assertEqual([e.fault.kind for e in events], ['silent'])
        self.assertIsNone(devices.get('optic_fl'))

    def test_overlapping_unplugs_do_not_leak_a_device(self):
        make = Factory()
        devices = DeviceSet(['optic_fl'], make,
                            [DeviceFault('optic_fl', 1.0, 3.0, 'unplug'),
                             DeviceFault('optic_fl', 2.0, 4.0, 'unplug')])
        for t in (1.0, 2.0, 3.0, 4.0):
            devices.apply_faults(t)
        self.assertEqual(len(make.made), 3)
        self.assertEqual([d.closed for d in make.made], [True, True, False])

    def test_update_feeds_the_truth_and_replugs_without_any_device_left(self):
        make = Factory()
        devices = DeviceSet([ENCODER_NAME], make,
                            [DeviceFault(ENCODER_NAME, 1.0, 2.0, 'unplug')])
        devices.update(1.0, FakeSim(), lambda x, y: 1.0)
        self.assertEqual(devices.devices, {})
        devices.update(2.0, FakeSim(), lambda x, y: 1.0)         # back, though none was left
        self.assertEqual(devices.get(ENCODER_NAME).updates, [(2.0, (0.1,))])

        optic = DeviceSet(['optic_fr'], Factory())
        optic.update(0.5, FakeSim(), lambda x, y: 0.25 if (x, y) == (5.0, 6.0) else 1.0)
        (t, (velocity, quality)), = optic.get('optic_fr').updates
        np.testing.assert_array_equal(velocity, [1.0, 2.0])
        self.assertEqual((t, quality), (0.5, 0.25))

    def test_close_reports_the_failures_and_empties_the_set(self):
        devices = DeviceSet(['optic_fl', 'optic_fr'], Factory())

        def fail():
            raise OSError('gone')
        devices.get('optic_fl').close = fail
        errors = devices.close()
        self.assertEqual([str(e) for e in errors], ['gone'])
        self.assertEqual(devices.devices, {})


class DeviceFactoryTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix='test_sim_device_set_')

    def tearDown(self):
        shutil.rmtree(self.dir)

    def test_each_px4flow_gets_its_frames_height_from_the_robot_description(self):
        geometry = load_urdf(default_urdf_path())
        heights = optic_heights(geometry)
        self.assertEqual(set(heights), set(OPTIC_NAMES))
        for name in OPTIC_NAMES:
            self.assertEqual(heights[name], geometry.frame(name).xyz[2])
        heights['optic_br'] = 0.25                       # a robot with one sensor mounted higher
        make = device_factory(self.dir, 7, heights, noise_sigma_mps=0.05)
        devices = [make(name) for name in ('optic_fl', 'optic_br', ENCODER_NAME)]
        try:
            fl, br, enc = devices
            self.assertEqual((fl.mount_height_m, br.mount_height_m), (heights['optic_fl'], 0.25))
            self.assertEqual((fl.noise_sigma_mps, br.noise_sigma_mps), (0.05, 0.05))
            self.assertEqual(fl.link_path, os.path.join(self.dir, 'optic_fl'))
            self.assertEqual(enc.link_path, os.path.join(self.dir, ENCODER_NAME))
        finally:
            for dev in devices:
                dev.close()


if __name__ == '__main__':
    unittest.main()
