"""How much of the machine a run had: the idle and the host-stolen share of all cores.

A virtual machine's host can take cores away while a run goes on (``steal`` in ``/proc/stat``;
``vmstat``'s ``st``). A real-time run that lost a third of the machine to the host says nothing
about the stack, so the experiment runner records both shares beside each run's metrics and
``bench/node_cpu.py`` prints them. No ROS; the text of ``/proc/stat`` is passed in for tests.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CpuTimes:
    """Jiffies of all cores since boot: stolen by the host, idle (idle + iowait), in all."""

    steal: int
    idle: int
    total: int


def parse_proc_stat(text: str) -> CpuTimes:
    """The aggregate ``cpu`` line of ``/proc/stat``'s text (user nice system idle iowait irq
    softirq steal ...; guest time is already inside user, so it is not added again)."""
    for line in text.splitlines():
        fields = line.split()
        if fields and fields[0] == "cpu":
            values = [int(v) for v in fields[1:9]]
            values += [0] * (8 - len(values))          # kernels without a steal column
            return CpuTimes(steal=values[7], idle=values[3] + values[4], total=sum(values))
    raise ValueError("no aggregate 'cpu' line in /proc/stat")


def read_cpu_times(path: str = "/proc/stat") -> CpuTimes:
    with open(path, encoding="ascii") as f:
        return parse_proc_stat(f.read())


def shares_pct(before: CpuTimes, after: CpuTimes) -> dict:
    """{'machine_idle_pct', 'host_stolen_pct'}: shares of all cores' time between two readings,
    %, rounded to 0.1 (NaN when no time passed)."""
    total = after.total - before.total
    if total <= 0:
        return {"machine_idle_pct": float("nan"), "host_stolen_pct": float("nan")}
    return {"machine_idle_pct": round(100.0 * (after.idle - before.idle) / total, 1),
            "host_stolen_pct": round(100.0 * (after.steal - before.steal) / total, 1)}
