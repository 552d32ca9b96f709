#!/usr/bin/env python3
"""A Foxglove WebSocket protocol client (subprotocol foxglove.websocket.v1), written from the
protocol's published specification, for tests/foxglove.rs.

It connects to the server (retrying until --timeout while the server is not up yet), reads
serverInfo and the advertisements until every --require topic is advertised, subscribes to
--subscribe topics, collects their binary Message Data (opcode 0x01: u32 subscription id,
u64 timestamp ns, payload; little endian) and Time (0x02) messages, decodes the payloads with
two outside decoders, mcap-ros2-support (from the schema the server advertised) and rosbags
(its own ROS 2 Jazzy type store), then unsubscribes one topic and counts what still comes.
Then, late in the run, it subscribes to --late topics (e.g. the latched /robot_description,
published once at the plant's start) and takes one message of each; and a second connection
subscribes to the same --late topics while the first still is, and must get them too.
It prints one JSON object on stdout; the test asserts on it.
"""

import argparse
import dataclasses
import json
import struct
import sys
import time

from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from rosbags.typesys import Stores, get_typestore
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.websocket.v1"


class Deadline(Exception):
    """The --timeout ran out."""


def to_plain(v):
    """A decoded message (either decoder's objects) as plain JSON-able values."""
    if isinstance(v, (str, int, float, bool)) or v is None:
        return v
    if isinstance(v, (list, tuple)):
        return [to_plain(x) for x in v]
    if hasattr(v, "tolist"):
        return v.tolist()
    if dataclasses.is_dataclass(v):
        return {f.name: to_plain(getattr(v, f.name)) for f in dataclasses.fields(v)
                if f.name != "__msgtype__"}
    if hasattr(v, "__slots__"):
        return {k: to_plain(getattr(v, k)) for k in v.__slots__}
    if hasattr(v, "__dict__"):
        return {k: to_plain(x) for k, x in vars(v).items() if not k.startswith("_")}
    return repr(v)


def connect_retrying(url, deadline):
    last = None
    while time.monotonic() < deadline:
        try:
            return connect(url, subprotocols=[SUBPROTOCOL], open_timeout=2, max_size=None)
        except (OSError, TimeoutError) as e:
            last = e
        except Exception as e:  # the server refusing the handshake: no point retrying
            raise SystemExit(f"foxglove_client: cannot connect to {url}: {e!r}")
        time.sleep(0.2)
    raise SystemExit(f"foxglove_client: no server at {url} before the timeout: {last!r}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--url", required=True)
    ap.add_argument("--require", default="", help="comma-separated topics that must be advertised")
    ap.add_argument("--subscribe", default="/joint_states,/tf")
    ap.add_argument("--samples", type=int, default=5, help="messages to collect per topic")
    ap.add_argument("--late", default="", help="comma-separated topics to subscribe to late")
    ap.add_argument("--timeout", type=float, default=60.0)
    a = ap.parse_args()
    deadline = time.monotonic() + a.timeout
    required = [t for t in a.require.split(",") if t]
    wanted = [t for t in a.subscribe.split(",") if t]

    late = [t for t in a.late.split(",") if t]
    ws = connect_retrying(a.url, deadline)
    out = {"subprotocol": ws.subprotocol, "server_info": None, "statuses": []}
    channels = {}  # id -> channel
    first_ops = []

    def recv():
        left = deadline - time.monotonic()
        if left <= 0:
            raise Deadline
        try:
            return ws.recv(timeout=min(left, 1.0))
        except TimeoutError:
            return None  # one slice of silence; the deadline decides

    def handle_text(msg):
        m = json.loads(msg)
        if len(first_ops) < 2:
            first_ops.append(m["op"])
        if m["op"] == "serverInfo":
            out["server_info"] = m
        elif m["op"] == "advertise":
            for ch in m["channels"]:
                channels[ch["id"]] = ch
        elif m["op"] == "unadvertise":
            for i in m["channelIds"]:
                channels.pop(i, None)
        elif m["op"] == "status":
            out["statuses"].append(m)

    # 1. The advertisements.
    def advertised():
        return {ch["topic"] for ch in channels.values()}

    try:
        while not set(required + wanted + late) <= advertised():
            msg = recv()
            if isinstance(msg, str):
                handle_text(msg)
    except Deadline:
        pass
    out["first_ops"] = first_ops
    out["channels"] = sorted(
        (
            {k: ch.get(k) for k in ("id", "topic", "encoding", "schemaName", "schemaEncoding")}
            | {"schema_bytes": len(ch.get("schema", ""))}
            for ch in channels.values()
        ),
        key=lambda c: c["topic"],
    )
    missing = sorted(set(required + wanted + late) - advertised())
    out["missing"] = missing
    if missing:
        print(json.dumps(out))
        return 1

    # 2. Subscribe, one subscription id per topic.
    by_topic = {ch["topic"]: ch for ch in channels.values()}
    subs = {}
    for i, topic in enumerate(wanted):
        subs[100 + i] = by_topic[topic]
    ws.send(json.dumps({
        "op": "subscribe",
        "subscriptions": [{"id": s, "channelId": ch["id"]} for s, ch in subs.items()],
    }))
    received = {ch["topic"]: [] for ch in subs.values()}
    times = []
    unknown_subscription = 0
    try:
        while any(len(v) < a.samples for v in received.values()):
            msg = recv()
            if isinstance(msg, str):
                handle_text(msg)
            elif isinstance(msg, bytes):
                op = msg[0]
                if op == 0x01:
                    sub, ts = struct.unpack_from("<IQ", msg, 1)
                    if sub not in subs:
                        unknown_subscription += 1
                        continue
                    received[subs[sub]["topic"]].append((ts, msg[13:]))
                elif op == 0x02:
                    (ts,) = struct.unpack_from("<Q", msg, 1)
                    times.append(ts)
    except Deadline:
        pass
    out["received"] = {t: len(v) for t, v in received.items()}
    out["unknown_subscription_messages"] = unknown_subscription
    out["time_messages"] = len(times)
    out["time_monotonic"] = all(b >= a_ for a_, b in zip(times, times[1:]))

    # 3. Decode with both outside decoders.
    out["decoded"] = {
        ch["topic"]: decode_all(ch, received[ch["topic"]]) for ch in subs.values()
    }

    # 4. Unsubscribe the first topic: after a grace period nothing more of it comes.
    first_sid, first = next(iter(subs.items()))
    ws.send(json.dumps({"op": "unsubscribe", "subscriptionIds": [first_sid]}))
    grace_end = time.monotonic() + 0.5
    count_end = grace_end + 1.0
    after = {ch["topic"]: 0 for ch in subs.values()}
    deadline = max(deadline, count_end + 1.0)
    while time.monotonic() < count_end:
        try:
            msg = ws.recv(timeout=max(0.01, count_end - time.monotonic()))
        except TimeoutError:
            break
        if isinstance(msg, bytes) and msg[0] == 0x01 and time.monotonic() >= grace_end:
            sub, _ = struct.unpack_from("<IQ", msg, 1)
            if sub in subs:
                after[subs[sub]["topic"]] += 1
    out["unsubscribed"] = first["topic"]
    out["received_after_unsubscribe"] = after

    # 5. Late subscriptions: one message of each --late topic on this connection (the
    #    bridge's DDS reader is new: a latched topic's writer sends its last sample), then on
    #    a second connection while the first is still subscribed (the bridge's reader has
    #    had that sample already: the server must keep it for later subscribers).
    def take_one_each(conn, channel_of, topics, first_sid):
        sids = {first_sid + i: channel_of[t] for i, t in enumerate(topics)}
        conn.send(json.dumps({
            "op": "subscribe",
            "subscriptions": [{"id": s, "channelId": ch["id"]} for s, ch in sids.items()],
        }))
        got = {}
        end = min(deadline, time.monotonic() + 15.0)
        while len(got) < len(sids) and time.monotonic() < end:
            try:
                msg = conn.recv(timeout=max(0.01, end - time.monotonic()))
            except TimeoutError:
                break
            if isinstance(msg, bytes) and msg[0] == 0x01:
                sub, ts = struct.unpack_from("<IQ", msg, 1)
                if sub in sids and sids[sub]["topic"] not in got:
                    got[sids[sub]["topic"]] = (ts, msg[13:])
            elif isinstance(msg, str):
                m = json.loads(msg)
                if m["op"] == "status":
                    out["statuses"].append(m)
        return {
            ch["topic"]: decode_all(ch, [got[ch["topic"]]] if ch["topic"] in got else [])
            for ch in sids.values()
        }

    if late:
        out["late"] = take_one_each(ws, by_topic, late, 200)
        second = connect_retrying(a.url, deadline)
        # Its own serverInfo and advertisements first: the channels as told to it.
        its_channels = {}
        end = min(deadline, time.monotonic() + 15.0)
        while not set(late) <= set(its_channels) and time.monotonic() < end:
            try:
                msg = second.recv(timeout=max(0.01, end - time.monotonic()))
            except TimeoutError:
                break
            if isinstance(msg, str):
                m = json.loads(msg)
                if m["op"] == "advertise":
                    its_channels.update({ch["topic"]: ch for ch in m["channels"]})
        if set(late) <= set(its_channels):
            out["second_client"] = take_one_each(second, its_channels, late, 300)
        else:
            out["second_client"] = {"missing": sorted(set(late) - set(its_channels))}
        second.close()
    ws.close()
    print(json.dumps(out))
    return 0


FACTORY = DecoderFactory()
STORE = get_typestore(Stores.ROS2_JAZZY)


def decode_all(ch, messages):
    """Each (timestamp, payload) of channel ch decoded by mcap-ros2-support (from the
    advertised schema) and by rosbags (its own type store), and whether the two agree."""
    schema = Schema(id=ch["id"], name=ch["schemaName"], encoding=ch["schemaEncoding"],
                    data=ch["schema"].encode())
    decoder = FACTORY.decoder_for(ch["encoding"], schema)
    rows = []
    agree = True
    for ts, payload in messages:
        via_schema = to_plain(decoder(payload))
        via_rosbags = to_plain(STORE.deserialize_cdr(payload, ch["schemaName"]))
        agree = agree and json.dumps(via_schema, sort_keys=True) == json.dumps(via_rosbags, sort_keys=True)
        rows.append({"timestamp_ns": ts, "message": via_schema})
    return {"messages": rows, "decoders_agree": agree}



if __name__ == "__main__":
    sys.exit(main())
