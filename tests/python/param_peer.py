#!/usr/bin/env python3
"""A ROS 2 parameter client on Eclipse Cyclone DDS, as `ros2 param` is over rmw_cyclonedds_cpp.

It speaks to a node's parameter services the way rmw_cyclonedds_cpp maps them onto DDS:

- topics `rq/<node>/<service>Request` and `rr/<node>/<service>Reply`, types
  `rcl_interfaces::srv::dds_::<Service>_Request_` / `_Response_`;
- every request and reply starts with rmw_cyclonedds's request header: the client id
  (uint64) and the request's sequence number (int64); the server echoes both, and a client takes
  only replies that carry its own id;
- XCDR1 data representation (what rmw_cyclonedds writes; RustDDS readers refuse XCDR2);
- reliable, volatile, keep last 10 (rmw_qos_profile_services_default).

Localhost only: Cyclone on 127.0.0.1 with the peer 127.0.0.1 and a participant index from the
well-known range, so that RustDDS (which in LOCALHOST mode finds peers by unicast to the first
participant ports on 127.0.0.1) and this peer find each other without multicast.

One-shot commands print what `ros2 param` prints:

    param_peer.py --domain 42 list /left_arm/sac_controller
    param_peer.py --domain 42 get /left_arm/sac_controller left.s1.sigma_per_s
    param_peer.py --domain 42 set /left_arm/sac_controller left.s1.sigma_per_s 0.02
    param_peer.py --domain 42 describe /left_arm/sac_controller arm

`serve` reads one JSON request per line on stdin ({"op": "list"|"get"|"set"|"describe",
"node": ..., "names": [...], "name": ..., "value": ...}) and answers one JSON line each on
stdout, for tests that interleave parameter calls with their own checks. Exit status: 0, or 1
when a call gets no answer (or a set is refused, for `set`), 2 for bad usage.
"""

import argparse
import json
import sys
import time
from dataclasses import dataclass
from typing import List

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int64, sequence, uint8, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

# ---- rcl_interfaces, as IDL (field order as in the .msg files) ------------------------------

NOT_SET, BOOL, INTEGER, DOUBLE, STRING = 0, 1, 2, 3, 4
BYTE_ARRAY, BOOL_ARRAY, INTEGER_ARRAY, DOUBLE_ARRAY, STRING_ARRAY = 5, 6, 7, 8, 9
TYPE_NAMES = {
    NOT_SET: "not set", BOOL: "boolean", INTEGER: "integer", DOUBLE: "double",
    STRING: "string", BYTE_ARRAY: "byte array", BOOL_ARRAY: "boolean array",
    INTEGER_ARRAY: "integer array", DOUBLE_ARRAY: "double array", STRING_ARRAY: "string array",
}


@dataclass
class ParameterValue(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterValue_"):
    type: uint8
    bool_value: bool
    integer_value: int64
    double_value: float64
    string_value: str
    byte_array_value: sequence[uint8]
    bool_array_value: sequence[bool]
    integer_array_value: sequence[int64]
    double_array_value: sequence[float64]
    string_array_value: sequence[str]


@dataclass
class Parameter(IdlStruct, typename="rcl_interfaces::msg::dds_::Parameter_"):
    name: str
    value: ParameterValue


@dataclass
class SetParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::SetParametersResult_"):
    successful: bool
    reason: str


@dataclass
class FloatingPointRange(IdlStruct, typename="rcl_interfaces::msg::dds_::FloatingPointRange_"):
    from_value: float64
    to_value: float64
    step: float64


@dataclass
class IntegerRange(IdlStruct, typename="rcl_interfaces::msg::dds_::IntegerRange_"):
    from_value: int64
    to_value: int64
    step: uint64


@dataclass
class ParameterDescriptor(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterDescriptor_"):
    name: str
    type: uint8
    description: str
    additional_constraints: str
    read_only: bool
    dynamic_typing: bool
    floating_point_range: sequence[FloatingPointRange, 1]
    integer_range: sequence[IntegerRange, 1]


@dataclass
class ListParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::ListParametersResult_"):
    names: sequence[str]
    prefixes: sequence[str]


# Each request and reply begins with rmw_cyclonedds's request header (client id, sequence
# number), written as two plain fields ahead of the service's own.
SRV = "rcl_interfaces::srv::dds_::"


@dataclass
class ListParametersRequest(IdlStruct, typename=SRV + "ListParameters_Request_"):
    client_id: uint64
    sequence_number: int64
    prefixes: sequence[str]
    depth: uint64


@dataclass
class ListParametersResponse(IdlStruct, typename=SRV + "ListParameters_Response_"):
    client_id: uint64
    sequence_number: int64
    result: ListParametersResult


@dataclass
class GetParametersRequest(IdlStruct, typename=SRV + "GetParameters_Request_"):
    client_id: uint64
    sequence_number: int64
    names: sequence[str]


@dataclass
class GetParametersResponse(IdlStruct, typename=SRV + "GetParameters_Response_"):
    client_id: uint64
    sequence_number: int64
    values: sequence[ParameterValue]


@dataclass
class SetParametersRequest(IdlStruct, typename=SRV + "SetParameters_Request_"):
    client_id: uint64
    sequence_number: int64
    parameters: sequence[Parameter]


@dataclass
class SetParametersResponse(IdlStruct, typename=SRV + "SetParameters_Response_"):
    client_id: uint64
    sequence_number: int64
    results: sequence[SetParametersResult]


@dataclass
class DescribeParametersRequest(IdlStruct, typename=SRV + "DescribeParameters_Request_"):
    client_id: uint64
    sequence_number: int64
    names: sequence[str]


@dataclass
class DescribeParametersResponse(IdlStruct, typename=SRV + "DescribeParameters_Response_"):
    client_id: uint64
    sequence_number: int64
    descriptors: sequence[ParameterDescriptor]


SERVICES = {
    "list_parameters": (ListParametersRequest, ListParametersResponse),
    "get_parameters": (GetParametersRequest, GetParametersResponse),
    "set_parameters": (SetParametersRequest, SetParametersResponse),
    "describe_parameters": (DescribeParametersRequest, DescribeParametersResponse),
}

# ---- values ---------------------------------------------------------------------------------


def make_value(v) -> ParameterValue:
    """A ParameterValue from a Python value (bool, int, float, str or a list of one kind)."""
    pv = ParameterValue(NOT_SET, False, 0, 0.0, "", [], [], [], [], [])
    if isinstance(v, bool):
        pv.type, pv.bool_value = BOOL, v
    elif isinstance(v, int):
        pv.type, pv.integer_value = INTEGER, v
    elif isinstance(v, float):
        pv.type, pv.double_value = DOUBLE, v
    elif isinstance(v, str):
        pv.type, pv.string_value = STRING, v
    elif isinstance(v, list) and all(isinstance(x, bool) for x in v) and v:
        pv.type, pv.bool_array_value = BOOL_ARRAY, v
    elif isinstance(v, list) and all(isinstance(x, int) and not isinstance(x, bool) for x in v) and v:
        pv.type, pv.integer_array_value = INTEGER_ARRAY, v
    elif isinstance(v, list) and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        pv.type, pv.double_array_value = DOUBLE_ARRAY, [float(x) for x in v]
    elif isinstance(v, list) and all(isinstance(x, str) for x in v):
        pv.type, pv.string_array_value = STRING_ARRAY, v
    else:
        raise ValueError(f"{v!r} has no ROS parameter type")
    return pv


def parse_text(text: str):
    """A command-line value as `ros2 param set` reads it (YAML scalars and flow lists)."""
    low = text.strip().lower()
    if low in ("true", "false"):
        return low == "true"
    try:
        return json.loads(text)
    except ValueError:
        return text


def value_of(pv: ParameterValue):
    return {
        NOT_SET: None, BOOL: pv.bool_value, INTEGER: pv.integer_value, DOUBLE: pv.double_value,
        STRING: pv.string_value, BYTE_ARRAY: list(pv.byte_array_value),
        BOOL_ARRAY: list(pv.bool_array_value), INTEGER_ARRAY: list(pv.integer_array_value),
        DOUBLE_ARRAY: list(pv.double_array_value), STRING_ARRAY: list(pv.string_array_value),
    }.get(pv.type)


def show(pv: ParameterValue) -> str:
    """As `ros2 param get` prints it."""
    kind = {BOOL: "Boolean", INTEGER: "Integer", DOUBLE: "Double", STRING: "String",
            BYTE_ARRAY: "Byte values", BOOL_ARRAY: "Boolean values",
            INTEGER_ARRAY: "Integer values", DOUBLE_ARRAY: "Double values",
            STRING_ARRAY: "String values"}.get(pv.type)
    if kind is None:
        return "Parameter not set."
    value = value_of(pv)
    if pv.type in (BOOL_ARRAY, INTEGER_ARRAY, DOUBLE_ARRAY, STRING_ARRAY, BYTE_ARRAY):
        return f"{kind} are: {value}"
    return f"{kind} value is: {value}"


# ---- DDS ------------------------------------------------------------------------------------

CONFIG = """<CycloneDDS><Domain id="any">
  <General>
    <Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces>
    <AllowMulticast>false</AllowMulticast>
  </General>
  <Discovery>
    <ParticipantIndex>auto</ParticipantIndex>
    <MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>
    <Peers><Peer address="127.0.0.1"/></Peers>
  </Discovery>
</Domain></CycloneDDS>"""

QOS = Qos(
    Policy.Reliability.Reliable(max_blocking_time=1_000_000_000),
    Policy.Durability.Volatile,
    Policy.History.KeepLast(10),
    Policy.DataRepresentation(use_cdrv0_representation=True),
)


class NoAnswer(Exception):
    pass


class Peer:
    """A participant with one request writer and reply reader per (node, service)."""

    def __init__(self, domain: int, timeout: float):
        self.domain = Domain(domain, CONFIG)
        self.participant = DomainParticipant(domain)
        self.timeout = timeout
        self.endpoints = {}
        self.sequence = 0

    def endpoint(self, node: str, service: str):
        key = (node, service)
        if key not in self.endpoints:
            req_t, resp_t = SERVICES[service]
            base = node.rstrip("/") + "/" + service
            rq = Topic(self.participant, "rq" + base + "Request", req_t, qos=QOS)
            rr = Topic(self.participant, "rr" + base + "Reply", resp_t, qos=QOS)
            writer = DataWriter(self.participant, rq, qos=QOS)
            reader = DataReader(self.participant, rr, qos=QOS)
            # rmw_cyclonedds uses an id of the client's own; here: 8 bytes of the writer's GUID.
            client_id = int.from_bytes(writer.guid.bytes[8:16], "little")
            self.endpoints[key] = (writer, reader, client_id)
        return self.endpoints[key]

    def call(self, node: str, service: str, **fields):
        writer, reader, client_id = self.endpoint(node, service)
        req_t, _ = SERVICES[service]
        deadline = time.monotonic() + self.timeout
        # The server must have matched the request writer and the reply reader.
        while not (writer.get_matched_subscriptions() and reader.get_matched_publications()):
            if time.monotonic() > deadline:
                raise NoAnswer(f"{node}/{service}: no server found within {self.timeout} s")
            time.sleep(0.02)
        # The server's reply writer may not have matched our reader yet when the first request
        # arrives (a service's two topics match independently), and the reply is then lost:
        # resend the same request each second. A set that is resent and applied again sets
        # the same value, which the node takes as no change.
        self.sequence += 1
        seq = self.sequence
        while True:
            writer.write(req_t(client_id=client_id, sequence_number=seq, **fields))
            resend = time.monotonic() + 1.0
            while time.monotonic() < min(resend, deadline):
                for reply in reader.take(N=16):
                    if reply.client_id == client_id and reply.sequence_number == seq:
                        return reply
                time.sleep(0.002)
            if time.monotonic() >= deadline:
                raise NoAnswer(f"{node}/{service}: no answer within {self.timeout} s")

    # What the ros2 param verbs ask.
    def list(self, node: str) -> List[str]:
        return list(self.call(node, "list_parameters", prefixes=[], depth=0).result.names)

    def get(self, node: str, names: List[str]):
        return list(self.call(node, "get_parameters", names=names).values)

    def set(self, node: str, name: str, value):
        p = Parameter(name=name, value=make_value(value))
        r = self.call(node, "set_parameters", parameters=[p]).results
        return r[0] if r else SetParametersResult(False, "no result")

    def describe(self, node: str, names: List[str]):
        return list(self.call(node, "describe_parameters", names=names).descriptors)


def describe_text(d: ParameterDescriptor) -> str:
    lines = [f"Parameter name: {d.name}", f"  Type: {TYPE_NAMES.get(d.type, d.type)}"]
    if d.description:
        lines.append(f"  Description: {d.description}")
    lines.append("  Constraints:")
    if d.read_only:
        lines.append("    Read only: true")
    if d.additional_constraints:
        lines.append(f"    Additional constraints: {d.additional_constraints}")
    return "\n".join(lines)


def descriptor_json(d: ParameterDescriptor):
    return {"name": d.name, "type": TYPE_NAMES.get(d.type, str(d.type)),
            "description": d.description, "additional_constraints": d.additional_constraints,
            "read_only": d.read_only, "dynamic_typing": d.dynamic_typing,
            "floating_point_range": [[r.from_value, r.to_value] for r in d.floating_point_range],
            "integer_range": [[r.from_value, r.to_value] for r in d.integer_range]}


def serve(peer: Peer) -> int:
    for line in sys.stdin:
        line = line.strip()
        if not line:
            continue
        t0 = time.monotonic()
        try:
            req = json.loads(line)
            op, node = req["op"], req["node"]
            if op == "list":
                out = {"names": peer.list(node)}
            elif op == "get":
                vals = peer.get(node, req["names"])
                out = {"values": [{"type": TYPE_NAMES[v.type], "value": value_of(v)} for v in vals]}
            elif op == "set":
                r = peer.set(node, req["name"], req["value"])
                out = {"successful": r.successful, "reason": r.reason}
            elif op == "describe":
                out = {"descriptors": [descriptor_json(d) for d in peer.describe(node, req["names"])]}
            else:
                out = {"error": f"unknown op {op!r}"}
        except NoAnswer as e:
            out = {"error": str(e)}
        except (KeyError, ValueError, TypeError) as e:
            out = {"error": f"bad request {line!r}: {e}"}
        out["elapsed_s"] = round(time.monotonic() - t0, 4)
        print(json.dumps(out), flush=True)
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--timeout", type=float, default=10.0, help="per call, s")
    sub = ap.add_subparsers(dest="verb", required=True)
    sub.add_parser("list").add_argument("node")
    g = sub.add_parser("get")
    g.add_argument("node")
    g.add_argument("name")
    s = sub.add_parser("set")
    s.add_argument("node")
    s.add_argument("name")
    s.add_argument("value")
    d = sub.add_parser("describe")
    d.add_argument("node")
    d.add_argument("names", nargs="+")
    sub.add_parser("serve")
    a = ap.parse_args()
    peer = Peer(a.domain, a.timeout)
    try:
        if a.verb == "serve":
            return serve(peer)
        if a.verb == "list":
            print(f"{a.node}:")
            for n in peer.list(a.node):
                print(f"  {n}")
        elif a.verb == "get":
            vals = peer.get(a.node, [a.name])
            print(show(vals[0]) if vals else "Parameter not set.")
        elif a.verb == "set":
            r = peer.set(a.node, a.name, parse_text(a.value))
            if r.successful:
                print("Set parameter successful")
            else:
                print(f"Setting parameter failed: {r.reason}")
                return 1
        elif a.verb == "describe":
            ds = peer.describe(a.node, a.names)
            if not ds:
                print("Parameter not set.")  # rclcpp answers nothing for an undeclared name
                return 1
            print("\n".join(describe_text(x) for x in ds))
    except NoAnswer as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
