#!/usr/bin/env python3
"""The fault suite of issue 10: the parsers fuzzed against pymavlink and the documented line
format, px4flow_node on a pty with device faults and SIGINTs, bad-config starts of every node.

Usage (in the built workspace, the venv's python first on PATH)::

    python test/fault/fault_suite.py --quick     # what `make test` runs (fault_suite.test)
    python test/fault/fault_suite.py             # the full run
    python test/fault/fault_suite.py --parts mavlink,encoder --seed 7

Parts (each prints one table of counts, then PASS or FAIL with what was wrong):

1. ``mavlink``: fuzz_mavlink (frames, lost, false, field differences from pymavlink, exceptions);
2. ``encoder``: fuzz_encoder (lines, lost, false, sequence gaps, exceptions);
3. ``px4flow``: px4flow_faults (twists, wrong twists, diagnostics, reconnect times, exit codes);
4. ``configs``: bad_configs (exit codes, the one line naming the parameter).

Parts 3 and 4 start a roscore of their own on a free port (nothing else is touched). Seeded and
deterministic for parts 1 and 2 (the seed is printed); parts 3 and 4 run in real time. Exits 0
when every part passed, 1 otherwise.
"""

import argparse
import os
import sys
import tempfile
import time

import bad_configs
import fuzz_encoder
import fuzz_mavlink
import px4flow_faults
from fault_common import Part, PrivateRoscore, cpu_seconds

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..'))
PARTS = ('mavlink', 'encoder', 'px4flow', 'configs')
#: (quick, full) sizes
SIZES = {'frames': (20_000, 100_000), 'lines': (20_000, 100_000), 'sigint': (10, 100),
         'unplugs': (3, 10)}


def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='the short run of make test')
    ap.add_argument('--seed', type=int, default=10, help='seed of the fuzzing (default 10)')
    ap.add_argument('--parts', default=','.join(PARTS),
                    help=f'comma-separated subset of {",".join(PARTS)}')
    for key, (quick, full) in SIZES.items():
        ap.add_argument(f'--{key}', type=int, default=None,
                        help=f'override (quick {quick}, full {full})')
    args = ap.parse_args(argv)
    for key, (quick, full) in SIZES.items():
        if getattr(args, key) is None:
            setattr(args, key, quick if args.quick else full)
    args.parts = [p.strip() for p in args.parts.split(',') if p.strip()]
    unknown = set(args.parts) - set(PARTS)
    if unknown:
        ap.error(f'unknown parts {sorted(unknown)}; choose from {PARTS}')
    return args


def timed(part, fn, *args):
    t0, c0 = time.monotonic(), cpu_seconds()
    try:
        fn(part, *args)
    except Exception as exc:  # noqa: BLE001 - a crash of the suite is a failed part
        import traceback
        part.check(False, f'the part crashed: {exc!r}')
        part.note(traceback.format_exc().strip().replace('\n', ' | '))
    part.seconds = time.monotonic() - t0
    part.cpu_seconds = cpu_seconds() - c0
    print(part.format(), flush=True)
    return part


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    t0, c0 = time.monotonic(), cpu_seconds()
    mode = 'quick' if args.quick else 'full'
    print(f'fault suite ({mode}): seed {args.seed}, parts {",".join(args.parts)}', flush=True)
    parts = []
    if 'mavlink' in args.parts:
        parts.append(timed(Part(f'1 MAVLink fuzzing vs pymavlink ({args.frames} messages)',
                                fuzz_mavlink.COLUMNS), fuzz_mavlink.run, args.seed,
                           args.frames))
    if 'encoder' in args.parts:
        parts.append(timed(Part(f'2 encoder line fuzzing ({args.lines} lines)',
                                fuzz_encoder.COLUMNS), fuzz_encoder.run, args.seed, args.lines))
    if 'px4flow' in args.parts or 'configs' in args.parts:
        with tempfile.TemporaryDirectory(prefix='fault_suite_') as tmp:
            roscore = None
            try:
                t_core = time.monotonic()
                roscore = PrivateRoscore()
                print(f'roscore of the suite on port {roscore.port}, up after '
                      f'{time.monotonic() - t_core:.1f} s', flush=True)
            except RuntimeError as exc:
                part = Part('roscore', ('error',))
                part.check(False, str(exc))
                parts.append(part)
                print(part.format(), flush=True)
            if roscore is not None:
                with roscore:
                    if 'px4flow' in args.parts:
                        parts.append(timed(
                            Part(f'3 px4flow_node on a pty ({args.unplugs} unplugs, '
                                 f'{args.sigint} SIGINTs)', px4flow_faults.COLUMNS),
                            _px4flow, roscore, tmp, args))
                    if 'configs' in args.parts:
                        parts.append(timed(
                            Part(f'4 bad-config starts ({mode})', bad_configs.COLUMNS),
                            bad_configs.run, ROOT, roscore, tmp, args.quick))
    failed = [p.title for p in parts if not p.passed]
    print(f'fault suite ({mode}): {len(parts) - len(failed)} of {len(parts)} parts passed '
          f'in {time.monotonic() - t0:.1f} s wall, {cpu_seconds() - c0:.1f} s CPU (with '
          f'children){"; FAILED: " + "; ".join(failed) if failed else ""}', flush=True)
    return 1 if failed else 0


def _px4flow(part, roscore, tmp, args):
    listener = px4flow_faults.Listener(roscore.env)
    try:
        px4flow_faults.run(part, ROOT, roscore.env, listener, args.sigint, args.unplugs, tmp)
    finally:
        listener.close()


if __name__ == '__main__':
    sys.exit(main())
