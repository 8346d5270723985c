"""Throughput of the PX4Flow MAVLink parser on one core: frames per second, clean and noisy.

Prints numbers and asserts nothing (``make bench`` pins it to core 0). For scale: four PX4Flows
at the 2013 firmware's ~125 Hz are 500 frames/s; a 921600-baud USB link full of 34-byte frames
is ~2700 frames/s. With pymavlink installed (a test-only dependency) the same streams are also
parsed by ``pymavlink`` (robust parsing) as a reference, and the clean frames each parser
recovers from the noisy stream are counted.

    python bench/bench_mavlink_parser.py [--frames N] [--repeats R]
"""

import argparse
import random
import time

from assembly_line_nav.sensing import mavlink_flow as mf


def make_streams(n_frames, seed=1):
    rng = random.Random(seed)
    frames = []
    for i in range(n_frames):
        msg = mf.OpticalFlow(time_usec=1_000_000 + 8000 * i, flow_comp_m_x=0.0,
                             flow_comp_m_y=0.0, ground_distance=0.0,
                             flow_x=rng.randint(-300, 300), flow_y=rng.randint(-300, 300),
                             sensor_id=77, quality=rng.choice((0, 153, 204, 255)))
        frames.append(mf.pack_optical_flow(msg, i))
        if i % 125 == 0:
            frames.append(mf.pack_heartbeat(i))
    clean = b"".join(frames)
    noisy = bytearray()
    corrupted = 0
    for frame in frames:
        r = rng.random()
        if r < 0.05:  # a burst of line noise between frames, rich in start bytes
            noisy += bytes(rng.choice((0xFE, 0xFD, 26, 100, rng.randrange(256)))
                           for _ in range(rng.randint(1, 20)))
            noisy += frame
        elif r < 0.10:  # bytes lost inside the frame
            cut = rng.randint(1, len(frame) - 2)
            noisy += frame[:cut] + frame[cut + rng.randint(1, 5):]
            corrupted += 1
        else:
            noisy += frame
    return len(frames), clean, bytes(noisy), corrupted


def chunks(data, size):
    return [data[i:i + size] for i in range(0, len(data), size)]


def time_ours(pieces, repeats):
    best = float("inf")
    for _ in range(repeats):
        parser = mf.MavlinkFlowParser()
        n = 0
        t0 = time.perf_counter()
        for piece in pieces:
            n += len(parser.feed(piece))
        n += len(parser.flush())
        best = min(best, time.perf_counter() - t0)
    return n, best, parser.stats


def time_pymavlink(pieces, repeats):
    from pymavlink.dialects.v10 import common

    best = float("inf")
    good = 0
    for _ in range(repeats):
        mav = common.MAVLink(None)
        mav.robust_parsing = True
        good = 0
        t0 = time.perf_counter()
        for piece in pieces:
            out = mav.parse_buffer(piece)
            if out:
                good += sum(1 for m in out if m.get_type() != "BAD_DATA")
        best = min(best, time.perf_counter() - t0)
    return good, best


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    total, clean, noisy, corrupted = make_streams(args.frames)
    print(f"stream: {total} frames ({len(clean)} B clean, {len(noisy)} B noisy, "
          f"{corrupted} frames damaged in the noisy one)")
    try:
        import pymavlink  # noqa: F401
        have_pymavlink = True
    except ImportError:
        have_pymavlink = False
    print(f"{'stream':<7} {'read size':>9} {'parser':<10} {'frames out':>10} "
          f"{'frames/s':>10} {'MB/s':>6}")
    for name, data in (("clean", clean), ("noisy", noisy)):
        for size in (64, 1024):
            pieces = chunks(data, size)
            n, dt, stats = time_ours(pieces, args.repeats)
            print(f"{name:<7} {size:>9} {'ours':<10} {n:>10} {n / dt:>10.0f} "
                  f"{len(data) / dt / 1e6:>6.2f}")
            if have_pymavlink:
                good, dt_ref = time_pymavlink(pieces, args.repeats)
                print(f"{name:<7} {size:>9} {'pymavlink':<10} {good:>10} {good / dt_ref:>10.0f} "
                      f"{len(data) / dt_ref / 1e6:>6.2f}")
        if name == "noisy":
            print(f"noisy stream, ours: lost {total - n} frames for {corrupted} damaged "
                  f"(crc errors {stats.crc_errors}, length errors {stats.length_errors}, "
                  f"unknown ids {stats.unknown_ids}, garbage bytes {stats.garbage_bytes})")
            if have_pymavlink:
                print(f"noisy stream, pymavlink: lost {total - good} frames")


if __name__ == "__main__":
    main()
