"""A serial reader that survives unplugging: reopens the port with exponential backoff.

The port is made by an injected ``open_port()`` callable, so tests can hand in any object with
``read(n) -> bytes`` and ``close()`` (and optionally ``in_waiting``); :func:`pyserial_opener`
makes the callable for a real port (or a pseudo-terminal) with pyserial. The link watchdogs
measure the hardware, so they run on ``time.monotonic`` (never ROS time, which stops when a
simulation pauses).

Failures the reader handles without raising: the port cannot be opened (absent, busy, no
permission), a read fails (unplugged: pyserial raises ``SerialException``, an ``OSError``), and
silence (a port that stays open but sends nothing for ``silence_timeout_s`` is reopened).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol


class ReadablePort(Protocol):
    """What the reader needs from a port."""

    def read(self, size: int) -> bytes: ...

    def close(self) -> None: ...


def pyserial_opener(port: str, baud: int, read_timeout_s: float = 0.05,
                    write_timeout_s: float = 0.1) -> Callable[[], ReadablePort]:
    """``open_port`` callable that opens ``port`` with pyserial, 8N1, no flow control."""
    import serial  # pyserial; imported here so the core imports without it

    def open_port() -> ReadablePort:
        return serial.Serial(port=port, baudrate=baud, bytesize=serial.EIGHTBITS,
                             parity=serial.PARITY_NONE, stopbits=serial.STOPBITS_ONE,
                             timeout=read_timeout_s, write_timeout=write_timeout_s,
                             xonxoff=False, rtscts=False, dsrdtr=False)

    return open_port


@dataclass
class LinkStats:
    """Counters and state of a :class:`ReconnectingSerialReader`.

    :ivar connected: the port is open.
    :ivar opens: successful opens.
    :ivar open_failures: failed open attempts.
    :ivar disconnects: read errors that closed the port.
    :ivar silence_reopens: ports closed because they sent nothing for ``silence_timeout_s``.
    :ivar bytes_read: bytes returned by :meth:`ReconnectingSerialReader.read`.
    :ivar last_error: text of the last open/read error ('' if none).
    :ivar last_data_time: monotonic time of the last non-empty read (None before any data).
    """

    connected: bool = False
    opens: int = 0
    open_failures: int = 0
    disconnects: int = 0
    silence_reopens: int = 0
    bytes_read: int = 0
    last_error: str = ""
    last_data_time: float | None = None
    bytes_written: int = 0


class ReconnectingSerialReader:
    """Owns one port: opens it, reads it, and reopens it with backoff after any failure.

    :param open_port: callable returning an open port; it may raise ``OSError`` (pyserial's
        ``SerialException`` is one) or ``ValueError`` (bad settings).
    :param backoff_min_s: wait after the first failure, > 0.
    :param backoff_max_s: the wait doubles on each failure up to this, >= backoff_min_s.
    :param silence_timeout_s: reopen an open port that sent nothing for this long (0: never).
    :param chunk_size: most bytes returned by one :meth:`read`.
    :param idle_wait_s: longest sleep in :meth:`read` while waiting to retry an open.
    :param clock: monotonic clock (s), injectable for tests.
    :param sleep: sleep function, injectable for tests.
    """

    def __init__(self, open_port: Callable[[], ReadablePort], backoff_min_s: float = 0.1,
                 backoff_max_s: float = 5.0, silence_timeout_s: float = 2.0,
                 chunk_size: int = 4096, idle_wait_s: float = 0.05,
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep):
        if not 0 < backoff_min_s <= backoff_max_s:
            raise ValueError("reconnect backoff must satisfy 0 < min <= max, got "
                             f"min={backoff_min_s} max={backoff_max_s}")
        if silence_timeout_s < 0:
            raise ValueError(f"silence_timeout_s must be >= 0, got {silence_timeout_s}")
        if chunk_size < 1:
            raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
        self._open_port = open_port
        self.backoff_min_s = backoff_min_s
        self.backoff_max_s = backoff_max_s
        self.silence_timeout_s = silence_timeout_s
        self.chunk_size = chunk_size
        self.idle_wait_s = idle_wait_s
        self._clock = clock
        self._sleep = sleep
        self._port: ReadablePort | None = None
        self._backoff_s = backoff_min_s
        self._next_attempt = clock()
        self._opened_at = 0.0
        self.stats = LinkStats()
        #: incremented on every (re)connect; lets the caller reset its parser state.
        self.generation = 0

    @property
    def connected(self) -> bool:
        return self._port is not None

    @property
    def current_backoff_s(self) -> float:
        """The wait before the next open attempt after a failure."""
        return self._backoff_s

    def _close(self) -> None:
        port, self._port = self._port, None
        self.stats.connected = False
        if port is not None:
            try:
                port.close()
            except OSError as exc:  # closing a vanished device can fail; it is gone either way
                self.stats.last_error = f"close: {exc}"

    def _schedule_retry(self, now: float) -> None:
        self._next_attempt = now + self._backoff_s
        self._backoff_s = min(self._backoff_s * 2.0, self.backoff_max_s)

    def _try_open(self, now: float) -> bool:
        try:
            port = self._open_port()
        except (OSError, ValueError) as exc:
            self.stats.open_failures += 1
            self.stats.last_error = f"open: {exc}"
            self._schedule_retry(now)
            return False
        self._port = port
        self._opened_at = now
        self._backoff_s = self.backoff_min_s
        self.stats.connected = True
        self.stats.opens += 1
        self.generation += 1
        return True

    def read(self) -> bytes:
        """Return the bytes available now (waiting at most the port's read timeout for the
        first one), or b'' while disconnected or on a timeout. Never raises for link errors.
        """
        now = self._clock()
        if self._port is None:
            if now < self._next_attempt:
                self._sleep(min(self._next_attempt - now, self.idle_wait_s))
                return b""
            if not self._try_open(now):
                return b""
        port = self._port
        try:
            waiting = getattr(port, "in_waiting", 0)
            data = port.read(min(max(waiting, 1), self.chunk_size))
            if data:
                more = getattr(port, "in_waiting", 0)
                if more:
                    data += port.read(min(more, self.chunk_size - len(data)))
        except OSError as exc:
            self.stats.disconnects += 1
            self.stats.last_error = f"read: {exc}"
            self._close()
            self._schedule_retry(self._clock())
            return b""
        now = self._clock()
        if data:
            self.stats.bytes_read += len(data)
            self.stats.last_data_time = now
            return bytes(data)
        if self.silence_timeout_s > 0:
            last = self.stats.last_data_time
            since = now - max(self._opened_at, last if last is not None else self._opened_at)
            if since > self.silence_timeout_s:
                self.stats.silence_reopens += 1
                self.stats.last_error = f"silent for {since:.1f} s, reopening"
                self._close()
                self._next_attempt = now  # reopen at once: the port was fine, just silent
        return b""

    def write(self, data: bytes) -> bool:
        """Write ``data`` to the open port (commands to the device). False, without raising,
        while disconnected or when the write fails (the next read notices a lost link)."""
        port = self._port
        if port is None or not hasattr(port, "write"):
            return False
        try:
            port.write(data)
        except OSError as exc:   # pyserial's SerialException and SerialTimeoutException
            self.stats.last_error = f"write: {exc}"
            return False
        self.stats.bytes_written += len(data)
        return True

    def seconds_since_data(self) -> float | None:
        """Monotonic seconds since the last byte arrived (None before any data)."""
        last = self.stats.last_data_time
        return None if last is None else self._clock() - last

    def close(self) -> None:
        """Close the port (shutdown); a later :meth:`read` reopens it."""
        self._close()


class LinkMonitor:
    """What changed on a :class:`ReconnectingSerialReader` since the last look, for the node's
    log: ``opened`` (a new generation: reset the parser), ``lost`` (connected, now not) and
    ``cannot_open`` (an open attempt failed while disconnected)."""

    def __init__(self):
        self.generation = 0
        self.was_connected = False
        self._open_failures = 0

    def events(self, reader: ReconnectingSerialReader) -> list[str]:
        out = []
        if reader.generation != self.generation:
            self.generation = reader.generation
            out.append("opened")
        connected = reader.connected
        if self.was_connected and not connected:
            out.append("lost")
        if not connected and reader.stats.open_failures != self._open_failures:
            out.append("cannot_open")
        self._open_failures = reader.stats.open_failures
        self.was_connected = connected
        return out
