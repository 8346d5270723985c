"""line_edge_estimator's start-up configuration and message helpers (no master), and the
surface velocity estimator's ~line_edges_topic."""
import os
import unittest

import yaml

from assembly_line_nav.common.package_paths import SOURCE_DIR
from assembly_line_nav.common.robot_geometry import default_urdf_path
from assembly_line_nav.nodes.line_edge_estimator import edge_markers, edges_msg, read_config
from assembly_line_nav.ros.params import ParamReader
from assembly_line_nav.sensing import estimator_params
from assembly_line_nav.sensing.line_edge_estimation import (
    EdgeEstimatorConfig,
    LineEdgeEstimator,
    line_from_edge_fields,
)

from . import refusals

HALL = os.path.join(SOURCE_DIR, 'config', 'worlds', 'assembly_hall.yaml')
with open(default_urdf_path(), encoding='utf-8') as _f:
    URDF = _f.read()


def read(**values):
    return read_config(ParamReader(dict({'world_file': HALL}, **values)), URDF)


class Config(unittest.TestCase):
    def test_the_shipped_config_file_is_accepted_and_is_the_core_defaults(self):
        with open(os.path.join(SOURCE_DIR, 'config', 'line_edge_estimator.yaml'),
                  encoding='utf-8') as f:
            values = yaml.safe_load(f)
        cfg = read(**values)
        self.assertEqual(cfg['core'], EdgeEstimatorConfig(flow_delay_s=-0.005))
        self.assertEqual(cfg['line_velocity_topic'], '')
        self.assertEqual(read()['core'], EdgeEstimatorConfig())
        self.assertEqual(cfg['world'].line.width, 1.5)

    def test_refusals_name_the_parameter(self):
        def refused(name, **values):
            return refusals.assert_refused(self, lambda: read(**values), name)
        self.assertIn('unknown', refused('~prior_sigma', prior_sigma=0.1))
        refused('~prior_sigma_m', prior_sigma_m=0.0)
        refused('~gate_sigma', gate_sigma='4')
        refused('~min_state_samples', min_state_samples=2.5)
        refused('~publish_rate_hz', publish_rate_hz=0.0)
        refused('~world_file', world_file='/nonexistent.yaml')
        refused('~sensors', sensors=['optic_fl', 'optic_fl'])

    def test_the_estimators_line_edges_topic(self):
        def est(**values):
            return estimator_params.read_config(
                ParamReader(dict({'world_file': HALL}, **values)), URDF)
        self.assertEqual(est().line_edges_topic, '')
        self.assertEqual(est(line_edges_topic='/line_edges').line_edges_topic, '/line_edges')
        refusals.assert_refused(self, lambda: est(line_edges_topic=3), '~line_edges_topic')


class Messages(unittest.TestCase):
    def test_the_message_round_trips_to_the_line(self):
        cfg = read()
        core = LineEdgeEstimator(cfg['world'].line)
        core.edges['left'].x[0] = 0.80
        core.edges['right'].x[0] = -0.70
        msg = edges_msg(core.estimate(), cfg['world'].line, 'map', None)
        self.assertEqual(list(msg.names), ['left', 'right'])
        self.assertEqual(list(msg.map_offset_m), [0.75, -0.75])
        line = line_from_edge_fields((msg.line_center_x, msg.line_center_y), msg.line_yaw,
                                     msg.line_length, 1.5, msg.names, msg.offset_m, msg.slope)
        self.assertAlmostEqual(line.center[1], 0.05)
        self.assertAlmostEqual(line.width, 1.5)
        markers = edge_markers(core.estimate(), cfg['world'].line, core.cfg.prior_sigma_m,
                               'map', None)
        self.assertEqual(len(markers.markers), 4)
        # unobserved: at the prior's sigma, drawn red
        self.assertGreater(markers.markers[1].color.r, 0.9)
