"""Fault suite part 1: the MAVLink parser (sensing.mavlink_flow) against pymavlink.

A seeded random stream of frames encoded by pymavlink (its MAVLink 1 dialect for v1 frames, its
MAVLink 2 dialect for v2, signed and unsigned): OPTICAL_FLOW, OPTICAL_FLOW_RAD, HEARTBEAT,
PARAM_VALUE, STATUSTEXT and ids the parser does not carry, from three sources, with truncated
and bit-flipped frames, duplicated frames, random garbage and fake headers between them. The
stream is fed to a :class:`MavlinkFlowParser` in random read sizes, with a ``flush()`` (an idle
link) at some frame boundaries, and every frame it returns is compared with what pymavlink
encoded at that offset:

* **false**: a returned frame that is not, byte for byte, a frame pymavlink encoded (a clean
  one, or a cut one completed by the bytes behind it, which pymavlink reads the same way);
* **field mismatches**: header (version, seq, sysid, compid, msgid, signed, size), payload, and
  every decoded field against pymavlink's decoding of the same bytes; v1 OPTICAL_FLOW has NaN
  flow_rate fields by the parser's contract;
* **lost**: a clean frame of a carried id (and version) not returned; **unexplained** if no
  returned frame overlaps it (the parser's documented guarantee: noise costs a clean frame only
  by forming a valid frame that runs into it);
* **lost_before** against the generator's own message count per source, and **rx_time**
  against the read that delivered the frame's last byte;
* **exceptions** raised by ``feed``/``flush``, and the byte accounting of ParserStats.

The same stream also goes through a parser with ``accept_v2=False``, which must return exactly
the v1 frames.
"""

import bisect
import math
import random
import struct

from pymavlink.dialects.v10 import common as mavlink1
from pymavlink.dialects.v20 import common as mavlink2

from assembly_line_nav.sensing import mavlink_flow as ours

#: (sysid, compid) of the senders: the PX4Flow, an autopilot, a second flow sensor.
SOURCES = ((81, 50), (1, 1), (81, 51))
SOURCE_WEIGHTS = (0.8, 0.1, 0.1)
#: ids the parser carries, with their share of the known frames
KNOWN = ((100, 0.45), (106, 0.2), (0, 0.12), (22, 0.15), (253, 0.08))
#: ids the parser does not carry (<= 255: sendable as v1 too; 256, 331: v2 only)
UNKNOWN_V1 = (1, 24, 30, 33, 74, 132, 147, 230, 241)
UNKNOWN_V2_ONLY = (256, 331)
SIGNING_KEY = bytes(range(32))
COLUMNS = ('parser', 'sent', 'returned', 'matched', 'lost', 'unexplained', 'reassembled',
           'false', 'field diffs', 'lost_before diffs', 'rx_time diffs', 'exceptions')
INT_RANGES = {
    'uint8_t': (0, 0xFF), 'int8_t': (-0x80, 0x7F), 'uint16_t': (0, 0xFFFF),
    'int16_t': (-0x8000, 0x7FFF), 'uint32_t': (0, 0xFFFFFFFF),
    'int32_t': (-0x80000000, 0x7FFFFFFF), 'uint64_t': (0, 0xFFFFFFFFFFFFFFFF),
    'int64_t': (-0x8000000000000000, 0x7FFFFFFFFFFFFFFF), 'uint8_t_mavlink_version': (0, 0xFF),
}


class Emitted:
    """One message as pymavlink encoded it, and what became of it in the stream."""

    __slots__ = ('offset', 'data', 'intended', 'kind', 'source', 'index', 'msgid', 'version',
                 'signed')

    def __init__(self, data, kind, source, index, msgid, version, signed):
        self.offset = 0
        self.data = data          # the bytes in the stream (cut or flipped for corruptions)
        self.intended = data      # the bytes pymavlink encoded
        self.kind = kind          # clean, duplicate, truncated, bitflip
        self.source = source
        self.index = index        # the source's message count (duplicates share it)
        self.msgid = msgid
        self.version = version
        self.signed = signed


def _float32(rng):
    r = rng.random()
    if r < 0.25:
        return 0.0
    if r < 0.27:
        return rng.choice((math.nan, math.inf, -math.inf, -0.0, 1e-40))
    if r < 0.32:   # any bit pattern but NaN (NaN payload bits need not survive a double)
        value = struct.unpack('<f', struct.pack('<I', rng.getrandbits(32)))[0]
        return 0.0 if math.isnan(value) else value
    return struct.unpack('<f', struct.pack('<f', rng.uniform(-50.0, 50.0)))[0]


def _value(rng, kind):
    if kind == 'char':
        return bytes(rng.randint(1, 127) for _ in range(rng.randint(0, 16)))
    if kind in ('float', 'double'):
        return _float32(rng)
    low, high = INT_RANGES[kind]
    r = rng.random()
    if r < 0.25:
        return 0
    if r < 0.35:
        return rng.choice((low, high))
    return rng.randint(low, high)


def random_message(rng, dialect, msgid):
    """A pymavlink message of ``msgid`` with random field values (many zeros, some extremes)."""
    cls = dialect.mavlink_map[msgid]
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths))   # wire order
    args = []
    for name, kind in zip(cls.fieldnames, cls.fieldtypes):
        length = lengths[name]
        if kind == 'char':
            text = _value(rng, 'char')[:length or 1]
            args.append(text)
        elif length:
            args.append([_value(rng, kind) for _ in range(length)])
        else:
            args.append(_value(rng, kind))
    return cls(*args)


class Encoders:
    """pymavlink encoders per source: MAVLink 1, MAVLink 2, MAVLink 2 signed; one sequence
    counter per source shared by all three (it counts every message of the link)."""

    def __init__(self):
        self.v1 = {s: mavlink1.MAVLink(None, srcSystem=s[0], srcComponent=s[1]) for s in SOURCES}
        self.v2 = {s: mavlink2.MAVLink(None, srcSystem=s[0], srcComponent=s[1]) for s in SOURCES}
        self.v2s = {}
        for s in SOURCES:
            mav = mavlink2.MAVLink(None, srcSystem=s[0], srcComponent=s[1])
            mav.signing.secret_key = SIGNING_KEY
            mav.signing.link_id = 3
            mav.signing.timestamp = 1_000_000
            mav.signing.sign_outgoing = True
            self.v2s[s] = mav
        self.count = dict.fromkeys(SOURCES, 0)

    def encode(self, rng, msgid, source, version, signed, new_index=True):
        if new_index:
            self.count[source] += 1
        index = self.count[source]
        dialect = mavlink1 if version == 1 else mavlink2
        mav = (self.v1 if version == 1 else self.v2s if signed else self.v2)[source]
        mav.seq = index & 0xFF
        data = random_message(rng, dialect, msgid).pack(mav)
        return data, index


def generate(rng, n_frames):
    """(stream bytes, [Emitted], flush offsets): about ``n_frames`` messages with noise."""
    enc = Encoders()
    stream = bytearray()
    emitted = []
    flushes = []
    known_ids = [m for m, _ in KNOWN]
    known_w = [w for _, w in KNOWN]
    last_clean = None
    while len(emitted) < n_frames:
        r = rng.random()
        if r < 0.08:   # garbage, biased towards start bytes
            stream += bytes(rng.choice((0xFE, 0xFD)) if rng.random() < 0.2
                            else rng.getrandbits(8) for _ in range(rng.randint(1, 64)))
            continue
        if r < 0.11:   # a fake header of a carried id: start byte, plausible length, junk
            msgid = rng.choice(known_ids)
            spec = ours.MESSAGE_SPECS[msgid]
            if rng.random() < 0.5:
                head = bytes((0xFE, spec.base_len, rng.getrandbits(8), 81, 50, msgid))
            else:
                head = bytes((0xFD, rng.randint(1, spec.max_len), rng.choice((0, 1)), 0,
                              rng.getrandbits(8), 81, 50, msgid, 0, 0))
            stream += head + bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 40)))
            continue
        if r < 0.14:
            flushes.append(len(stream))
            continue
        if r < 0.15 and last_clean is not None:   # the same frame again
            e = Emitted(last_clean.data, 'duplicate', last_clean.source, last_clean.index,
                        last_clean.msgid, last_clean.version, last_clean.signed)
            e.offset = len(stream)
            stream += e.data
            emitted.append(e)
            continue
        source = rng.choices(SOURCES, SOURCE_WEIGHTS)[0]
        v = rng.random()
        version, signed = (1, False) if v < 0.5 else (2, v > 0.88)
        if r < 0.20:
            msgid = rng.choice(UNKNOWN_V1 + (UNKNOWN_V2_ONLY if version == 2 else ()))
        else:
            msgid = rng.choices(known_ids, known_w)[0]
        data, index = enc.encode(rng, msgid, source, version, signed)
        kind = 'clean'
        c = rng.random()
        if c < 0.06:
            kind = 'truncated'
        elif c < 0.12:
            kind = 'bitflip'
        e = Emitted(data, kind, source, index, msgid, version, signed)
        if kind == 'truncated':
            e.data = data[:rng.randint(1, len(data) - 1)]
        elif kind == 'bitflip':
            flipped = bytearray(data)
            for _ in range(rng.randint(1, 3)):
                flipped[rng.randrange(len(flipped))] ^= 1 << rng.randrange(8)
            e.data = bytes(flipped)
            if e.data == data:
                e.kind = 'clean'
        e.offset = len(stream)
        stream += e.data
        emitted.append(e)
        if e.kind == 'clean':
            last_clean = e
    return bytes(stream), emitted, flushes


def chunk_plan(rng, length, flushes):
    """[(start, end, flush_after)]: random read sizes, a read ending at every flush offset."""
    cuts = sorted(set(flushes) | {length})
    plan = []
    pos = 0
    for cut in cuts:
        while pos < cut:
            r = rng.random()
            size = rng.randint(1, 8) if r < 0.3 else (rng.randint(9, 64) if r < 0.7
                                                      else rng.randint(65, 600))
            end = min(cut, pos + size)
            plan.append([pos, end, False])
            pos = end
        if plan and cut != length:
            plan[-1][2] = True
    return plan


def _same(a, b):
    if isinstance(a, float) or isinstance(b, float):
        a, b = float(a), float(b)
        return (math.isnan(a) and math.isnan(b)) or a == b
    return a == b


def _field_diffs(frame, ref_msg, emitted):
    """Names of the frame's fields that differ from pymavlink's decoding of the same bytes."""
    diffs = []
    head = (frame.version, frame.seq, frame.sysid, frame.compid, frame.msgid, frame.signed,
            frame.size)
    want = (emitted.version, emitted.index & 0xFF, emitted.source[0], emitted.source[1],
            emitted.msgid, emitted.signed, len(emitted.intended))
    names = ('version', 'seq', 'sysid', 'compid', 'msgid', 'signed', 'size')
    diffs += [n for n, a, b in zip(names, head, want) if a != b]
    header_len = 6 if emitted.version == 1 else 10
    payload = emitted.intended[header_len:header_len + emitted.intended[1]]
    spec = ours.MESSAGE_SPECS[emitted.msgid]
    padded = payload + bytes(spec.max_len - len(payload)) if emitted.version == 2 else payload
    if frame.payload != padded:
        diffs.append('payload')
    msg = frame.message
    if msg is None:
        if emitted.msgid in (0, 100, 106):
            diffs.append('message')
        return diffs
    for name in msg.__dataclass_fields__:
        value = getattr(msg, name)
        if emitted.version == 1 and name in ('flow_rate_x', 'flow_rate_y'):
            if not math.isnan(value):
                diffs.append(name)   # no extension fields in v1: NaN by contract
            continue
        if not _same(value, getattr(ref_msg, name)):
            diffs.append(name)
    return diffs


def run_parser(stream, emitted, plan, accept_v2):
    """Feed ``stream`` by ``plan``; compare; return the row of counts and a few examples."""
    parser = ours.MavlinkFlowParser(accept_v2=accept_v2)
    decoder = mavlink2.MAVLink(None)
    returned = []
    exceptions = 0
    chunk_of_end = []   # (end offset, rx_time) of each read
    for i, (start, end, flush) in enumerate(plan):
        rx = float(i + 1)
        chunk_of_end.append(end)
        try:
            returned += parser.feed(stream[start:end], rx)
            if flush:
                returned += parser.flush()
        except Exception:  # noqa: BLE001 - the count is the result
            exceptions += 1
    try:
        returned += parser.flush()
    except Exception:  # noqa: BLE001
        exceptions += 1

    by_offset = {}
    for e in emitted:
        by_offset.setdefault(e.offset, e)
    carried = [e for e in emitted if e.kind in ('clean', 'duplicate')
               and e.msgid in ours.MESSAGE_SPECS and (accept_v2 or e.version == 1)]
    matched = reassembled = false = field_diffs = lost_diffs = rx_diffs = signature_cuts = 0
    covered = []   # (start, end) of every returned frame
    examples = []
    last_index = {}
    total_lost = {}
    marks = {}
    for frame in returned:
        start, end = frame.offset, frame.offset + frame.size
        covered.append((start, end))
        e = by_offset.get(start)
        # a signature is not verified (no key on this link): a signed frame cut in its
        # signature and completed by the next bytes carries the sender's frame all the same
        signed_end = end - ours.SIGNATURE_LEN if frame.signed else end
        if (e is None or len(e.intended) != frame.size
                or stream[start:signed_end] != e.intended[:signed_end - start]):
            false += 1
            if len(examples) < 3:
                examples.append(f'false frame at {start}: {stream[start:end].hex()}')
            continue
        if stream[start:end] == e.data[:frame.size] and e.kind in ('clean', 'duplicate'):
            matched += 1
        else:
            reassembled += 1   # a cut frame completed by the bytes behind it, as sent
            if stream[start:end] != e.intended:
                signature_cuts += 1
        ref = decoder.decode(bytearray(e.intended))
        diffs = _field_diffs(frame, ref, e)
        if diffs:
            field_diffs += 1
            if len(examples) < 3:
                examples.append(f'{e.kind} msgid {e.msgid} v{e.version} at {start}: {diffs}')
        # lost_before from the generator's message count of the source
        last = last_index.get(e.source)
        lost = 0 if last is None or e.index <= last else e.index - last - 1
        last_index[e.source] = e.index
        total = total_lost.get(e.source, 0) + lost
        total_lost[e.source] = total
        key = (e.source, e.msgid)
        want_lost = total - marks.get(key, total)
        marks[key] = total
        if frame.lost_before != want_lost:
            lost_diffs += 1
            if len(examples) < 3:
                examples.append(f'lost_before {frame.lost_before} != {want_lost} at {start}')
        want_rx = float(bisect.bisect_left(chunk_of_end, end) + 1)
        if frame.rx_time != want_rx:
            rx_diffs += 1
            if len(examples) < 3:
                examples.append(f'rx_time {frame.rx_time} != {want_rx} at {start}')
    returned_offsets = {f.offset for f in returned}
    lost = [e for e in carried if e.offset not in returned_offsets]
    starts = [c[0] for c in covered]
    unexplained = 0
    for e in lost:
        i = bisect.bisect_right(starts, e.offset + len(e.data) - 1)
        overlapped = any(s < e.offset + len(e.data) and t > e.offset
                         for s, t in covered[max(0, i - 2):i])
        if not overlapped:
            unexplained += 1
            if len(examples) < 3:
                examples.append(f'clean msgid {e.msgid} v{e.version} lost at {e.offset}')
    s = parser.stats
    accounting = (s.bytes_in == len(stream) and parser.buffered == 0
                  and s.frame_bytes + s.garbage_bytes == s.bytes_in
                  and s.frames_ok == len(returned))
    row = dict(parser='v1+v2' if accept_v2 else 'v1 only', sent=len(carried),
               returned=len(returned), matched=matched, lost=len(lost), unexplained=unexplained,
               reassembled=reassembled, false=false, **{
                   'field diffs': field_diffs, 'lost_before diffs': lost_diffs,
                   'rx_time diffs': rx_diffs, 'exceptions': exceptions})
    if not accepted_versions_ok(returned, accept_v2):
        examples.append('a v2 frame came out of the v1-only parser')
        row['false'] += 1
    if signature_cuts:
        examples.append(f'{signature_cuts} of the reassembled frames are signed frames cut in '
                        'their (unverified) signature, completed by the next frame\'s bytes')
    return row, accounting, examples, s


def run_pymavlink(stream, emitted, plan):
    """The same reads through pymavlink's own parser (robust mode), for comparison only."""
    mav = mavlink2.MAVLink(None)
    mav.robust_parsing = True
    got = []
    exceptions = 0
    for start, end, _ in plan:
        try:
            got += mav.parse_buffer(stream[start:end]) or []
        except Exception:  # noqa: BLE001 - the count is the result
            exceptions += 1
    intended = {}
    for e in emitted:
        intended.setdefault(bytes(e.intended), e)
    messages = [m for m in got if not isinstance(m, mavlink2.MAVLink_bad_data)]
    found = [intended.get(bytes(m.get_msgbuf())) for m in messages]
    carried = [e for e in emitted if e.kind in ('clean', 'duplicate')
               and e.msgid in ours.MESSAGE_SPECS]
    matched = sum(1 for e in found if e is not None and e.msgid in ours.MESSAGE_SPECS)
    return dict(parser='pymavlink', sent=len(carried), returned=len(messages),
                matched=matched, lost=max(0, len(carried) - matched), unexplained='-',
                reassembled='-', false=sum(1 for e in found if e is None),
                **{'field diffs': '-', 'lost_before diffs': '-', 'rx_time diffs': '-',
                   'exceptions': exceptions})


def accepted_versions_ok(returned, accept_v2):
    return accept_v2 or all(f.version == 1 for f in returned)


def run(part, seed, n_frames):
    rng = random.Random(seed)
    stream, emitted, flushes = generate(rng, n_frames)
    plan = chunk_plan(rng, len(stream), flushes)
    kinds = {}
    for e in emitted:
        kinds[e.kind] = kinds.get(e.kind, 0) + 1
    unknown = sum(1 for e in emitted if e.msgid not in ours.MESSAGE_SPECS)
    part.note(f'seed {seed}: {len(emitted)} messages encoded by pymavlink ({kinds}; '
              f'{unknown} of ids the parser does not carry), {len(stream)} bytes, '
              f'{len(plan)} reads, {len(flushes)} flushes')
    for accept_v2 in (True, False):
        row, accounting, examples, stats = run_parser(stream, emitted, plan, accept_v2)
        part.add_row(**row)
        name = row['parser']
        part.check(row['false'] == 0, f'{name}: {row["false"]} false frames')
        part.check(row['exceptions'] == 0, f'{name}: {row["exceptions"]} exceptions')
        part.check(row['field diffs'] == 0, f'{name}: {row["field diffs"]} frames differ '
                   'from pymavlink')
        part.check(row['unexplained'] == 0, f'{name}: {row["unexplained"]} clean frames lost '
                   'without an overlapping frame made of noise')
        part.check(row['lost_before diffs'] == 0, f'{name}: lost_before wrong '
                   f'{row["lost_before diffs"]} times')
        part.check(row['rx_time diffs'] == 0, f'{name}: rx_time wrong {row["rx_time diffs"]} '
                   'times')
        part.check(accounting, f'{name}: byte accounting of ParserStats does not add up')
        part.check(row['matched'] > 0.5 * row['sent'], f'{name}: only {row["matched"]} of '
                   f'{row["sent"]} clean frames returned')
        for example in examples:
            part.note(f'{name}: {example}')
        if accept_v2:
            part.note(f'{name} parser stats: crc errors {stats.crc_errors}, length errors '
                      f'{stats.length_errors}, unknown ids {stats.unknown_ids}, incompat '
                      f'{stats.incompat_errors}, truncated {stats.truncated}, garbage bytes '
                      f'{stats.garbage_bytes}, seq repeats {stats.seq_repeats}')
    part.add_row(**run_pymavlink(stream, emitted, plan))
    part.note('pymavlink row: its own parser on the same reads, for comparison (not checked); '
              'returned = messages of any id, matched = frames of the ids ours carries')
    return len(emitted)
