#!/usr/bin/env python3
"""A Foxglove WebSocket protocol client (subprotocol foxglove.websocket.v1), written from the
protocol's published specification ("Foxglove WebSocket protocol v1"), for tests/foxglove.rs.

What it reads of the specification:
- the handshake offers the subprotocol `foxglove.websocket.v1`, and the server must select it;
- the server's first message is serverInfo (its capabilities), then at least one advertise;
- advertise lists channels (id, topic, encoding, schemaName, schema, schemaEncoding), and
  unadvertise withdraws channel ids;
- the client's subscribe (subscription id chosen by the client, channel id) and
  unsubscribe (subscription ids);
- binary Message Data: opcode 0x01, u32 subscription id, u64 log/receive timestamp (ns),
  then the payload (little endian); binary Time: opcode 0x02, u64 timestamp (ns), only from a
  server that declared the `time` capability;
- status (level 0 info, 1 warning, 2 error, message).

Two modes, each printing one JSON object on stdout for the test to assert on:

`run`: during a run of the suite. It connects (retrying until --timeout while the server is
not up yet), reads serverInfo and the advertisements until every --require topic is
advertised, subscribes to the --subscribe topics, collects their Message Data and Time
messages, decodes the payloads with two outside decoders, mcap-ros2-support (from the schema
the server advertised) and rosbags (its own ROS 2 Jazzy type store, and the suite's pneumarm_msgs registered from their .msg
files), then unsubscribes one
topic and counts what still comes. Then it subscribes to the --late topics (e.g. the latched
/robot_description, published once at the plant's start) and takes one message of each; and
a second connection subscribes to the same --late topics while the first still is, and must
get them too.

`withdraw`: beside a server and one publisher of the graph whose process id is --kill. It
checks the subprotocol negotiation (the server selects foxglove.websocket.v1 among the
offered subprotocols and refuses a handshake that does not offer it), subscribes to the
--watch topics and takes messages of each, then stops the publisher (SIGINT) and waits for
the unadvertise of every watched channel, counting any message of a withdrawn channel that
still comes; last it subscribes to a withdrawn channel id, which the server must refuse.
"""

import argparse
import dataclasses
import json
import os
import signal
import struct
import sys
import time
from pathlib import Path

from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.websocket.v1"

# Binary opcodes, server to client.
OP_MESSAGE_DATA = 0x01
OP_TIME = 0x02
# Message Data: opcode, then u32 subscription id and u64 timestamp, little endian.
MESSAGE_DATA_HEADER = struct.Struct("<BIQ")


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


def open_connection(url, subprotocols):
    # proxy=None: straight to the server, whatever proxy the environment names; legacy=True:
    # the connection itself, closed by the caller (websockets >= 17.1).
    return connect(url, subprotocols=subprotocols, open_timeout=2, max_size=None, proxy=None,
                   legacy=True)


def connect_retrying(url, deadline, subprotocols=(SUBPROTOCOL,)):
    last = None
    while time.monotonic() < deadline:
        try:
            return open_connection(url, list(subprotocols))
        except (OSError, TimeoutError) as e:
            last = e
        except Exception as e:  # the server refusing the handshake: no point retrying
            raise SystemExit(f"foxglove_client: cannot connect to {url}: {e!r}")
        time.sleep(0.2)
    raise SystemExit(f"foxglove_client: no server at {url} before the timeout: {last!r}")


def try_handshake(url, subprotocols):
    """One handshake offering `subprotocols` (None: no Sec-WebSocket-Protocol header): whether
    the server accepted it, with what subprotocol, or the HTTP status it refused it with."""
    try:
        ws = open_connection(url, subprotocols)
    except InvalidStatus as e:
        return {"accepted": False, "http_status": e.response.status_code}
    except Exception as e:
        return {"accepted": False, "error": repr(e)}
    chosen = ws.subprotocol
    ws.close()
    return {"accepted": True, "subprotocol": chosen}


def parse_message_data(msg):
    """(subscription id, timestamp ns, payload) of a Message Data message."""
    _, sub, ts = MESSAGE_DATA_HEADER.unpack_from(msg, 0)
    return sub, ts, msg[MESSAGE_DATA_HEADER.size:]


FACTORY = DecoderFactory()
# rosbags' own ROS 2 Jazzy definitions of the standard types, and the suite's pneumarm_msgs
# from its .msg files (msgs/pneumarm_msgs/msg/ in the repository): the definitions the server
# was built from, not the schema it advertises.
STORE = get_typestore(Stores.ROS2_JAZZY)
MSG_DIR = Path(__file__).resolve().parents[2] / "msgs" / "pneumarm_msgs" / "msg"
STORE.register({
    name: definition
    for path in sorted(MSG_DIR.glob("*.msg"))
    for name, definition in get_types_from_msg(path.read_text(),
                                               f"pneumarm_msgs/msg/{path.stem}").items()
})


def decode_all(ch, messages):
    """Each (timestamp, payload) of channel ch decoded by mcap-ros2-support (from the
    advertised schema) and by rosbags (its own type store), and whether the two agree; and
    the CDR encapsulation headers seen (the payload's first 4 bytes, hex)."""
    schema = Schema(id=ch["id"], name=ch["schemaName"], encoding=ch["schemaEncoding"],
                    data=ch["schema"].encode())
    decoder = FACTORY.decoder_for(ch["encoding"], schema)
    rows = []
    agree = True
    headers = set()
    for ts, payload in messages:
        headers.add(payload[:4].hex())
        via_schema = to_plain(decoder(payload))
        via_rosbags = to_plain(STORE.deserialize_cdr(payload, ch["schemaName"]))
        agree = agree and json.dumps(via_schema, sort_keys=True) == json.dumps(via_rosbags, sort_keys=True)
        rows.append({"timestamp_ns": ts, "message": via_schema})
    return {"messages": rows, "decoders_agree": agree, "cdr_headers": sorted(headers)}


class Session:
    """One connection's view of the server: serverInfo, the channels as advertised and
    withdrawn, statuses, and the order of the first messages."""

    def __init__(self, ws, deadline):
        self.ws = ws
        self.deadline = deadline
        self.server_info = None
        self.channels = {}  # id -> channel
        self.withdrawn = []  # (channel id, monotonic time of its unadvertise)
        self.statuses = []
        self.first_ops = []
        self.time_messages = []
        self.short_binary = 0

    def recv(self, until=None):
        """The next message, or None after a slice of silence; Deadline past `until` (the
        session's deadline by default)."""
        end = self.deadline if until is None else until
        left = end - time.monotonic()
        if left <= 0:
            raise Deadline
        try:
            msg = self.ws.recv(timeout=min(left, 1.0))
        except TimeoutError:
            return None
        if isinstance(msg, str):
            self.handle_text(msg)
        elif isinstance(msg, bytes):
            if len(msg) < 1 or (msg[0] == OP_MESSAGE_DATA and len(msg) < MESSAGE_DATA_HEADER.size):
                self.short_binary += 1
            elif msg[0] == OP_TIME:
                (ts,) = struct.unpack_from("<Q", msg, 1)
                self.time_messages.append(ts)
        return msg

    def handle_text(self, msg):
        m = json.loads(msg)
        if len(self.first_ops) < 2:
            self.first_ops.append(m["op"])
        if m["op"] == "serverInfo":
            self.server_info = m
        elif m["op"] == "advertise":
            for ch in m["channels"]:
                self.channels[ch["id"]] = ch
        elif m["op"] == "unadvertise":
            now = time.monotonic()
            for i in m["channelIds"]:
                self.withdrawn.append((i, now))
                self.channels.pop(i, None)
        elif m["op"] == "status":
            self.statuses.append(m)

    def advertised(self):
        return {ch["topic"] for ch in self.channels.values()}

    def by_topic(self):
        return {ch["topic"]: ch for ch in self.channels.values()}

    def await_topics(self, topics, until=None):
        """Reads until every topic of `topics` is advertised (or the time is up)."""
        try:
            while not set(topics) <= self.advertised():
                self.recv(until)
        except Deadline:
            pass
        return sorted(set(topics) - self.advertised())

    def subscribe(self, subs):
        """subs: subscription id -> channel."""
        self.ws.send(json.dumps({
            "op": "subscribe",
            "subscriptions": [{"id": s, "channelId": ch["id"]} for s, ch in subs.items()],
        }))

    def channel_list(self):
        return sorted(
            (
                {k: ch.get(k) for k in ("id", "topic", "encoding", "schemaName", "schemaEncoding")}
                | {"schema_bytes": len(ch.get("schema", ""))}
                for ch in self.channels.values()
            ),
            key=lambda c: c["topic"],
        )


def topics_arg(s):
    return [t for t in s.split(",") if t]


def run_mode(a):
    deadline = time.monotonic() + a.timeout
    required, wanted, late = topics_arg(a.require), topics_arg(a.subscribe), topics_arg(a.late)

    s = Session(connect_retrying(a.url, deadline), deadline)
    out = {"subprotocol": s.ws.subprotocol}

    # 1. The advertisements.
    missing = s.await_topics(required + wanted + late)
    out["first_ops"] = s.first_ops
    out["server_info"] = s.server_info
    out["channels"] = s.channel_list()
    out["missing"] = missing
    if missing:
        out["statuses"] = s.statuses
        print(json.dumps(out))
        return 1

    # 2. Subscribe, one subscription id per topic.
    by_topic = s.by_topic()
    subs = {100 + i: by_topic[t] for i, t in enumerate(wanted)}
    s.subscribe(subs)
    received = {ch["topic"]: [] for ch in subs.values()}
    unknown_subscription = 0
    try:
        while any(len(v) < a.samples for v in received.values()):
            msg = s.recv()
            if isinstance(msg, bytes) and msg[:1] == bytes([OP_MESSAGE_DATA]) \
                    and len(msg) >= MESSAGE_DATA_HEADER.size:
                sub, ts, payload = parse_message_data(msg)
                if sub not in subs:
                    unknown_subscription += 1
                    continue
                received[subs[sub]["topic"]].append((ts, payload))
    except Deadline:
        pass
    out["received"] = {t: len(v) for t, v in received.items()}
    out["unknown_subscription_messages"] = unknown_subscription

    # 3. Decode with both outside decoders.
    out["decoded"] = {
        ch["topic"]: decode_all(ch, received[ch["topic"]]) for ch in subs.values()
    }

    # 4. Unsubscribe the first topic: after a grace period nothing more of it comes.
    first_sid, first = next(iter(subs.items()))
    s.ws.send(json.dumps({"op": "unsubscribe", "subscriptionIds": [first_sid]}))
    grace_end = time.monotonic() + 0.5
    count_end = grace_end + 1.0
    after = {ch["topic"]: 0 for ch in subs.values()}
    s.deadline = max(s.deadline, count_end + 1.0)
    try:
        while True:
            msg = s.recv(until=count_end)
            if isinstance(msg, bytes) and msg[:1] == bytes([OP_MESSAGE_DATA]) \
                    and time.monotonic() >= grace_end:
                sub, _, _ = parse_message_data(msg)
                if sub in subs:
                    after[subs[sub]["topic"]] += 1
    except Deadline:
        pass
    out["unsubscribed"] = first["topic"]
    out["received_after_unsubscribe"] = after

    # 5. Late subscriptions: one message of each --late topic on this connection (the
    #    bridge's DDS reader is new: a latched topic's writer sends its last sample), then on
    #    a second connection while the first is still subscribed (the bridge's reader has
    #    had that sample already: the server must keep it for later subscribers).
    def take_one_each(session, topics, first_sid):
        channel_of = session.by_topic()
        sids = {first_sid + i: channel_of[t] for i, t in enumerate(topics)}
        session.subscribe(sids)
        got = {}
        end = min(session.deadline, time.monotonic() + 15.0)
        try:
            while len(got) < len(sids):
                msg = session.recv(until=end)
                if isinstance(msg, bytes) and msg[:1] == bytes([OP_MESSAGE_DATA]):
                    sub, ts, payload = parse_message_data(msg)
                    if sub in sids and sids[sub]["topic"] not in got:
                        got[sids[sub]["topic"]] = (ts, payload)
        except Deadline:
            pass
        return {
            ch["topic"]: decode_all(ch, [got[ch["topic"]]] if ch["topic"] in got else [])
            for ch in sids.values()
        }

    statuses = s.statuses
    if late:
        out["late"] = take_one_each(s, late, 200)
        second = Session(connect_retrying(a.url, deadline), deadline)
        # Its own serverInfo and advertisements first: the channels as told to it.
        not_seen = second.await_topics(late, until=min(deadline, time.monotonic() + 15.0))
        if not not_seen:
            out["second_client"] = take_one_each(second, late, 300)
        else:
            out["second_client"] = {"missing": not_seen}
        out["second_client_first_ops"] = second.first_ops
        statuses = statuses + second.statuses
        second.ws.close()
    out["time_messages"] = len(s.time_messages)
    out["time_monotonic"] = all(b >= a_ for a_, b in zip(s.time_messages, s.time_messages[1:]))
    out["short_binary_messages"] = s.short_binary
    out["statuses"] = statuses
    s.ws.close()
    print(json.dumps(out))
    return 0


def withdraw_mode(a):
    deadline = time.monotonic() + a.timeout
    watched = topics_arg(a.watch)
    out = {}

    # 1. Subprotocol negotiation: an unknown subprotocol offered first, then this one; the
    #    server must select this one.
    s = Session(connect_retrying(a.url, deadline, ["foxglove.websocket.v0-unknown", SUBPROTOCOL]),
                deadline)
    out["subprotocol"] = s.ws.subprotocol
    # A handshake that offers only another subprotocol, or none, must not be served.
    out["handshake_other_only"] = try_handshake(a.url, ["foxglove.websocket.v0-unknown"])
    out["handshake_none"] = try_handshake(a.url, None)

    # 2. The advertisements of the watched topics (the publisher may still be starting).
    missing = s.await_topics(watched)
    out["first_ops"] = s.first_ops
    out["server_info"] = s.server_info
    out["channels"] = s.channel_list()
    out["missing"] = missing
    if missing:
        out["statuses"] = s.statuses
        print(json.dumps(out))
        return 1

    # 3. Subscribe to each and take --samples messages of each (or what comes in time).
    by_topic = s.by_topic()
    subs = {1 + i: by_topic[t] for i, t in enumerate(watched)}
    s.subscribe(subs)
    received = {ch["topic"]: [] for ch in subs.values()}
    clock_offsets = []  # receive timestamp minus this host's wall clock, s
    try:
        end = min(deadline, time.monotonic() + 20.0)
        while any(len(v) < a.samples for v in received.values()):
            msg = s.recv(until=end)
            if isinstance(msg, bytes) and msg[:1] == bytes([OP_MESSAGE_DATA]) \
                    and len(msg) >= MESSAGE_DATA_HEADER.size:
                sub, ts, payload = parse_message_data(msg)
                if sub in subs:
                    received[subs[sub]["topic"]].append((ts, payload))
                    clock_offsets.append(ts * 1e-9 - time.time())
    except Deadline:
        pass
    out["received"] = {t: len(v) for t, v in received.items()}
    out["decoded"] = {
        ch["topic"]: decode_all(ch, received[ch["topic"]]) for ch in subs.values()
    }
    out["max_abs_clock_offset_s"] = max((abs(o) for o in clock_offsets), default=None)

    # 4. The publisher goes; every watched channel must be withdrawn, and nothing of a
    #    withdrawn channel may come after its unadvertise.
    channel_of_sub = {sid: ch["id"] for sid, ch in subs.items()}
    watched_ids = set(channel_of_sub.values())
    os.kill(a.kill, signal.SIGINT)
    killed_at = time.monotonic()
    after_unadvertise = {ch["topic"]: 0 for ch in subs.values()}
    try:
        end = min(deadline, killed_at + a.withdraw_timeout)
        while not watched_ids <= {i for i, _ in s.withdrawn}:
            msg = s.recv(until=end)
            if isinstance(msg, bytes) and msg[:1] == bytes([OP_MESSAGE_DATA]) \
                    and len(msg) >= MESSAGE_DATA_HEADER.size:
                sub, _, _ = parse_message_data(msg)
                gone = {i for i, _ in s.withdrawn}
                if channel_of_sub.get(sub) in gone:
                    after_unadvertise[subs[sub]["topic"]] += 1
        # A little longer: anything still queued for a withdrawn channel shows up here.
        end = min(deadline, time.monotonic() + 1.0)
        while True:
            msg = s.recv(until=end)
            if isinstance(msg, bytes) and msg[:1] == bytes([OP_MESSAGE_DATA]) \
                    and len(msg) >= MESSAGE_DATA_HEADER.size:
                sub, _, _ = parse_message_data(msg)
                if sub in subs:
                    after_unadvertise[subs[sub]["topic"]] += 1
    except Deadline:
        pass
    topic_of_id = {ch["id"]: ch["topic"] for ch in subs.values()}
    out["withdrawn"] = {
        topic_of_id[i]: round(t - killed_at, 3) for i, t in s.withdrawn if i in topic_of_id
    }
    out["withdrawn_other"] = sorted(i for i, _ in s.withdrawn if i not in topic_of_id)
    out["still_advertised"] = sorted(s.advertised())
    out["received_after_unadvertise"] = after_unadvertise

    # 5. Subscribing to a withdrawn channel is refused with a status.
    before = len(s.statuses)
    gone_id = next(iter(watched_ids))
    s.subscribe({99: {"id": gone_id}})
    try:
        end = min(deadline, time.monotonic() + 3.0)
        while len(s.statuses) == before:
            s.recv(until=end)
    except Deadline:
        pass
    out["status_for_withdrawn_channel"] = s.statuses[before:]
    out["statuses_before"] = s.statuses[:before]
    out["time_messages"] = len(s.time_messages)
    out["short_binary_messages"] = s.short_binary
    s.ws.close()
    print(json.dumps(out))
    return 0


def main():
    ap = argparse.ArgumentParser()
    modes = ap.add_subparsers(dest="mode", required=True)
    run = modes.add_parser("run", help="during a run of the suite")
    run.add_argument("--url", required=True)
    run.add_argument("--require", default="", help="comma-separated topics that must be advertised")
    run.add_argument("--subscribe", default="/joint_states,/tf")
    run.add_argument("--samples", type=int, default=5, help="messages to collect per topic")
    run.add_argument("--late", default="", help="comma-separated topics to subscribe to late")
    run.add_argument("--timeout", type=float, default=60.0)
    wd = modes.add_parser("withdraw", help="a publisher that goes away")
    wd.add_argument("--url", required=True)
    wd.add_argument("--watch", required=True, help="comma-separated topics of the publisher")
    wd.add_argument("--kill", type=int, required=True, help="the publisher's process id")
    wd.add_argument("--samples", type=int, default=1, help="messages to take per topic first")
    wd.add_argument("--withdraw-timeout", type=float, default=15.0)
    wd.add_argument("--timeout", type=float, default=60.0)
    a = ap.parse_args()
    return run_mode(a) if a.mode == "run" else withdraw_mode(a)


if __name__ == "__main__":
    sys.exit(main())
