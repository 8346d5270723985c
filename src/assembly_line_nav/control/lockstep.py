"""Lock-stepped control cycles: the controller's cycle at t waits for its inputs stamped t.

In a lock-stepped simulation the cycle for the joint states stamped t first waits for the
path follower's twist computed from the pose at t (``command``) and the simulator's surface
velocity at t (``surface``). Each input comes over a connection of its own, served by a thread
of its own; without the wait a cycle uses this period's input or the last one as the threads
happen to run, and two runs of one scenario differ.
"""
from dataclasses import dataclass


@dataclass(frozen=True)
class LockstepConfig:
    """Which inputs a cycle waits for, and for how long (s wall)."""

    command: bool = False
    surface: bool = False
    timeout: float = 0.3


class LockstepGate:
    """The wait policy of a lock-stepped cycle, without the waiting (the node waits on its
    condition variable with :meth:`arrived` as the predicate, :attr:`timeout` as the limit).

    Stamps are integer ns. A cycle whose inputs are not in within the timeout runs on the
    newest inputs and is a miss, except at the first stamp: the simulator repeats t0 while the
    other nodes come up, so waiting there is expected.
    """

    def __init__(self, config, compensate=True):
        self.wait_command = bool(config.command)
        self.wait_surface = bool(config.surface) and bool(compensate)   # no surface: no wait
        self.timeout = float(config.timeout)
        self.command_stamp_ns = -1        # newest stamps of the inputs waited for
        self.surface_stamp_ns = -1
        self.first_stamp_ns = None
        self.misses = 0

    @property
    def active(self):
        """True when a cycle waits for anything."""
        return self.wait_command or self.wait_surface

    def command_in(self, stamp_ns):
        self.command_stamp_ns = max(self.command_stamp_ns, stamp_ns)

    def surface_in(self, stamp_ns):
        self.surface_stamp_ns = max(self.surface_stamp_ns, stamp_ns)

    def begin(self, stamp_ns):
        """A cycle for ``stamp_ns`` starts waiting."""
        if self.first_stamp_ns is None:
            self.first_stamp_ns = stamp_ns

    def arrived(self, stamp_ns):
        """Every input the cycle for ``stamp_ns`` waits for is in."""
        return ((not self.wait_command or self.command_stamp_ns >= stamp_ns)
                and (not self.wait_surface or self.surface_stamp_ns >= stamp_ns))

    def timed_out(self, stamp_ns):
        """The wait for ``stamp_ns`` timed out: True (and counted) if that is a miss."""
        if stamp_ns == self.first_stamp_ns:
            return False
        self.misses += 1
        return True
