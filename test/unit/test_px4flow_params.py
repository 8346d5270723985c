"""The PX4Flow's firmware parameters: the table, and FirmwareConfigurator's PARAM_SET /
PARAM_VALUE exchange (frames checked with pymavlink, the reference encoder)."""

import unittest

from assembly_line_nav.sensing import mavlink_flow as mav
from assembly_line_nav.sensing.px4flow_params import (
    CONFIRMED,
    FIRMWARE_PARAMS,
    PARAM_DEFAULTS,
    PARAM_NAMES,
    REFUSED,
    FirmwareConfigurator,
    as_float32,
)

try:
    from pymavlink.dialects.v10 import common as pymav
except ImportError:   # the Python 3.8 run has no pymavlink
    pymav = None


def value_msg(name, value):
    return mav.ParamValue(name, value, mav.PARAM_TYPE_REAL32, len(PARAM_NAMES),
                          PARAM_NAMES.index(name))


class TableTest(unittest.TestCase):
    def test_the_firmware_defaults(self):
        self.assertEqual(len(FIRMWARE_PARAMS), 46)      # ONBOARD_PARAM_COUNT
        self.assertEqual(PARAM_DEFAULTS["BFLOW_RATE"], 10.0)
        self.assertEqual(PARAM_DEFAULTS["USB_SEND_VIDEO"], 1.0)
        self.assertEqual(PARAM_DEFAULTS["BFLOW_GYRO_COM"], 0.0)
        self.assertEqual(PARAM_NAMES.index("BFLOW_RATE"), 34)
        self.assertEqual(PARAM_NAMES.index("USB_SEND_VIDEO"), 21)
        self.assertTrue(all(len(name) <= 14 for name in PARAM_NAMES))
        read_only = {name for name, _, writable in FIRMWARE_PARAMS if not writable}
        self.assertEqual(read_only, {"USART_2_BAUD", "USART_3_BAUD", "IMAGE_WIDTH",
                                     "IMAGE_HEIGHT", "BFLOW_MAX_PIX"})


class ConfiguratorTest(unittest.TestCase):
    def setUp(self):
        self.cfg = FirmwareConfigurator({"BFLOW_RATE": 110.0, "USB_SEND_VIDEO": 0.0},
                                        retry_s=1.5)

    def test_nothing_is_sent_before_the_sensor_is_seen(self):
        self.assertEqual(self.cfg.outgoing(0.0), [])
        self.cfg.saw_sensor(81, 50)
        frames = self.cfg.outgoing(0.0)
        self.assertEqual(len(frames), 2)
        parsed = mav.MavlinkFlowParser().feed(b"".join(frames))
        sets = {f.message.param_id: f.message for f in parsed}
        self.assertEqual(sets["BFLOW_RATE"].param_value, 110.0)
        self.assertEqual((sets["BFLOW_RATE"].target_system, sets["BFLOW_RATE"].target_component),
                         (81, 50))
        self.assertEqual({f.sysid for f in parsed}, {mav.HOST_SYSID})

    @unittest.skipIf(pymav is None, "needs pymavlink (the reference parser)")
    def test_pymavlink_reads_the_param_set(self):
        self.cfg.saw_sensor(81, 50)
        ref = pymav.MAVLink(None)
        msgs = ref.parse_buffer(b"".join(self.cfg.outgoing(0.0)))
        self.assertEqual([m.get_type() for m in msgs], ["PARAM_SET", "PARAM_SET"])
        self.assertEqual(msgs[0].param_id, "BFLOW_RATE")
        self.assertEqual((msgs[0].param_value, msgs[0].param_type), (110.0, 9))
        self.assertEqual((msgs[0].target_system, msgs[0].target_component), (81, 50))

    def test_confirmed_by_the_read_back_and_retried_until_then(self):
        self.cfg.saw_sensor(81, 50)
        self.cfg.outgoing(0.0)
        self.assertEqual(self.cfg.outgoing(1.0), [])            # within retry_s
        self.cfg.on_param_value(value_msg("BFLOW_RATE", 110.0), 1.2)
        self.assertEqual(self.cfg.params["BFLOW_RATE"].state, CONFIRMED)
        self.assertEqual(self.cfg.params["BFLOW_RATE"].confirmed_at, 1.2)
        self.assertFalse(self.cfg.confirmed)
        again = mav.MavlinkFlowParser().feed(b"".join(self.cfg.outgoing(1.6)))
        self.assertEqual([f.message.param_id for f in again], ["USB_SEND_VIDEO"])
        self.cfg.on_param_value(value_msg("USB_SEND_VIDEO", 0.0))
        self.assertTrue(self.cfg.confirmed)
        self.assertEqual(self.cfg.outgoing(10.0), [])
        self.assertEqual(self.cfg.params["USB_SEND_VIDEO"].sets_sent, 2)
        self.assertIn("confirmed: want 0, reads 0", dict(self.cfg.rows())["param USB_SEND_VIDEO"])

    def test_a_refusing_sensor_is_reported_and_left_alone(self):
        self.cfg.saw_sensor(81, 50)
        t = 0.0
        for _ in range(3):
            self.cfg.outgoing(t)
            self.cfg.on_param_value(value_msg("BFLOW_RATE", 10.0))   # answers its old value
            t += 2.0
        p = self.cfg.params["BFLOW_RATE"]
        self.assertEqual((p.state, p.reported, p.refusals), (REFUSED, 10.0, 3))
        names = [f.message.param_id for f in mav.MavlinkFlowParser().feed(
            b"".join(self.cfg.outgoing(t + 5.0)))]
        self.assertNotIn("BFLOW_RATE", names)

    def test_a_value_changed_later_is_set_again(self):
        self.cfg.saw_sensor(81, 50)
        self.cfg.outgoing(0.0)
        self.cfg.on_param_value(value_msg("BFLOW_RATE", 110.0))
        self.cfg.on_param_value(value_msg("BFLOW_RATE", 10.0))    # e.g. another host's list
        self.assertNotEqual(self.cfg.params["BFLOW_RATE"].state, CONFIRMED)
        names = [f.message.param_id for f in mav.MavlinkFlowParser().feed(
            b"".join(self.cfg.outgoing(0.1)))]
        self.assertIn("BFLOW_RATE", names)

    def test_reset_starts_over(self):
        self.cfg.saw_sensor(81, 50)
        self.cfg.outgoing(0.0)
        self.cfg.on_param_value(value_msg("BFLOW_RATE", 110.0))
        applies = self.cfg.applies
        self.cfg.reset()
        self.assertEqual(self.cfg.applies, applies + 1)
        self.assertIsNone(self.cfg.target)
        self.assertTrue(all(p.state == "unsent" for p in self.cfg.params.values()))

    def test_float32_comparison_and_bad_wishes(self):
        cfg = FirmwareConfigurator({"GYRO_COMP_THR": 0.01})
        cfg.saw_sensor(81, 50)
        cfg.outgoing(0.0)
        cfg.on_param_value(value_msg("GYRO_COMP_THR", as_float32(0.01)))
        self.assertTrue(cfg.confirmed)
        for wanted in ({"BFLOW_RATE": float("nan")}, {"A_NAME_LONGER_THAN_16": 1.0}):
            with self.assertRaises(ValueError):
                FirmwareConfigurator(wanted)
        with self.assertRaises(ValueError):
            FirmwareConfigurator({}, retry_s=0.0)


if __name__ == "__main__":
    unittest.main()
