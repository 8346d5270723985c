"""Start-up configuration of car_tracker and of the path follower's car goal: read from plain
dicts (config/*.yaml), refusals name the parameter."""
import functools
import math
import os
import unittest

import yaml

from assembly_line_nav.common.package_paths import SOURCE_DIR
from assembly_line_nav.control.follower_params import read_config as read_follower
from assembly_line_nav.nodes import car_tracker
from assembly_line_nav.ros.params import ParamReader

from . import refusals


def yaml_of(name):
    with open(os.path.join(SOURCE_DIR, 'config', name), encoding='utf-8') as f:
        return yaml.safe_load(f)


def refused(test, read, values, *fragments):
    return refusals.assert_refused(test, functools.partial(read, ParamReader(values)),
                                   *fragments)


class TestCarTrackerConfig(unittest.TestCase):
    def values(self, **extra):
        v = yaml_of('car_tracker.yaml')
        v['world_file'] = 'w.yaml'
        v.update(extra)
        return v

    def test_the_yaml_reads(self):
        cfg = car_tracker.read_config(ParamReader(self.values()))
        self.assertEqual(cfg['track'].nominal_size_m, (3.0, 0.8))
        self.assertAlmostEqual(cfg['fit'].heading_window_rad, math.radians(30.0))
        self.assertEqual(cfg['line_velocity_topic'], '')

    def test_refusals(self):
        refused(self, car_tracker.read_config, {}, '~world_file', 'required')
        refused(self, car_tracker.read_config, self.values(fit={'min_points': 1}),
                '~fit/min_points')
        refused(self, car_tracker.read_config, self.values(track={'gate_m': 'far'}),
                '~track/gate_m')
        refused(self, car_tracker.read_config, self.values(track={'nominal_size_m': [3.0]}),
                '~track/nominal_size_m')
        refused(self, car_tracker.read_config, self.values(track={'nominal_size_m': [3, -1]}),
                '~track/nominal_size_m[1]')
        refused(self, car_tracker.read_config, self.values(line_velocity_type='odom'),
                '~line_velocity_type')
        refused(self, car_tracker.read_config, self.values(fit={'gap_m': 0.5}),
                '~fit/gap_m', 'unknown')


class TestCarGoalConfig(unittest.TestCase):
    def values(self, **extra):
        v = yaml_of('path_follower.yaml')
        v.update(extra)
        return v

    def test_car_goal_replaces_the_waypoints(self):
        cfg = read_follower(ParamReader(self.values(
            car_goal={'car': 'nearest', 'x_m': 1.1, 'y_m': 0.8, 'yaw_deg': 90.0})))
        self.assertIsNone(cfg.path)
        self.assertEqual(cfg.car_goal.car, 'nearest')
        self.assertAlmostEqual(cfg.car_goal.yaw, math.pi / 2)
        cfg = read_follower(ParamReader(self.values(car_goal={'car': 4, 'y_m': 1.0})))
        self.assertEqual((cfg.car_goal.car, cfg.car_goal.x), ('4', 0.0))

    def test_refusals(self):
        refused(self, read_follower, self.values(), '~waypoints', '~car_goal')
        refused(self, read_follower, self.values(car_goal={'car': 'first'}), '~car_goal/car')
        refused(self, read_follower, self.values(car_goal={'car': True}), '~car_goal/car')
        refused(self, read_follower, self.values(car_goal={'x': 1.0}), '~car_goal/x')
        refused(self, read_follower, self.values(car_goal={'x_m': 'a'}), '~car_goal/x_m')
        refused(self, read_follower, self.values(car_goal=[1.0, 0.8]), '~car_goal')
        refused(self, read_follower, self.values(car_goal={}, car_k_integral=-1.0),
                '~car_k_integral')
