"""Start-up configuration of px4flow_node and ground_truth_encoder (issue 10 item 5; no master)."""

import math
import unittest

from assembly_line_nav.common.robot_geometry import default_urdf_path
from assembly_line_nav.ros.params import ParamReader
from assembly_line_nav.sensing.driver_config import (
    mount_height_from_description,
    read_encoder_config,
    read_px4flow_config,
)

from . import refusals

with open(default_urdf_path(), encoding="utf-8") as _f:
    URDF = _f.read()


def px4flow(**params):
    return read_px4flow_config(ParamReader(params), "optic_fl", URDF)


def encoder(**params):
    return read_encoder_config(ParamReader(params))


class Px4FlowConfigTest(unittest.TestCase):
    def refused(self, name, value, *words):
        return refusals.assert_refused(self, lambda: px4flow(**{name: value}), name, *words)

    def test_defaults_and_the_height_from_the_robot_description(self):
        cfg = px4flow()
        self.assertEqual((cfg.link.port, cfg.link.baud, cfg.frame_id), ("/dev/ttyACM0", 115200,
                                                                        "optic_fl"))
        self.assertAlmostEqual(cfg.flow.mount_height_m,
                               mount_height_from_description(URDF, "optic_fl")[0])
        self.assertGreater(cfg.flow.mount_height_m, 0.1)
        self.assertEqual(cfg.mount_height_source, "robot_description")
        self.assertEqual(cfg.link.diagnostic_period_s, 1.0)

    def test_mount_height_override(self):
        cfg = px4flow(mount_height_m=0.2)
        self.assertEqual((cfg.flow.mount_height_m, cfg.mount_height_source),
                         (0.2, "~mount_height_m"))
        self.assertEqual(read_px4flow_config(ParamReader({"mount_height_m": 0.2}), "optic_fl",
                                             None).flow.mount_height_m, 0.2)

    def test_no_description_and_no_override_is_an_error(self):
        refusals.assert_refused(
            self, lambda: read_px4flow_config(ParamReader({}), "optic_fl", None),
            "robot_description")
        refusals.assert_refused(
            self, lambda: read_px4flow_config(ParamReader({"frame_id": "optic_xx"}), "optic_fl",
                                              URDF), "optic_xx")

    def test_the_issue_10_holes_are_refused(self):
        self.refused("mount_height_m", True, "True")            # was 1.0 m: velocity x5.4
        self.refused("port", 123, "string")
        self.refused("port", "", "non-empty")
        for name in ("stale_timeout_s", "silence_timeout_s", "reconnect_backoff_max_s"):
            self.refused(name, math.nan, "finite")
            self.refused(name, math.inf, "finite")
        self.refused("diagnostic_period", -1, "> 0")
        self.refused("diagnostic_period", "abc", "number")

    def test_more_bad_values(self):
        self.refused("min_quality", 256, "255")
        self.refused("min_quality", 50.5, "integer")
        self.refused("period_mode", "sonar", "measured")
        self.refused("accept_mavlink_v2", "false", "true or false")
        self.refused("baud", 0, ">= 1")
        self.refused("frame_id", "/optic_fl", "leading '/'")
        self.refused("reconnect_backoff_max_s", 0.01, ">= 0.1")
        self.refused("mount_height_m", 0.0, "(0.0, 2.0]")

    def test_focal_length_forms(self):
        self.assertAlmostEqual(px4flow(focal_length_mm=12.0,
                                       pixel_size_um=24.0).flow.focal_length_px, 500.0)
        refusals.assert_refused(self, lambda: px4flow(focal_length_mm=12.0),
                                "~focal_length_mm", "~pixel_size_um", "together")
        refusals.assert_refused(
            self, lambda: px4flow(focal_length_px=500.0, focal_length_mm=12.0,
                                  pixel_size_um=24.0), "~focal_length_px", "not both")

    def test_unknown_names_are_refused(self):
        text = self.refused("mount_hieght_m", 0.2, "unknown")
        self.assertIn("mount_height_m", text)   # the known names are listed
        refusals.assert_refused(self, lambda: px4flow(link={"baud": 9600}), "unknown",
                                "~link/baud")

    def test_the_shipped_config_file_is_accepted(self):
        import os

        import yaml

        from assembly_line_nav.common.package_paths import SOURCE_DIR
        with open(os.path.join(SOURCE_DIR, "config", "px4flow.yaml"), encoding="utf-8") as f:
            params = yaml.safe_load(f)
        params.update(port="/dev/ttyACM0", frame_id="optic_fl")
        self.assertEqual(read_px4flow_config(ParamReader(params), "x", URDF).mount_height_source,
                         "robot_description")


class EncoderConfigTest(unittest.TestCase):
    def refused(self, name, value, *words):
        return refusals.assert_refused(self, lambda: encoder(**{name: value}), name, *words)

    def test_defaults(self):
        cfg = encoder()
        self.assertEqual((cfg.link.port, cfg.frame_id, cfg.direction), ("/dev/ttyACM1",
                                                                        "line_belt", 1))
        self.assertEqual(cfg.estimator().window_s, 0.1)
        self.assertEqual(encoder(direction=-1).direction, -1)

    def test_the_issue_10_holes_are_refused(self):
        self.refused("ticks_per_rev", True, "number")
        self.refused("direction", 1.5, "-1, 1")
        self.refused("port", "", "non-empty")
        self.refused("window_s", math.inf, "finite")
        self.refused("wheel_radius_m", 0.0, "> 0")
        self.refused("stamp_at_window_centre", 1, "true or false")
        self.refused("diagnostic_period", "abc", "number")
        self.refused("windw_s", 0.1, "unknown")

    def test_the_shipped_config_file_is_accepted(self):
        import os

        import yaml

        from assembly_line_nav.common.package_paths import SOURCE_DIR
        path = os.path.join(SOURCE_DIR, "config", "ground_truth_encoder.yaml")
        with open(path, encoding="utf-8") as f:
            self.assertEqual(read_encoder_config(ParamReader(yaml.safe_load(f))).ticks_per_rev,
                             2000.0)


if __name__ == "__main__":
    unittest.main()
