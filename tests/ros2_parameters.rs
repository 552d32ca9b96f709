//! The parameter services of a running node, called by an outside ROS 2 peer: Eclipse Cyclone
//! DDS (tests/python/param_peer.py) speaking to the node as `ros2 param` does over
//! rmw_cyclonedds_cpp. The `sac_controller` runs as a process (localhost only, on a domain of
//! this test's own, `RMW_IMPLEMENTATION=rmw_cyclonedds_cpp`) in lock-step, fed joint states,
//! impedance states and chamber pressures by this test. Through the peer: list, get, a gain
//! set in range (accepted, and the node's pressure command shows no jump over the change), a
//! value out of range (refused with the message a bad start-up value gives), a read-only one
//! (refused), describe.
//!
//! The node binaries must be built in release first (tests/run.sh does it):
//! `cargo build --release --locked --bins -p pneumarm_ros`.

use std::io::{BufRead, BufReader, Write};
use std::process::{ChildStdin, ChildStdout, Command, Stdio};
use std::time::{Duration, Instant};

use pneumarm_description::Side;
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::pneumarm_msgs::{ChamberPressures, ImpedanceState, PressureCommand};
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::Header;
use pneumarm_node::time::time_from_secs;
use pneumarm_node::{qos, DdsConfig, Node, Publisher, RosArgs, Subscription};
use pneumarm_testkit::domain::ROS2_PARAMETERS;
use pneumarm_testkit::{assert_no_own_errors, release_bin, repo, Domain, NodeProcess};
use serde_json::{json, Value};

const NODE: &str = "/left_arm/sac_controller";
const P0: f64 = 493_325.0;

fn sac_ros_args(extra: &[&str]) -> Vec<String> {
    let mut a: Vec<String> = ["--ros-args", "-r", "__ns:=/left_arm", "-p", "arm:=left"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

fn start_sac(domain: &Domain) -> NodeProcess {
    NodeProcess::command(release_bin("sac_controller"))
        .domain(domain)
        .arg("--lock-step")
        .args(sac_ros_args(&[]))
        .env("RMW_IMPLEMENTATION", "rmw_cyclonedds_cpp")
        .spawn()
}

/// The message a bad start-up value gives: the node refuses to start, naming the key.
fn start_up_error(extra: &[&str]) -> String {
    let out = Command::new(release_bin("sac_controller"))
        .args(sac_ros_args(extra))
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    err.lines()
        .find_map(|l| l.strip_prefix("sac_controller: error: "))
        .unwrap_or_else(|| panic!("no error line in {err:?}"))
        .to_string()
}

/// The Cyclone DDS peer in `serve` mode: one JSON request per line, one answer each.
struct Peer {
    proc: NodeProcess,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
}

impl Peer {
    fn start(domain: &Domain) -> Peer {
        repo::require_python_modules(&["cyclonedds.domain", "cyclonedds.idl"]);
        let mut proc = NodeProcess::command(repo::python())
            .arg(repo::repo_path("tests/python/param_peer.py"))
            .args(["--domain", &domain.to_string(), "--timeout", "10", "serve"])
            .piped()
            .spawn();
        let stdin = proc.take_stdin();
        let stdout = BufReader::new(proc.take_stdout());
        Peer {
            proc,
            stdin,
            stdout,
        }
    }

    fn call(&mut self, request: Value) -> Value {
        writeln!(self.stdin, "{request}").unwrap();
        self.stdin.flush().unwrap();
        let mut line = String::new();
        let n = self.stdout.read_line(&mut line).unwrap();
        assert!(
            n > 0,
            "the peer stopped on {request}:\n{}",
            self.proc.log_text()
        );
        let v: Value = serde_json::from_str(&line).unwrap();
        assert!(
            v.get("error").is_none(),
            "peer: {request} -> {v}\n{}",
            self.proc.log_text()
        );
        v
    }
}

fn header(stamp: &Time) -> Header {
    Header {
        stamp: stamp.clone(),
        frame_id: String::new(),
    }
}

/// A slow, smooth motion of the left arm and targets a little ahead of it.
fn joints_at(k: u32) -> ([f64; 7], [f64; 7]) {
    let t = k as f64 * 0.01;
    (
        std::array::from_fn(|i| 0.1 * i as f64 - 0.2 + 0.02 * (2.0 * t + i as f64).sin()),
        std::array::from_fn(|i| 0.04 * (2.0 * t + i as f64).cos()),
    )
}

fn targets_at(k: u32) -> ([f64; 7], [f64; 7]) {
    let t = k as f64 * 0.01;
    (
        std::array::from_fn(|i| 0.1 * i as f64 - 0.19 + 0.01 * t),
        [0.01; 7],
    )
}

struct Fake<'n> {
    joints: Publisher<'n, JointState>,
    impedance: Publisher<'n, ImpedanceState>,
    pressures: Publisher<'n, ChamberPressures>,
    commands: Subscription<'n, PressureCommand>,
}

impl<'n> Fake<'n> {
    fn new(node: &'n Node) -> Fake<'n> {
        Fake {
            joints: node.publisher("/joint_states", qos::ros_default()).unwrap(),
            impedance: node
                .publisher("/left_arm/impedance_state", qos::ros_default())
                .unwrap(),
            pressures: node
                .publisher("/chamber_pressures", qos::ros_default())
                .unwrap(),
            commands: node
                .subscription("/left_arm/pressure_command", qos::ros_default())
                .unwrap(),
        }
    }

    fn send(&self, k: u32, stamp: &Time) {
        let (q, qd) = joints_at(k);
        let names = Side::Left.joint_names();
        self.joints
            .publish(JointState {
                header: header(stamp),
                name: names.to_vec(),
                position: q.to_vec(),
                velocity: qd.to_vec(),
                effort: vec![0.0; 7],
            })
            .unwrap();
        let (qm, qmd) = targets_at(k);
        self.impedance
            .publish(ImpedanceState {
                header: header(stamp),
                joint_names: names.to_vec(),
                theta_m: qm.to_vec(),
                theta_m_dot: qmd.to_vec(),
                ..Default::default()
            })
            .unwrap();
    }

    /// The chamber pressures of an arm holding itself: the left arm's ΔPc of −30..42 kPa.
    fn send_pressures(&self, stamp: &Time) {
        let mut name = Vec::new();
        let mut pressure_pa = Vec::new();
        for side in Side::BOTH {
            let mut c = 0;
            for (j, lines) in [(1, 2), (2, 4), (3, 4), (4, 4)] {
                for k in 1..=lines {
                    name.push(format!("{}s{j}_p{k}", side.prefix()));
                    let d = if side == Side::Left {
                        12_000.0 * (c / 2) as f64 - 30_000.0
                    } else {
                        0.0
                    };
                    pressure_pa.push(if c % 2 == 0 { P0 - d } else { P0 + d });
                    c += 1;
                }
            }
        }
        self.pressures
            .publish(ChamberPressures {
                header: header(stamp),
                name,
                pressure_pa,
            })
            .unwrap();
    }

    /// The command stamped `stamp`, within `wait`.
    fn command(&self, stamp: &Time, wait: Duration) -> Option<PressureCommand> {
        let deadline = Instant::now() + wait;
        loop {
            while let Some(m) = self.commands.take() {
                if &m.header.stamp == stamp {
                    return Some(m);
                }
            }
            if Instant::now() > deadline {
                return None;
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }
}

fn stamp(k: u32) -> Time {
    time_from_secs(1.0 + k as f64 * 0.01)
}

/// One lock-step period: the inputs for step k, the node's command for them.
fn step(fake: &Fake<'_>, sac: &mut NodeProcess, k: u32) -> Vec<f64> {
    let t = stamp(k);
    fake.send(k, &t);
    match fake.command(&t, Duration::from_secs(5)) {
        Some(m) => m.delta_p_pa,
        None => panic!("no command for step {k}:\n{}", sac.log_text()),
    }
}

fn max_change(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn ros2_param_list_get_set_describe_through_a_cyclone_dds_peer() {
    let domain = ROS2_PARAMETERS.claim();
    let bad_start = start_up_error(&["-p", "left.s1.sigma_per_s:=-1.0"]);
    let mut sac = start_sac(&domain);
    let mut peer = Peer::start(&domain);
    let node = Node::builder("fake_inputs")
        .args(RosArgs::parse(["--ros-args"]).unwrap())
        .dds(DdsConfig::localhost(domain.id()))
        .build()
        .unwrap();
    let fake = Fake::new(&node);

    // The first command, once the node has its preset from the chamber pressures.
    let start = Instant::now();
    let mut outputs = loop {
        assert!(sac.running(), "sac_controller exited:\n{}", sac.log_text());
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "no first command:\n{}",
            sac.log_text()
        );
        fake.send_pressures(&stamp(0));
        fake.send(0, &stamp(0));
        if let Some(m) = fake.command(&stamp(0), Duration::from_millis(300)) {
            break vec![m.delta_p_pa];
        }
    };

    // ros2 param list
    let t0 = Instant::now();
    let list = peer.call(json!({"op": "list", "node": NODE}));
    let names: Vec<&str> = list["names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    println!(
        "ros2 param list {NODE} ({} parameters, first answer after {:.2} s):\n{NODE}:",
        names.len(),
        t0.elapsed().as_secs_f64()
    );
    for n in &names {
        println!("  {n}");
    }
    for want in [
        "arm",
        "subsystems",
        "use_sim_time",
        "control_period_s",
        "compensator.s1.k",
        "left.s1.sigma_per_s",
        "right.s4.initial_gain_kgf_per_cm2_per_rad",
        "reference_model.hold",
        "input_timeout_s",
    ] {
        assert!(names.contains(&want), "{want} not listed: {names:?}");
    }
    let mut sorted = names.clone();
    sorted.sort_unstable();
    assert_eq!(sorted, names, "listed in name order");

    // ros2 param get
    let got = peer.call(json!({"op": "get", "node": NODE,
        "names": ["compensator.s1.k", "arm", "subsystems", "use_sim_time"]}));
    assert_eq!(
        got["values"],
        json!([
            {"type": "double array", "value": [1.0]},
            {"type": "string", "value": "left"},
            {"type": "integer array", "value": [1, 2, 3, 4]},
            {"type": "boolean", "value": false},
        ])
    );

    // Steady running, then a gain set in range: K_H of the shoulder's H(s), 1 → 2.
    for k in 1..=40 {
        outputs.push(step(&fake, &mut sac, k));
    }
    let set = peer.call(json!({"op": "set", "node": NODE,
        "name": "compensator.s1.k", "value": [2.0]}));
    assert_eq!(
        set,
        json!({"successful": true, "reason": "", "elapsed_s": set["elapsed_s"]})
    );
    for k in 41..=80 {
        outputs.push(step(&fake, &mut sac, k));
    }
    let got = peer.call(json!({"op": "get", "node": NODE, "names": ["compensator.s1.k"]}));
    assert_eq!(
        got["values"],
        json!([{"type": "double array", "value": [2.0]}])
    );
    // No jump: the change over each period stays within the steady per-period change; a
    // naive switch of K_H would double the shoulder's command (tens of kPa).
    let normal = (2..=40)
        .map(|k| max_change(&outputs[k], &outputs[k - 1]))
        .fold(0.0, f64::max);
    let around = (41..=80)
        .map(|k| max_change(&outputs[k], &outputs[k - 1]))
        .fold(0.0, f64::max);
    let shoulder = outputs[40][0].abs();
    println!(
        "pressure command: largest per-period change {normal:.1} Pa before the set, {around:.1} \
         Pa over and after it; shoulder ΔPc {shoulder:.0} Pa at the set"
    );
    assert!(shoulder > 10_000.0, "{shoulder}");
    assert!(around <= 1.5 * normal + 1.0, "{around} vs {normal}");
    let log = sac.log_text();
    assert!(log.contains("applied compensator.s1.k"), "{log}");

    // Out of range: refused with the start-up message (only the origin differs).
    let bad = peer.call(json!({"op": "set", "node": NODE,
        "name": "left.s1.sigma_per_s", "value": -1.0}));
    assert_eq!(bad["successful"], json!(false), "{bad}");
    let reason = bad["reason"].as_str().unwrap();
    println!("refused: {reason}\nat start-up: {bad_start}");
    let tail = |m: &str| m.split_once(": node ").map(|(_, t)| t.to_string());
    assert!(
        reason.starts_with("set_parameters service: node "),
        "{reason}"
    );
    assert_eq!(tail(reason), tail(&bad_start), "{reason} vs {bad_start}");
    assert!(reason.contains("key left.s1.sigma_per_s"), "{reason}");

    // Read-only, wrong type, undeclared: refused, with a reason.
    let ro = peer.call(json!({"op": "set", "node": NODE, "name": "arm", "value": "right"}));
    assert_eq!(ro["successful"], json!(false), "{ro}");
    assert!(ro["reason"].as_str().unwrap().contains("read-only"), "{ro}");
    let wrong = peer.call(json!({"op": "set", "node": NODE,
        "name": "left.s1.sigma_per_s", "value": "fast"}));
    assert_eq!(wrong["successful"], json!(false), "{wrong}");
    assert!(
        wrong["reason"].as_str().unwrap().contains("wrong type"),
        "{wrong}"
    );
    let none = peer.call(json!({"op": "set", "node": NODE, "name": "no_such", "value": 1}));
    assert_eq!(none["successful"], json!(false), "{none}");

    // ros2 param describe
    let d = peer.call(json!({"op": "describe", "node": NODE,
        "names": ["arm", "compensator.s1.k", "left.s1.sigma_per_s", "right.s1.sigma_per_s",
            "subsystems"]}));
    let d = d["descriptors"].as_array().unwrap();
    assert_eq!(d.len(), 5);
    // From the declarations (pneumarm_sac::SacParams): description, unit, range; the other
    // arm's gains read-only.
    for (i, read_only) in [(2, false), (3, true)] {
        let text = d[i]["description"].as_str().unwrap();
        assert!(
            text.starts_with("σ of the σ-modification") && text.contains("[1/s]"),
            "{:?}",
            d[i]
        );
        assert_eq!(
            d[i]["floating_point_range"],
            json!([[0.0, 100.0]]),
            "{:?}",
            d[i]
        );
        assert_eq!(d[i]["read_only"], json!(read_only), "{:?}", d[i]);
    }
    assert_eq!(
        d[4]["integer_range"],
        json!([]),
        "an array has none: {:?}",
        d[4]
    );
    assert!(
        d[1]["description"]
            .as_str()
            .unwrap()
            .starts_with("K_H row-major"),
        "{:?}",
        d[1]
    );
    assert_eq!(
        (&d[0]["name"], &d[0]["type"], &d[0]["read_only"]),
        (&json!("arm"), &json!("string"), &json!(true))
    );
    assert_eq!(
        (&d[1]["name"], &d[1]["type"], &d[1]["read_only"]),
        (
            &json!("compensator.s1.k"),
            &json!("double array"),
            &json!(false)
        )
    );
    assert!(
        d[1]["description"]
            .as_str()
            .unwrap()
            .contains("set_parameters service"),
        "{:?}",
        d[1]
    );

    // Still stepping after all that, and a clean stop that counts the one change.
    outputs.push(step(&fake, &mut sac, 81));
    drop(fake);
    drop(node);
    let (status, log) = sac.terminate();
    assert!(status.success(), "{status}:\n{log}");
    assert!(log.contains("parameter changes 1"), "{log}");
    assert_no_own_errors(&log);
}
