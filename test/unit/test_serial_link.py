"""Unit tests of the reconnecting serial reader with fake ports and a fake clock."""

import unittest

from assembly_line_nav.sensing.serial_link import LinkMonitor, ReconnectingSerialReader


class FakeClock:
    def __init__(self):
        self.t = 100.0
        self.slept = []

    def __call__(self):
        return self.t

    def sleep(self, dt):
        self.slept.append(dt)
        self.t += dt


class FakePort:
    """Serves scripted chunks; an exception instance in the script is raised by read()."""

    def __init__(self, script):
        self.script = list(script)
        self.closed = False
        self.reads = []

    @property
    def in_waiting(self):
        head = self.script[0] if self.script else b""
        return len(head) if isinstance(head, bytes) else 0

    def read(self, size):
        self.reads.append(size)
        if not self.script:
            return b""
        head = self.script[0]
        if isinstance(head, Exception):
            self.script.pop(0)
            raise head
        out, rest = head[:size], head[size:]
        if rest:
            self.script[0] = rest
        else:
            self.script.pop(0)
        return out

    def close(self):
        self.closed = True


class Opener:
    """Returns the next scripted result: a port, or an exception to raise."""

    def __init__(self, results):
        self.results = list(results)
        self.calls = 0

    def __call__(self):
        self.calls += 1
        result = self.results.pop(0)
        if isinstance(result, Exception):
            raise result
        return result


def make(opener, clock, **kw):
    return ReconnectingSerialReader(opener, clock=clock, sleep=clock.sleep, **kw)


class ReaderTest(unittest.TestCase):
    def test_reads_what_is_available(self):
        clock = FakeClock()
        port = FakePort([b"abcdef", b"gh"])
        reader = make(Opener([port]), clock)
        # asks for what in_waiting reports, then for what arrived meanwhile
        self.assertEqual(reader.read(), b"abcdefgh")
        self.assertEqual(port.reads, [6, 2])
        self.assertEqual(reader.read(), b"")
        self.assertEqual(reader.stats.bytes_read, 8)
        self.assertTrue(reader.connected)
        self.assertEqual(reader.generation, 1)

    def test_chunk_size_bounds_one_read(self):
        reader = make(Opener([FakePort([b"x" * 100])]), FakeClock(), chunk_size=30)
        self.assertEqual(len(reader.read()), 30)

    def test_port_without_in_waiting_is_read_one_byte_at_a_time(self):
        class Minimal:
            def __init__(self):
                self.data = b"xy"

            def read(self, size):
                out, self.data = self.data[:size], self.data[size:]
                return out

            def close(self):
                pass

        reader = make(Opener([Minimal()]), FakeClock())
        self.assertEqual(reader.read() + reader.read(), b"xy")

    def test_open_failures_back_off_exponentially_up_to_max(self):
        clock = FakeClock()
        opener = Opener([OSError("no such device")] * 6 + [FakePort([b"ok"])])
        reader = make(opener, clock, backoff_min_s=0.1, backoff_max_s=0.5)
        attempts = []
        while not reader.connected:
            calls = opener.calls
            reader.read()
            if opener.calls != calls:
                attempts.append(round(clock.t - 100.0, 6))
        gaps = [round(attempts[i + 1] - attempts[i], 6) for i in range(len(attempts) - 1)]
        self.assertEqual(gaps, [0.1, 0.2, 0.4, 0.5, 0.5, 0.5])
        self.assertEqual(reader.stats.open_failures, 6)
        self.assertIn("no such device", reader.stats.last_error)
        self.assertEqual(reader.current_backoff_s, 0.1)  # reset by the successful open
        self.assertTrue(all(dt <= reader.idle_wait_s for dt in clock.slept))

    def test_read_error_closes_and_reopens_after_backoff(self):
        clock = FakeClock()
        first = FakePort([b"12", OSError("device disconnected")])
        second = FakePort([b"34"])
        reader = make(Opener([first, second]), clock, backoff_min_s=0.2)
        self.assertEqual(reader.read(), b"12")
        self.assertEqual(reader.read(), b"")
        self.assertTrue(first.closed)
        self.assertFalse(reader.connected)
        self.assertEqual(reader.stats.disconnects, 1)
        out = b""
        while not out:
            out = reader.read()
        self.assertEqual(out, b"34")
        self.assertGreaterEqual(clock.t - 100.0, 0.2)
        self.assertEqual(reader.generation, 2)

    def test_value_error_on_open_is_handled(self):
        reader = make(Opener([ValueError("bad baud"), FakePort([b"z"])]), FakeClock())
        self.assertEqual(reader.read(), b"")
        self.assertIn("bad baud", reader.stats.last_error)

    def test_silent_port_is_reopened(self):
        clock = FakeClock()
        silent, fresh = FakePort([]), FakePort([b"hi"])
        reader = make(Opener([silent, fresh]), clock, silence_timeout_s=1.0)
        for _ in range(5):
            reader.read()
            clock.t += 0.3
        self.assertTrue(silent.closed)
        self.assertEqual(reader.stats.silence_reopens, 1)
        self.assertEqual(reader.read(), b"hi")

    def test_silence_timeout_zero_never_reopens(self):
        clock = FakeClock()
        port = FakePort([])
        reader = make(Opener([port]), clock, silence_timeout_s=0.0)
        for _ in range(20):
            reader.read()
            clock.t += 1.0
        self.assertFalse(port.closed)

    def test_bad_settings_refused(self):
        clock = FakeClock()
        for kw in ({"backoff_min_s": 0.0}, {"backoff_min_s": 2.0, "backoff_max_s": 1.0},
                   {"silence_timeout_s": -1.0}, {"chunk_size": 0}):
            with self.assertRaises(ValueError):
                make(Opener([]), clock, **kw)

    def test_link_monitor_reports_open_lost_and_cannot_open(self):
        clock = FakeClock()
        opener = Opener([OSError("busy"), FakePort([b"a", OSError("unplugged")]),
                         OSError("gone")])
        reader = make(opener, clock, backoff_min_s=0.1, backoff_max_s=0.1)
        monitor = LinkMonitor()
        events = []
        for _ in range(40):
            reader.read()
            events += monitor.events(reader)
            if reader.stats.open_failures >= 2:
                break
        self.assertEqual(events, ["cannot_open", "opened", "lost", "cannot_open"])

    def test_close_then_read_reopens(self):
        clock = FakeClock()
        ports = [FakePort([b"a"]), FakePort([b"b"])]
        reader = make(Opener(ports), clock)
        self.assertEqual(reader.read(), b"a")
        reader.close()
        self.assertTrue(ports[0].closed)
        self.assertEqual(reader.read(), b"b")
