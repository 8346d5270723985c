"""Unit tests of the flow -> velocity conversion (no ROS master)."""

import math
import unittest

from assembly_line_nav.common.robot_geometry import default_urdf_path, load_urdf
from assembly_line_nav.sensing.mavlink_flow import OpticalFlow, OpticalFlowRad
from assembly_line_nav.sensing.optical_flow_velocity import (
    DEFAULT_FOCAL_LENGTH_PX,
    FlowVelocityConfig,
    FlowVelocityConverter,
    flow_from_velocity,
    focal_length_px_from_mm,
    rad_flow_dpix,
    twist_covariance,
    velocity_from_flow,
)

H = float(load_urdf(default_urdf_path()).frame("optic_fl").xyz[2])   # the robot description
SIGMA = FlowVelocityConfig(mount_height_m=H).sigma_mps
F = DEFAULT_FOCAL_LENGTH_PX


def flow(t_us, fx, fy, quality=255):
    return OpticalFlow(time_usec=t_us, flow_comp_m_x=0.0, flow_comp_m_y=0.0,
                       ground_distance=0.0, flow_x=fx, flow_y=fy, sensor_id=77, quality=quality)


def rad(ix, iy, t_int_us=10000, quality=255):
    return OpticalFlowRad(time_usec=0, integration_time_us=t_int_us, integrated_x=ix,
                          integrated_y=iy, integrated_xgyro=0.0, integrated_ygyro=0.0,
                          integrated_zgyro=0.0, time_delta_distance_us=0, distance=-1.0,
                          temperature=2500, sensor_id=77, quality=quality)


class FormulaTest(unittest.TestCase):
    def test_focal_length_of_the_px4flow_optics(self):
        self.assertAlmostEqual(focal_length_px_from_mm(16.0, 24.0), 666.6667, places=3)
        self.assertAlmostEqual(focal_length_px_from_mm(12.0, 24.0), 500.0)
        with self.assertRaises(ValueError):
            focal_length_px_from_mm(0.0, 24.0)

    def test_velocity_from_deci_pixels(self):
        # 100 dpix = 10 px in 10 ms at h with f = 666.67 px: 10 * h / 666.67 / 0.01
        vx, vy = velocity_from_flow(100, -50, 0.01, F, H)
        self.assertAlmostEqual(vx, 10 * H / F / 0.01, places=9)
        self.assertAlmostEqual(vy, -5 * H / F / 0.01, places=9)

    def test_inverse(self):
        fx, fy = flow_from_velocity(0.2, -0.05, 0.008, F, H)
        vx, vy = velocity_from_flow(fx, fy, 0.008, F, H)
        self.assertAlmostEqual(vx, 0.2)
        self.assertAlmostEqual(vy, -0.05)
        self.assertGreater(fx, 0)  # positive flow = ground moving along +x relative to sensor

    def test_scale_is_proportional_to_height(self):
        v1 = velocity_from_flow(100, 0, 0.01, F, H)[0]
        v2 = velocity_from_flow(100, 0, 0.01, F, H + 0.001)[0]
        self.assertAlmostEqual(v2 / v1 - 1.0, 0.001 / H, places=9)   # 1 mm: 0.54 % of scale


class ConverterTest(unittest.TestCase):
    def setUp(self):
        self.conv = FlowVelocityConverter(FlowVelocityConfig(mount_height_m=H, min_quality=100))

    def test_first_message_has_no_period_then_period_from_time_usec(self):
        r0 = self.conv.convert_optical_flow(flow(1_000_000, 80, 0))
        self.assertFalse(r0.valid)
        self.assertEqual(r0.reason, "no_period")
        r1 = self.conv.convert_optical_flow(flow(1_008_000, 80, 0))
        self.assertTrue(r1.valid)
        self.assertAlmostEqual(r1.period_s, 0.008)
        self.assertAlmostEqual(r1.vx, velocity_from_flow(80, 0, 0.008, F, H)[0])
        self.assertEqual(r1.vy, 0.0)

    def test_lost_message_uses_the_period_estimate(self):
        t = 0
        for _ in range(20):
            t += 10_000
            self.conv.convert_optical_flow(flow(t, 50, 0))
        self.assertAlmostEqual(self.conv.period_estimate_s, 0.01)
        t += 20_000  # one frame lost: this one's flow covers only 10 ms
        r = self.conv.convert_optical_flow(flow(t, 50, 0), lost_before=1)
        self.assertTrue(r.valid)
        self.assertAlmostEqual(r.period_s, 0.01)
        self.assertAlmostEqual(r.vx, velocity_from_flow(50, 0, 0.01, F, H)[0])

    def test_a_gap_in_time_usec_is_a_loss_even_without_lost_before(self):
        t = 0
        for _ in range(20):
            t += 10_000
            self.conv.convert_optical_flow(flow(t, 50, 0))
        t += 20_000
        r = self.conv.convert_optical_flow(flow(t, 50, 0))   # sequence said nothing
        self.assertAlmostEqual(r.period_s, 0.01)
        self.assertAlmostEqual(self.conv.period_estimate_s, 0.01)
        self.assertEqual(self.conv.bridged, 1)

    def test_a_lasting_rate_change_is_learnt(self):
        t = 0
        for _ in range(20):
            t += 10_000
            self.conv.convert_optical_flow(flow(t, 50, 0))
        periods = []
        for _ in range(5):
            t += 25_000
            periods.append(self.conv.convert_optical_flow(flow(t, 50, 0)).period_s)
        self.assertAlmostEqual(periods[0], 0.01)      # first taken for a loss
        self.assertAlmostEqual(periods[-1], 0.025)    # then the new rate
        self.assertAlmostEqual(self.conv.period_estimate_s, 0.025)

    def test_lost_message_before_any_estimate_is_not_valid(self):
        self.conv.convert_optical_flow(flow(0, 50, 0))
        r = self.conv.convert_optical_flow(flow(20_000, 50, 0), lost_before=1)
        self.assertEqual(r.reason, "no_period")

    def test_time_backwards_and_long_gap_are_bad_periods(self):
        self.conv.convert_optical_flow(flow(5_000_000, 10, 0))
        self.assertEqual(self.conv.convert_optical_flow(flow(4_000_000, 10, 0)).reason,
                         "bad_period")  # sensor rebooted
        self.assertTrue(self.conv.convert_optical_flow(flow(4_010_000, 10, 0)).valid)
        self.assertEqual(self.conv.convert_optical_flow(flow(5_010_000, 10, 0)).reason,
                         "bad_period")
        self.assertEqual(self.conv.convert_optical_flow(flow(5_010_000, 10, 0)).reason,
                         "bad_period")  # zero period

    def test_quality_gate(self):
        self.conv.convert_optical_flow(flow(0, 10, 0))
        low = self.conv.convert_optical_flow(flow(10_000, 10, 0, quality=99))
        self.assertFalse(low.valid)
        self.assertEqual(low.reason, "low_quality")
        self.assertTrue(math.isnan(low.vx))
        self.assertTrue(self.conv.convert_optical_flow(flow(20_000, 10, 0, quality=100)).valid)

    def test_quality_zero_is_never_valid(self):
        conv = FlowVelocityConverter(FlowVelocityConfig(mount_height_m=H, min_quality=0))
        conv.convert_optical_flow(flow(0, 0, 0))
        self.assertFalse(conv.convert_optical_flow(flow(10_000, 0, 0, quality=0)).valid)

    def test_variance_grows_as_quality_drops(self):
        self.conv.convert_optical_flow(flow(0, 0, 0))
        full = self.conv.convert_optical_flow(flow(10_000, 0, 0, quality=255)).variance
        half = self.conv.convert_optical_flow(flow(20_000, 0, 0, quality=127)).variance
        step = 0.1 * H / (F * 0.01)
        self.assertAlmostEqual(full, SIGMA ** 2 + step ** 2 / 12)
        self.assertAlmostEqual(half, SIGMA ** 2 * 255 / 127 + step ** 2 / 12)

    def test_rad_axes_are_swapped_back(self):
        # integrated_y = -sum px_x / f: negative integrated_y is ground moving along +x
        r = self.conv.convert_optical_flow_rad(rad(ix=0.02, iy=-0.01, t_int_us=10_000))
        self.assertTrue(r.valid)
        self.assertAlmostEqual(r.vx, 0.01 * H / 0.01)
        self.assertAlmostEqual(r.vy, 0.02 * H / 0.01)

    def test_rad_as_deci_pixels_uses_the_same_axis_swap(self):
        fx, fy = rad_flow_dpix(rad(ix=0.02, iy=-0.01), F)
        self.assertAlmostEqual(fx, 10 * F * 0.01)
        self.assertAlmostEqual(fy, 10 * F * 0.02)

    def test_mount_height_has_no_default(self):
        with self.assertRaises(TypeError):
            FlowVelocityConfig()

    def test_rad_agrees_with_optical_flow_for_the_same_motion(self):
        fx, fy = flow_from_velocity(0.15, 0.05, 0.01, F, H)  # deci-pixels
        self.conv.convert_optical_flow(flow(0, 0, 0))
        r_of = self.conv.convert_optical_flow(flow(10_000, round(fx), round(fy)))
        r_rad = self.conv.convert_optical_flow_rad(rad(ix=fy / 10 / F, iy=-fx / 10 / F))
        half_step = 0.5 * 0.1 * H / (F * 0.01)  # OPTICAL_FLOW is rounded to deci-pixels
        self.assertLessEqual(abs(r_of.vx - r_rad.vx), half_step)
        self.assertLessEqual(abs(r_of.vy - r_rad.vy), half_step)
        self.assertAlmostEqual(r_rad.vx, 0.15)
        self.assertAlmostEqual(r_rad.vy, 0.05)

    def test_rad_non_finite_and_bad_integration_time(self):
        self.assertEqual(self.conv.convert_optical_flow_rad(rad(math.nan, 0.0)).reason,
                         "non_finite")
        self.assertEqual(self.conv.convert_optical_flow_rad(rad(0.0, 0.0, t_int_us=0)).reason,
                         "bad_period")

    def test_smoothed_period_removes_millisecond_stamp_jitter(self):
        # 125 Hz flow (8 ms, two 4 ms camera frames) stamped in whole ms: the stamps jitter
        fx = round(flow_from_velocity(0.2, 0.0, 0.008, F, H)[0])
        true_us = [1_000_000 + 8000 * i + 500 for i in range(200)]
        stamps = [(t // 1000) * 1000 + (1000 if i % 3 == 0 else 0) for i, t in
                  enumerate(true_us)]
        errors = {}
        for mode in ("measured", "smoothed"):
            conv = FlowVelocityConverter(FlowVelocityConfig(mount_height_m=H, period_mode=mode))
            v = [conv.convert_optical_flow(flow(t, fx, 0)).vx for t in stamps]
            errors[mode] = max(abs(x - 0.2) for x in v[50:])
        self.assertGreater(errors["measured"], 0.02)
        self.assertLess(errors["smoothed"], 0.006)

    def test_reset_forgets_previous_time(self):
        self.conv.convert_optical_flow(flow(0, 0, 0))
        self.conv.reset()
        self.assertEqual(self.conv.convert_optical_flow(flow(10_000, 0, 0)).reason, "no_period")


class ConfigTest(unittest.TestCase):
    def test_bad_values_are_refused_with_the_name(self):
        for kwargs, name in (({"focal_length_px": 0.0}, "focal_length_px"),
                             ({"mount_height_m": -0.1}, "mount_height_m"),
                             ({"mount_height_m": math.nan}, "mount_height_m"),
                             ({"min_quality": 256}, "min_quality"),
                             ({"sigma_mps": 0.0}, "sigma_mps"),
                             ({"max_period_s": 0.0}, "max_period_s"),
                             ({"period_smoothing": 0.0}, "period_smoothing"),
                             ({"period_mode": "sonar"}, "period_mode")):
            with self.assertRaises(ValueError) as ctx:
                FlowVelocityConfig(**dict({"mount_height_m": H}, **kwargs))
            self.assertIn(name, str(ctx.exception))

    def test_covariance_layout(self):
        cov = twist_covariance(0.0009)
        self.assertEqual(len(cov), 36)
        self.assertEqual((cov[0], cov[7]), (0.0009, 0.0009))
        self.assertEqual([cov[i] for i in (14, 21, 28, 35)], [1e6] * 4)
        self.assertEqual(sum(c for i, c in enumerate(cov) if i % 7), 0.0)
