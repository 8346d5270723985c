"""Start-up configuration of px4flow_node and ground_truth_encoder (issue 10 item 5; no master)."""

import math
import unittest

from assembly_line_nav.common.robot_geometry import default_urdf_path
from assembly_line_nav.ros.params import ParamReader
from assembly_line_nav.sensing.driver_config import (
    check_distinct_sensors,
    mount_height_from_description,
    px4flow_sensor_params,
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


class Px4FlowSensorsTest(unittest.TestCase):
    """One px4flow_node for several sensors (~sensors), as launch/px4flow.launch runs it."""

    FOUR = ["optic_fl", "optic_bl", "optic_br", "optic_fr"]

    def configs(self, params):
        return [read_px4flow_config(ParamReader(p), name, URDF)
                for name, _prefix, p in px4flow_sensor_params(params, "ns")]

    def test_without_sensors_one_sensor_named_by_the_namespace(self):
        self.assertEqual(px4flow_sensor_params({"min_quality": 60}, "optic_fl"),
                         [("optic_fl", "", {"min_quality": 60})])

    def test_shared_values_overlaid_by_each_sensors_group(self):
        params = {"sensors": self.FOUR, "min_quality": 60,
                  "firmware_params": {"BFLOW_RATE": 110.0, "USB_SEND_VIDEO": 0.0},
                  "optic_br": {"port": "/dev/b", "min_quality": 120,
                               "firmware_params": {"BFLOW_RATE": 55.0}}}
        for k, name in enumerate(self.FOUR):
            if name != "optic_br":
                params[name] = {"port": f"/dev/tty{k}"}
        split = px4flow_sensor_params(params, "ignored")
        self.assertEqual([(n, prefix) for n, prefix, _ in split],
                         [(n, n + "/") for n in self.FOUR])
        cfgs = {c.frame_id: c for c in self.configs(params)}
        self.assertEqual(sorted(cfgs), sorted(self.FOUR))     # frame_id defaults to the name
        self.assertEqual(cfgs["optic_br"].link.port, "/dev/b")
        self.assertEqual(cfgs["optic_br"].flow.min_quality, 120)
        self.assertEqual(cfgs["optic_fl"].flow.min_quality, 60)
        # a group inside a sensor's group overrides key by key
        self.assertEqual(cfgs["optic_br"].firmware_params,
                         {"BFLOW_RATE": 55.0, "USB_SEND_VIDEO": 0.0})
        self.assertEqual(cfgs["optic_fl"].firmware_params["BFLOW_RATE"], 110.0)
        # the shared dict is not changed by the overlay
        self.assertEqual(params["firmware_params"]["BFLOW_RATE"], 110.0)
        # each sensor's height is its own frame's in the robot description
        for name, cfg in cfgs.items():
            self.assertAlmostEqual(cfg.flow.mount_height_m,
                                   mount_height_from_description(URDF, name)[0])

    def test_bad_sensor_lists_and_groups_are_refused(self):
        def refused(params, *words):
            return refusals.assert_refused(self, lambda: self.configs(params), *words)

        refused({"sensors": []}, "~sensors", "non-empty list")
        refused({"sensors": "optic_fl"}, "~sensors")
        refused({"sensors": ["optic fl"]}, "~sensors")
        refused({"sensors": ["/optic_fl"]}, "~sensors")
        refused({"sensors": ["optic_fl", "optic_fl"]}, "~sensors", "twice")
        refused({"sensors": ["optic_fl"], "optic_fl": "/dev/ttyACM0"}, "~optic_fl",
                "mapping")
        refused({"sensors": self.FOUR, "port": "/dev/ttyACM0"}, "~port", "own")
        refused({"sensors": self.FOUR, "frame_id": "optic_fl"}, "~frame_id", "own")
        refused({"sensors": ["optic_fl"], "optic_fl": {"diagnostic_period": 0.5}},
                "~optic_fl/diagnostic_period", "once")
        refused({"sensors": ["optic_fl"], "optic_fl": {"realtime_priority": 20}},
                "~optic_fl/realtime_priority", "one process", "once")
        # a group for a sensor not in the list is an unknown parameter of every sensor
        refused({"sensors": ["optic_fl"], "optic_xx": {"port": "/dev/a"}}, "unknown",
                "~optic_xx/port")

    def test_two_sensors_on_one_port_or_frame_are_refused(self):
        both = {"sensors": ["optic_fl", "optic_bl"]}
        refusals.assert_refused(self, lambda: check_distinct_sensors(self.configs(both)),
                                "~port", "/dev/ttyACM0", "more than one")
        same_frame = dict(both, optic_fl={"port": "/dev/a"},
                          optic_bl={"port": "/dev/b", "frame_id": "optic_fl"})
        refusals.assert_refused(self, lambda: check_distinct_sensors(self.configs(same_frame)),
                                "~frame_id", "optic_fl")
        check_distinct_sensors(self.configs(dict(both, optic_fl={"port": "/dev/a"},
                                                 optic_bl={"port": "/dev/b"})))

    def test_the_shipped_launch_parameters_are_accepted(self):
        import os
        import xml.etree.ElementTree as ET

        import yaml

        from assembly_line_nav.common.package_paths import SOURCE_DIR
        with open(os.path.join(SOURCE_DIR, "config", "px4flow.yaml"), encoding="utf-8") as f:
            params = yaml.safe_load(f)
        node = ET.parse(os.path.join(SOURCE_DIR, "launch", "px4flow.launch")).find("node")
        for rp in node.findall("rosparam"):
            if rp.get("param"):
                params[rp.get("param")] = yaml.safe_load(rp.text)
        for p in node.findall("param"):
            group, _, key = p.get("name").rpartition("/")
            (params.setdefault(group, {}) if group else params)[key] = p.get("value")
        for k, name in enumerate(self.FOUR):     # the launch file's $(arg port_xx)
            params[name]["port"] = f"/dev/ttyACM{k}"
        params.pop("calibration_file")      # read by the node itself, beside the config
        cfgs = self.configs(params)
        self.assertEqual([c.frame_id for c in cfgs], self.FOUR)
        check_distinct_sensors(cfgs)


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
