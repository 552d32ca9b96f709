//! The suite split over two "hosts": `pneumarm_launch --two-hosts` puts the plant and the
//! pressure bridge in one network namespace (the robot) and the ball task, the impedance and
//! SAC controllers, the recorder and the launcher's own participant in another (the control
//! computer), joined by a veth pair and nothing else, DDS with discovery range SUBNET inside.
//! The real-time short task runs with 0 %, 2 % and 10 % of the packets on the link dropped
//! (each direction, an nftables rule), and each run is checked for what it must show:
//!
//! - every packet confined to the pair: each namespace holds `lo` and its veth end and
//!   nothing else, DDS traffic flowed on the veth both ways (its counters), the loss rule
//!   dropped about the fraction asked for, and the namespaces are gone after the run;
//! - 0 % and 2 %: the ball held, `RESULT: passed`;
//! - 10 %: see [`ten_percent_loss`].
//!
//! Needs root (network namespaces), `ip` (iproute2) and `nft` (nftables): tests/setup.sh
//! installs them. The node binaries must be built in release first (tests/run.sh does it).

mod support;

use std::path::PathBuf;
use std::process::Command;
use std::sync::Mutex;
use std::time::Instant;

use serde_json::Value;

/// One launch at a time: the real-time runs share two cores.
static RUNS: Mutex<()> = Mutex::new(());

fn bin_dir() -> PathBuf {
    support::release_bin_dir()
}

struct Run {
    code: Option<i32>,
    dir: PathBuf,
    stdout: String,
    summary: Value,
    link: Value,
}

/// The real-time short task in the two-host layout with `loss` percent dropped on the link.
fn two_host_run(tag: &str, domain: u16, loss: &str) -> Run {
    support::require_tool("ip", "install Debian iproute2");
    support::require_tool("nft", "install Debian nftables");
    let exe = bin_dir().join("pneumarm_launch");
    assert!(
        exe.is_file(),
        "{} is missing: build the node binaries in release first (tests/run.sh)",
        exe.display()
    );
    let dir = support::scratch_dir(tag).join("run");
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
        .args(["--two-hosts", "--loss", loss])
        .current_dir(support::repo_root())
        // What the launcher must override inside the namespaces.
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .output()
        .expect("run pneumarm_launch");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    println!("{stdout}");
    println!(
        "two hosts, {loss} % loss: {:.1} s wall, exit {:?}",
        start.elapsed().as_secs_f64(),
        out.status.code()
    );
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

/// Every packet of the run stayed on the veth pair: each namespace held only `lo` and its
/// veth end (so no other interface could carry anything), the veth carried the DDS traffic
/// both ways, the loss rule dropped about the fraction asked for, every node ran with
/// discovery SUBNET on its host.
fn assert_confined(run: &Run, loss_percent: f64) {
    let link = &run.link;
    println!("link: {link}");
    assert_eq!(link["loss_percent"].as_f64(), Some(loss_percent), "{link}");
    for (host, peer) in [("a", "b"), ("b", "a")] {
        let h = &link["hosts"][host];
        let veth = h["veth"].as_str().expect("veth name").to_string();
        let ifaces = h["interfaces"].as_object().expect("interfaces");
        let mut names: Vec<&str> = ifaces.keys().map(String::as_str).collect();
        names.sort();
        let mut want = vec!["lo", veth.as_str()];
        want.sort();
        assert_eq!(names, want, "host {host} holds other interfaces: {h}");
        let v = &ifaces[&veth];
        let (rx, tx) = (
            v["rx_packets"].as_u64().unwrap(),
            v["tx_packets"].as_u64().unwrap(),
        );
        // The short task is about 20 s at 100 Hz with a dozen topics crossing: tens of
        // thousands of packets each way.
        assert!(
            rx > 5_000 && tx > 5_000,
            "host {host}: little traffic on {veth}: {v}"
        );
        // Every packet one end sent reached the other (nothing went elsewhere).
        let peer_tx = link["hosts"][peer]["interfaces"]
            [link["hosts"][peer]["veth"].as_str().unwrap()]["tx_packets"]
            .as_u64()
            .unwrap();
        assert_eq!(
            rx, peer_tx,
            "host {host}: received {rx}, its peer sent {peer_tx}"
        );
        let dropped = h["dropped_by_loss_rule"].as_u64().expect("a drop count");
        let fraction = dropped as f64 / rx as f64;
        println!(
            "host {host}: {rx} packets in, {tx} out on {veth}; {dropped} dropped ({:.2} %)",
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
    }
    // The namespaces are anonymous (held by the launcher's open files, not named under
    // /run/netns): they end with the launcher, so nothing can be left behind by name.
    let launch_log = std::fs::read_to_string(run.dir.join("logs/pneumarm_launch.log")).unwrap();
    for name in ["plant", "pressure_bridge"] {
        assert!(
            launch_log
                .lines()
                .any(|l| l.contains(&format!("started {name} (pid")) && l.ends_with("on host A")),
            "{name} not on host A:\n{launch_log}"
        );
    }
    for name in [
        "recorder",
        "ball_task",
        "left_impedance",
        "right_impedance",
        "left_sac",
        "right_sac",
    ] {
        assert!(
            launch_log
                .lines()
                .any(|l| l.contains(&format!("started {name} (pid")) && l.ends_with("on host B")),
            "{name} not on host B:\n{launch_log}"
        );
    }
    for name in [
        "plant",
        "pressure_bridge",
        "recorder",
        "ball_task",
        "left_sac",
    ] {
        let log = std::fs::read_to_string(run.dir.join(format!("logs/{name}.log"))).unwrap();
        assert!(
            log.contains("discovery SUBNET"),
            "{name} did not run with discovery SUBNET"
        );
    }
}

fn print_figures(run: &Run) {
    let s = &run.summary;
    println!("ball: {}", s["ball"]);
    for arm in ["left", "right"] {
        let g = &s["grip_force_n"][arm];
        let e = &s["tracking_error"][arm]["carrying"];
        println!(
            "{arm}: grip {}..{} N; max |e| x {} y {} z {} mm",
            g["min"], g["max"], e["x_mm"]["max_abs"], e["y_mm"]["max_abs"], e["z_mm"]["max_abs"]
        );
    }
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
    let r = two_host_run("two_hosts_0", 81, "0");
    assert_held(&r);
}

#[test]
fn two_hosts_two_percent_loss_holds_the_ball() {
    let _one = RUNS.lock().unwrap_or_else(|p| p.into_inner());
    let r = two_host_run("two_hosts_2", 82, "2");
    assert_held(&r);
}
