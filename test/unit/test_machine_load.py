"""The idle and host-stolen shares a run records (common/machine_load.py; no master)."""

import math
import unittest

from assembly_line_nav.common.machine_load import CpuTimes, parse_proc_stat, shares_pct

STAT = """cpu  100 5 50 800 20 3 2 70 10 0
cpu0 50 2 25 400 10 1 1 35 5 0
intr 12345
"""


class MachineLoadTest(unittest.TestCase):
    def test_the_aggregate_line_is_read(self):
        # idle = idle + iowait; steal is the 8th column; guest (9th) is inside user already
        self.assertEqual(parse_proc_stat(STAT), CpuTimes(steal=70, idle=820, total=1050))

    def test_an_old_kernel_without_steal_and_a_missing_line(self):
        self.assertEqual(parse_proc_stat("cpu 1 2 3 4\n"), CpuTimes(steal=0, idle=4, total=10))
        with self.assertRaises(ValueError):
            parse_proc_stat("cpu0 1 2 3 4\n")

    def test_shares_between_two_readings(self):
        before = CpuTimes(steal=70, idle=820, total=1050)
        after = CpuTimes(steal=70 + 300, idle=820 + 100, total=1050 + 1000)
        self.assertEqual(shares_pct(before, after),
                         {"machine_idle_pct": 10.0, "host_stolen_pct": 30.0})
        same = shares_pct(before, before)
        self.assertTrue(math.isnan(same["host_stolen_pct"]))


if __name__ == "__main__":
    unittest.main()
