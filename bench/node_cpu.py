#!/usr/bin/env python3
"""CPU per ROS node over a whole run: wraps a command and samples /proc while it runs.

    python bench/node_cpu.py [--period 0.5] [--json out.json] -- COMMAND [ARGS...]

for example ``python bench/node_cpu.py -- python experiments/run_experiment.py --scenario
traverse_onboard --controllers compensated --rtf 1.0``. Every ``--period`` seconds it reads the
process CPU (utime + stime of all threads, /proc/<pid>/stat) of every process whose command line
names a ROS node (``__name:=`` as roslaunch starts them; rosmaster, rosout and roslaunch by their
script names); the last reading of a process before it ends is its CPU over its life (a node
that ends between two samples loses at most one period). At the end it prints, per node, its CPU
in seconds, its share of a core over its own lifetime and over the run, largest first, and the
machine's load average before and after. The command's own output passes through; the exit
status is the command's.

It also sums, over the threads of each node, the time they spent runnable but waiting for a
core (the kernel's per-thread ``/proc/<pid>/task/<tid>/schedstat``, second field; a thread
that ends keeps its last sample): ``rq wait s`` in all, and ``wait/CPU``, seconds waited per
second run. On an idle machine ``wait/CPU`` is near 0; when the cores are oversubscribed every
node waits, and a wait/CPU of 5 means a message's handling takes about six times its CPU time.
This tells a node starved of CPU from one that is waiting on its inputs.

On a virtual machine the host can take cores away: the header gives the share of the machine's
time that was stolen (``/proc/stat``'s steal column) and idle over the run. A run with much
steal says little about the stack (on 2026-12-17 a hold run had up to 46 % stolen in a second).
"""
import argparse
import json
import os
import re
import subprocess
import sys
import time

try:
    import assembly_line_nav  # noqa: F401  (the built workspace)
except ImportError:   # not sourced: the pure modules straight from the source tree
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'src'))

from assembly_line_nav.common.machine_load import read_cpu_times, shares_pct

CLK_TCK = os.sysconf('SC_CLK_TCK')
NAME_ARG = re.compile(r'^__name:=(.+)$')
#: processes without a __name:= that are part of a ROS run, named by their script
INFRA = ('rosmaster', 'rosout', 'roslaunch', 'rosbag')


def node_name(argv, environ_ns=''):
    """The ROS node a command line starts, or None when it is not one (``environ_ns``: the
    process's ROS_NAMESPACE, which roslaunch sets instead of a ``__ns:=``)."""
    ns = environ_ns.rstrip('/')
    name = None
    for arg in argv:
        if arg.startswith('__ns:='):
            ns = arg[len('__ns:='):].rstrip('/')
        m = NAME_ARG.match(arg)
        if m:
            name = m.group(1)
    if name is not None:
        return f'{ns}/{name}' if ns else name
    for arg in argv[:3]:
        base = os.path.basename(arg)
        if base in INFRA:
            return base
    return None


def read_cmdline(pid):
    with open(f'/proc/{pid}/cmdline', 'rb') as f:
        return [a.decode(errors='replace') for a in f.read().split(b'\0') if a]


def read_namespace(pid):
    """The process's ROS_NAMESPACE ('' without one)."""
    with open(f'/proc/{pid}/environ', 'rb') as f:
        for entry in f.read().split(b'\0'):
            if entry.startswith(b'ROS_NAMESPACE='):
                return entry[len(b'ROS_NAMESPACE='):].decode(errors='replace')
    return ''


def read_runqueue_wait_s(pid):
    """{tid: seconds the thread has waited runnable for a core} of every thread of ``pid``."""
    out = {}
    for tid in os.listdir(f'/proc/{pid}/task'):
        try:
            with open(f'/proc/{pid}/task/{tid}/schedstat') as f:
                out[tid] = int(f.read().split()[1]) * 1e-9
        except (FileNotFoundError, ProcessLookupError):
            continue        # the thread ended between the listing and the read
    return out


def read_cpu_s(pid):
    """utime + stime of the process (all its threads) in seconds."""
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


class Sampler:
    """The command line is read again at every sample: a process seen between its fork and
    its exec still has roslaunch's (so a pid's node name is the last one it had)."""

    def __init__(self):
        self.seen = {}          # pid -> dict(name, cpu_s, first_s, last_s, waits {tid: s})

    def sample(self, now):
        for entry in os.listdir('/proc'):
            if not entry.isdigit():
                continue
            pid = int(entry)
            try:
                argv = read_cmdline(pid)
                name = node_name(argv)
                if name is None:
                    continue
                if name not in INFRA:
                    name = node_name(argv, read_namespace(pid))
                rec = self.seen.get(pid)
                if rec is None:
                    rec = self.seen[pid] = dict(name=name, cpu_s=0.0, first_s=now, last_s=now,
                                                waits={})
                rec['name'] = name
                rec['cpu_s'] = read_cpu_s(pid)
                rec['waits'].update(read_runqueue_wait_s(pid))
                rec['last_s'] = now
            except (FileNotFoundError, ProcessLookupError, PermissionError):
                continue    # ended between the listing and the read: its last sample stands

    def per_node(self):
        """{node name: (cpu_s, life_s, runqueue wait s)} summed over its processes (a respawned
        node adds up)."""
        out = {}
        for rec in self.seen.values():
            cpu, life, wait = out.get(rec['name'], (0.0, 0.0, 0.0))
            out[rec['name']] = (cpu + rec['cpu_s'], life + rec['last_s'] - rec['first_s'],
                                wait + sum(rec['waits'].values()))
        return out


def report(nodes, wall_s, loads, machine):
    """``machine``: machine_load.shares_pct over the run."""
    total = sum(cpu for cpu, _, _ in nodes.values())
    waited = sum(wait for _, _, wait in nodes.values())
    print(f'\nCPU per node over the run ({wall_s:.1f} s wall; load average {loads[0]:.1f} '
          f'before, {loads[1]:.1f} after; {total:.1f} s CPU = {total / wall_s:.2f} cores; '
          f'{waited:.1f} s waited for a core; the machine {machine["machine_idle_pct"]:.0f} % '
          f'idle, {machine["host_stolen_pct"]:.0f} % stolen by the host)')
    print(f'{"node":44s} {"CPU s":>8s} {"% core (life)":>14s} {"% core (run)":>13s} '
          f'{"rq wait s":>10s} {"wait/CPU":>9s}')
    for name, (cpu, life, wait) in sorted(nodes.items(), key=lambda kv: -kv[1][0]):
        own = 100.0 * cpu / life if life > 0 else float('nan')
        ratio = wait / cpu if cpu > 0 else float('nan')
        print(f'{name:44s} {cpu:8.2f} {own:14.1f} {100.0 * cpu / wall_s:13.1f} {wait:10.2f} '
              f'{ratio:9.2f}')


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--period', type=float, default=0.5, help='s between samples (0.5)')
    ap.add_argument('--json', help='also write {node: {cpu_s, life_s, runqueue_wait_s}} here')
    ap.add_argument('command', nargs=argparse.REMAINDER, help='-- COMMAND [ARGS...]')
    args = ap.parse_args(argv)
    command = args.command[1:] if args.command[:1] == ['--'] else args.command
    if not command:
        ap.error('no command given (put it after --)')
    if not args.period > 0:
        ap.error(f'--period must be > 0 s, got {args.period}')
    sampler = Sampler()
    load0 = os.getloadavg()[0]
    machine0 = read_cpu_times()
    t0 = time.monotonic()
    proc = subprocess.Popen(command)
    try:
        while proc.poll() is None:
            sampler.sample(time.monotonic() - t0)
            time.sleep(args.period)
    except KeyboardInterrupt:
        proc.wait()
    wall = time.monotonic() - t0
    machine = shares_pct(machine0, read_cpu_times())
    nodes = sampler.per_node()
    report(nodes, wall, (load0, os.getloadavg()[0]), machine)
    if args.json:
        with open(args.json, 'w') as f:
            json.dump({n: dict(cpu_s=cpu, life_s=life, runqueue_wait_s=wait)
                       for n, (cpu, life, wait) in nodes.items()}, f, indent=1)
    return proc.returncode


if __name__ == '__main__':
    sys.exit(main())
