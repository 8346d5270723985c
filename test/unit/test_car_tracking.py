"""Car fitting and tracking (perception.car_fitting, perception.car_tracking) on synthetic
scans: a box seen from different sides, noise, outliers, occlusion, two cars, a car that stops
and starts again."""
import math

import numpy as np

from assembly_line_nav.common.line_world import LineGeometry
from assembly_line_nav.localization.scan_geometry import RayCaster2D, beam_table
from assembly_line_nav.perception.car_fitting import (
    UNFIXED_VAR_M2,
    FitConfig,
    closeness_heading,
    observe_cars,
)
from assembly_line_nav.perception.car_tracking import CarTracker, TrackConfig

LINE = LineGeometry(center=np.array([0.0, 0.0]), length=40.0, width=1.5, yaw=0.0)
ANGLE_MIN, INC, BEAMS = -math.radians(135), math.radians(0.5), 541
CFG = FitConfig()


def scan(origin, yaw, boxes, noise=0.01, rng=None, outliers=0):
    """(points in map, beam index, ranges) of a 270 degree scanner at origin/yaw seeing boxes
    [(center, (length, width), yaw)]."""
    rng = rng or np.random.default_rng(0)
    caster = RayCaster2D.from_boxes(boxes)
    table = beam_table(ANGLE_MIN, INC, BEAMS)
    c, s = math.cos(yaw), math.sin(yaw)
    dirs = table @ np.array([[c, s], [-s, c]])
    ranges = caster.cast(np.asarray(origin, float), dirs, 29.0)
    finite = np.isfinite(ranges)
    ranges[finite] += rng.normal(0.0, noise, int(finite.sum()))
    if outliers:
        hit = np.flatnonzero(finite)
        bad = rng.choice(hit, outliers, replace=False)
        ranges[bad] *= rng.uniform(0.3, 0.9, outliers)
    idx = np.flatnonzero(np.isfinite(ranges))
    pts = np.asarray(origin, float) + dirs[idx] * ranges[idx, None]
    return pts, idx, ranges


def observe(origin, yaw, boxes, size=(3.0, 0.8), **kw):
    pts, idx, ranges = scan(origin, yaw, boxes, **kw)
    return observe_cars(pts, idx, ranges, origin, LINE, lambda c: size, 0.0, CFG)


CAR = (np.array([1.0, 0.0]), (3.0, 0.8), 0.0)


VIEWS = [
    ((1.0, 1.8), -math.pi / 2),      # beside the left side, the side only
    ((3.5, 1.5), -2.3),              # ahead-left: side and front (an L)
    ((-2.0, -1.6), 0.8),             # behind-right: rear and right side
    ((2.3, 0.9), -math.pi / 2),      # close beside the front door (a robot at its goal)
]


def check_rectangle_seen_from(origin, yaw):
    obs = observe(origin, yaw, [CAR])
    assert len(obs) == 1
    o = obs[0]
    assert abs(o.yaw) < math.radians(0.3)
    across = abs(o.center[1])
    assert across < 0.01
    if o.along_fixed:
        assert abs(o.center[0] - 1.0) < 0.03
        assert o.cov[0, 0] < 0.03 ** 2
    else:
        assert o.cov[0, 0] >= UNFIXED_VAR_M2 * 0.9


def test_rectangle_from_different_sides():
    """Every view (a plain loop: catkin's nose runs these files too, without pytest's
    parametrize)."""
    for origin, yaw in VIEWS:
        try:
            check_rectangle_seen_from(origin, yaw)
        except AssertionError as exc:
            raise AssertionError(f'seen from {origin}, yaw {yaw:.2f}: {exc}') from exc


def test_l_shape_fixes_both_axes_and_the_width():
    o = observe((3.5, 1.5), -2.3, [CAR])[0]
    assert o.along_fixed
    assert abs(o.center[0] - 1.0) < 0.01 and abs(o.center[1]) < 0.01
    assert abs(o.width_obs - 0.8) < 0.03


def test_heading_of_a_turned_box():
    box = (np.array([0.0, 0.0]), (3.0, 0.8), math.radians(7.0))
    pts, _, _ = scan((0.5, 1.8), -math.pi / 2, [box], noise=0.005)
    h = closeness_heading(pts[np.abs(pts[:, 1]) < 1.0], CFG)
    assert abs(math.degrees(h) - 7.0) < 0.5


def test_noise_and_outliers():
    rng = np.random.default_rng(3)
    errs = []
    for _ in range(20):
        obs = observe((3.5, 1.5), -2.3, [CAR], noise=0.02, rng=rng, outliers=15)
        best = min(obs, key=lambda o: np.hypot(*(o.center - CAR[0])))
        errs.append(np.hypot(*(best.center - CAR[0])))
    assert np.median(errs) < 0.02


def test_partial_occlusion_leaves_along_unfixed_or_right():
    occluder = (np.array([1.5, 1.2]), (0.4, 0.2), 0.0)   # a post in front of the car's middle
    obs = observe((1.0, 2.5), -math.pi / 2, [CAR, occluder])
    car_obs = [o for o in obs if abs(o.center[1]) < 0.3]
    assert car_obs
    for o in car_obs:
        assert abs(o.center[1]) < max(0.01, 3 * math.sqrt(o.cov[1, 1]))
        if o.along_fixed:
            assert abs(o.center[0] - 1.0) < 0.05
        else:
            assert o.cov[0, 0] >= 0.9 * UNFIXED_VAR_M2


def test_two_cars_two_observations():
    other = (np.array([-4.0, 0.0]), (3.0, 0.8), 0.0)
    obs = observe((-1.5, 2.5), -math.pi / 2, [CAR, other])
    xs = sorted(o.center[0] for o in obs)
    assert len(obs) == 2
    assert abs(xs[0] + 4.0) < 0.1 and abs(xs[1] - 1.0) < 0.1


def run_track(speed_of, t_end, origin_of, boxes_of, cfg=None, dt=0.04):
    tracker = CarTracker(0.0, cfg or TrackConfig())
    rng = np.random.default_rng(1)
    out = []
    for k in range(int(t_end / dt)):
        t = k * dt
        origin, yaw = origin_of(t)
        pts, idx, ranges = scan(origin, yaw, boxes_of(t), rng=rng)
        obs = observe_cars(pts, idx, ranges, origin, LINE, tracker.size_near, t, CFG)
        tracker.update(t, obs)
        out.append((t, tracker.estimates()))
    return tracker, out


def moving_car(x0, speed_of, dt=0.04, t_end=12.0):
    """(boxes_of(t), {t: x}) of a car whose speed is speed_of(t), integrated over dt."""
    truth, x = {}, x0
    for k in range(int(t_end / dt) + 1):
        truth[k * dt] = x
        x += speed_of(k * dt) * dt

    def boxes(t):
        return [(np.array([truth[t], 0.0]), (3.0, 0.8), 0.0)]
    return boxes, truth


def test_track_a_moving_car_pose_velocity_size():
    boxes, truth = moving_car(-2.0, lambda t: 0.2)
    # a robot riding 2.5 m beside the car's front half: it sees both ends of the side
    tracker, out = run_track(None, 8.0, lambda t: ((-2.0 + 0.2 * t + 1.3, 2.5), -math.pi / 2),
                             boxes, TrackConfig(nominal_size_m=(2.8, 0.8)))
    t, est = out[-1]
    assert len(est) == 1
    e = est[0]
    assert abs(e.size[0] - 3.0) < 0.03
    assert abs(e.pose[0] - truth[t]) < 0.015
    assert abs(e.pose[1]) < 0.01
    assert abs(e.velocity[0] - 0.2) < 0.01
    assert abs(e.velocity[1]) < 0.005


def test_car_that_stops_and_restarts():
    def speed(t):
        if t < 3.0:
            return 0.2
        if t < 4.0:
            return 0.2 * (4.0 - t)
        if t < 7.0:
            return 0.0
        return min(0.2, 0.2 * (t - 7.0))
    boxes, truth = moving_car(0.0, speed)
    tracker, out = run_track(None, 10.0, lambda t: ((0.0 + 1.3, 2.0), -math.pi / 2), boxes)
    errs = {round(t, 2): abs(est[0].pose[0] - truth[t]) for t, est in out if est}
    vel = {round(t, 2): est[0].velocity[0] for t, est in out if est}
    assert abs(vel[6.0]) < 0.01                      # stopped
    assert abs(vel[9.6] - 0.2) < 0.02                # going again
    assert max(errs[k] for k in errs if k > 1.0) < 0.05
    assert len({e.track_id for _, est in out for e in est}) == 1


def test_track_birth_and_death():
    tracker = CarTracker(0.0, TrackConfig(confirm_hits=3, timeout_s=0.5))
    origin = (1.0, 1.8)
    for k in range(5):
        pts, idx, ranges = scan(origin, -math.pi / 2, [CAR])
        tracker.update(0.04 * k, observe_cars(pts, idx, ranges, origin, LINE,
                                              tracker.size_near, 0.04 * k, CFG))
        if k == 1:
            assert tracker.estimates() == []            # tentative
    assert len(tracker.estimates()) == 1
    tracker.update(1.0, [])
    assert tracker.tracks == []
    assert tracker.counters['died'] == 1


def test_two_cars_two_tracks():
    other = (np.array([-4.0, 0.0]), (3.0, 0.8), 0.0)
    tracker = CarTracker(0.0)
    origin = (-1.5, 2.5)
    for k in range(6):
        pts, idx, ranges = scan(origin, -math.pi / 2, [CAR, other])
        tracker.update(0.04 * k, observe_cars(pts, idx, ranges, origin, LINE,
                                              tracker.size_near, 0.04 * k, CFG))
    est = tracker.estimates()
    assert len(est) == 2
    assert len({e.track_id for e in est}) == 2


def test_belt_speed_measures_the_velocity_along_the_line():
    tracker = CarTracker(0.0, TrackConfig())
    rng = np.random.default_rng(2)
    speed, x, errs = 0.0, 0.0, []
    for k in range(200):
        t = k * 0.04
        speed = min(0.2, 0.2 * t) if t < 5.0 else max(0.0, 0.2 - 0.2 * (t - 5.0))
        origin = (x + 1.3, 1.8)
        pts, idx, ranges = scan(origin, -math.pi / 2, [(np.array([x, 0.0]), (3.0, 0.8), 0.0)],
                                rng=rng)
        tracker.set_line_speed(t, speed, 0.005 ** 2)
        tracker.update(t, observe_cars(pts, idx, ranges, origin, LINE, tracker.size_near, t,
                                       CFG))
        est = tracker.estimates()
        if est and t > 0.5:
            errs.append(abs(est[0].velocity[0] - speed))
        x += speed * 0.04
    assert max(errs) < 0.02           # ramps included (a constant-velocity filter lags them)


def test_riding_beside_the_front_does_not_grow_the_size():
    """A robot riding at the front door, a few mm behind its goal (its front S300 6 cm ahead
    of the car's front face, which it sees at grazing incidence, 1 cm range noise along the
    beams, so along the face): the extent is a lower bound of the size that the noise's tails
    do not push up (the plain extent did, by 3 mm a time, 13 times in these 600 scans)."""
    rng = np.random.default_rng(7)
    tracker = CarTracker(0.0, TrackConfig())
    over = 0
    for k in range(600):
        origin = (2.558 + rng.uniform(-0.001, 0.001), 0.565 + 0.003 * rng.uniform(-1.0, 1.0))
        pts, idx, ranges = scan(origin, -math.pi / 4, [CAR], rng=rng)
        obs = observe_cars(pts, idx, ranges, origin, LINE, tracker.size_near, 0.04 * k, CFG)
        over += sum(o.extent[1] > 0.8 + TrackConfig().extent_margin_m for o in obs)
        tracker.update(0.04 * k, obs)
    assert over == 0
    assert abs(tracker.tracks[0].size[1] - 0.8) < 0.002
    assert abs(tracker.tracks[0].size[0] - 3.0) < 0.002


def widths_seen_at(angle_deg, distance_m, rng, n=60):
    """Width observations of CAR's front face from scanners whose beam to the far corner
    meets the face at ``angle_deg`` (+-2), ``distance_m`` (lowest, highest) away."""
    out = []
    corner = np.array([2.5, -0.4])
    for _ in range(n):
        d = rng.uniform(*distance_m)
        th = math.radians(angle_deg + rng.uniform(-2.0, 2.0))
        origin = corner + d * np.array([math.sin(th), math.cos(th)])
        yaw = math.atan2(-origin[1], 1.0 - origin[0])
        pts, idx, ranges = scan(origin, yaw, [CAR], rng=rng)
        out += [o.width_obs for o in observe_cars(pts, idx, ranges, origin, LINE,
                                                  lambda c: (3.0, 0.8), 0.0, CFG)
                if math.isfinite(o.width_obs)]
    return out


def test_no_size_from_a_corner_seen_at_grazing_incidence():
    """A far corner seen at grazing incidence (the range noise along the face, its
    outermost return taken for the end) measures no width (before: 30-55 widths of these
    views, 3 mm too large on average at 12-16 degrees); from 25 degrees it does."""
    rng = np.random.default_rng(11)
    for angle in (8.0, 12.0, 16.0):
        assert widths_seen_at(angle, (1.0, 1.6), rng) == [], angle
    steeper = widths_seen_at(25.0, (1.5, 2.5), rng)
    assert len(steeper) > 20
    assert abs(np.mean(steeper) - 0.8) < 0.005
