"""A stop request for a driver's read loop, set by SIGINT/SIGTERM, that touches nothing else.

rospy's own SIGINT handler shuts the node down *inside* the signal handler, which Python runs in
the main thread between two bytecodes of whatever it was doing: closing the topics while the
interrupted code holds a publisher's lock deadlocks (a stop that hangs), and closing the serial
port under an interrupted read raises in the read (a traceback, exit 1). A node that starts
rospy with ``disable_signals=True`` and installs :class:`StopRequest` instead only gets a flag
set; its loop sees it, ends, closes the port and then shuts rospy down, all outside the handler.
"""

from __future__ import annotations

import signal
import threading


class StopRequest:
    """``requested`` becomes True on one of ``signals`` (or :meth:`set`)."""

    def __init__(self):
        self._event = threading.Event()
        self.signal_name: str | None = None

    @property
    def requested(self) -> bool:
        return self._event.is_set()

    def set(self, reason: str = "requested") -> None:
        self.signal_name = self.signal_name or reason
        self._event.set()

    def _handle(self, signum, _frame) -> None:
        self.set(signal.Signals(signum).name)

    def install(self, signals=(signal.SIGINT, signal.SIGTERM)) -> dict:
        """Handle ``signals`` (main thread only); returns the previous handlers."""
        return {sig: signal.signal(sig, self._handle) for sig in signals}
