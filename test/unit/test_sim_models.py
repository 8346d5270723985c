"""line_sim's encoder and motor models and its parameter checking."""
import functools
import math
import os
import shutil
import tempfile
import unittest

import numpy as np
import yaml

from assembly_line_nav.common.package_paths import SOURCE_DIR
from assembly_line_nav.sensing.surface_kalman import PAPER_MEASUREMENT_SIGMA_MPS
from assembly_line_nav.sim.encoder_model import EncoderModel, EncoderSpec, quantize
from assembly_line_nav.sim.line_simulation import DRIVE_COUNTS_PER_REV
from assembly_line_nav.sim.motor_models import MotorCommandError, VelocityServoBank
from assembly_line_nav.sim.sim_params import settings_from_params

from . import refusals


class ModelsTest(unittest.TestCase):
    def test_positions_are_whole_encoder_counts(self):
        spec = EncoderSpec(counts_per_rev=DRIVE_COUNTS_PER_REV)
        enc = EncoderModel(spec, np.random.default_rng(0))
        true = np.array([0.1234567, -3.3, 12.0])
        p, v = enc.measure(true, np.array([1.0, 2.0, 3.0]))
        counts = p / (2 * math.pi / DRIVE_COUNTS_PER_REV)
        np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
        assert np.max(np.abs(p - true)) <= math.pi / DRIVE_COUNTS_PER_REV + 1e-12
        np.testing.assert_array_equal(v, [1.0, 2.0, 3.0])      # no rate noise configured


    def test_noise_has_the_configured_spread_and_steering_wraps(self):
        spec = EncoderSpec(counts_per_rev=0, position_noise=0.01, velocity_noise=0.05)
        enc = EncoderModel(spec, np.random.default_rng(1), wrap=True)
        p, v = enc.measure(np.full(20000, math.pi - 0.001), np.full(20000, 2.0))
        assert np.all((p >= -math.pi) & (p < math.pi))
        unwrapped = np.unwrap(np.concatenate([[math.pi - 0.001], p]))[1:]
        self.assertAlmostEqual(np.std(unwrapped), 0.01, delta=0.01 * 0.05)
        self.assertAlmostEqual(np.mean(v), 2.0, delta=2e-3)
        self.assertAlmostEqual(np.std(v), 0.05, delta=0.05 * 0.05)


    def test_rate_quantization_and_bad_specs(self):
        np.testing.assert_allclose(quantize([0.26, -0.26, 0.24], 0.5), [0.5, -0.5, 0.0])
        with self.assertRaises(ValueError):
            EncoderModel(EncoderSpec(position_noise=-1.0), np.random.default_rng(0))


    def test_servo_bank_clips_to_the_rate_limit_and_slews(self):
        bank = VelocityServoBank(['a', 'b'], [10.0, 10.0], [100.0, 100.0])
        bank.set_targets(['b', 'a'], [50.0, -3.0])           # by name, not by order
        np.testing.assert_array_equal(bank.targets, [-3.0, 10.0])
        out = bank.update(0.01)                               # 1 rad/s per 10 ms at 100 rad/s^2
        np.testing.assert_allclose(out, [-1.0, 1.0])
        for _ in range(20):
            out = bank.update(0.01)
        np.testing.assert_allclose(out, [-3.0, 10.0])
        bank.hold()
        np.testing.assert_allclose(bank.update(0.01), [-2.0, 9.0])


    def test_servo_bank_refuses_bad_commands_and_keeps_its_targets(self):
        bank = VelocityServoBank(['a', 'b'], 10.0, 100.0)
        bank.set_targets(['a', 'b'], [1.0, 2.0])
        for names, rates in ((['a', 'b'], [float('nan'), 0.0]), (['a', 'x'], [0.0, 0.0]),
                             (['a'], [0.0, 1.0])):
            with self.assertRaises(MotorCommandError):
                bank.set_targets(names, rates)
            np.testing.assert_array_equal(bank.targets, [1.0, 2.0])


class SettingsTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix='test_sim_models_')
        self.world = os.path.join(self.dir, 'w.yaml')
        with open(self.world, 'w', encoding='utf-8') as f:
            f.write('line: {center: [0, 0], length: 10, width: 1}\n')

    def tearDown(self):
        shutil.rmtree(self.dir)

    def settings(self, **params):
        return settings_from_params({'world': self.world, **params})

    def test_defaults_and_overrides(self):
        s = self.settings(start_pose=[1.0, 2.0, 90.0], motors={'drive_kv': 50.0},
                          scan={'rate': 12.5}, line_speed={'on_speed': 0.2})
        np.testing.assert_allclose(s.start_pose, (1.0, 2.0, math.pi / 2), rtol=1e-6)
        self.assertTrue(s.sim.model.drive_kv == 50.0 and s.sim.model.steer_kv == 30.0)
        self.assertTrue(s.sim.scan.rate == 12.5 and s.sim.scan.beams == 541)
        self.assertTrue(s.real_time_factor == 1.0 and s.lockstep)
        self.assertEqual(s.line_speed, {'on_speed': 0.2})
        self.assertEqual(s.px4flow_noise_sigma_mps, PAPER_MEASUREMENT_SIGMA_MPS)
        rel = settings_from_params({'world': 'w.yaml', 'line_speed': {'on_speed': 0.1}},
                                   package_dir=self.dir)
        self.assertEqual(rel.world_path, self.world)

    def test_the_shipped_config_gives_the_documented_defaults(self):
        with open(os.path.join(SOURCE_DIR, 'config', 'line_sim.yaml'), encoding='utf-8') as f:
            params = yaml.safe_load(f)
        from_file = settings_from_params(params, SOURCE_DIR)
        defaults = settings_from_params({'line_speed': params['line_speed'],
                                         'start_pose': params['start_pose']}, SOURCE_DIR)
        self.assertEqual(from_file, defaults)

    def test_device_faults_are_parsed_in_order(self):
        s = self.settings(px4flow_devices=True,
                          device_faults=[['optic_fl', 8, 12.5, 'unplug'],
                                         ['optic_br', 12, 14, 'corrupt']])
        first, second = s.device_faults
        self.assertEqual((first.device, first.start_s, first.end_s, first.kind),
                         ('optic_fl', 8.0, 12.5, 'unplug'))
        self.assertEqual(second.kind, 'corrupt')
        self.assertTrue(not first.active(7.99) and first.active(8.0)
                        and not first.active(12.5))

    def test_bad_settings_say_what_to_fix(self):
        for params, fragment in BAD_SETTINGS:
            with self.subTest(params=params):
                refusals.assert_refused(self, functools.partial(self.settings, **params),
                                        fragment)

    def test_inline_world_keys_are_checked(self):
        world = {'line': {'center': [0, 0], 'length': 10, 'width': 1}, 'walls': []}
        s = settings_from_params({'world': world})
        self.assertEqual(s.world, world)
        refusals.assert_refused(
            self, lambda: settings_from_params({'world': {'line': {'center': [0, 0],
                                                                   'lenght': 10, 'width': 1}}}),
            '~world/line/lenght')


BAD_SETTINGS = [
    ({'worlds': 'x'}, 'unknown parameter ~worlds'),
    ({'world': '/no/such/file.yaml'}, 'does not exist'),
    ({'world': 5}, '~world must be a string'),
    ({'line_speed': {'speed': 0.1}}, '~line_speed/on_speed is required'),
    ({'line_speed': {'on_speed': 0.1, 'ramp': 1.0}}, 'unknown parameter ~line_speed/ramp'),
    ({'line_speed': {'on_speed': True}}, '~line_speed/on_speed must be a number'),
    ({'line_speed': {'on_speed': 0.1, 'schedule': [[0.0, 'maybe']]}},
     '~line_speed/schedule[0][1] must be true or false'),
    ({'line_speed': 0.1}, '~line_speed must be a dictionary'),
    ({'start_pose': [0, 0]}, '~start_pose must be [x_m, y_m, yaw_deg]'),
    ({'start_pose': [0, 0, float('nan')]}, '~start_pose[2] must be a finite number'),
    ({'motors': {'drive_kv': -1}}, '~motors/drive_kv must be > 0.0, got -1'),
    ({'motors': {'drive_kw': 1}}, 'unknown parameter ~motors/drive_kw'),
    ({'motors': {'drive_kv': True}}, '~motors/drive_kv must be a number, got True'),
    ({'motors': {'drive_kv': float('inf')}}, '~motors/drive_kv must be a finite number'),
    ({'control_period': 0.021}, 'whole multiple'),
    ({'scan': {'range_noise': 'loud'}}, '~scan/range_noise must be a number'),
    ({'scan': {'beams': 541.5}}, '~scan/beams must be an integer'),
    ({'texture_patches': [[0, 0, 1, 1, 2.0]]}, 'quality'),
    ({'seed': -1}, '~seed must be >= 0'),
    ({'seed': True}, '~seed must be an integer'),
    ({'lockstep': 'yes'}, '~lockstep must be true or false'),
    ({'lockstep': 1}, '~lockstep must be true or false'),
    ({'real_time_factor': float('nan')}, '~real_time_factor must be a finite number'),
    ({'command_timeout': float('inf')}, '~command_timeout must be a finite number'),
    ({'max_waiting_misses': 0}, '~max_waiting_misses must be >= 1'),
    ({'device_dir': ''}, '~device_dir must be a non-empty string'),
    ({'px4flow_noise_sigma_mps': -0.1}, '~px4flow_noise_sigma_mps must be >= 0.0'),
    ({'wait_for_subscribers': [['/a', 1.5]]}, '~wait_for_subscribers[0][1] must be an integer'),
    ({'wait_for_messages': ['']}, '~wait_for_messages[0] must be a non-empty string'),
    ({'px4flow_devices': True, 'device_faults': [['optic_xx', 1, 2, 'unplug']]},
     "(device) must be one of 'optic_fl'"),
    ({'px4flow_devices': True, 'device_faults': [['optic_fl', 1, 2, 'melt']]},
     "(kind) must be one of 'unplug'"),
    ({'px4flow_devices': True, 'device_faults': [['optic_fl', 2, 1, 'silent']]},
     '(end_s) must be > 2.0'),
    ({'device_faults': [['optic_fl', 1, 2, 'silent']]}, 'needs ~px4flow_devices'),
    ({'encoder_device': True, 'device_faults': [['surface_encoder', 1, 2, 'corrupt']]},
     'optic_'),
]


if __name__ == '__main__':
    unittest.main()
