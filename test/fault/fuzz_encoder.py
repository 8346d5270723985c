"""Fault suite part 2: the ground-truth encoder's line parser (sensing.encoder_protocol).

The reference is the protocol as the firmware sends it (firmware/ground_truth_encoder, README
there), written again here from that text: ``$ENC,<seq>,<micros>,<ticks>*<CRC>\\r\\n`` with
``seq`` uint16, ``micros`` uint32, ``ticks`` int32 (``%u``, ``%lu``, ``%ld``) and the CRC of
avr-libc's ``_crc_xmodem_update`` bit by bit (poly 0x1021, init 0xFFFF) over the characters
between ``$`` and ``*``, four upper-case hex digits; ``$BOOT,<version>*<CRC>\\r\\n`` after a
reset. Nothing of encoder_protocol's formatting or CRC is used to make the stream.

A seeded device runs through counter and clock wraps and resets; its lines are cut, bit-flipped,
duplicated, mixed with garbage (biased towards ``$``, ``*``, ``,``, digits and newlines), overlong
junk and lines that have a valid CRC but bad content (out-of-range fields, unknown type, wrong
field count, non-digits), and fed in random read sizes. Every returned sample must be the next
sent line, field for field (else it is false), stamped with the read that delivered its
newline; the parser's sequence-gap count must match the lines lost; a clean line lost without a
corruption just in front of it is counted as unexplained. The samples also go through
SurfaceSpeedEstimator (no exception, no non-finite speed). A flipped line whose flip fell in
the CRC's text so that it reads the same number (a hex digit in lower case, a leading 0 turned
into a blank) carries the fields sent: it is counted as recovered, not as false.
"""

import bisect
import math
import random

from assembly_line_nav.sensing.encoder_protocol import (
    EncoderBoot,
    EncoderLineParser,
    EncoderSample,
    SurfaceSpeedEstimator,
)

COLUMNS = ('lines sent', 'returned', 'matched', 'recovered', 'lost', 'unexplained', 'false',
           'rx_time diffs', 'seq gaps (want)', 'corrupt', 'exceptions', 'non-finite speeds')
GARBAGE_ALPHABET = b'$*,\r\n0123456789ABCDEFENCBOOT-'
#: a returned line is looked for among this many sent lines after the previous match
SEARCH_AHEAD = 64


def xmodem_crc(text):
    """avr-libc _crc_xmodem_update over ``text``, starting from 0xFFFF."""
    crc = 0xFFFF
    for byte in text:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
    return crc


def line(body):
    """``$<body>*<CRC>\\r\\n`` as the sketch's sendLine writes it."""
    return b'$' + body + b'*%04X\r\n' % xmodem_crc(body)


class Item:
    __slots__ = ('offset', 'data', 'kind', 'fields', 'epoch')

    def __init__(self, data, kind, fields=None, epoch=0):
        self.offset = 0
        self.data = data
        self.kind = kind          # sample, boot, truncated, bitflip, garbage, invalid
        self.fields = fields      # (seq, micros, ticks) or (version,) or None
        self.epoch = epoch


class Device:
    """The Arduino's state: counter, micros() and the cumulative count, all wrapping."""

    def __init__(self, rng):
        self.rng = rng
        self.epoch = 0
        self.reset(first=True)

    def reset(self, first=False):
        rng = self.rng
        self.seq = rng.choice((0, 65530, rng.randrange(65536))) if first else 0
        self.micros = rng.choice((rng.randrange(1 << 32), (1 << 32) - 100_000, 3_000))
        self.ticks = rng.choice((0, (1 << 31) - 500, -(1 << 31) + 500, rng.randint(-5000, 5000)))
        self.epoch += 1

    def sample(self):
        rng = self.rng
        fields = (self.seq, self.micros, self.ticks)
        body = b'ENC,%d,%d,%d' % fields
        self.seq = (self.seq + 1) % 65536
        self.micros = (self.micros + 20_000 + rng.randint(-8, 8)) % (1 << 32)
        step = rng.randint(-60, 60)
        self.ticks = (self.ticks + step + (1 << 31)) % (1 << 32) - (1 << 31)
        return body, fields


def invalid_line(rng):
    """A line with a valid CRC and bad content."""
    choice = rng.randrange(6)
    bodies = (b'ENC,65536,1000,5', b'ENC,1,4294967296,5', b'ENC,1,1000,2147483648',
              b'ENC,1,1000', b'FOO,1,2,3', b'ENC,1,1x00,5')
    return line(bodies[choice])


def generate(rng, n_lines):
    device = Device(rng)
    items = []
    stream = bytearray()
    sent = 0
    while sent < n_lines:
        r = rng.random()
        if r < 0.07:
            data = bytes(rng.choice(GARBAGE_ALPHABET) if rng.random() < 0.5
                         else rng.getrandbits(8) for _ in range(rng.randint(1, 24)))
            item = Item(data, 'garbage')
        elif r < 0.09:   # overlong junk after a start character
            body = bytes(rng.choice(b'0123456789,ENC') for _ in range(rng.randint(60, 90)))
            item = Item(b'$' + body + (b'\r\n' if rng.random() < 0.5 else b''), 'garbage')
        elif r < 0.11:
            item = Item(invalid_line(rng), 'invalid')
        elif r < 0.115:
            device.reset()
            item = Item(line(b'BOOT,1'), 'boot', (1,), device.epoch)
            sent += 1
        elif r < 0.125 and items and items[-1].kind == 'sample':
            prev = items[-1]
            item = Item(prev.data, 'sample', prev.fields, prev.epoch)
            sent += 1
        else:
            body, fields = device.sample()
            data = line(body)
            c = rng.random()
            if c < 0.05:
                item = Item(data[:rng.randint(1, len(data) - 1)], 'truncated', fields,
                            device.epoch)
            elif c < 0.10:
                flipped = bytearray(data)
                for _ in range(rng.randint(1, 3)):
                    flipped[rng.randrange(len(flipped))] ^= 1 << rng.randrange(8)
                item = Item(bytes(flipped), 'bitflip' if bytes(flipped) != data else 'sample',
                            fields, device.epoch)
            else:
                item = Item(data, 'sample', fields, device.epoch)
            sent += 1
        item.offset = len(stream)
        stream += item.data
        items.append(item)
    return bytes(stream), items


def reads(rng, length):
    out = []
    pos = 0
    while pos < length:
        r = rng.random()
        size = rng.randint(1, 4) if r < 0.3 else (rng.randint(5, 40) if r < 0.7
                                                  else rng.randint(41, 400))
        out.append((pos, min(length, pos + size)))
        pos += size
    return out


def want_seq_gaps(matched):
    """The sequence gaps a parser must count over the returned lines: lines lost between two
    returned samples of one device run, and whatever the counter jump says when the BOOT line
    that separated two runs was lost (the parser cannot know better)."""
    gaps = 0
    last = None
    for item in matched:
        if item.kind == 'boot':
            last = None
            continue
        if last is not None and item.fields[0] != last.fields[0]:   # a repeat loses nothing
            gaps += (item.fields[0] - last.fields[0] - 1) % 65536
        last = item
    return gaps


def run(part, seed, n_lines):
    rng = random.Random(seed)
    stream, items = generate(rng, n_lines)
    plan = reads(rng, len(stream))
    ends = [end for _, end in plan]
    parser = EncoderLineParser()
    estimator = SurfaceSpeedEstimator(2000.0, 0.025)
    returned = []
    exceptions = non_finite = 0
    for i, (start, end) in enumerate(plan):
        try:
            returned += [(x, float(i + 1)) for x in parser.feed(stream[start:end], float(i + 1))]
        except Exception:  # noqa: BLE001 - the count is the result
            exceptions += 1
    expected = [it for it in items if it.kind in ('sample', 'boot')]
    # a flipped line may still be read: the bit was in the CRC's text (a hex digit in lower
    # case, a leading 0 turned into a blank) and the fields are the ones sent
    candidates = [it for it in items if it.kind in ('sample', 'boot', 'bitflip')]
    recovered = 0
    matched = []
    false = rx_diffs = 0
    examples = []
    pos = 0
    for got, _rx in returned:
        j = pos
        stop = min(len(candidates), pos + SEARCH_AHEAD)
        while j < stop and not _same(got, candidates[j]):
            j += 1
        item = candidates[j] if j < stop else None
        if item is not None and item.kind == 'bitflip':
            star = item.data.rfind(b'*')
            if item.data[:star] == line(_body(item))[:star]:
                recovered += 1
            else:
                item = None
        if item is None:
            false += 1
            if len(examples) < 3:
                examples.append(f'false line {got}')
            continue
        pos = j + 1
        matched.append(item)
        newline = item.offset + len(item.data) - 1
        want_rx = float(bisect.bisect_right(ends, newline) + 1)
        if got.rx_time != want_rx:
            rx_diffs += 1
            if len(examples) < 3:
                examples.append(f'rx_time {got.rx_time} != {want_rx} for {item.data!r}')
        if isinstance(got, EncoderSample):
            try:
                speed = estimator.add(got)
            except Exception:  # noqa: BLE001
                exceptions += 1
                speed = None
            if speed is not None and not (math.isfinite(speed.speed_mps)
                                          and math.isfinite(speed.resolution_mps)):
                non_finite += 1
        else:
            estimator.reset()
    matched_ids = {id(it) for it in matched}
    lost = [it for it in expected if id(it) not in matched_ids]
    corrupt_kinds = ('truncated', 'bitflip', 'garbage', 'invalid')
    index = {id(it): k for k, it in enumerate(items)}
    unexplained = sum(1 for it in lost
                      if index[id(it)] == 0 or items[index[id(it)] - 1].kind not in corrupt_kinds)
    gaps_want = want_seq_gaps(matched)
    corrupt = sum(1 for it in items if it.kind in corrupt_kinds)
    part.add_row(**{'lines sent': len(expected), 'returned': len(returned),
                    'matched': len(matched) - recovered, 'recovered': recovered,
                    'lost': len(lost), 'unexplained': unexplained,
                    'false': false, 'rx_time diffs': rx_diffs,
                    'seq gaps (want)': f'{parser.stats.seq_gaps} ({gaps_want})',
                    'corrupt': corrupt, 'exceptions': exceptions,
                    'non-finite speeds': non_finite})
    s = parser.stats
    part.note(f'seed {seed}: {len(items)} items, {len(stream)} bytes, {len(plan)} reads; parser '
              f'stats: lines ok {s.lines_ok}, boots {s.boots}, checksum errors '
              f'{s.checksum_errors}, malformed {s.malformed_lines}, overlong '
              f'{s.overlong_lines}, garbage bytes {s.garbage_bytes}; estimator resets '
              f'{estimator.resets}')
    for example in examples:
        part.note(example)
    part.check(false == 0, f'{false} false lines')
    part.check(exceptions == 0, f'{exceptions} exceptions')
    part.check(unexplained == 0, f'{unexplained} clean lines lost without a corruption before '
               'them')
    part.check(rx_diffs == 0, f'rx_time wrong {rx_diffs} times')
    part.check(parser.stats.seq_gaps == gaps_want,
               f'sequence gaps {parser.stats.seq_gaps}, the lines say {gaps_want}')
    part.check(non_finite == 0, f'{non_finite} non-finite speeds')
    part.check(s.lines_ok + s.boots == len(returned), 'lines ok + boots != lines returned')
    return len(expected)


def _same(got, item):
    if isinstance(got, EncoderBoot):
        return item.kind == 'boot' and got.version == item.fields[0]
    return (item.kind in ('sample', 'bitflip')
            and (got.seq, got.device_time_us, got.ticks) == item.fields)


def _body(item):
    return b'ENC,%d,%d,%d' % item.fields
