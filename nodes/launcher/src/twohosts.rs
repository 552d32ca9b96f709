//! `--two-hosts`: the suite split over two "hosts", as on a robot with its control computer
//! apart. Two network namespaces made for the run, joined by one veth pair and nothing else:
//!
//! - host A (10.77.0.1/24 on `veth-a`): the plant and the pressure bridge, the robot's side;
//! - host B (10.77.0.2/24 on `veth-b`): the ball task, both impedance controllers, both SAC
//!   controllers, the recorder and the launcher's own participant, the control computer's
//!   side.
//!
//! Each namespace holds only `lo` and its veth end: no default route, no link to a real
//! interface, so DDS (`ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET` inside) can use nothing but the
//! pair. SPDP discovery goes by multicast over the veth (a multicast route `224.0.0.0/4 dev
//! VETH` in each namespace, which stays on the pair); user data goes by unicast to the
//! 10.77.0.x locators the participants advertise. `ROS_STATIC_PEERS` is not used (the suite's
//! DDS layer does not support it).
//!
//! The namespaces have no name (nothing in `/run/netns`): the launcher holds each by an open
//! file, the nodes join theirs with `setns(2)` between fork and exec, and a namespace ends with
//! the last process in it. A launcher killed outright leaves nothing behind, and two launches
//! at once do not meet (each pair of namespaces has its own addresses and interfaces).
//!
//! Privileges: as root (with `CAP_SYS_ADMIN` and `CAP_NET_ADMIN`) the namespaces are made
//! directly. Otherwise the launcher first makes a user namespace, in which it is root and owns
//! the network namespaces it makes ([`enter_user_namespace`]); it maps only its own user, so
//! every file it and the nodes write belongs to that user outside. This needs unprivileged user
//! namespaces (the Linux default; `kernel.unprivileged_userns_clone`, `user.max_user_namespaces`
//! and Ubuntu's `kernel.apparmor_restrict_unprivileged_userns` can forbid them).
//!
//! `--loss PERCENT` drops that fraction of the packets that cross the link, in each direction,
//! with an nftables rule in each namespace's input hook (`numgen random mod 1000 < N drop`,
//! resolution 0.1 %, counted). `--link-delay MS` adds a netem delay on both veth ends where the
//! kernel has `sch_netem`, and is refused with a clear error where it does not; whether netem
//! is there is probed on every two-host launch and written to `RUN/two_hosts.json`.

use std::fs::File;
use std::io::Write;
use std::os::fd::{AsRawFd, BorrowedFd, RawFd};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use nix::sched::CloneFlags;

/// Which side of the link a node runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Host {
    /// The robot: plant and pressure bridge.
    A,
    /// The control computer: task, controllers, recorder, the launcher's participant.
    B,
}

impl Host {
    /// Where node `name` (the launcher's process names) runs.
    pub fn of(name: &str) -> Host {
        match name {
            "plant" | "pressure_bridge" => Host::A,
            _ => Host::B,
        }
    }
}

/// How the launcher has the right to make network namespaces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Privileges {
    /// Root with `CAP_SYS_ADMIN` and `CAP_NET_ADMIN`.
    Root,
    /// An unprivileged user (uid outside) in a user namespace of its own.
    UserNamespace { uid: u32 },
}

impl Privileges {
    fn describe(self) -> String {
        match self {
            Privileges::Root => "root".to_string(),
            Privileges::UserNamespace { uid } => {
                format!("a user namespace of uid {uid} (no privileges on the machine)")
            }
        }
    }
}

/// Whether the effective capability set holds `CAP_SYS_ADMIN` (21) and `CAP_NET_ADMIN` (12).
fn has_namespace_capabilities() -> bool {
    let Ok(status) = std::fs::read_to_string("/proc/self/status") else {
        return false;
    };
    status
        .lines()
        .find_map(|l| l.strip_prefix("CapEff:"))
        .and_then(|v| u64::from_str_radix(v.trim(), 16).ok())
        .is_some_and(|caps| caps & (1 << 21) != 0 && caps & (1 << 12) != 0)
}

/// Makes sure the launcher may make network namespaces: as root it may; otherwise it moves
/// into a new user namespace in which it is root (uid and gid 0 mapped to its own). Must be
/// called before the process starts a second thread (`unshare(CLONE_NEWUSER)` refuses a
/// multithreaded process).
pub fn enter_user_namespace() -> Result<Privileges, String> {
    if nix::unistd::geteuid().is_root() && has_namespace_capabilities() {
        return Ok(Privileges::Root);
    }
    let (uid, gid) = (nix::unistd::geteuid(), nix::unistd::getegid());
    nix::sched::unshare(CloneFlags::CLONE_NEWUSER).map_err(|e| {
        format!(
            "--two-hosts: cannot make a user namespace ({e}); the two hosts' network \
             namespaces need root or unprivileged user namespaces (check the sysctls \
             user.max_user_namespaces, kernel.unprivileged_userns_clone and \
             kernel.apparmor_restrict_unprivileged_userns)"
        )
    })?;
    let write = |file: &str, text: String| {
        std::fs::write(format!("/proc/self/{file}"), text).map_err(|e| {
            format!("--two-hosts: writing /proc/self/{file} in the user namespace: {e}")
        })
    };
    write("setgroups", "deny".into())?;
    write("uid_map", format!("0 {uid} 1\n"))?;
    write("gid_map", format!("0 {gid} 1\n"))?;
    Ok(Privileges::UserNamespace { uid: uid.as_raw() })
}

/// An outside tool: on `PATH`, or in the system directories a normal user's `PATH` lacks.
pub fn tool(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .chain(["/usr/sbin", "/sbin", "/usr/bin", "/bin"].map(PathBuf::from))
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

fn need_tool(name: &str, package: &str) -> Result<PathBuf, String> {
    tool(name).ok_or(format!(
        "--two-hosts needs `{name}` (Debian package {package}), which is not installed"
    ))
}

/// Runs `program ARGS` in the network namespace `ns` (with `input` on its stdin), its stdout,
/// or an error with its stderr.
fn run_in(ns: RawFd, program: &Path, args: &[&str], input: Option<&str>) -> Result<String, String> {
    let mut cmd = Command::new(program);
    cmd.args(args)
        .stdin(if input.is_some() {
            Stdio::piped()
        } else {
            Stdio::null()
        })
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    join_netns(&mut cmd, ns);
    let mut child = cmd
        .spawn()
        .map_err(|e| format!("cannot run `{}`: {e}", program.display()))?;
    if let (Some(text), Some(mut stdin)) = (input, child.stdin.take()) {
        stdin
            .write_all(text.as_bytes())
            .map_err(|e| format!("`{}`: {e}", program.display()))?;
    }
    let out = child
        .wait_with_output()
        .map_err(|e| format!("`{}`: {e}", program.display()))?;
    if !out.status.success() {
        return Err(format!(
            "`{} {}` failed ({}): {}",
            program.display(),
            args.join(" "),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// The command will run in the network namespace `ns` (an open namespace file that outlives
/// the spawn): `setns(2)` in the child between fork and exec.
// One of the launcher's two unsafe blocks (the other: `placement::keep_on`): `pre_exec` is
// unsafe because the closure runs in the forked child, where only async-signal-safe calls
// are allowed. This one makes a single system call (no allocation, no lock).
#[allow(unsafe_code)]
pub fn join_netns(cmd: &mut Command, ns: RawFd) {
    // SAFETY: setns is a plain system call, safe between fork and exec; the file stays open
    // in the parent (the Link) for as long as commands are spawned with it.
    unsafe {
        cmd.pre_exec(move || {
            let fd = BorrowedFd::borrow_raw(ns);
            nix::sched::setns(fd, CloneFlags::CLONE_NEWNET).map_err(std::io::Error::from)
        });
    }
}

/// A new network namespace (holding only a `lo` that is down), as an open file.
fn new_netns() -> Result<File, String> {
    // Only the thread that calls unshare moves: a short-lived one, so the launcher stays where
    // it is.
    std::thread::spawn(|| {
        nix::sched::unshare(CloneFlags::CLONE_NEWNET)
            .map_err(|e| format!("cannot make a network namespace: {e}"))?;
        File::open("/proc/thread-self/ns/net").map_err(|e| format!("/proc/thread-self/ns/net: {e}"))
    })
    .join()
    .map_err(|_| "the thread making a network namespace panicked".to_string())?
}

/// The inode that names a network namespace (as `ls -l /proc/PID/ns/net` shows it).
fn inode(f: &File) -> u64 {
    use std::os::unix::fs::MetadataExt;
    f.metadata().map(|m| m.ino()).unwrap_or(0)
}

/// One side of the link: its namespace, veth end and address.
#[derive(Debug)]
pub struct Side {
    pub veth: &'static str,
    pub addr: &'static str,
    netns: File,
}

impl Side {
    /// The namespace's file descriptor, for [`join_netns`].
    pub fn netns_fd(&self) -> RawFd {
        self.netns.as_raw_fd()
    }
}

/// Whether the kernel has netem, probed on host A's veth before the link went up.
#[derive(Debug, Clone)]
pub enum Netem {
    Available,
    /// Why not (`tc`'s message, or that `tc` is missing).
    Unavailable(String),
}

/// The two namespaces and the veth pair between them; they end with their last process.
#[derive(Debug)]
pub struct Link {
    pub a: Side,
    pub b: Side,
    /// Packets dropped per 1000 crossing the link (each direction).
    pub loss_per_mille: u32,
    /// The netem delay on each veth end, ms (0: none).
    pub delay_ms: f64,
    pub netem: Netem,
    pub privileges: Privileges,
    ip: PathBuf,
    nft: Option<PathBuf>,
}

const LOSS_TABLE: &str = "pneumarm_loss";

impl Link {
    /// Builds both namespaces, the pair, the addresses, the loss rules and the delay.
    pub fn create(
        privileges: Privileges,
        loss_percent: f64,
        delay_ms: f64,
    ) -> Result<Link, String> {
        let ip = need_tool("ip", "iproute2")?;
        let loss_per_mille = (loss_percent * 10.0).round() as u32;
        let nft = if loss_per_mille > 0 {
            Some(need_tool("nft", "nftables")?)
        } else {
            tool("nft")
        };
        let a = Side {
            veth: "veth-a",
            addr: "10.77.0.1",
            netns: new_netns()?,
        };
        let b = Side {
            veth: "veth-b",
            addr: "10.77.0.2",
            netns: new_netns()?,
        };
        // Both ends are made in their namespaces: the pair never touches the launcher's.
        let peer_ns = format!("/proc/{}/fd/{}", std::process::id(), b.netns_fd());
        run_in(
            a.netns_fd(),
            &ip,
            &[
                "link", "add", "name", a.veth, "type", "veth", "peer", "name", b.veth, "netns",
                &peer_ns,
            ],
            None,
        )?;
        let netem = match tool("tc") {
            None => Netem::Unavailable("`tc` (Debian iproute2) is not installed".into()),
            Some(tc) => {
                let probe = [
                    "qdisc", "add", "dev", a.veth, "root", "netem", "delay", "0ms",
                ];
                match run_in(a.netns_fd(), &tc, &probe, None) {
                    Ok(_) => {
                        run_in(
                            a.netns_fd(),
                            &tc,
                            &["qdisc", "del", "dev", a.veth, "root"],
                            None,
                        )?;
                        Netem::Available
                    }
                    Err(e) => Netem::Unavailable(e),
                }
            }
        };
        for side in [&a, &b] {
            let ns = side.netns_fd();
            run_in(ns, &ip, &["link", "set", "lo", "up"], None)?;
            let cidr = format!("{}/24", side.addr);
            run_in(ns, &ip, &["addr", "add", &cidr, "dev", side.veth], None)?;
            run_in(ns, &ip, &["link", "set", side.veth, "up"], None)?;
            // RustDDS sends multicast out of each interface by IP_MULTICAST_IF, but leaves its
            // groups at the end on "any" interface, which without a multicast route is ENODEV
            // (an error line per socket in every log): the route keeps multicast on the pair.
            run_in(
                ns,
                &ip,
                &["route", "add", "224.0.0.0/4", "dev", side.veth],
                None,
            )?;
        }
        if loss_per_mille > 0 {
            let nft = nft.as_deref().expect("checked above");
            for (side, peer) in [(&a, &b), (&b, &a)] {
                let rules = format!(
                    "table inet {LOSS_TABLE} {{\n  chain input {{\n    type filter hook input \
                     priority 0; policy accept;\n    iifname \"{}\" ip saddr {} numgen random \
                     mod 1000 < {loss_per_mille} counter drop\n  }}\n}}\n",
                    side.veth, peer.addr
                );
                run_in(side.netns_fd(), nft, &["-f", "-"], Some(&rules))?;
            }
        }
        if delay_ms > 0.0 {
            if let Netem::Unavailable(why) = &netem {
                return Err(format!(
                    "--link-delay: this kernel has no netem qdisc (sch_netem), so no delay can \
                     be added on the link ({why}); --loss works without it"
                ));
            }
            let tc = tool("tc").expect("netem was probed with tc");
            let d = format!("{delay_ms}ms");
            for side in [&a, &b] {
                let args = [
                    "qdisc", "add", "dev", side.veth, "root", "netem", "delay", &d,
                ];
                run_in(side.netns_fd(), &tc, &args, None)?;
            }
        }
        Ok(Link {
            a,
            b,
            loss_per_mille,
            delay_ms,
            netem,
            privileges,
            ip,
            nft,
        })
    }

    /// The side `host` runs on.
    pub fn side(&self, host: Host) -> &Side {
        match host {
            Host::A => &self.a,
            Host::B => &self.b,
        }
    }

    fn netem_line(&self) -> String {
        match (&self.netem, self.delay_ms > 0.0) {
            (Netem::Available, true) => format!("{} ms netem delay each way", self.delay_ms),
            (Netem::Available, false) => "no added delay (netem available)".to_string(),
            (Netem::Unavailable(_), _) => {
                "no added delay (this kernel has no netem qdisc: --link-delay unavailable)"
                    .to_string()
            }
        }
    }

    /// One line for the console and the log.
    pub fn describe(&self) -> String {
        format!(
            "two hosts, network namespaces made as {}: A {} on {} (plant, pressure_bridge), B \
             {} on {} (ball_task, impedance x2, sac x2, recorder, this launcher's \
             participant); loss {:.1} % each way (nftables); {}",
            self.privileges.describe(),
            self.a.addr,
            self.a.veth,
            self.b.addr,
            self.b.veth,
            self.loss_per_mille as f64 / 10.0,
            self.netem_line()
        )
    }

    /// Moves the calling thread (and the threads it starts afterwards) into `host`'s
    /// namespace: for the launcher's own participant.
    pub fn enter(&self, host: Host) -> Result<(), String> {
        nix::sched::setns(&self.side(host).netns, CloneFlags::CLONE_NEWNET)
            .map_err(|e| format!("setns into host {host:?}'s network namespace: {e}"))
    }

    /// What each namespace holds and what crossed the link: every interface with its
    /// counters, and the packets the loss rules dropped. For RUN/two_hosts.json.
    pub fn statistics(&self) -> serde_json::Value {
        let read = |side: &Side| {
            run_in(
                side.netns_fd(),
                &self.ip,
                &["-s", "-j", "link", "show"],
                None,
            )
            .ok()
            .and_then(|s| serde_json::from_str::<serde_json::Value>(&s).ok())
            .unwrap_or(serde_json::Value::Null)
        };
        // Both sides' counters as of one moment: the kernel itself may still send a packet
        // (IPv6 neighbour discovery, multicast listener reports) between the two reads, so
        // read them again until a second reading of both equals the first.
        let mut links = (read(&self.a), read(&self.b));
        for _ in 0..10 {
            let again = (read(&self.a), read(&self.b));
            if again == links {
                break;
            }
            links = again;
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let mut hosts = serde_json::Map::new();
        for (name, side, links) in [("a", &self.a, links.0), ("b", &self.b, links.1)] {
            let ns = side.netns_fd();
            let mut ifaces = serde_json::Map::new();
            for l in links.as_array().into_iter().flatten() {
                let Some(ifname) = l["ifname"].as_str() else {
                    continue;
                };
                let stats = &l["stats64"];
                ifaces.insert(
                    ifname.to_string(),
                    serde_json::json!({
                        "rx_packets": stats["rx"]["packets"],
                        "rx_bytes": stats["rx"]["bytes"],
                        "tx_packets": stats["tx"]["packets"],
                        "tx_bytes": stats["tx"]["bytes"],
                    }),
                );
            }
            let dropped = match (&self.nft, self.loss_per_mille > 0) {
                (_, false) => Some(0),
                (None, true) => None,
                (Some(nft), true) => {
                    run_in(ns, nft, &["-j", "list", "table", "inet", LOSS_TABLE], None)
                        .ok()
                        .and_then(|s| serde_json::from_str::<serde_json::Value>(&s).ok())
                        .and_then(|v| {
                            v["nftables"].as_array().and_then(|items| {
                                items.iter().find_map(|i| {
                                    i["rule"]["expr"].as_array().and_then(|ex| {
                                        ex.iter().find_map(|e| e["counter"]["packets"].as_u64())
                                    })
                                })
                            })
                        })
                }
            };
            hosts.insert(
                name.to_string(),
                serde_json::json!({
                    "netns_inode": inode(&side.netns),
                    "veth": side.veth,
                    "address": side.addr,
                    "interfaces": ifaces,
                    "dropped_by_loss_rule": dropped,
                }),
            );
        }
        let (netem, why) = match &self.netem {
            Netem::Available => (true, None),
            Netem::Unavailable(why) => (false, Some(why.clone())),
        };
        serde_json::json!({
            "privileges": match self.privileges {
                Privileges::Root => "root",
                Privileges::UserNamespace { .. } => "user namespace",
            },
            "loss_percent": self.loss_per_mille as f64 / 10.0,
            "delay_ms": self.delay_ms,
            "netem_available": netem,
            "netem_unavailable_because": why,
            "hosts": hosts,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_robot_side_is_the_plant_and_the_bridge() {
        assert_eq!(Host::of("plant"), Host::A);
        assert_eq!(Host::of("pressure_bridge"), Host::A);
        for n in [
            "recorder",
            "ball_task",
            "left_impedance",
            "right_impedance",
            "left_sac",
            "right_sac",
        ] {
            assert_eq!(Host::of(n), Host::B, "{n}");
        }
    }
}
