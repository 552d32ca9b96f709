"""A stand-in for the `ros2` command-line tools on Eclipse Cyclone DDS (PyPI `cyclonedds`,
the DDS under rmw_cyclonedds_cpp), to check that the suite's nodes look to ROS 2 tools as ROS 2
nodes do: `ros2 node list`, `ros2 topic list -t`, `ros2 topic echo`, `ros2 topic hz` and
`ros2 topic pub`, with the QoS and data representation those tools use.

Nothing here comes from the suite's Rust code: the types are written from the ROS 2 `.msg`
definitions (msgs/ and the standard ROS 2 packages), as rosidl would generate their IDL.

Used by tests/ros2_interop.rs (`check`: one JSON report of everything on stdout) and by hand:

    python tests/python/ros2_peer.py --domain 42 node-list
    python tests/python/ros2_peer.py --domain 42 topic-list
    python tests/python/ros2_peer.py --domain 42 echo /joint_states
    python tests/python/ros2_peer.py --domain 42 hz /joint_states
    python tests/python/ros2_peer.py --domain 42 pub /emergency_stop true

Discovery on this host only (`--range LOCALHOST`, the default), as rmw_cyclonedds configures
Cyclone for ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST; see `localhost_config`.
"""

import argparse
import json
import math
import sys
import threading
import time
from dataclasses import dataclass, field

from cyclonedds.builtin import (
    BuiltinDataReader,
    BuiltinTopicDcpsPublication,
    BuiltinTopicDcpsSubscription,
)
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.idl import IdlStruct
import cyclonedds.idl.annotations as annotate
from cyclonedds.idl.types import array, float64, int32, sequence, uint8, uint32, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


# ---------------------------------------------------------------------------------------------
# Discovery configuration


def localhost_config(max_participant_index: int = 32) -> str:
    """Cyclone's configuration for ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, as rmw_cyclonedds
    builds it: only the loopback interface, no multicast, and the local participants found by
    unicast to their well-known ports.

    Why discovery works both ways with the suite's RustDDS nodes:
    - RustDDS in LOCALHOST mode (`with_only_networks([127.0.0.1])`, `same_host_loopback`)
      sends its participant announcements (SPDP) to 127.0.0.1 at the discovery unicast port
      of participant ids 0..11 (7400 + 250·domain + 10 + 2·id). Loopback usually has no
      multicast flag, so unicast is all there is.
    - `ParticipantIndex auto` makes Cyclone take the lowest free participant index and bind
      its discovery unicast socket to that same port formula; the RustDDS nodes started first
      hold the lowest ids, so the peer takes the next free one, below 12 while fewer than 12
      participants run, and so hears their announcements.
    - `Peers 127.0.0.1` with `AllowMulticast false` makes Cyclone send its own announcements
      to the discovery port of every index 0..MaxAutoParticipantIndex on 127.0.0.1, where the
      RustDDS participants listen. Either side answering the other's announcement then
      completes the match; user data goes to the unicast locators each side advertised, all on
      127.0.0.1.
    """
    return (
        "<CycloneDDS><Domain id=\"any\">"
        "<General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
        "<AllowMulticast>false</AllowMulticast></General>"
        "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
        f"<MaxAutoParticipantIndex>{max_participant_index}</MaxAutoParticipantIndex>"
        "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>"
        "</Domain></CycloneDDS>"
    )


def subnet_config() -> str:
    """Cyclone's defaults (every interface, multicast discovery): ROS 2's SUBNET."""
    return "<CycloneDDS><Domain id=\"any\"></Domain></CycloneDDS>"


# ---------------------------------------------------------------------------------------------
# Types, as rosidl generates them for DDS: module `pkg::msg::dds_`, struct `Type_`, final.


def _ros(pkg: str, name: str) -> str:
    return f"{pkg}::msg::dds_::{name}_"


@dataclass
@annotate.final
class Time(IdlStruct, typename=_ros("builtin_interfaces", "Time")):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
@annotate.final
class Header(IdlStruct, typename=_ros("std_msgs", "Header")):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
@annotate.final
class String(IdlStruct, typename=_ros("std_msgs", "String")):
    data: str = ""


@dataclass
@annotate.final
class Bool(IdlStruct, typename=_ros("std_msgs", "Bool")):
    data: bool = False


@dataclass
@annotate.final
class Clock(IdlStruct, typename=_ros("rosgraph_msgs", "Clock")):
    clock: Time = field(default_factory=Time)


@dataclass
@annotate.final
class JointState(IdlStruct, typename=_ros("sensor_msgs", "JointState")):
    header: Header = field(default_factory=Header)
    name: sequence[str] = field(default_factory=list)
    position: sequence[float64] = field(default_factory=list)
    velocity: sequence[float64] = field(default_factory=list)
    effort: sequence[float64] = field(default_factory=list)


@dataclass
@annotate.final
class Vector3(IdlStruct, typename=_ros("geometry_msgs", "Vector3")):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
@annotate.final
class Quaternion(IdlStruct, typename=_ros("geometry_msgs", "Quaternion")):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
@annotate.final
class Wrench(IdlStruct, typename=_ros("geometry_msgs", "Wrench")):
    force: Vector3 = field(default_factory=Vector3)
    torque: Vector3 = field(default_factory=Vector3)


@dataclass
@annotate.final
class WrenchStamped(IdlStruct, typename=_ros("geometry_msgs", "WrenchStamped")):
    header: Header = field(default_factory=Header)
    wrench: Wrench = field(default_factory=Wrench)


@dataclass
@annotate.final
class Transform(IdlStruct, typename=_ros("geometry_msgs", "Transform")):
    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


@dataclass
@annotate.final
class TransformStamped(IdlStruct, typename=_ros("geometry_msgs", "TransformStamped")):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    transform: Transform = field(default_factory=Transform)


@dataclass
@annotate.final
class TFMessage(IdlStruct, typename=_ros("tf2_msgs", "TFMessage")):
    transforms: sequence[TransformStamped] = field(default_factory=list)


@dataclass
@annotate.final
class ChamberPressures(IdlStruct, typename=_ros("pneumarm_msgs", "ChamberPressures")):
    header: Header = field(default_factory=Header)
    name: sequence[str] = field(default_factory=list)
    pressure_pa: sequence[float64] = field(default_factory=list)


@dataclass
@annotate.final
class PressureCommand(IdlStruct, typename=_ros("pneumarm_msgs", "PressureCommand")):
    header: Header = field(default_factory=Header)
    cylinder: sequence[str] = field(default_factory=list)
    delta_p_pa: sequence[float64] = field(default_factory=list)


@dataclass
@annotate.final
class BridgeState(IdlStruct, typename=_ros("pneumarm_msgs", "BridgeState")):
    ACTIVE = 0
    HOLDING = 1
    VENTING = 2
    STOPPED = 3
    header: Header = field(default_factory=Header)
    mode: uint8 = 0
    accepted: uint64 = 0
    rejected: uint64 = 0
    holds: uint64 = 0
    vents: uint64 = 0
    backend_errors: uint64 = 0
    setpoints_pa: sequence[float64] = field(default_factory=list)


# rmw_dds_common (Iron and newer: 16-byte GIDs), what rmw publishes on `ros_discovery_info`.
@dataclass
@annotate.final
class Gid(IdlStruct, typename="rmw_dds_common::msg::dds_::Gid_"):
    data: array[uint8, 16] = field(default_factory=lambda: [0] * 16)


@dataclass
@annotate.final
class NodeEntitiesInfo(IdlStruct, typename="rmw_dds_common::msg::dds_::NodeEntitiesInfo_"):
    node_namespace: str = ""
    node_name: str = ""
    reader_gid_seq: sequence[Gid] = field(default_factory=list)
    writer_gid_seq: sequence[Gid] = field(default_factory=list)


@dataclass
@annotate.final
class ParticipantEntitiesInfo(
    IdlStruct, typename="rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"
):
    gid: Gid = field(default_factory=Gid)
    node_entities_info_seq: sequence[NodeEntitiesInfo] = field(default_factory=list)


# ROS type name (as `ros2 topic list -t` prints it) -> IDL class, for echo and pub by hand.
TYPES = {
    "std_msgs/msg/String": String,
    "std_msgs/msg/Bool": Bool,
    "rosgraph_msgs/msg/Clock": Clock,
    "sensor_msgs/msg/JointState": JointState,
    "geometry_msgs/msg/WrenchStamped": WrenchStamped,
    "tf2_msgs/msg/TFMessage": TFMessage,
    "pneumarm_msgs/msg/ChamberPressures": ChamberPressures,
    "pneumarm_msgs/msg/PressureCommand": PressureCommand,
    "pneumarm_msgs/msg/BridgeState": BridgeState,
}


# ---------------------------------------------------------------------------------------------
# QoS, as the ROS 2 tools ask for it. XCDR1 always: rmw_cyclonedds writes and reads XCDR1 only
# (RustDDS readers refuse XCDR2 writers).


def qos(reliable: bool = True, transient_local: bool = False, depth: int = 10) -> Qos:
    """A ROS 2 profile: keep last `depth`, reliable or best effort, volatile or transient
    local, XCDR1."""
    return Qos(
        Policy.Reliability.Reliable(duration(seconds=1))
        if reliable
        else Policy.Reliability.BestEffort,
        Policy.Durability.TransientLocal if transient_local else Policy.Durability.Volatile,
        Policy.History.KeepLast(depth),
        Policy.DataRepresentation(use_cdrv0_representation=True),
    )


DEFAULT = qos()  # rmw_qos_profile_default
SENSOR = qos(reliable=False, depth=5)  # rmw_qos_profile_sensor_data
LATCHED = qos(transient_local=True, depth=1)


def ros_topic(dds_name: str) -> str | None:
    """`rt/x` -> `/x`; None for what `ros2 topic list` hides (services, DDS-only topics)."""
    return "/" + dds_name[3:] if dds_name.startswith("rt/") else None


def ros_type(dds_type: str) -> str:
    """`pkg::msg::dds_::Type_` -> `pkg/msg/Type`; anything else unchanged."""
    parts = dds_type.split("::")
    if len(parts) == 4 and parts[2] == "dds_" and parts[3].endswith("_"):
        return f"{parts[0]}/{parts[1]}/{parts[3][:-1]}"
    return dds_type


def stamp_s(h: Header) -> float:
    return h.stamp.sec + 1e-9 * h.stamp.nanosec


# ---------------------------------------------------------------------------------------------
# The peer


class Peer:
    """One Cyclone participant doing what the `ros2` tools do."""

    def __init__(self, domain_id: int, config: str | None = None):
        self.domain = Domain(domain_id, config if config is not None else localhost_config())
        self.dp = DomainParticipant(domain_id)
        self._topics: dict[tuple[str, type], Topic] = {}

    def topic(self, ros_name: str, cls: type) -> Topic:
        key = (ros_name, cls)
        if key not in self._topics:
            self._topics[key] = Topic(self.dp, "rt" + ros_name, cls)
        return self._topics[key]

    def reader(self, ros_name: str, cls: type, q: Qos = DEFAULT) -> DataReader:
        return DataReader(self.dp, self.topic(ros_name, cls), qos=q)

    def writer(self, ros_name: str, cls: type, q: Qos = DEFAULT) -> DataWriter:
        return DataWriter(self.dp, self.topic(ros_name, cls), qos=q)

    # ros2 node list ------------------------------------------------------------------------

    def node_list(self, expect: set[str] = frozenset(), timeout_s: float = 10.0) -> list[str]:
        """Fully qualified names of the nodes the other participants announce on
        `ros_discovery_info` (reliable, transient local: what they announced before this
        reader existed comes too). Waits until every name in `expect` is seen, at most
        `timeout_s`, then one more second for stragglers."""
        t = Topic(self.dp, "ros_discovery_info", ParticipantEntitiesInfo)
        r = DataReader(self.dp, t, qos=qos(transient_local=True, depth=100))
        by_participant: dict[bytes, list[str]] = {}
        deadline = time.monotonic() + timeout_s
        settle = None
        while time.monotonic() < (settle or deadline):
            for s in r.take(N=100):
                names = []
                for n in s.node_entities_info_seq:
                    ns = n.node_namespace.rstrip("/")
                    names.append(f"{ns}/{n.node_name}")
                by_participant[bytes(s.gid.data)] = names
            seen = {n for v in by_participant.values() for n in v}
            if settle is None and expect <= seen:
                settle = time.monotonic() + 1.0
            time.sleep(0.02)
        return sorted({n for v in by_participant.values() for n in v})

    # ros2 topic list -t ----------------------------------------------------------------------

    def topic_list(
        self, expect: set[str] = frozenset(), timeout_s: float = 10.0
    ) -> dict[str, list[str]]:
        """ROS topic name -> ROS type names, from DDS builtin discovery of the other
        participants' writers and readers, as `ros2 topic list -t`. Waits for `expect` (names)
        as `node_list` does."""
        readers = [
            BuiltinDataReader(self.dp, BuiltinTopicDcpsPublication),
            BuiltinDataReader(self.dp, BuiltinTopicDcpsSubscription),
        ]
        me = self.dp.guid
        found: dict[str, set[str]] = {}
        deadline = time.monotonic() + timeout_s
        settle = None
        while time.monotonic() < (settle or deadline):
            for r in readers:
                for e in r.take(N=200):
                    if e.participant_key == me:
                        continue
                    name = ros_topic(e.topic_name)
                    if name is not None:
                        found.setdefault(name, set()).add(ros_type(e.type_name))
            if settle is None and expect <= set(found):
                settle = time.monotonic() + 1.0
            time.sleep(0.02)
        return {k: sorted(v) for k, v in sorted(found.items())}

    def endpoint_qos(self, ros_name: str, timeout_s: float = 5.0) -> list[dict]:
        """The QoS the other participants' writers of `ros_name` offer (reliability,
        durability, history), as `ros2 topic info -v` shows."""
        r = BuiltinDataReader(self.dp, BuiltinTopicDcpsPublication)
        out = []
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not out:
            for e in r.take(N=200):
                if e.topic_name == "rt" + ros_name and e.participant_key != self.dp.guid:
                    out.append(_qos_summary(e.qos))
            time.sleep(0.02)
        return out

    # ros2 topic echo -------------------------------------------------------------------------

    def echo(
        self, ros_name: str, cls: type, q: Qos = DEFAULT, count: int = 1, timeout_s: float = 5.0
    ) -> list:
        """The first `count` samples of `ros_name` (fewer if `timeout_s` runs out)."""
        r = self.reader(ros_name, cls, q)
        out = []
        deadline = time.monotonic() + timeout_s
        while len(out) < count and time.monotonic() < deadline:
            out.extend(r.take(N=count - len(out)))
            if len(out) < count:
                time.sleep(0.002)
        return out

    # ros2 topic hz ---------------------------------------------------------------------------

    def hz(self, ros_name: str, cls: type, seconds: float, q: Qos = DEFAULT) -> dict:
        """Receive rate of `ros_name` over `seconds` of wall time after the first sample:
        mean, min, max, std dev of the intervals (as `ros2 topic hz` prints them), and the
        rate from the header stamps if the type has one."""
        r = self.reader(ros_name, cls, q)
        return _rate(_collect(r, seconds))

    # ros2 topic pub --------------------------------------------------------------------------

    def pub(
        self,
        ros_name: str,
        msg,
        rate_hz: float = 10.0,
        until=None,
        timeout_s: float = 5.0,
        q: Qos = DEFAULT,
    ) -> int:
        """Publishes `msg` at `rate_hz` (as `ros2 topic pub -r`) until `until()` is true or
        `timeout_s` passes; the number of samples written."""
        w = self.writer(ros_name, type(msg), q)
        n = 0
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            w.write(msg)
            n += 1
            if until is not None and until():
                break
            time.sleep(1.0 / rate_hz)
        return n


def _qos_summary(q: Qos) -> dict:
    """Reliability, durability, history and data representation, e.g. {"reliability":
    "Reliable", "durability": "TransientLocal", "history": "KeepLast(1)", ...}."""
    out = {}
    for p in q:
        s = p.__scope__
        kind = type(p).__name__.split(".")[-1]
        if s == "Reliability":
            out["reliability"] = kind
        elif s == "Durability":
            out["durability"] = kind
        elif s == "History":
            out["history"] = kind + (f"({p.depth})" if hasattr(p, "depth") else "")
        elif s == "DataRepresentation":
            out["xcdr1"] = p.use_cdrv0_representation
            out["xcdr2"] = p.use_xcdrv2_representation
    return out


def _collect(r: DataReader, seconds: float, first_timeout_s: float = 5.0) -> list:
    """(arrival time, sample) for `seconds` after the first sample."""
    got = []
    start = None
    deadline = time.monotonic() + first_timeout_s
    while True:
        now = time.monotonic()
        if start is None and now > deadline:
            break
        if start is not None and now - start > seconds:
            break
        for s in r.take(N=100):
            t = time.monotonic()
            got.append((t, s))
            if start is None:
                start = t
        time.sleep(0.0005)
    return got


def _rate(got: list) -> dict:
    n = len(got)
    out = {"samples": n}
    if n < 3:
        return out
    times = [t for t, _ in got]
    dts = [b - a for a, b in zip(times, times[1:])]
    mean = sum(dts) / len(dts)
    out["rate_hz"] = 1.0 / mean
    out["min_s"] = min(dts)
    out["max_s"] = max(dts)
    out["std_dev_s"] = math.sqrt(sum((d - mean) ** 2 for d in dts) / len(dts))
    out["window_s"] = times[-1] - times[0]
    headers = [getattr(s, "header", None) for _, s in got]
    if all(h is not None for h in headers):
        span = stamp_s(headers[-1]) - stamp_s(headers[0])
        out["stamp_rate_hz"] = (n - 1) / span if span > 0 else None
    return out


# ---------------------------------------------------------------------------------------------
# Plain-data views for JSON


def _time(t: Time) -> dict:
    return {"sec": t.sec, "nanosec": t.nanosec}


def _header(h: Header) -> dict:
    return {"stamp": _time(h.stamp), "frame_id": h.frame_id}


def _v3(v: Vector3) -> list:
    return [v.x, v.y, v.z]


def to_plain(m):
    """A message as JSON-able data (what `ros2 topic echo` prints, as a dict)."""
    if isinstance(m, JointState):
        return {
            "header": _header(m.header),
            "name": list(m.name),
            "position": list(m.position),
            "velocity": list(m.velocity),
            "effort": list(m.effort),
        }
    if isinstance(m, WrenchStamped):
        return {
            "header": _header(m.header),
            "force": _v3(m.wrench.force),
            "torque": _v3(m.wrench.torque),
        }
    if isinstance(m, TFMessage):
        return {
            "transforms": [
                {
                    "header": _header(t.header),
                    "child_frame_id": t.child_frame_id,
                    "translation": _v3(t.transform.translation),
                    "rotation": [
                        t.transform.rotation.x,
                        t.transform.rotation.y,
                        t.transform.rotation.z,
                        t.transform.rotation.w,
                    ],
                }
                for t in m.transforms
            ]
        }
    if isinstance(m, (String, Bool)):
        return {"data": m.data}
    if isinstance(m, ChamberPressures):
        return {
            "header": _header(m.header),
            "name": list(m.name),
            "pressure_pa": list(m.pressure_pa),
        }
    if isinstance(m, PressureCommand):
        return {
            "header": _header(m.header),
            "cylinder": list(m.cylinder),
            "delta_p_pa": list(m.delta_p_pa),
        }
    if isinstance(m, BridgeState):
        return {
            "header": _header(m.header),
            "mode": m.mode,
            "accepted": m.accepted,
            "rejected": m.rejected,
            "holds": m.holds,
            "vents": m.vents,
            "backend_errors": m.backend_errors,
            "setpoints_pa": list(m.setpoints_pa),
        }
    raise TypeError(f"no plain view of {type(m).__name__}")


# ---------------------------------------------------------------------------------------------
# The check tests/ros2_interop.rs runs


SUITE_TOPICS = {
    "/joint_states",
    "/left_arm/wrench",
    "/right_arm/wrench",
    "/chamber_pressures",
    "/tf",
    "/tf_static",
    "/robot_description",
    "/pressure_setpoints",
    "/pressure_bridge/state",
    "/emergency_stop",
}

CYLINDERS = [f"{s}_c{n}" for s in ("left", "right") for n in range(1, 8)]


class StateLog:
    """Every BridgeState and the newest measured chamber pressures, collected by a thread."""

    def __init__(self, peer: Peer):
        self.states = peer.reader("/pressure_bridge/state", BridgeState)
        self.pressures = peer.reader("/chamber_pressures", ChamberPressures)
        self.lock = threading.Lock()
        # (arrival time, state, newest measured pressures at that arrival)
        self.log: list[tuple[float, BridgeState, list | None]] = []
        self.measured = None
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while not self.stop.is_set():
            for p in self.pressures.take(N=50):
                self.measured = list(p.pressure_pa)
            for s in self.states.take(N=50):
                with self.lock:
                    self.log.append((time.monotonic(), s, self.measured))
            time.sleep(0.001)

    def since(self, t0: float) -> list:
        with self.lock:
            return [e for e in self.log if e[0] >= t0]

    def wait(self, pred, t0: float, timeout_s: float):
        """The first state after t0 for which pred(state) holds, with its arrival."""
        deadline = time.monotonic() + timeout_s
        while True:
            for e in self.since(t0):
                if pred(e[1]):
                    return e
            if time.monotonic() >= deadline:
                return None
            time.sleep(0.005)


class Commander:
    """Plays both SAC controllers: ΔPc for every cylinder at 100 Hz, default QoS, stamped as
    they stamp: with the newest `/clock` when the suite runs on simulated time (the nodes
    refuse stamps more than 1 s after their clock), else with the system time."""

    def __init__(self, peer: Peer, delta_p_pa: float):
        self.writers = [
            peer.writer("/left_arm/pressure_command", PressureCommand),
            peer.writer("/right_arm/pressure_command", PressureCommand),
        ]
        self.clock = peer.reader("/clock", Clock, qos(reliable=False, depth=1))
        self.sim_now = None
        self.delta = delta_p_pa
        self.sent = 0
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while not self.stop.is_set():
            for c in self.clock.take(N=100):
                t = c.clock.sec + c.clock.nanosec * 1e-9
                self.sim_now = t if self.sim_now is None else max(self.sim_now, t)
            now = self.sim_now if self.sim_now is not None else time.time()
            h = Header(stamp=Time(sec=int(now), nanosec=int(round((now % 1) * 1e9)) % 1_000_000_000))
            for arm, w in enumerate(self.writers):
                names = CYLINDERS[7 * arm : 7 * arm + 7]
                w.write(PressureCommand(header=h, cylinder=names, delta_p_pa=[self.delta] * 7))
            self.sent += 1
            time.sleep(0.01)


def emergency_stop_check(peer: Peer, delta_p_pa: float, stopped_s: float) -> dict:
    """`ros2 topic pub /emergency_stop std_msgs/msg/Bool` against the bridge while this peer
    commands it as the SAC controllers would: ACTIVE and following, then STOPPED (ramping to
    P0 though commands go on), then released and ACTIVE again."""
    log = StateLog(peer)
    cmd = Commander(peer, delta_p_pa)
    out: dict = {"delta_p_pa": delta_p_pa}
    t0 = time.monotonic()

    def plain(e):
        if e is None:
            return None
        return {"t": e[0] - t0, "state": to_plain(e[1]), "measured_pa": e[2]}

    # Following the commands: chamber 1 (left_s1_p2, P2 of left_c1) at P0 + ΔPc.
    following = log.wait(
        lambda s: s.mode == BridgeState.ACTIVE
        and len(s.setpoints_pa) == 28
        and abs(s.setpoints_pa[1] - s.setpoints_pa[0] - 2 * delta_p_pa) < 1.0,
        t0,
        8.0,
    )
    out["following"] = plain(following)
    if following is None:
        out["states_seen"] = [to_plain(e[1]) for e in log.since(t0)[-5:]]
        cmd.stop.set()
        log.stop.set()
        return out

    stop_t = time.monotonic()
    out["stop_writes"] = peer.pub(
        "/emergency_stop",
        Bool(data=True),
        rate_hz=20.0,
        until=lambda: log.wait(lambda s: s.mode == BridgeState.STOPPED, stop_t, 0.0)
        is not None,
        timeout_s=5.0,
    )
    first_stopped = log.wait(lambda s: s.mode == BridgeState.STOPPED, stop_t, 0.5)
    out["first_stopped"] = plain(first_stopped)
    time.sleep(stopped_s)
    stopped = [e for e in log.since(stop_t) if e[1].mode == BridgeState.STOPPED]
    out["stopped_states"] = len(stopped)
    out["last_stopped"] = plain(stopped[-1]) if stopped else None
    # The ramp: the largest change of any set point between consecutive STOPPED states, per
    # second of their stamps.
    ramp = 0.0
    for a, b in zip(stopped, stopped[1:]):
        dt = stamp_s(b[1].header) - stamp_s(a[1].header)
        if dt > 0:
            step = max(abs(x - y) for x, y in zip(a[1].setpoints_pa, b[1].setpoints_pa))
            ramp = max(ramp, step / dt)
    out["stopped_max_rate_pa_per_s"] = ramp
    out["modes_while_stopped"] = sorted(
        {e[1].mode for e in log.since(first_stopped[0])} if first_stopped else []
    )
    out["commands_sent_while_stopped"] = cmd.sent

    release_t = time.monotonic()
    out["release_writes"] = peer.pub(
        "/emergency_stop",
        Bool(data=False),
        rate_hz=20.0,
        until=lambda: log.wait(lambda s: s.mode == BridgeState.ACTIVE, release_t, 0.0)
        is not None,
        timeout_s=5.0,
    )
    resumed = log.wait(lambda s: s.mode == BridgeState.ACTIVE, release_t, 1.0)
    out["first_active_after_release"] = plain(resumed)
    before = [e for e in log.since(release_t) if e[1].mode == BridgeState.STOPPED]
    out["last_stopped_before_release"] = plain(before[-1]) if before else out["last_stopped"]
    refollow = log.wait(
        lambda s: s.mode == BridgeState.ACTIVE
        and abs(s.setpoints_pa[1] - s.setpoints_pa[0] - 2 * delta_p_pa) < 1.0,
        release_t,
        3.0,
    )
    out["following_again"] = plain(refollow)
    cmd.stop.set()
    log.stop.set()
    cmd.thread.join()
    log.thread.join()
    return out


def check(domain_id: int, hz_seconds: float, expect_nodes: list[str]) -> dict:
    peer = Peer(domain_id)
    report: dict = {}
    t0 = time.monotonic()
    report["nodes"] = peer.node_list(expect=set(expect_nodes), timeout_s=10.0)
    report["topics"] = peer.topic_list(expect=SUITE_TOPICS, timeout_s=10.0)
    report["discovery_s"] = time.monotonic() - t0
    report["qos_offered"] = {
        t: peer.endpoint_qos(t, timeout_s=2.0) for t in ("/tf_static", "/robot_description")
    }

    echo = {}
    for name, cls, q in [
        ("/joint_states", JointState, DEFAULT),
        ("/left_arm/wrench", WrenchStamped, DEFAULT),
        ("/right_arm/wrench", WrenchStamped, SENSOR),
        ("/tf", TFMessage, qos(depth=100)),
        ("/chamber_pressures", ChamberPressures, DEFAULT),
    ]:
        got = peer.echo(name, cls, q, count=1, timeout_s=5.0)
        echo[name] = to_plain(got[0]) if got else None
    # Latched topics, subscribed now, long after they were published: transient local.
    for name, cls in [("/robot_description", String), ("/tf_static", TFMessage)]:
        got = peer.echo(name, cls, LATCHED, count=1, timeout_s=5.0)
        echo[name] = to_plain(got[0]) if got else None
    report["echo"] = echo

    # ros2 topic hz, with a reliable and a best-effort subscriber at once.
    rel = peer.reader("/joint_states", JointState, DEFAULT)
    be = peer.reader("/joint_states", JointState, SENSOR)
    got_be: list = []
    be_thread = threading.Thread(target=lambda: got_be.extend(_collect(be, hz_seconds)))
    be_thread.start()
    report["hz_reliable"] = _rate(_collect(rel, hz_seconds))
    be_thread.join()
    report["hz_best_effort"] = _rate(got_be)

    report["emergency_stop"] = emergency_stop_check(peer, delta_p_pa=100_000.0, stopped_s=1.0)
    report["total_s"] = time.monotonic() - t0
    return report


# ---------------------------------------------------------------------------------------------
# CLI


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--range", choices=["LOCALHOST", "SUBNET"], default="LOCALHOST")
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("check", help="everything tests/ros2_interop.rs asserts, as JSON")
    c.add_argument("--hz-seconds", type=float, default=2.0)
    c.add_argument("--expect-node", action="append", default=[])
    nl = sub.add_parser("node-list")
    nl.add_argument("--expect", action="append", default=[],
                    help="wait (up to --timeout) until this node is seen; repeatable")
    nl.add_argument("--timeout", type=float, default=3.0)
    sub.add_parser("topic-list")
    e = sub.add_parser("echo")
    e.add_argument("topic")
    e.add_argument("--type", help="ROS type (default: as discovered)")
    e.add_argument("--count", type=int, default=1)
    e.add_argument("--latched", action="store_true", help="transient local (as for /tf_static)")
    e.add_argument("--best-effort", action="store_true")
    h = sub.add_parser("hz")
    h.add_argument("topic")
    h.add_argument("--type")
    h.add_argument("--seconds", type=float, default=3.0)
    p = sub.add_parser("pub", help="std_msgs/Bool only: pub TOPIC true|false")
    p.add_argument("topic")
    p.add_argument("value", choices=["true", "false"])
    p.add_argument("--times", type=int, default=10)
    s = sub.add_parser("listen", help="a passive participant for the given seconds (tests)")
    s.add_argument("--seconds", type=float, default=3.0)
    args = ap.parse_args(argv)

    config = localhost_config() if args.range == "LOCALHOST" else subnet_config()
    if args.cmd == "check":
        print(json.dumps(check(args.domain, args.hz_seconds, args.expect_node)))
        return 0
    peer = Peer(args.domain, config)
    if args.cmd == "node-list":
        print("\n".join(peer.node_list(expect=set(args.expect), timeout_s=args.timeout)))
    elif args.cmd == "topic-list":
        for name, types in peer.topic_list(timeout_s=3.0).items():
            print(f"{name} [{', '.join(types)}]")
    elif args.cmd in ("echo", "hz"):
        type_name = args.type or next(iter(peer.topic_list(timeout_s=3.0).get(args.topic, [])), None)
        cls = TYPES.get(type_name)
        if cls is None:
            print(f"{args.topic}: unknown or unsupported type {type_name!r}", file=sys.stderr)
            return 1
        if args.cmd == "echo":
            q = LATCHED if args.latched else (SENSOR if args.best_effort else DEFAULT)
            for m in peer.echo(args.topic, cls, q, count=args.count, timeout_s=10.0):
                print(json.dumps(to_plain(m)))
                print("---")
        else:
            print(json.dumps(peer.hz(args.topic, cls, args.seconds)))
    elif args.cmd == "pub":
        n = peer.pub(args.topic, Bool(data=args.value == "true"), timeout_s=args.times / 10.0)
        print(f"published {n} times")
    elif args.cmd == "listen":
        # Discovery traffic only: a participant with one reader, so there is something to
        # announce and match.
        peer.reader("/joint_states", JointState, DEFAULT)
        time.sleep(args.seconds)
    return 0


if __name__ == "__main__":
    sys.exit(main())
