//! `--two-hosts`: the suite split over two "hosts", as on a robot with its control computer
//! apart. Two network namespaces made for the run, joined by one veth pair and nothing else:
//!
//! - host A (`pneumarm-a-PID`, 10.77.0.1/24 on `pma-PID`): the plant and the pressure bridge,
//!   the robot's side;
//! - host B (`pneumarm-b-PID`, 10.77.0.2/24 on `pmb-PID`): the ball task, both impedance
//!   controllers, both SAC controllers, the recorder and the launcher's own participant, the
//!   control computer's side.
//!
//! Each namespace holds only `lo` and its veth end: no default route, no link to a real
//! interface, so DDS (`ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET` inside) can use nothing but the
//! pair. SPDP discovery goes by multicast over the veth (a multicast route `224.0.0.0/4 dev
//! VETH` in each namespace, which stays on the pair); user data goes by unicast to the
//! 10.77.0.x locators the participants advertise. `ROS_STATIC_PEERS` is not used (the suite's
//! DDS layer does not support it).
//!
//! `--loss PERCENT` drops that fraction of the packets that cross the link, in each direction,
//! with an nftables rule in each namespace's input hook (`numgen random mod 1000 < N drop`,
//! resolution 0.1 %, counted). `--link-delay MS` adds a netem delay on both veth ends where the
//! kernel has `sch_netem`, and is refused with a clear error where it does not.
//!
//! Everything is removed when the [`Link`] is dropped (the end of the run, Ctrl-C, a failure):
//! deleting a namespace deletes its veth end, and the pair with it. A launcher killed outright
//! leaves its namespaces behind; the next `--two-hosts` launch deletes those whose launcher
//! process is gone.

use std::path::Path;
use std::process::Command;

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

/// One side of the link: its namespace, veth end and address.
#[derive(Debug, Clone)]
pub struct Side {
    pub netns: String,
    pub veth: String,
    pub addr: &'static str,
}

/// The two namespaces and the veth pair between them, deleted on drop.
#[derive(Debug)]
pub struct Link {
    pub a: Side,
    pub b: Side,
    /// Packets dropped per 1000 crossing the link (each direction).
    pub loss_per_mille: u32,
    /// The netem delay on each veth end, ms (0: none).
    pub delay_ms: f64,
    made: Vec<String>,
}

const PREFIX: &str = "pneumarm-";
const NETNS_DIR: &str = "/run/netns";

/// Runs `ip ARGS` (or another tool), an error with its stderr when it fails.
fn run(program: &str, args: &[&str]) -> Result<String, String> {
    let out = Command::new(program)
        .args(args)
        .output()
        .map_err(|e| format!("cannot run `{program}`: {e} (Debian iproute2, nftables)"))?;
    if !out.status.success() {
        return Err(format!(
            "`{program} {}` failed ({}): {}",
            args.join(" "),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Deletes the namespaces of earlier launches whose launcher process is gone.
fn remove_stale() {
    let Ok(entries) = std::fs::read_dir(NETNS_DIR) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = name
            .strip_prefix(PREFIX)
            .and_then(|rest| rest.strip_prefix("a-").or_else(|| rest.strip_prefix("b-")))
            .and_then(|pid| pid.parse::<u32>().ok())
        else {
            continue;
        };
        if !Path::new(&format!("/proc/{pid}")).exists() {
            log::warn!("deleting the network namespace {name} of a launcher that is gone");
            let _ = run("ip", &["netns", "del", &name]);
        }
    }
}

impl Link {
    /// Builds both namespaces, the pair, the addresses, the loss rules and the delay.
    pub fn create(loss_percent: f64, delay_ms: f64) -> Result<Link, String> {
        remove_stale();
        let pid = std::process::id();
        let mut link = Link {
            a: Side {
                netns: format!("{PREFIX}a-{pid}"),
                veth: format!("pma-{pid}"),
                addr: "10.77.0.1",
            },
            b: Side {
                netns: format!("{PREFIX}b-{pid}"),
                veth: format!("pmb-{pid}"),
                addr: "10.77.0.2",
            },
            loss_per_mille: (loss_percent * 10.0).round() as u32,
            delay_ms,
            made: Vec::new(),
        };
        for side in [link.a.clone(), link.b.clone()] {
            run("ip", &["netns", "add", &side.netns])?;
            link.made.push(side.netns.clone());
        }
        let (a, b) = (&link.a, &link.b);
        // Both ends are made inside their namespaces: the pair never touches this one.
        run(
            "ip",
            &[
                "link", "add", &a.veth, "netns", &a.netns, "type", "veth", "peer", "name",
                &b.veth, "netns", &b.netns,
            ],
        )?;
        for side in [a, b] {
            let ns = side.netns.as_str();
            run("ip", &["-n", ns, "link", "set", "lo", "up"])?;
            let cidr = format!("{}/24", side.addr);
            run("ip", &["-n", ns, "addr", "add", &cidr, "dev", &side.veth])?;
            run("ip", &["-n", ns, "link", "set", &side.veth, "up"])?;
            // RustDDS sends multicast out of each interface by IP_MULTICAST_IF, but leaves its
            // groups at the end on "any" interface, which without a multicast route is ENODEV
            // (an error line per socket in every log): the route keeps multicast on the pair.
            run(
                "ip",
                &["-n", ns, "route", "add", "224.0.0.0/4", "dev", &side.veth],
            )?;
        }
        if link.loss_per_mille > 0 {
            for (side, peer) in [(a, b), (b, a)] {
                let rules = format!(
                    "table inet pneumarm_loss {{\n  chain input {{\n    type filter hook input \
                     priority 0; policy accept;\n    iifname \"{}\" ip saddr {} numgen random \
                     mod 1000 < {} counter drop\n  }}\n}}\n",
                    side.veth, peer.addr, link.loss_per_mille
                );
                let file = std::env::temp_dir().join(format!("{}.nft", side.netns));
                std::fs::write(&file, rules).map_err(|e| format!("{}: {e}", file.display()))?;
                let f = file.display().to_string();
                let r = run("ip", &["netns", "exec", &side.netns, "nft", "-f", &f]);
                let _ = std::fs::remove_file(&file);
                r?;
            }
        }
        if delay_ms > 0.0 {
            for side in [a, b] {
                let d = format!("{delay_ms}ms");
                run(
                    "ip",
                    &[
                        "netns", "exec", &side.netns, "tc", "qdisc", "add", "dev", &side.veth,
                        "root", "netem", "delay", &d,
                    ],
                )
                .map_err(|e| {
                    format!("--link-delay needs the kernel's netem qdisc (sch_netem): {e}")
                })?;
            }
        }
        Ok(link)
    }

    /// The side `host` runs on.
    pub fn side(&self, host: Host) -> &Side {
        match host {
            Host::A => &self.a,
            Host::B => &self.b,
        }
    }

    /// One line for the console and the log.
    pub fn describe(&self) -> String {
        let delay = if self.delay_ms > 0.0 {
            format!("{} ms netem delay each way", self.delay_ms)
        } else {
            "no added delay".to_string()
        };
        format!(
            "two hosts: A {} ({} on {}: plant, pressure_bridge), B {} ({} on {}: ball_task, \
             impedance x2, sac x2, recorder, this launcher's participant); loss {:.1} % each \
             way, {delay}",
            self.a.netns,
            self.a.addr,
            self.a.veth,
            self.b.netns,
            self.b.addr,
            self.b.veth,
            self.loss_per_mille as f64 / 10.0
        )
    }

    /// Moves the calling thread (and the threads it starts afterwards) into `host`'s
    /// namespace: for the launcher's own participant.
    pub fn enter(&self, host: Host) -> Result<(), String> {
        let path = Path::new(NETNS_DIR).join(&self.side(host).netns);
        let f = std::fs::File::open(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        nix::sched::setns(&f, nix::sched::CloneFlags::CLONE_NEWNET)
            .map_err(|e| format!("setns into {}: {e}", path.display()))
    }

    /// What each namespace holds and what crossed the link: every interface with its
    /// counters, and the packets the loss rules dropped. For RUN/two_hosts.json.
    pub fn statistics(&self) -> serde_json::Value {
        let mut hosts = serde_json::Map::new();
        for (name, side) in [("a", &self.a), ("b", &self.b)] {
            let links = run("ip", &["-n", &side.netns, "-s", "-j", "link", "show"])
                .ok()
                .and_then(|s| serde_json::from_str::<serde_json::Value>(&s).ok())
                .unwrap_or(serde_json::Value::Null);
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
            let dropped = if self.loss_per_mille > 0 {
                run(
                    "ip",
                    &[
                        "netns", "exec", &side.netns, "nft", "-j", "list", "table", "inet",
                        "pneumarm_loss",
                    ],
                )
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
            } else {
                Some(0)
            };
            hosts.insert(
                name.to_string(),
                serde_json::json!({
                    "netns": side.netns,
                    "veth": side.veth,
                    "address": side.addr,
                    "interfaces": ifaces,
                    "dropped_by_loss_rule": dropped,
                }),
            );
        }
        serde_json::json!({
            "loss_percent": self.loss_per_mille as f64 / 10.0,
            "delay_ms": self.delay_ms,
            "hosts": hosts,
        })
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        for ns in self.made.drain(..).rev() {
            if let Err(e) = run("ip", &["netns", "del", &ns]) {
                log::warn!("{e}");
            }
        }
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
