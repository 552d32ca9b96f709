#!/usr/bin/env python3
"""A hostile ROS 2 peer (Eclipse Cyclone DDS) for tests/robustness.rs: joins a running suite,
waits until its simulated time reaches --start, then publishes every kind of bad input on the
topics the nodes subscribe to, and meanwhile watches /pressure_setpoints. Prints one JSON
object: what it sent, by topic and kind, and what the set points did.

Each bad message is bad for both arms (the two SAC and impedance controllers read the same
/joint_states), stamped with the suite's newest /clock unless its kind is about the stamp.
"""

import argparse
import json
import math
import os
import sys
import time
from dataclasses import dataclass

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import cyclonedds.idl.annotations as annotate  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
from cyclonedds.idl.types import int32  # noqa: E402

from ros2_peer import (  # noqa: E402
    DEFAULT,
    ChamberPressures,
    Clock,
    Header,
    JointState,
    Peer,
    PressureCommand,
    Time,
    Vector3,
    Wrench,
    WrenchStamped,
    _ros,
    qos,
)

SIDES = ("left", "right")
JOINTS = [
    f"{s}_{j}"
    for s in SIDES
    for j in (
        "shoulder_rot",
        "shoulder_bend",
        "shoulder_roll",
        "elbow_bend",
        "elbow_roll",
        "wrist_bend",
        "wrist_roll",
    )
]


@dataclass
@annotate.final
class BogusJointState(IdlStruct, typename=_ros("sensor_msgs", "JointState")):
    """The type name of sensor_msgs/JointState with another layout: its CDR does not decode
    as a JointState."""

    x: int32 = 0


def stamp(t: float) -> Time:
    sec = math.floor(t)
    return Time(sec=int(sec), nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)


def joint_states(kind: str, now: float) -> JointState:
    n = len(JOINTS)
    t = {"future": now + 1000.0, "past": now - 5.0}.get(kind, now)
    m = JointState(
        header=Header(stamp=stamp(t)),
        name=list(JOINTS),
        position=[0.0] * n,
        velocity=[0.0] * n,
        effort=[0.0] * n,
    )
    if kind == "nan":
        m.position = [math.nan] * n
    elif kind == "inf":
        m.velocity = [math.inf] * n
    elif kind == "wrong_length":
        m.position = [0.0] * 3
    elif kind == "empty":
        m = JointState(header=m.header)
    elif kind == "unknown_names":
        m.name = [f"nobody_{i}" for i in range(n)]
    elif kind == "duplicate_names":
        m.name = [JOINTS[0]] * n
    elif kind == "huge":
        m.position = [1e6] * n
    return m


def wrench(side: str, kind: str, now: float) -> WrenchStamped:
    t = now + 1000.0 if kind == "future" else now
    f = {"nan": math.nan, "huge": 1e12}.get(kind, 0.0)
    frame = "somewhere_else" if kind == "wrong_frame" else f"{side}_ft_sensor"
    return WrenchStamped(
        header=Header(stamp=stamp(t), frame_id=frame),
        wrench=Wrench(force=Vector3(x=f, y=f, z=f), torque=Vector3()),
    )


def command(side: str, kind: str, now: float) -> PressureCommand:
    t = now + 1000.0 if kind == "future" else now
    other = "right" if side == "left" else "left"
    names = [f"{side}_c{c}" for c in range(1, 8)]
    values = [0.0] * 7
    if kind == "nan":
        values[0] = math.nan
    elif kind == "out_of_range":
        values[0] = 1e7
    elif kind == "unknown_names":
        names = [f"{side}_c{c}" for c in range(11, 18)]
    elif kind == "wrong_length":
        values = values[:3]
    elif kind == "other_arm":
        names = [f"{other}_c{c}" for c in range(1, 8)]
    return PressureCommand(header=Header(stamp=stamp(t)), cylinder=names, delta_p_pa=values)


KINDS = {
    "/joint_states": [
        "nan",
        "inf",
        "wrong_length",
        "empty",
        "unknown_names",
        "duplicate_names",
        "huge",
        "future",
        "past",
    ],
    "wrench": ["nan", "huge", "wrong_frame", "future"],
    "pressure_command": ["nan", "out_of_range", "unknown_names", "wrong_length", "other_arm", "future"],
    "undecodable": ["/joint_states"],
}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--start", type=float, default=12.0, help="simulated s to start at")
    ap.add_argument("--per-kind", type=int, default=10, help="messages of each kind")
    ap.add_argument("--rate", type=float, default=50.0, help="messages per second")
    ap.add_argument("--after", type=float, default=3.0, help="wall s to watch after")
    ap.add_argument("--timeout", type=float, default=120.0)
    a = ap.parse_args()

    peer = Peer(a.domain)
    clock = peer.reader("/clock", Clock, qos(reliable=False, depth=1))
    setpoints = peer.reader("/pressure_setpoints", ChamberPressures, DEFAULT)
    js = peer.writer("/joint_states", JointState)
    bogus = peer.writer("/joint_states", BogusJointState)
    wrenches = {s: peer.writer(f"/{s}_arm/wrench", WrenchStamped) for s in SIDES}
    commands = {s: peer.writer(f"/{s}_arm/pressure_command", PressureCommand) for s in SIDES}

    sp = {"messages": 0, "non_finite": 0, "min_pa": math.inf, "max_pa": -math.inf}

    def watch():
        for m in setpoints.take(N=1000):
            sp["messages"] += 1
            for p in m.pressure_pa:
                if not math.isfinite(p):
                    sp["non_finite"] += 1
                else:
                    sp["min_pa"] = min(sp["min_pa"], p)
                    sp["max_pa"] = max(sp["max_pa"], p)

    now = [0.0]

    def tick():
        for c in clock.take(N=100):
            now[0] = max(now[0], c.clock.sec + c.clock.nanosec * 1e-9)
        watch()

    deadline = time.monotonic() + a.timeout
    while now[0] < a.start:
        if time.monotonic() > deadline:
            print(json.dumps({"error": f"simulated time stayed at {now[0]} s"}))
            return 1
        tick()
        time.sleep(0.005)
    # Let every writer be matched before the first bad sample.
    time.sleep(1.0)
    sent: dict[str, dict[str, int]] = {}
    started = now[0]
    for topic, kinds in KINDS.items():
        for kind in kinds:
            for _ in range(a.per_kind):
                tick()
                if topic == "/joint_states":
                    js.write(joint_states(kind, now[0]))
                elif topic == "wrench":
                    for s in SIDES:
                        wrenches[s].write(wrench(s, kind, now[0]))
                elif topic == "pressure_command":
                    for s in SIDES:
                        commands[s].write(command(s, kind, now[0]))
                else:
                    bogus.write(BogusJointState(x=7))
                sent.setdefault(topic, {}).setdefault(kind, 0)
                sent[topic][kind] += 1
                time.sleep(1.0 / a.rate)
    ended = now[0]
    t_end = time.monotonic() + a.after
    while time.monotonic() < t_end:
        tick()
        time.sleep(0.005)
    print(
        json.dumps(
            {
                "sent": sent,
                "attack_sim_s": [started, ended],
                "setpoints": sp,
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
