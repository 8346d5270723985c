# cob's halt_detector with raw3's values (issue 11: stop_threshold 0.001, stop_timeout 10 s;
# reference undercarriage.md 2.4: stuck_threshold 0.1745 rad): with these cob_bringup.test fails,
# the stand-in halts the drives during the hold on a moving line.
stop_threshold: 0.001
stop_timeout: 10.0
stuck_threshold: 0.1745
