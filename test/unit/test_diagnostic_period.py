"""``~diagnostic_period``: every node with a diagnostic_updater reads it through one reader.

The updater re-reads the parameter itself, so a node that did not accept it either refused a
user's setting as unknown or left it unset (each of the updater's reads then went to the master).
Each configuration reader must take it, default 1.0 s, and refuse what is no period.
"""
import os
import unittest

from assembly_line_nav.common.package_paths import SOURCE_DIR
from assembly_line_nav.common.robot_geometry import default_urdf_path
from assembly_line_nav.control import follower_params
from assembly_line_nav.nodes import line_edge_estimator
from assembly_line_nav.ros.params import DEFAULT_DIAGNOSTIC_PERIOD_S, ParamReader
from assembly_line_nav.sensing import driver_config, estimator_params
from assembly_line_nav.sim import sim_params

from . import refusals

HALL = os.path.join(SOURCE_DIR, 'config', 'worlds', 'assembly_hall.yaml')
with open(default_urdf_path(), encoding='utf-8') as _f:
    URDF = _f.read()


def _estimator(values):
    cfg = estimator_params.read_config(ParamReader(dict(values, world_file=HALL)), URDF)
    return cfg.diagnostic_period_s


def _line_edges(values):
    cfg = line_edge_estimator.read_config(ParamReader(dict(values, world_file=HALL)), URDF)
    return cfg['diagnostic_period_s']


def _follower(values):
    cfg = follower_params.read_config(ParamReader(dict(values, waypoints=[[0, 0, 0]])))
    return cfg.diagnostic_period_s


def _line_sim(values):
    return sim_params.settings_from_params(dict(values, world=HALL)).diagnostic_period_s


def _px4flow(values):
    cfg = driver_config.read_px4flow_config(ParamReader(dict(values)), 'optic_fl', URDF)
    return cfg.link.diagnostic_period_s


def _encoder(values):
    return driver_config.read_encoder_config(ParamReader(dict(values))).link.diagnostic_period_s


READERS = {'surface_velocity_estimator': _estimator, 'line_edge_estimator': _line_edges,
           'path_follower': _follower, 'line_sim': _line_sim, 'px4flow_node': _px4flow,
           'ground_truth_encoder': _encoder}


class DiagnosticPeriod(unittest.TestCase):
    def test_every_reader_takes_it_with_the_updaters_default(self):
        for node, read in READERS.items():
            with self.subTest(node=node):
                self.assertEqual(read({}), DEFAULT_DIAGNOSTIC_PERIOD_S)
                self.assertEqual(read({'diagnostic_period': 0.25}), 0.25)

    def test_every_reader_refuses_what_is_no_period(self):
        for node, read in READERS.items():
            for bad in (0.0, -1.0, 'abc', True):
                with self.subTest(node=node, value=bad):
                    refusals.assert_refused(
                        self, lambda r=read, v=bad: r({'diagnostic_period': v}),
                        '~diagnostic_period')


if __name__ == '__main__':
    unittest.main()
