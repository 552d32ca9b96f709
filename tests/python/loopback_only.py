"""Counts the packets a suite node and a Cyclone DDS peer put on a network interface other
than loopback, inside a private network namespace (run it under `unshare --net`; it refuses
to run in the host's namespace, whose interfaces it would otherwise change).

The namespace gets loopback and a veth pair `pnm0`/`pnm1` (IPv4 10.213.0.1/24 on pnm0,
multicast on, IPv6 off so the kernel's own neighbour discovery does not add packets), and a
route for multicast through pnm0, so that a participant which does not keep to loopback has
every chance to send there. Nothing can leave the machine: the namespace's only interfaces
are loopback and the two ends of that pair, and it has no other route.

Then, with ROS_AUTOMATIC_DISCOVERY_RANGE=RANGE for the node, it starts the node and lets a
Cyclone peer in its LOCALHOST configuration (ros2_peer.localhost_config, whatever RANGE is:
so that in a SUBNET run whatever reaches pnm0 is the node's doing) discover it for SECONDS,
while raw AF_PACKET sockets on pnm0 and lo count every frame either way, and prints a JSON
report:
{"range", "interface": {"frames", "udp", "igmp", "other", "examples"}, "loopback": {...},
"nodes_seen", "node_exit"}.

    unshare --net -- python tests/python/loopback_only.py --range LOCALHOST --seconds 3 \\
        --domain 7 -- target/release/plant --duration 30
"""

import argparse
import json
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
import time

ETH_P_ALL = 0x0003
IFACE, PEER_IFACE = "pnm0", "pnm1"


def sh(*cmd: str) -> None:
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"loopback_only: `{' '.join(cmd)}` failed: {r.stderr.strip()}")


def in_private_namespace() -> bool:
    """Whether this process's network namespace is not its parent's (`unshare --net` execs
    this script, so the parent is whoever called unshare, in the namespace it came from)."""
    try:
        own = os.readlink("/proc/self/ns/net")
        parent = os.readlink(f"/proc/{os.getppid()}/ns/net")
    except OSError:
        return False
    return own != parent


def set_up_namespace() -> None:
    # /proc/self/net follows the namespace (/sys/class/net shows the one sysfs was mounted in).
    with open("/proc/self/net/dev") as f:
        links = sorted(line.split(":")[0].strip() for line in f.readlines()[2:])
    if links != ["lo"]:
        raise SystemExit(f"loopback_only: expected a fresh namespace with only lo, found {links}")
    for path in ("all", "default"):
        with open(f"/proc/sys/net/ipv6/conf/{path}/disable_ipv6", "w") as f:
            f.write("1\n")
    sh("ip", "link", "set", "lo", "up")
    sh("ip", "link", "add", IFACE, "type", "veth", "peer", "name", PEER_IFACE)
    sh("ip", "addr", "add", "10.213.0.1/24", "dev", IFACE)
    sh("ip", "link", "set", IFACE, "multicast", "on", "up")
    sh("ip", "link", "set", PEER_IFACE, "up")
    sh("ip", "route", "add", "224.0.0.0/4", "dev", IFACE)


class Capture:
    """Every frame seen on one interface (sent or received), classified."""

    def __init__(self, iface: str):
        self.sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
        self.sock.bind((iface, 0))
        self.sock.settimeout(0.1)
        self.iface = iface
        self.counts = {"frames": 0, "udp": 0, "igmp": 0, "other": 0}
        self.examples: list[str] = []
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self.stop.is_set():
            try:
                data, addr = self.sock.recvfrom(65535)
            except socket.timeout:
                continue
            self.counts["frames"] += 1
            kind, what = classify(data, self.iface == "lo")
            self.counts[kind] += 1
            if len(self.examples) < 5:
                self.examples.append(f"{'out' if addr[2] == 4 else 'in'} {what}")

    def finish(self) -> dict:
        self.stop.set()
        self.thread.join()
        self.sock.close()
        return dict(self.counts, examples=self.examples)


def classify(frame: bytes, loopback: bool) -> tuple[str, str]:
    """("udp" | "igmp" | "other", a short description) of an Ethernet (or loopback) frame."""
    if len(frame) < 14 + 20:
        return "other", f"{len(frame)} bytes"
    ethertype = struct.unpack("!H", frame[12:14])[0]
    if ethertype != 0x0800:
        return "other", f"ethertype {ethertype:#06x}"
    ip = frame[14:]
    ihl = (ip[0] & 0x0F) * 4
    proto = ip[9]
    src, dst = socket.inet_ntoa(ip[12:16]), socket.inet_ntoa(ip[16:20])
    if proto == 17 and len(ip) >= ihl + 4:
        sport, dport = struct.unpack("!HH", ip[ihl : ihl + 4])
        return "udp", f"udp {src}:{sport} -> {dst}:{dport}"
    if proto == 2:
        return "igmp", f"igmp {src} -> {dst}"
    return "other", f"ip proto {proto} {src} -> {dst}"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--range", choices=["LOCALHOST", "SUBNET"], required=True)
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("node", nargs=argparse.REMAINDER, help="-- the node's command line")
    args = ap.parse_args()
    node_cmd = args.node[1:] if args.node[:1] == ["--"] else args.node
    if not node_cmd:
        raise SystemExit("loopback_only: no node command after --")
    if not in_private_namespace():
        raise SystemExit(
            "loopback_only: not in a private network namespace; run under `unshare --net`"
        )
    set_up_namespace()

    # Imported only now: nothing of Cyclone exists before the namespace is set up.
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import ros2_peer

    captures = {"interface": Capture(IFACE), "loopback": Capture("lo")}
    env = dict(os.environ)
    env.pop("ROS_LOCALHOST_ONLY", None)
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE=args.range, ROS_DOMAIN_ID=str(args.domain))
    node = subprocess.Popen(
        node_cmd, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE, text=True,
    )
    try:
        peer = ros2_peer.Peer(args.domain, ros2_peer.localhost_config())
        peer.reader("/joint_states", ros2_peer.JointState, ros2_peer.DEFAULT)
        nodes = peer.node_list(expect={"/plant"}, timeout_s=args.seconds)
        remaining = args.seconds - 1.0
        if remaining > 0:
            time.sleep(remaining)
    finally:
        node.send_signal(signal.SIGINT)
        try:
            _, err = node.communicate(timeout=5)
        except subprocess.TimeoutExpired:
            node.kill()
            _, err = node.communicate()
    report = {"range": args.range, "nodes_seen": nodes, "node_exit": node.returncode}
    report.update({k: c.finish() for k, c in captures.items()})
    report["node_stderr_tail"] = err.strip().splitlines()[-3:]
    print(json.dumps(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
