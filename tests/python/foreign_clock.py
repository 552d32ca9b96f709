#!/usr/bin/env python3
"""A second writer of /clock (Eclipse Cyclone DDS), as a foreign simulator or a bag played
with --clock would be: joins a running suite, waits until the suite's simulated time reaches
--start, then publishes --count samples of --to seconds on /clock, best effort as a clock is.
Prints one JSON object: the suite's time when it wrote, and what it wrote."""

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from ros2_peer import Clock, Peer, Time, qos  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--start", type=float, default=15.0, help="simulated s to write at")
    ap.add_argument("--to", type=float, default=1000.0, help="the foreign time, s")
    ap.add_argument("--count", type=int, default=3)
    ap.add_argument("--timeout", type=float, default=120.0)
    a = ap.parse_args()

    peer = Peer(a.domain)
    best_effort = qos(reliable=False, depth=1)
    reader = peer.reader("/clock", Clock, best_effort)
    writer = peer.writer("/clock", Clock, best_effort)
    now = 0.0
    deadline = time.monotonic() + a.timeout
    while now < a.start:
        if time.monotonic() > deadline:
            print(json.dumps({"error": f"simulated time stayed at {now} s"}))
            return 1
        for c in reader.take(N=100):
            now = max(now, c.clock.sec + c.clock.nanosec * 1e-9)
        time.sleep(0.005)
    # Matched with the recorder and the nodes by now (they joined long before).
    sec = int(a.to)
    for k in range(a.count):
        writer.write(Clock(clock=Time(sec=sec + k, nanosec=0)))
        time.sleep(0.05)
    time.sleep(0.5)
    print(json.dumps({"suite_time_s": now, "wrote_s": [sec + k for k in range(a.count)]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
