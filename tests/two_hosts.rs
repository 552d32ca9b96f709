//! The suite split over two "hosts": `pneumarm_launch --two-hosts` puts the plant and the
//! pressure bridge in one network namespace (host A, the robot) and the ball task, the
//! impedance and SAC controllers, the recorder and the launcher's own participant in another
//! (host B, the control computer), joined by a veth pair and nothing else, DDS with discovery
//! range SUBNET inside. The real-time short task runs with 0 %, 2 % and 10 % of the packets
//! crossing the link dropped (each direction, an nftables rule), and each run is checked for:
//!
//! - every packet confined to the pair: each namespace holds `lo` and its veth end and
//!   nothing else, the veth carried the DDS traffic both ways and each end received exactly
//!   what the other sent, the loss rule dropped about the fraction asked for, every node ran
//!   with discovery SUBNET on its own host, the pair never appeared in the test's own network
//!   namespace, and no process is left in either namespace after the run (so they are gone);
//! - 0 % and 2 %: the ball held, `RESULT: passed`;
//! - 10 %: a safe stop, see [`two_hosts_ten_percent_loss_stops_safely`].
//!
//! `--link-delay` needs the kernel's netem qdisc: [`two_hosts_link_delay_needs_netem`] checks
//! that the launcher's answer agrees with a probe of the kernel.
//!
//! Runs as root or as a normal user (the launcher then makes a user namespace); needs `ip`
//! (iproute2), `nft` (nftables) and `tc` (iproute2), which tests/setup.sh installs, and the
//! node binaries built in release (tests/run.sh). A missing tool fails the test.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Mutex;
use std::time::Instant;

use pneumarm_testkit::domain::TWO_HOSTS;
use pneumarm_testkit::{repo, scratch_dir};
use serde_json::Value;

/// One launch at a time: the real-time runs share two cores.
static RUNS: Mutex<()> = Mutex::new(());

/// Every node of the launch and the host it must run on.
const NODES: [(&str, &str); 8] = [
    ("plant", "A"),
    ("pressure_bridge", "A"),
    ("recorder", "B"),
    ("ball_task", "B"),
    ("left_impedance", "B"),
    ("right_impedance", "B"),
    ("left_sac", "B"),
    ("right_sac", "B"),
];

fn bin_dir() -> PathBuf {
    repo::release_bin_dir()
}

/// An outside tool on `PATH` or in the system directories a normal user's `PATH` lacks
/// (Debian puts `nft` and `tc` in /usr/sbin), or a failure saying how to install it.
fn tool(name: &str, package: &str) -> PathBuf {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .chain(["/usr/sbin", "/sbin"].map(PathBuf::from))
        .map(|d| d.join(name))
        .find(|p| p.is_file())
        .unwrap_or_else(|| {
            panic!("`{name}` not found: install Debian {package} (or run `bash tests/setup.sh`)")
        })
}

fn is_root() -> bool {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("Uid:"))
                .and_then(|v| v.split_whitespace().nth(1).map(|e| e == "0"))
        })
        .unwrap_or(false)
}

/// Whether this kernel has the netem qdisc, asked in a throw-away network namespace of our own.
fn kernel_has_netem() -> bool {
    let tc = tool("tc", "iproute2");
    let unshare = tool("unshare", "util-linux");
    let ns: &[&str] = if is_root() {
        &["--net"]
    } else {
        &["--user", "--map-root-user", "--net"]
    };
    let out = Command::new(unshare)
        .args(ns)
        .arg("--")
        .arg(tc)
        .args(["qdisc", "add", "dev", "lo", "root", "netem", "delay", "1ms"])
        .output()
        .expect("run unshare");
    let stderr = String::from_utf8_lossy(&out.stderr);
    if out.status.success() {
        return true;
    }
    assert!(
        stderr.contains("qdisc kind is unknown") || stderr.contains("No such file"),
        "cannot probe netem (a network namespace of our own is needed): {stderr}"
    );
    false
}

/// Starts `pneumarm_launch` for the real-time short task with `args` added, in a fresh run
/// directory; its output and the run directory.
fn launch(tag: &str, domain: u16, args: &[&str]) -> (Output, PathBuf) {
    tool("ip", "iproute2");
    tool("nft", "nftables");
    let exe = bin_dir().join("pneumarm_launch");
    assert!(
        exe.is_file(),
        "{} is missing: build the node binaries in release first (tests/run.sh)",
        exe.display()
    );
    let dir = scratch_dir!(tag).join("run");
    // A fixed domain of pneumarm_testkit's table, held for the run (another run of it waits).
    let domain = TWO_HOSTS.claim_fixed(domain);
    let start = Instant::now();
    let out = Command::new(&exe)
        .arg("--run-dir")
        .arg(&dir)
        .args(["--domain", &domain.to_string()])
        .args([
            "--real-time",
            "--task-params",
            "params/ball_task_short.yaml",
        ])
        .arg("--two-hosts")
        .args(args)
        .current_dir(repo::repo_root())
        // What the launcher must override inside the namespaces.
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .output()
        .expect("run pneumarm_launch");
    println!(
        "two hosts {args:?}: {:.1} s wall, exit {:?}",
        start.elapsed().as_secs_f64(),
        out.status.code()
    );
    (out, dir)
}

struct Run {
    code: Option<i32>,
    dir: PathBuf,
    stdout: String,
    summary: Value,
    link: Value,
}

impl Run {
    fn log(&self, name: &str) -> String {
        let p = self.dir.join("logs").join(format!("{name}.log"));
        std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
    }
}

/// The real-time short task in the two-host layout with `loss` percent dropped on the link,
/// checked for confinement; the run's outputs.
fn two_host_run(tag: &str, domain: u16, loss: &str, extra: &[&str]) -> Run {
    let mut args = vec!["--loss", loss];
    args.extend_from_slice(extra);
    let (out, dir) = launch(tag, domain, &args);
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    println!("{stdout}");
    assert!(
        matches!(out.status.code(), Some(0 | 3)),
        "pneumarm_launch failed ({}):\n{stdout}\n{stderr}\nlogs in {}",
        out.status,
        dir.join("logs").display()
    );
    let read = |name: &str| -> Value {
        let p = dir.join(name);
        let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
    };
    let run = Run {
        code: out.status.code(),
        summary: read("summary.json"),
        link: read("two_hosts.json"),
        dir,
        stdout,
    };
    assert_confined(&run, loss.parse().unwrap());
    print_figures(&run);
    run
}

/// The network namespace inodes of every process still running.
fn live_netns() -> Vec<(u32, u64)> {
    let mut v = Vec::new();
    for e in std::fs::read_dir("/proc").expect("/proc").flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(target) = std::fs::read_link(e.path().join("ns/net")) else {
            continue;
        };
        let t = target.to_string_lossy();
        if let Some(ino) = t
            .strip_prefix("net:[")
            .and_then(|r| r.strip_suffix(']'))
            .and_then(|n| n.parse().ok())
        {
            v.push((pid, ino));
        }
    }
    v
}

/// Every packet of the run stayed on the veth pair (see the module's comment).
fn assert_confined(run: &Run, loss_percent: f64) {
    let link = &run.link;
    println!("link: {link}");
    assert_eq!(link["loss_percent"].as_f64(), Some(loss_percent), "{link}");
    if !is_root() {
        assert_eq!(link["privileges"], "user namespace", "{link}");
    }
    assert_eq!(
        link["netem_available"].as_bool(),
        Some(kernel_has_netem()),
        "the launcher's netem probe disagrees with the kernel: {link}"
    );
    let mut inodes = Vec::new();
    for (host, peer) in [("a", "b"), ("b", "a")] {
        let h = &link["hosts"][host];
        let veth = h["veth"].as_str().expect("veth name");
        let ifaces = h["interfaces"].as_object().expect("interfaces");
        let mut names: Vec<&str> = ifaces.keys().map(String::as_str).collect();
        names.sort();
        let mut want = vec!["lo", veth];
        want.sort();
        assert_eq!(names, want, "host {host} holds other interfaces: {h}");
        let v = &ifaces[veth];
        let packets = |i: &Value, k: &str| i[k].as_u64().unwrap_or_else(|| panic!("{k}: {i}"));
        let (rx, tx) = (packets(v, "rx_packets"), packets(v, "tx_packets"));
        // The short task is about 35 s at 100 Hz with a dozen topics crossing: tens of
        // thousands of packets each way.
        assert!(
            rx > 5_000 && tx > 5_000,
            "host {host}: little traffic on {veth}: {v}"
        );
        // A veth end receives exactly what its peer sends: nothing went elsewhere or came
        // from elsewhere.
        let p = &link["hosts"][peer];
        let peer_tx = packets(&p["interfaces"][p["veth"].as_str().unwrap()], "tx_packets");
        assert_eq!(
            rx, peer_tx,
            "host {host}: received {rx}, its peer sent {peer_tx}"
        );
        let lo = &ifaces["lo"];
        let (lo_rx, lo_tx) = (packets(lo, "rx_packets"), packets(lo, "tx_packets"));
        assert_eq!(lo_rx, lo_tx, "host {host}: lo {lo}");
        let dropped = h["dropped_by_loss_rule"].as_u64().expect("a drop count");
        let fraction = dropped as f64 / rx as f64;
        println!(
            "host {host}: {veth} {rx} packets in, {tx} out; lo {lo_rx} packets (its own \
             nodes); {dropped} of those coming in dropped by the loss rule ({:.2} %)",
            fraction * 100.0
        );
        if loss_percent == 0.0 {
            assert_eq!(dropped, 0);
        } else {
            let p = loss_percent / 100.0;
            assert!(
                (0.7 * p..=1.3 * p).contains(&fraction),
                "host {host}: {fraction} of the packets dropped, asked {p}"
            );
        }
        inodes.push(h["netns_inode"].as_u64().expect("netns inode"));
    }
    assert_ne!(inodes[0], inodes[1], "both hosts in one namespace");
    // The pair was made inside the two namespaces: it never was in ours.
    let ours = Command::new(tool("ip", "iproute2"))
        .args(["-o", "link", "show"])
        .output()
        .expect("ip link show");
    let ours = String::from_utf8_lossy(&ours.stdout);
    for veth in ["veth-a", "veth-b"] {
        assert!(
            !ours.contains(&format!(": {veth}")),
            "{veth} in the test's namespace:\n{ours}"
        );
    }
    // The namespaces end with their last process: none may be left.
    let left: Vec<_> = live_netns()
        .into_iter()
        .filter(|(_, ino)| inodes.contains(ino))
        .collect();
    assert!(
        left.is_empty(),
        "processes left in the hosts' namespaces: {left:?}"
    );
    let launch_log = run.log("pneumarm_launch");
    for (name, host) in NODES {
        assert!(
            launch_log
                .lines()
                .any(|l| l.contains(&format!("started {name} (pid"))
                    && l.ends_with(&format!("on host {host}"))),
            "{name} not on host {host}:\n{launch_log}"
        );
        assert!(
            run.log(name).contains("discovery SUBNET"),
            "{name} did not run with discovery SUBNET"
        );
    }
}

/// `key N` in `text`: the number after the first `key `.
fn count_after(text: &str, key: &str) -> Option<u64> {
    let at = text.find(key)? + key.len();
    text[at..]
        .trim_start()
        .split(|c: char| !c.is_ascii_digit())
        .next()?
        .parse()
        .ok()
}

/// Prints what the run measured: the ball, the errors, the periods without a set point, the
/// bridge's watchdog episodes, what the rule dropped, the loop's delay as the plant saw it.
/// The plant's delay line is required (the figure the README quotes).
fn print_figures(run: &Run) {
    let s = &run.summary;
    println!("ball: {}", s["ball"]["verdict"]);
    for arm in ["left", "right"] {
        let g = &s["grip_force_n"][arm];
        let e = &s["tracking_error"][arm]["carrying"];
        println!(
            "{arm}: grip {}..{} N; max |e| x {} y {} z {} mm",
            g["min"], g["max"], e["x_mm"]["max_abs"], e["y_mm"]["max_abs"], e["z_mm"]["max_abs"]
        );
    }
    let d = &s["deadline"];
    println!(
        "missed periods {} in {} gaps (longest {} s), stale set points {}",
        d["missed_periods"], d["gap_events"], d["max_gap_s"], d["stale_setpoints"]
    );
    let bridge = run.log("pressure_bridge");
    let last = bridge
        .lines()
        .rfind(|l| l.contains("stopping: updates"))
        .unwrap_or_else(|| panic!("no final report of the bridge:\n{bridge}"));
    println!(
        "bridge: HOLDING {} times, VENTING {} times; updates {:?}, commands accepted {:?}",
        bridge.matches("HOLDING the last set points").count(),
        bridge.matches("VENTING to P0").count(),
        count_after(last, "updates"),
        count_after(last, "commands accepted"),
    );
    let plant = run.log("plant");
    let delay = plant
        .lines()
        .rfind(|l| l.contains("set point delay (arrival minus stamp)"))
        .unwrap_or_else(|| panic!("the plant logged no set point delay:\n{plant}"));
    println!(
        "plant: {}",
        &delay[delay.find("set point delay").unwrap()..]
    );
}

/// The ball held, the task done, the launcher's verdict `RESULT: passed`.
fn assert_held(run: &Run) {
    let ball = &run.summary["ball"];
    assert_eq!(ball["verdict"], "held", "{ball}");
    assert_eq!(ball["dropped"], Value::Bool(false), "{ball}");
    for arm in ["left", "right"] {
        let g = &run.summary["grip_force_n"][arm];
        let (lo, hi) = (g["min"].as_f64().unwrap(), g["max"].as_f64().unwrap());
        assert!(lo >= 60.0 && hi <= 110.0, "{arm} grip {lo}–{hi} N");
    }
    assert_eq!(run.code, Some(0), "{}", run.stdout);
    assert!(run.stdout.contains("RESULT: passed"), "{}", run.stdout);
}

#[test]
fn two_hosts_clean_link_holds_the_ball() {
    let _one = RUNS.lock().unwrap_or_else(|p| p.into_inner());
    let r = two_host_run("two_hosts_0", 87, "0", &[]);
    assert_held(&r);
}

#[test]
fn two_hosts_two_percent_loss_holds_the_ball() {
    let _one = RUNS.lock().unwrap_or_else(|p| p.into_inner());
    let r = two_host_run("two_hosts_2", 88, "2", &[]);
    assert_held(&r);
}

/// 10 % lost each way: a safe stop (README, "Two hosts"). Some fifth of the periods pass
/// without a new command at the bridge, which feeds the joint loops commands a period old or
/// more, beyond their margin for delay (the arms begin to oscillate, and knocked the ball off
/// in most runs before the link was supervised). The bridge's supervision stops it: more than
/// 15 % of the updates within 1 s without a new command, LINK_LOST, venting to P0, commands
/// ignored. Asserted: the bridge stopped so once, within 5 s of the first command it accepted
/// (discovery over the lossy link can take seconds before that), before the ball left its
/// stand; the launcher ended the run with `RESULT: FAILED: safe stop`
/// (exit 3) and says so in faults.json; every node ran to the end and stopped cleanly (none
/// exited, none respawned); nothing non-finite reached the plant; the task waited from the
/// stop on (it never completed).
#[test]
fn two_hosts_ten_percent_loss_stops_safely() {
    let _one = RUNS.lock().unwrap_or_else(|p| p.into_inner());
    let r = two_host_run("two_hosts_10", 89, "10", &[]);
    let bridge = r.log("pressure_bridge");
    let stops: Vec<&str> = bridge.lines().filter(|l| l.contains("LINK LOST")).collect();
    assert_eq!(stops.len(), 1, "one latched stop for the link:\n{bridge}");
    let stamp_of = |line: &str| {
        line.split("t = ")
            .nth(1)
            .and_then(|s| s.split(' ').next())
            .and_then(|s| s.parse::<f64>().ok())
            .unwrap_or_else(|| panic!("no time in {line}"))
    };
    let at = stamp_of(stops[0]);
    let first = bridge
        .lines()
        .find(|l| l.contains("first command accepted"))
        .map(stamp_of)
        .unwrap_or_else(|| panic!("the bridge never accepted a command:\n{bridge}"));
    println!(
        "10 % loss: first command at t = {first:.2} s, LINK LOST at t = {at:.2} s ({:.2} s later)",
        at - first
    );
    // Discovery over the lossy link may take seconds before any command arrives (the bridge
    // holds meanwhile and its supervision waits for commands); from the first command on, the
    // supervision's 1 s window fills and trips.
    assert!(
        at > first && at - first <= 5.0,
        "the stop came {:.2} s after the first command (at most 5 s)",
        at - first
    );
    assert!(stops[0].contains("venting to P0"), "{}", stops[0]);
    assert_eq!(r.code, Some(3), "{}", r.stdout);
    assert!(
        r.stdout
            .contains("RESULT: FAILED: safe stop: the pressure bridge stopped for a lost link"),
        "{}",
        r.stdout
    );
    let ball = &r.summary["ball"];
    assert_eq!(ball["dropped"], Value::Bool(false), "{ball}");
    let last = r.summary["phases"]
        .as_array()
        .and_then(|p| p.last())
        .and_then(|p| p["label"].as_str())
        .unwrap_or("");
    assert_ne!(last, "done", "the task completed after the stop");
    let final_report = bridge
        .lines()
        .rfind(|l| l.contains("stopping: updates"))
        .unwrap_or_else(|| panic!("no final report of the bridge:\n{bridge}"));
    assert!(final_report.contains("link stops 1"), "{final_report}");
    assert!(
        count_after(final_report, "(commands ignored").unwrap_or(0) > 0,
        "the controllers' commands after the stop were not ignored: {final_report}"
    );
    let launch_log = r.log("pneumarm_launch");
    for (name, _) in NODES {
        assert!(
            launch_log
                .lines()
                .any(|l| l.ends_with(&format!("{name} exited: exit status: 0"))),
            "{name} did not stop cleanly at the end:\n{launch_log}"
        );
    }
    let faults: Value = serde_json::from_str(
        &std::fs::read_to_string(r.dir.join("faults.json")).expect("faults.json"),
    )
    .expect("faults.json");
    assert_eq!(faults["node_failure"], Value::Null, "{faults}");
    assert!(faults["safe_stop"].is_string(), "{faults}");
    assert_eq!(faults["respawned"], serde_json::json!([]), "{faults}");
    let plant = r.log("plant");
    let last = plant
        .lines()
        .rfind(|l| l.contains("set points accepted"))
        .unwrap_or_else(|| panic!("no final report of the plant:\n{plant}"));
    // Nothing non-finite reached the valves (the plant refuses such set points, counted).
    assert!(last.contains(", values 0)"), "{last}");
}

/// `--link-delay` where the kernel has no netem: refused before any node starts, with an
/// error that says so. Where it has netem: the delay is there (the plant's mean set point
/// delay, which crosses the link twice, at least the two delays) and the run completes.
#[test]
fn two_hosts_link_delay_needs_netem() {
    let _one = RUNS.lock().unwrap_or_else(|p| p.into_inner());
    if kernel_has_netem() {
        println!("this kernel has netem: a run with 2 ms each way");
        let r = two_host_run("two_hosts_delay", 90, "0", &["--link-delay", "2"]);
        assert_eq!(r.link["delay_ms"].as_f64(), Some(2.0), "{}", r.link);
        let plant = r.log("plant");
        let line = plant
            .lines()
            .rfind(|l| l.contains("set point delay"))
            .unwrap();
        let mean: f64 = line
            .split("mean ")
            .nth(1)
            .and_then(|m| m.split(' ').next())
            .and_then(|m| m.parse().ok())
            .unwrap_or_else(|| panic!("{line}"));
        assert!(
            mean >= 4.0,
            "2 ms each way, yet a mean loop delay of {mean} ms"
        );
    } else {
        println!("this kernel has no netem: --link-delay must be refused");
        let (out, dir) = launch("two_hosts_delay", 90, &["--link-delay", "2"]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{stderr}");
        assert!(
            stderr.contains("this kernel has no netem qdisc"),
            "the refusal does not say why: {stderr}"
        );
        for (name, _) in NODES {
            let log = dir.join("logs").join(format!("{name}.log"));
            assert!(!log.exists(), "{name} was started: {}", log.display());
        }
        assert!(!Path::new(&dir.join("two_hosts.json")).exists());
    }
}
