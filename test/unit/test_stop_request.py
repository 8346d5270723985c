"""StopRequest: SIGINT/SIGTERM only set a flag (issue 10 item 4; no master)."""

import os
import signal
import unittest

from assembly_line_nav.sensing.stop_request import StopRequest


class StopRequestTest(unittest.TestCase):
    def test_a_signal_sets_the_flag_and_nothing_else(self):
        stop = StopRequest()
        previous = stop.install((signal.SIGUSR1,))
        try:
            self.assertFalse(stop.requested)
            os.kill(os.getpid(), signal.SIGUSR1)
            self.assertTrue(stop.requested)
            self.assertEqual(stop.signal_name, "SIGUSR1")
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)

    def test_set_by_hand(self):
        stop = StopRequest()
        stop.set("test")
        self.assertTrue(stop.requested)
        self.assertEqual(stop.signal_name, "test")


if __name__ == "__main__":
    unittest.main()
