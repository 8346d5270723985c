"""A sensor's clock mapped onto the host's: offset from receive times, wrap and reboot aware.

A PX4Flow stamps its messages with its own boot time in microseconds, a 32-bit counter
(``get_boot_time_us``: it wraps every 2**32 us = 71.6 min) that restarts at every boot. The host
knows when each frame's last byte arrived (``rx_time``), which is the sensor time plus a constant
offset plus a transport delay that is never negative and jitters (USB polling, the OS, a read
that waits). So :class:`SensorClockFilter` estimates the offset as the smallest
``rx_time - sensor_time`` seen within the last ``window_s`` (the least-delayed frame bounds the
offset from above, and jitter can only make the others larger); a window rather than all time
lets the estimate follow a slow drift between the two crystals and recover from a host clock
that jumped forward.

Unwrapping: each new raw time is placed in the 2**32 period that puts it closest to where the
host's elapsed time says it should be (last sensor time + host time since); so a wrap is taken
as a wrap even after a long silence. A raw time that cannot be placed within ``max_jump_s`` of
that prediction, or host time going backwards, is a discontinuity: the sensor rebooted (or a
simulation restarted); the filter starts again (:attr:`SensorClockFilter.restarts`) and says
so, so that the caller can re-apply what a reboot forgets.

No ROS, no wall clock: all times are passed in (seconds, any epoch for the host).
"""

from __future__ import annotations

from collections import deque

#: The PX4Flow's clock period: a 32-bit microsecond counter.
WRAP_US = 1 << 32


class SensorClockFilter:
    """Sensor time (raw, wrapping microseconds) to host time (s).

    :param window_s: host seconds of samples the offset minimum is taken over, > 0.
    :param max_jump_s: largest disagreement between the sensor's and the host's elapsed time
        still taken as the same boot, s (covers delay jitter and long silences; a reboot puts
        the sensor clock back by its whole uptime).
    :param wrap_us: the counter's period, us.
    """

    def __init__(self, window_s: float = 10.0, max_jump_s: float = 2.0,
                 wrap_us: int = WRAP_US):
        if not (window_s > 0 and max_jump_s > 0 and wrap_us > 0):
            raise ValueError("window_s, max_jump_s and wrap_us must be > 0, got "
                             f"{window_s}, {max_jump_s}, {wrap_us}")
        self.window_s = window_s
        self.max_jump_s = max_jump_s
        self.wrap_us = int(wrap_us)
        self.samples = 0
        self.wraps = 0
        self.restarts = 0
        self.reset()

    def reset(self) -> None:
        """Forget the sensor's clock (a new link: its boot is unknown)."""
        self._last_rx: float | None = None
        self._last_us: int | None = None     # unwrapped, us
        self._period = 0                     # wraps in the current boot
        self._window: deque = deque()        # (rx_time, offset) with increasing offsets

    @property
    def offset_s(self) -> float | None:
        """Current estimate of host time minus sensor time (s), None before a sample."""
        return self._window[0][1] if self._window else None

    def _place(self, raw_us: int, rx_time: float) -> int | None:
        """``raw_us`` unwrapped into this boot, or None for a discontinuity."""
        if self._last_us is None:
            return raw_us
        elapsed_s = rx_time - self._last_rx
        if elapsed_s < 0:
            return None                      # host time went backwards
        expected = self._last_us + elapsed_s * 1e6
        period = round((expected - raw_us) / self.wrap_us)
        unwrapped = raw_us + period * self.wrap_us
        if abs(unwrapped - expected) > self.max_jump_s * 1e6 or unwrapped < self._last_us:
            return None
        return unwrapped

    def observe(self, raw_us: int, rx_time: float) -> bool:
        """Add one frame's sensor time and the host time its last byte arrived.

        :return: True if it did not fit the clock so far (reboot, restart): the filter started
            again from this frame.
        """
        unwrapped = self._place(int(raw_us), rx_time)
        restarted = unwrapped is None
        if restarted:
            self.restarts += 1
            self.reset()
            unwrapped = int(raw_us)
        else:
            period = (unwrapped - int(raw_us)) // self.wrap_us
            if self._last_us is not None and period > self._period:
                self.wraps += period - self._period
            self._period = period
        self._last_us, self._last_rx = unwrapped, rx_time
        self.samples += 1
        offset = rx_time - unwrapped * 1e-6
        window = self._window
        while window and window[-1][1] >= offset:
            window.pop()
        window.append((rx_time, offset))
        while window[0][0] < rx_time - self.window_s:
            window.popleft()
        return restarted

    def unwrap_us(self, raw_us: int) -> int:
        """``raw_us`` (at most one period from the last observed time) unwrapped, us."""
        if self._last_us is None:
            return int(raw_us)
        period = round((self._last_us - raw_us) / self.wrap_us)
        return int(raw_us) + period * self.wrap_us

    def host_time(self, sensor_us: float) -> float | None:
        """Host time (s) of an unwrapped sensor time (us); None before a sample."""
        offset = self.offset_s
        return None if offset is None else sensor_us * 1e-6 + offset
