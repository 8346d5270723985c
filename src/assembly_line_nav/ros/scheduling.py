"""Real-time scheduling of a node's threads: the ``~realtime_priority`` every node of the
on-board loop accepts.

Under Linux's normal scheduler every node gets an equal share of the cores when they are busy
(roslaunch starts each node in a session of its own, so each is a scheduling group of its own).
A node woken by a message then waits its turn behind every other busy process, and a Python
thread can be preempted while it holds the GIL, which stalls the node's other threads with it.
On 2 cores at real time each node of the loop waited 4-5 s for a core per second it ran (README,
"The whole on-board loop"). Under ``SCHED_FIFO`` a woken thread runs as soon as a core is not
running a thread of higher or equal real-time priority, and it is not preempted by a time slice.

The scheduling policy belongs to each thread (Linux), and a new thread inherits its creator's.
So :func:`set_fifo_scheduling` sets every thread the process has, until no new one appears, and
the threads rospy starts later (a connection per subscriber, the XML-RPC handlers) inherit it.
The kernel still keeps 5 % of each second for the normal scheduler
(``/proc/sys/kernel/sched_rt_runtime_us``), so a runaway node cannot lock the machine.

The OS refuses it without the right (root, ``CAP_SYS_NICE``, or an ``rtprio`` limit in
``/etc/security/limits.conf`` at least the priority asked for): the node then warns and runs on
under the normal scheduler, as it would with ``~realtime_priority`` 0.
"""
from __future__ import annotations

import os

from assembly_line_nav.ros.params import ParamReader

#: The private parameter: SCHED_FIFO priority of every thread of the node, 0 = the normal
#: scheduler (SCHED_OTHER).
REALTIME_PRIORITY_PARAM = 'realtime_priority'
#: Linux's SCHED_FIFO priorities are 1..99 (``chrt -m``).
MAX_REALTIME_PRIORITY = 99

TASK_DIR = '/proc/self/task'


def read_realtime_priority(reader: ParamReader) -> int:
    """``~realtime_priority`` (int, 0..99, default 0): SCHED_FIFO priority of the node's threads,
    0 = the normal scheduler; ConfigError otherwise."""
    return reader.get(REALTIME_PRIORITY_PARAM, 0, int, low=0, high=MAX_REALTIME_PRIORITY)


def split_realtime_priority(params) -> tuple[int, dict]:
    """(``~realtime_priority``, the other parameters) of a node's private parameter dict, for a
    node that reads the rest with readers of its own (one per sensor, a simulator's settings);
    ConfigError when ``params`` is not a mapping, as :class:`ParamReader` says it."""
    reader = ParamReader(params)
    rest = {k: v for k, v in params.items() if k != REALTIME_PRIORITY_PARAM}
    return read_realtime_priority(reader), rest


def set_fifo_scheduling(priority: int, task_dir: str = TASK_DIR,
                        setter=os.sched_setscheduler) -> int:
    """Put every thread of this process under SCHED_FIFO at ``priority`` (1..99), including
    threads started while it runs; returns how many it set. PermissionError when the OS refuses
    (nothing is changed then: the first thread set is the first refused)."""
    if not 1 <= priority <= MAX_REALTIME_PRIORITY:
        raise ValueError(f'a SCHED_FIFO priority is 1..{MAX_REALTIME_PRIORITY}, got {priority}')
    return _set_every_thread(os.SCHED_FIFO, priority, task_dir, setter)


def set_normal_scheduling(task_dir: str = TASK_DIR, setter=os.sched_setscheduler) -> int:
    """Put every thread of this process back under the normal scheduler (SCHED_OTHER; always
    permitted); returns how many it set.

    A node does this when it shuts down: rospy's XML-RPC thread then polls its closed server
    socket without blocking until the process exits. Under SCHED_OTHER that costs a few
    milliseconds; at a real-time priority it held a core for the 15 s until roslaunch killed
    the node (one node of the loop did so in 14 of 24 runs at 20), and every thread of equal
    priority on that core waited behind it."""
    return _set_every_thread(os.SCHED_OTHER, 0, task_dir, setter)


def _set_every_thread(policy, priority, task_dir, setter):
    param = os.sched_param(priority)
    done = set()
    while True:
        new = sorted({int(t) for t in os.listdir(task_dir)} - done)
        if not new:
            return len(done)
        for tid in new:
            try:
                setter(tid, policy, param)
            except ProcessLookupError:   # the thread ended since the listing
                pass
            done.add(tid)


def apply_realtime_priority(priority: int, node: str, log_info, log_warn) -> bool:
    """Set ``priority`` (``~realtime_priority``) on the whole process, saying so in the log;
    False when it is 0 or the OS refused it (then the node runs on under the normal scheduler)."""
    if priority == 0:
        return False
    try:
        n = set_fifo_scheduling(priority)
    except PermissionError:
        log_warn(f'{node}: ~{REALTIME_PRIORITY_PARAM} {priority} refused by the OS (needs root, '
                 f'CAP_SYS_NICE or an rtprio limit >= {priority}, e.g. "@ros - rtprio 50" in '
                 '/etc/security/limits.conf): running under the normal scheduler')
        return False
    log_info(f'{node}: SCHED_FIFO priority {priority} on its {n} threads '
             f'(~{REALTIME_PRIORITY_PARAM})')
    return True
