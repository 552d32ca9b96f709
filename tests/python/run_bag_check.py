#!/usr/bin/env python3
"""Reads a run's bag with the outside readers, as ROS 2 users would: PyPI `mcap` with
`mcap-ros2-support` on the MCAP file, and `rosbags`' AnyReader on the bag directory (types
built from the ros2msg schemas stored in the file). Decodes every message with both and checks
a few values that must hold in any run (finite joint positions, 14 joints, set points within
the supply range). Used by tests/ball_handling.rs.

Usage: run_bag_check.py BAG_DIR
Prints JSON: {"mcap": {topic: count}, "rosbags": {topic: count}, "profile": ..., "errors": [...]}
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path


def main() -> int:
    bag = Path(sys.argv[1])
    out: dict = {"mcap": {}, "rosbags": {}, "errors": []}
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    files = sorted(bag.glob("*.mcap"))
    if len(files) != 1:
        out["errors"].append(f"expected one .mcap in the bag, found {len(files)}")
    else:
        with files[0].open("rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            out["profile"] = reader.get_header().profile
            summary = reader.get_summary()
            out["chunks"] = len(summary.chunk_indexes) if summary else 0
            out["compression"] = sorted({c.compression for c in summary.chunk_indexes}) if summary else []
            for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
                out["mcap"][channel.topic] = out["mcap"].get(channel.topic, 0) + 1
                if channel.topic == "/joint_states":
                    if len(decoded.name) != 14 or not all(math.isfinite(p) for p in decoded.position):
                        out["errors"].append(f"mcap: bad joint state at {message.log_time}")
                if channel.topic == "/pressure_setpoints":
                    if not all(1.0e5 <= p <= 9.0e5 for p in decoded.pressure_pa):
                        out["errors"].append(f"mcap: set point out of range at {message.log_time}")

    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        for connection, timestamp, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            out["rosbags"][connection.topic] = out["rosbags"].get(connection.topic, 0) + 1
            if connection.topic == "/left_arm/impedance_state" and len(msg.theta_m) != 7:
                out["errors"].append(f"rosbags: bad impedance state at {timestamp}")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
