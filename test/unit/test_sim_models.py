"""line_sim's encoder and motor models and its parameter checking."""
import math
import os
import shutil
import tempfile

import numpy as np
import pytest

from assembly_line_nav.sim.encoder_model import EncoderModel, EncoderSpec, quantize
from assembly_line_nav.sim.line_simulation import DRIVE_COUNTS_PER_REV
from assembly_line_nav.sim.motor_models import MotorCommandError, VelocityServoBank
from assembly_line_nav.sim.sim_params import SimParamError, settings_from_params


def test_positions_are_whole_encoder_counts():
    spec = EncoderSpec(counts_per_rev=DRIVE_COUNTS_PER_REV)
    enc = EncoderModel(spec, np.random.default_rng(0))
    true = np.array([0.1234567, -3.3, 12.0])
    p, v = enc.measure(true, np.array([1.0, 2.0, 3.0]))
    counts = p / (2 * math.pi / DRIVE_COUNTS_PER_REV)
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    assert np.max(np.abs(p - true)) <= math.pi / DRIVE_COUNTS_PER_REV + 1e-12
    np.testing.assert_array_equal(v, [1.0, 2.0, 3.0])      # no rate noise configured


def test_noise_has_the_configured_spread_and_steering_wraps():
    spec = EncoderSpec(counts_per_rev=0, position_noise=0.01, velocity_noise=0.05)
    enc = EncoderModel(spec, np.random.default_rng(1), wrap=True)
    p, v = enc.measure(np.full(20000, math.pi - 0.001), np.full(20000, 2.0))
    assert np.all((p >= -math.pi) & (p < math.pi))
    unwrapped = np.unwrap(np.concatenate([[math.pi - 0.001], p]))[1:]
    assert np.std(unwrapped) == pytest.approx(0.01, rel=0.05)
    assert np.mean(v) == pytest.approx(2.0, abs=2e-3)
    assert np.std(v) == pytest.approx(0.05, rel=0.05)


def test_rate_quantization_and_bad_specs():
    np.testing.assert_allclose(quantize([0.26, -0.26, 0.24], 0.5), [0.5, -0.5, 0.0])
    with pytest.raises(ValueError):
        EncoderModel(EncoderSpec(position_noise=-1.0), np.random.default_rng(0))


def test_servo_bank_clips_to_the_rate_limit_and_slews():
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


def test_servo_bank_refuses_bad_commands_and_keeps_its_targets():
    bank = VelocityServoBank(['a', 'b'], 10.0, 100.0)
    bank.set_targets(['a', 'b'], [1.0, 2.0])
    for names, rates in ((['a', 'b'], [float('nan'), 0.0]), (['a', 'x'], [0.0, 0.0]),
                         (['a'], [0.0, 1.0])):
        with pytest.raises(MotorCommandError):
            bank.set_targets(names, rates)
        np.testing.assert_array_equal(bank.targets, [1.0, 2.0])


def _world_dir():
    d = tempfile.mkdtemp(prefix='test_sim_models_')
    with open(os.path.join(d, 'w.yaml'), 'w', encoding='utf-8') as f:
        f.write('line: {center: [0, 0], length: 10, width: 1}\n')
    return d


def test_settings_defaults_and_overrides():
    d = _world_dir()
    world = os.path.join(d, 'w.yaml')
    s = settings_from_params({'world': world, 'start_pose': [1.0, 2.0, 90.0],
                              'motors': {'drive_kv': 50.0}, 'scan': {'rate': 12.5},
                              'line_speed': {'on_speed': 0.2}})
    assert s.start_pose == pytest.approx((1.0, 2.0, math.pi / 2))
    assert s.sim.model.drive_kv == 50.0 and s.sim.model.steer_kv == 30.0
    assert s.sim.scan.rate == 12.5 and s.sim.scan.beams == 541
    assert s.real_time_factor == 1.0 and s.lockstep
    rel = settings_from_params({'world': 'w.yaml', 'line_speed': {'on_speed': 0.1}},
                               package_dir=d)
    assert rel.world_path == world
    shutil.rmtree(d)


BAD_SETTINGS = [
    ({'worlds': 'x'}, 'unknown keys'),
    ({'world': '/no/such/file.yaml'}, 'does not exist'),
    ({'line_speed': {'speed': 0.1}}, 'on_speed'),
    ({'start_pose': [0, 0]}, 'start_pose'),
    ({'motors': {'drive_kv': -1}}, 'drive_kv must be > 0'),
    ({'motors': {'drive_kw': 1}}, 'unknown keys'),
    ({'control_period': 0.021}, 'whole multiple'),
    ({'scan': {'range_noise': 'loud'}}, 'must be a number'),
    ({'texture_patches': [[0, 0, 1, 1, 2.0]]}, 'quality'),
    ({'seed': -1}, 'seed'),
    ({'lockstep': 'yes'}, 'true or false'),
    ({'px4flow_devices': True, 'device_faults': [['optic_xx', 1, 2, 'unplug']]}, 'device one of'),
    ({'px4flow_devices': True, 'device_faults': [['optic_fl', 1, 2, 'melt']]}, 'kind one of'),
    ({'px4flow_devices': True, 'device_faults': [['optic_fl', 2, 1, 'silent']]}, 'start_s < end_s'),
    ({'device_faults': [['optic_fl', 1, 2, 'silent']]}, 'needs ~px4flow_devices'),
    ({'encoder_device': True, 'device_faults': [['surface_encoder', 1, 2, 'corrupt']]},
     'optic_'),
]


def test_device_faults_are_parsed_in_order():
    d = _world_dir()
    s = settings_from_params({'world': os.path.join(d, 'w.yaml'), 'px4flow_devices': True,
                              'device_faults': [['optic_fl', 8, 12.5, 'unplug'],
                                                ['optic_br', 12, 14, 'corrupt']]})
    shutil.rmtree(d)
    first, second = s.device_faults
    assert (first.device, first.start_s, first.end_s, first.kind) == ('optic_fl', 8.0, 12.5,
                                                                      'unplug')
    assert second.kind == 'corrupt'
    assert not first.active(7.99) and first.active(8.0) and not first.active(12.5)


def test_bad_settings_say_what_to_fix():
    d = _world_dir()
    for params, fragment in BAD_SETTINGS:
        with pytest.raises(SimParamError, match=fragment):
            settings_from_params({'world': os.path.join(d, 'w.yaml'), **params})
    shutil.rmtree(d)
