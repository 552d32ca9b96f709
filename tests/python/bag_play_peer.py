"""A Cyclone DDS subscriber for `pneumarm bag play` (nodes/cli/tests/bag_play.rs): it
subscribes the given topics with the QoS given for each, as a ROS 2 node would, and reports per
topic how many samples came, their total CDR bytes (each sample as it came off the wire,
encapsulation header included), when the first and last came (monotonic s), the header stamps'
range for types with a header, and for /clock every time received.

    python tests/python/bag_play_peer.py --domain 42 \\
        --topic /joint_states sensor_msgs/msg/JointState reliable \\
        --topic /robot_description std_msgs/msg/String latched

QOS is `reliable` (reliable, volatile), `best_effort` (best effort, volatile) or `latched`
(reliable, transient local); every reader keeps the last 1000 samples so that none is lost in
this process. It prints `ready` once the readers exist, then collects until stdin is closed
(or says `stop`), takes what is still on its way for --grace seconds, and prints one JSON
report. Discovery on this host only (ros2_peer.localhost_config), as the suite's tests run.
"""

import argparse
import json
import sys
import threading
import time

from cyclonedds._clayer import ddspy_take
from cyclonedds.core import InstanceState, SampleState, ViewState

from ros2_peer import TYPES, Peer, qos

QOS = {
    "reliable": lambda: qos(reliable=True, depth=1000),
    "best_effort": lambda: qos(reliable=False, depth=1000),
    "latched": lambda: qos(reliable=True, transient_local=True, depth=1000),
}


def ns(t) -> int:
    return t.sec * 1_000_000_000 + t.nanosec


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--topic", nargs=3, action="append", default=[],
                    metavar=("NAME", "TYPE", "QOS"))
    ap.add_argument("--grace", type=float, default=1.0,
                    help="seconds to go on taking after stdin closes")
    ap.add_argument("--max-seconds", type=float, default=60.0)
    args = ap.parse_args(argv)

    peer = Peer(args.domain)
    readers = []
    for name, type_name, q in args.topic:
        cls = TYPES.get(type_name)
        if cls is None or q not in QOS:
            print(f"bag_play_peer: unsupported {type_name} or QoS {q}", file=sys.stderr)
            return 2
        readers.append((name, cls, peer.reader(name, cls, QOS[q]())))
    report = {
        name: {"count": 0, "bytes": 0, "first_s": None, "last_s": None,
               "stamp_min_ns": None, "stamp_max_ns": None, "clock_ns": []}
        for name, _, _ in readers
    }

    stop = threading.Event()

    def wait_for_stdin():
        for line in sys.stdin:
            if line.strip() == "stop":
                break
        stop.set()

    threading.Thread(target=wait_for_stdin, daemon=True).start()
    print("ready", flush=True)

    mask = SampleState.Any | ViewState.Any | InstanceState.Any
    start = time.monotonic()
    end = None
    while True:
        now = time.monotonic()
        if end is None and (stop.is_set() or now - start > args.max_seconds):
            end = now + args.grace
        if end is not None and now > end:
            break
        got = False
        for name, cls, reader in readers:
            ret = ddspy_take(reader._ref, mask, 256)
            if isinstance(ret, int):
                print(f"bag_play_peer: take on {name} failed: {ret}", file=sys.stderr)
                return 1
            r = report[name]
            for data, info in ret:
                if not info.valid_data:
                    continue
                got = True
                t = time.monotonic()
                r["count"] += 1
                r["bytes"] += len(data)
                r["first_s"] = t if r["first_s"] is None else r["first_s"]
                r["last_s"] = t
                msg = cls.deserialize(data)
                if hasattr(msg, "clock"):
                    r["clock_ns"].append(ns(msg.clock))
                if hasattr(msg, "header"):
                    s = ns(msg.header.stamp)
                    r["stamp_min_ns"] = s if r["stamp_min_ns"] is None else min(s, r["stamp_min_ns"])
                    r["stamp_max_ns"] = s if r["stamp_max_ns"] is None else max(s, r["stamp_max_ns"])
        if not got:
            time.sleep(0.001)
    print(json.dumps(report), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
