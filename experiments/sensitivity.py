#!/usr/bin/env python3
"""In-process twin of an experiment run, for finding out what limits a metric.

Runs a scenario with the same cores the nodes wrap (LineSimulation, UndercarriageController,
PathFollower) in one process and lockstep, without ROS, so a run takes about a second and is
bitwise repeatable. Parameters of any of the three can be overridden to see which one a metric
depends on, e.g.

    experiments/sensitivity.py --scenario traverse_fast \
        --vary controller.steer_ctrl.spring=15,60 --vary follower.k_position=1.5,3

prints the scenario's metrics for every combination. It is a diagnostic tool: the experiments
themselves (run_experiment.py) run the real nodes.
"""
import argparse
import itertools
import os

import numpy as np
import run_experiment
import yaml

from assembly_line_nav.common.line_world import SpeedProfile, World
from assembly_line_nav.common.robot_geometry import default_urdf_path
from assembly_line_nav.control.controller_params import CONTROLLER_PARAMS, read_config
from assembly_line_nav.control.follower_params import IGNORED as FOLLOWER_IGNORED
from assembly_line_nav.control.follower_params import read_config as read_follower_config
from assembly_line_nav.control.path_following import FollowingSession
from assembly_line_nav.control.undercarriage_controller import UndercarriageController
from assembly_line_nav.evaluation.run_log import RunLog
from assembly_line_nav.ros.params import ConfigError, ParamReader
from assembly_line_nav.sim.sim_params import settings_from_params

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def controller_config(overrides):
    """The controller's ControllerConfig as its node reads it (control.controller_params):
    config/undercarriage_controller.yaml with ``controller.<group>.<key>`` overrides (or
    ``controller.<key>`` for a ControllerConfig field, its group implied)."""
    with open(os.path.join(ROOT, 'config', 'undercarriage_controller.yaml'),
              encoding='utf-8') as f:
        values = yaml.safe_load(f) or {}
    for key, value in overrides.items():
        path = key.split('.')[1:]
        if len(path) == 1 and path[0] in CONTROLLER_PARAMS:
            path = [CONTROLLER_PARAMS[path[0]][0], path[0]]
        node = values
        for part in path[:-1]:
            node = node.setdefault(part, {})
        node[path[-1]] = value
    try:
        return read_config(ParamReader(values)).controller
    except ConfigError as exc:
        raise SystemExit(f'--vary: {exc}') from None


def follower_session(scenario, overrides, now):
    """The path follower as its node reads it (control.follower_params): its yaml file, the
    ``follower.<key>`` overrides, then the scenario's ``path_follower:`` section on top."""
    with open(os.path.join(ROOT, 'config', 'path_follower.yaml'), encoding='utf-8') as f:
        values = yaml.safe_load(f) or {}
    values.update({k.split('.', 1)[1]: v for k, v in overrides.items()
                   if k.startswith('follower.')})
    values.update(scenario['path_follower'])
    try:
        config = read_follower_config(ParamReader(values, ignore=FOLLOWER_IGNORED))
    except ConfigError as exc:
        raise SystemExit(f'path_follower: {exc}') from None
    if config.path is None:
        raise SystemExit('path_follower: the twin needs ~waypoints (no ~path_topic)')
    session = FollowingSession(config.follower, config.start_time)
    session.set_path(config.path, max(config.start_time, now))
    return session


def run(scenario, compensate, overrides, seed=0):
    """One in-process run; returns a RunLog like the recorder's."""
    sim_params = dict(scenario.get('line_sim', {}))
    sim_overrides = {k[4:]: v for k, v in overrides.items() if k.startswith('sim.')}
    for key, value in sim_overrides.items():
        section, _, name = key.partition('.')
        if name:
            sim_params.setdefault(section, {})
            sim_params[section] = {**sim_params[section], name: value}
        else:
            sim_params[section] = value
    settings = settings_from_params(sim_params, ROOT)
    world = World.load(settings.world_path) if settings.world is None else World.from_dict(
        settings.world)
    profile = SpeedProfile.from_dict(settings.line_speed, np.random.default_rng(seed))
    with open(default_urdf_path(), encoding='utf-8') as f:
        urdf = f.read()
    from assembly_line_nav.sim.line_simulation import LineSimulation
    sim = LineSimulation(urdf, world, profile, settings.start_pose, settings.sim, seed,
                         cars=settings.cars)
    g = sim.geometry
    ctl = UndercarriageController(
        g.steer_axes_xy, g.wheel_radius, g.steer_rate_limit, g.drive_rate_limit,
        controller_config({k: v for k, v in overrides.items() if k.startswith('controller.')}),
        compensate=compensate)
    follower = follower_session(scenario, overrides, sim.time)
    n = g.num_wheels
    odom, line, effort, surface, command = [], [], [], [], []
    duration = float(scenario['experiment']['duration_s'])
    while sim.time < duration - 1e-9:
        t = sim.time
        pose = sim.base_pose()
        out = follower.update(t, pose)
        ctl.set_command(t, *out.twist)
        v, on = sim.surface_velocity()
        ctl.set_surface_velocity(t, v, on)
        p, _ = sim.measured_joint_state()
        cmd = ctl.update(t, p[:n])
        odom.append((t, *pose, *sim.base_twist()))
        line.append((t, *sim.belt_velocity()))
        effort.append((t, *sim.joint_efforts()))
        surface.append((t, *on.astype(float), *v.ravel()))
        command.append((t, *out.twist))
        sim.set_wheel_targets(g.steer_joints, cmd.steer_velocity, g.drive_joints,
                              cmd.drive_velocity)
        sim.step()
    a = {k: np.array(v, dtype=float) for k, v in (('odom', odom), ('line', line),
                                                   ('effort', effort), ('surface', surface),
                                                   ('command', command))}
    return RunLog(t=a['odom'][:, 0], x=a['odom'][:, 1], y=a['odom'][:, 2], yaw=a['odom'][:, 3],
                  twist=a['odom'][:, 4:7], line_t=a['line'][:, 0], line_v=a['line'][:, 1:3],
                  effort_t=a['effort'][:, 0], effort=a['effort'][:, 1:],
                  effort_names=list(sim.joint_names), surface_t=a['surface'][:, 0],
                  on_line=a['surface'][:, 1:5] > 0.5, command_t=a['command'][:, 0],
                  command=a['command'][:, 1:4], meta={'complete': True})


def parse_vary(items):
    axes = []
    for item in items:
        key, _, values = item.partition('=')
        if not values:
            raise SystemExit(f'--vary needs key=v1,v2,...: {item!r}')
        axes.append((key, [yaml.safe_load(v) for v in values.split(',')]))
    return axes


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--scenario', required=True)
    ap.add_argument('--controllers', default='compensated')
    ap.add_argument('--vary', action='append', default=[],
                    help='controller.<key>, follower.<key> or sim.<section>.<key> = values')
    ap.add_argument('--metrics', default='', help='comma-separated metric names to print')
    args = ap.parse_args(argv)
    try:
        _, scenario = run_experiment.load_scenario(args.scenario)
    except run_experiment.ScenarioError as exc:
        ap.error(str(exc))
    if 'parts' in scenario['experiment']:
        ap.error(f'{args.scenario} is a suite of {scenario["experiment"]["parts"]}: '
                 'name one of its parts')
    evaluation = __import__(f'assembly_line_nav.evaluation.{scenario["experiment"]["evaluation"]}',
                            fromlist=['evaluate'])
    axes = parse_vary(args.vary)
    keys = [k for k, _ in axes]
    wanted = [m for m in args.metrics.split(',') if m]
    for combo in itertools.product(*[v for _, v in axes]) if axes else [()]:
        overrides = {key: combo[i] for i, key in enumerate(keys)}
        for controller in args.controllers.split(','):
            log = run(scenario, controller == 'compensated', overrides)
            metrics = evaluation.evaluate(log, scenario)
            shown = {k: v for k, v in metrics.items() if isinstance(v, float)
                     and (not wanted or k in wanted)}
            label = ' '.join(f'{k}={v}' for k, v in overrides.items()) or 'defaults'
            print(f'{controller:<12} {label:<60} ' +
                  ' '.join(f'{k} {v:.4f}' for k, v in shown.items()), flush=True)


if __name__ == '__main__':
    main()
