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
