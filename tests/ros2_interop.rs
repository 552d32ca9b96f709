//! The suite as ROS 2 tools see it (issue 6), with Eclipse Cyclone DDS, the DDS under
//! rmw_cyclonedds_cpp, standing in for the `ros2` commands (tests/python/ros2_peer.py): the
//! plant and the pressure bridge run as separate processes (release binaries, real time, the
//! bridge on the plant's /clock, LOCALHOST discovery), and the peer lists the nodes and topics, echoes the suite's topics with
//! types written from the `.msg` definitions, measures the joint-state rate, and stops the
//! bridge with `/emergency_stop`.
//!
//! And, with the whole launch running (pneumarm_launch, real time, the short task), that a peer
//! joining late lists every node.
//!
//! And that LOCALHOST keeps every packet on loopback: in a private network namespace with a
//! second interface, a node and a peer with LOCALHOST put nothing on that interface, while
//! the same run with SUBNET does (so the capture is shown able to see a leak).
//!
//! The node binaries must be built in release first (tests/run.sh does it):
//! `cargo build --release --locked --bins -p pneumarm_ros` (and, for the
//! whole launch, the bins of every node package, as tests/run.sh builds them).

use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::process::Command;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use pneumarm_bridge::BridgeParams;
use pneumarm_testkit::domain::{ROS2_INTEROP, ROS2_INTEROP_NETNS};
use pneumarm_testkit::{output_within, release_bin, repo, scratch_dir, NodeProcess};
use serde_json::Value;

/// One test at a time: the rate measurement wants the two cores to itself.
static SERIAL: Mutex<()> = Mutex::new(());

/// SIGINT, then the exit code and the log (SIGKILL after 5 s: None).
fn stop(node: &mut NodeProcess) -> (Option<i32>, String) {
    let status = node.stop(Some("INT"), Duration::from_secs(5));
    (status.and_then(|s| s.code()), node.log_text())
}

/// Runs `cmd`, killing it after `limit`; its stdout, or a panic with both outputs.
fn run_bounded(mut cmd: Command, what: &str, limit: Duration) -> String {
    let out = output_within(&mut cmd, limit);
    let (stdout, stderr) = (out.stdout, out.stderr);
    match out.status {
        Some(s) if s.success() => stdout,
        Some(s) => panic!("{what} failed ({s}):\n--- stdout\n{stdout}\n--- stderr\n{stderr}"),
        None => panic!("{what} did not finish within {limit:?}:\n{stdout}\n{stderr}"),
    }
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap_or(f64::NAN))
        .collect()
}

fn strs(v: &Value) -> Vec<String> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_str().unwrap_or_default().to_string())
        .collect()
}

/// The topics and types `ros2 topic list -t` must show for the plant and the bridge.
const EXPECTED_TOPICS: &[(&str, &str)] = &[
    ("/joint_states", "sensor_msgs/msg/JointState"),
    ("/left_arm/wrench", "geometry_msgs/msg/WrenchStamped"),
    ("/right_arm/wrench", "geometry_msgs/msg/WrenchStamped"),
    ("/chamber_pressures", "pneumarm_msgs/msg/ChamberPressures"),
    ("/air_supply", "pneumarm_msgs/msg/AirSupply"),
    ("/ball/pose", "geometry_msgs/msg/PoseStamped"),
    ("/tf", "tf2_msgs/msg/TFMessage"),
    ("/tf_static", "tf2_msgs/msg/TFMessage"),
    ("/robot_description", "std_msgs/msg/String"),
    ("/clock", "rosgraph_msgs/msg/Clock"),
    ("/pressure_setpoints", "pneumarm_msgs/msg/ChamberPressures"),
    ("/pressure_bridge/state", "pneumarm_msgs/msg/BridgeState"),
    (
        "/left_arm/pressure_command",
        "pneumarm_msgs/msg/PressureCommand",
    ),
    (
        "/right_arm/pressure_command",
        "pneumarm_msgs/msg/PressureCommand",
    ),
    ("/emergency_stop", "std_msgs/msg/Bool"),
];

#[test]
fn ros2_tools_on_cyclone_dds_see_and_drive_the_suite() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    repo::require_python_modules(&["cyclonedds"]);
    let (plant_exe, bridge_exe) = (release_bin("plant"), release_bin("pressure_bridge"));
    let dir = scratch_dir!("ros2-interop");
    let domain = ROS2_INTEROP.claim();
    let start = Instant::now();
    // --duration: an orphan stops by itself.
    let mut plant = NodeProcess::command(&plant_exe)
        .domain(&domain)
        .log_at(dir.join("plant.log"))
        .args(["--duration", "90"])
        .ros_args(["-p", "use_sim_time:=false"])
        .spawn();
    let mut bridge = NodeProcess::command(&bridge_exe)
        .domain(&domain)
        .log_at(dir.join("pressure_bridge.log"))
        // On the plant's /clock, as the launcher runs the controllers: the plant takes only
        // set points stamped with its own time.
        .ros_args(["-p", "use_sim_time:=true"])
        .spawn();

    let mut peer = Command::new(repo::python());
    peer.arg(repo::repo_path("tests/python/ros2_peer.py"))
        .args([
            "--domain",
            &domain.to_string(),
            "check",
            "--hz-seconds",
            "2",
        ])
        .args([
            "--expect-node",
            "/plant",
            "--expect-node",
            "/pressure_bridge",
        ])
        .env_remove("CYCLONEDDS_URI");
    let stdout = run_bounded(peer, "ros2_peer.py check", Duration::from_secs(90));
    let (bridge_exit, bridge_log) = stop(&mut bridge);
    let (plant_exit, plant_log) = stop(&mut plant);
    println!("wall time {:.1} s", start.elapsed().as_secs_f64());
    let r: Value = serde_json::from_str(stdout.trim()).unwrap_or_else(|e| {
        panic!("the peer's report does not parse ({e}):\n{stdout}");
    });
    println!(
        "peer: discovery {:.2} s, total {:.2} s",
        r["discovery_s"].as_f64().unwrap_or(f64::NAN),
        r["total_s"].as_f64().unwrap_or(f64::NAN)
    );

    // ros2 node list
    let nodes = strs(&r["nodes"]);
    println!("$ ros2 node list\n{}", nodes.join("\n"));
    for n in ["/plant", "/pressure_bridge"] {
        assert!(nodes.iter().any(|m| m == n), "{n} not in {nodes:?}");
    }

    // ros2 topic list -t
    let topics: BTreeMap<String, Vec<String>> =
        serde_json::from_value(r["topics"].clone()).expect("topics");
    println!("$ ros2 topic list -t");
    for (name, types) in &topics {
        println!("{name} [{}]", types.join(", "));
    }
    for (name, ty) in EXPECTED_TOPICS {
        assert_eq!(
            topics.get(*name).map(Vec::as_slice),
            Some(&[ty.to_string()][..]),
            "{name} in ros2 topic list -t: {topics:?}"
        );
    }

    // Latched topics are offered reliable and transient local (what late subscribers need).
    for t in ["/tf_static", "/robot_description"] {
        let offered = r["qos_offered"][t].as_array().cloned().unwrap_or_default();
        assert_eq!(offered.len(), 1, "{t}: {offered:?}");
        let q = &offered[0];
        assert_eq!(q["reliability"], "Reliable", "{t}: {q}");
        assert_eq!(q["durability"], "TransientLocal", "{t}: {q}");
    }

    let echo = &r["echo"];
    // /joint_states: the 14 joints of docs/TOPICS.md, in order, finite.
    let js = &echo["/joint_states"];
    let expected: Vec<String> = pneumarm_description::Side::BOTH
        .iter()
        .flat_map(|s| s.joint_names())
        .collect();
    assert_eq!(strs(&js["name"]), expected, "{js}");
    for field in ["position", "velocity", "effort"] {
        let v = f64s(&js[field]);
        assert_eq!(v.len(), 14, "{field}: {v:?}");
        assert!(
            v.iter().all(|x| x.is_finite() && x.abs() < 1e3),
            "{field}: {v:?}"
        );
    }
    assert!(f64s(&js["position"]).iter().any(|x| *x != 0.0), "{js}");

    // Wrenches in their sensor frames (the right one echoed best effort).
    for side in ["left", "right"] {
        let w = &echo[&format!("/{side}_arm/wrench")];
        assert_eq!(w["header"]["frame_id"], format!("{side}_ft_sensor"), "{w}");
        let f: Vec<f64> = f64s(&w["force"])
            .into_iter()
            .chain(f64s(&w["torque"]))
            .collect();
        assert!(
            f.len() == 6 && f.iter().all(|x| x.is_finite() && x.abs() < 1e4),
            "{w}"
        );
    }

    // /chamber_pressures: 28 chambers, absolute pressures between vacuum and 10 bar.
    let cp = &echo["/chamber_pressures"];
    let names = strs(&cp["name"]);
    assert_eq!(names.len(), 28);
    assert_eq!(
        (names[0].as_str(), names[27].as_str()),
        ("left_s1_p1", "right_s4_p4")
    );
    assert!(f64s(&cp["pressure_pa"])
        .iter()
        .all(|p| p.is_finite() && *p > 5e4 && *p < 1e6));

    // /tf and /tf_static: every frame chained to base_link, one parent each.
    let tf = echo["/tf"]["transforms"].as_array().expect("/tf").clone();
    let statics = echo["/tf_static"]["transforms"]
        .as_array()
        .expect("/tf_static (latched, subscribed late)")
        .clone();
    assert_eq!((tf.len(), statics.len()), (15, 6), "{tf:?}\n{statics:?}");
    let mut parent: HashMap<String, String> = HashMap::new();
    for t in tf.iter().chain(&statics) {
        let q = f64s(&t["rotation"]);
        let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-9, "{t}");
        assert!(f64s(&t["translation"]).iter().all(|x| x.is_finite()));
        let child = t["child_frame_id"].as_str().unwrap().to_string();
        let prev = parent.insert(
            child.clone(),
            t["header"]["frame_id"].as_str().unwrap().into(),
        );
        assert!(prev.is_none(), "{child} has two parents");
    }
    for child in parent.keys() {
        let mut at = child.as_str();
        for _ in 0..20 {
            if at == "base_link" {
                break;
            }
            at = parent
                .get(at)
                .unwrap_or_else(|| panic!("{child}: {at} has no TF parent"));
        }
        assert_eq!(at, "base_link", "{child} does not chain to base_link");
    }
    assert!(statics.iter().all(
        |t| t["child_frame_id"].as_str().unwrap().ends_with("ft_sensor")
            || t["child_frame_id"].as_str().unwrap().ends_with("_tool")
            || t["child_frame_id"].as_str().unwrap().ends_with("_pad")
    ));

    // /robot_description, latched: a URDF with the 14 moving joints, the shipped one.
    let urdf = echo["/robot_description"]["data"]
        .as_str()
        .expect("/robot_description (latched, subscribed late)");
    let robot = urdf_rs::read_from_string(urdf).expect("the URDF parses");
    let moving = robot
        .joints
        .iter()
        .filter(|j| !matches!(j.joint_type, urdf_rs::JointType::Fixed))
        .count();
    assert_eq!(moving, 14);
    assert_eq!(urdf, pneumarm_description::URDF);

    // ros2 topic hz /joint_states: the plant's 10 ms period, reliable and best effort alike.
    for (what, h) in [
        ("reliable", &r["hz_reliable"]),
        ("best effort", &r["hz_best_effort"]),
    ] {
        let rate = h["rate_hz"].as_f64().unwrap_or(f64::NAN);
        let stamps = h["stamp_rate_hz"].as_f64().unwrap_or(f64::NAN);
        println!(
            "$ ros2 topic hz /joint_states ({what}): average rate {rate:.3}, min {:.4} s, max \
             {:.4} s, std dev {:.5} s, {} samples; from the stamps {stamps:.3}",
            h["min_s"].as_f64().unwrap_or(f64::NAN),
            h["max_s"].as_f64().unwrap_or(f64::NAN),
            h["std_dev_s"].as_f64().unwrap_or(f64::NAN),
            h["samples"]
        );
        assert!((rate - 100.0).abs() < 10.0, "{what}: {rate} Hz: {h}");
        assert!(
            (stamps - 100.0).abs() < 1.0,
            "{what}: stamps at {stamps} Hz: {h}"
        );
    }

    // ros2 topic pub /emergency_stop: the bridge stops, ramps to P0, ignores commands, and
    // follows them again after the release.
    let p = BridgeParams::shipped();
    let e = &r["emergency_stop"];
    let mode = |s: &Value| s["state"]["mode"].as_u64().unwrap_or(99);
    let setpoints = |s: &Value| f64s(&s["state"]["setpoints_pa"]);
    let following = &e["following"];
    assert_eq!(
        mode(following),
        0,
        "never followed the peer's commands: {e}"
    );
    let sp = setpoints(following);
    assert!((sp[1] - sp[0] - 2.0 * 100_000.0).abs() < 1.0, "{sp:?}");
    let first_stopped = &e["first_stopped"];
    assert_eq!(
        mode(first_stopped),
        3,
        "no STOPPED state after /emergency_stop true: {e}"
    );
    assert_eq!(e["modes_while_stopped"], serde_json::json!([3]), "{e}");
    let ramp = e["stopped_max_rate_pa_per_s"].as_f64().unwrap();
    assert!(
        ramp > 0.5 * p.vent_rate_pa_per_s && ramp < 1.05 * p.vent_rate_pa_per_s,
        "stopped set points moved at {ramp} Pa/s, not the vent rate {}",
        p.vent_rate_pa_per_s
    );
    let last = setpoints(&e["last_stopped"]);
    assert!(
        last.iter().all(|v| (v - p.p0_pa).abs() < 1.0),
        "after 1 s stopped, not at P0 though commands went on: {last:?}"
    );
    let resumed = &e["first_active_after_release"];
    assert_eq!(
        mode(resumed),
        0,
        "not ACTIVE after /emergency_stop false: {e}"
    );
    // Bumpless: the first set points after the release are the measured pressures moved by
    // at most one or two rate-limited steps.
    let measured = f64s(&resumed["measured_pa"]);
    let jump = setpoints(resumed)
        .iter()
        .zip(&measured)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        jump <= 2.0 * p.rate_limit_pa_per_s * 0.01 + 1e3,
        "{jump} Pa from the measured pressures"
    );
    let again = setpoints(&e["following_again"]);
    assert!((again[1] - again[0] - 2.0 * 100_000.0).abs() < 1.0, "{e}");
    println!(
        "emergency stop: STOPPED {:.3} s after the first true ({} writes), ramp {ramp:.0} Pa/s, \
         ACTIVE again {:.3} s after the release",
        first_stopped["t"].as_f64().unwrap() - following["t"].as_f64().unwrap(),
        e["stop_writes"],
        resumed["t"].as_f64().unwrap() - e["last_stopped"]["t"].as_f64().unwrap(),
    );

    // Both nodes stop cleanly; the bridge counted one stop and the commands it ignored.
    assert_eq!(bridge_exit, Some(0), "bridge:\n{bridge_log}");
    assert_eq!(plant_exit, Some(0), "plant:\n{plant_log}");
    let report = bridge_log
        .lines()
        .find(|l| l.contains("stopping: updates"))
        .unwrap_or_else(|| panic!("no final report:\n{bridge_log}"));
    assert!(
        report.contains("emergency stops 1 (commands ignored "),
        "{report}"
    );
    assert!(!report.contains("commands ignored 0)"), "{report}");
}

/// One run of tests/python/loopback_only.py in a new network namespace, made with `unshare`
/// and the options `netns_options` found to work here.
fn capture_run(range: &str, plant: &Path, netns_options: &[&str]) -> Value {
    let mut cmd = Command::new("unshare");
    cmd.args(netns_options)
        .arg("--")
        .arg(repo::python())
        .arg(repo::repo_path("tests/python/loopback_only.py"))
        .args(["--range", range, "--seconds", "3", "--domain"])
        .arg(ROS2_INTEROP_NETNS.in_own_netns(7).to_string())
        .arg("--")
        .arg(plant)
        .args(["--duration", "30"])
        .env_remove("CYCLONEDDS_URI");
    let out = run_bounded(
        cmd,
        &format!("loopback_only {range}"),
        Duration::from_secs(60),
    );
    serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("{range}: bad report ({e}): {out}"))
}

#[test]
fn localhost_discovery_keeps_every_packet_on_loopback() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    repo::require_python_modules(&["cyclonedds"]);
    repo::require_tool("ip", "install iproute2");
    let unshare = repo::require_tool("unshare", "install util-linux");
    let plant = release_bin("plant");
    // As root a network namespace alone; as a normal user inside a user namespace of its own
    // (root in there, nobody outside), where the kernel allows unprivileged ones.
    let mut errors = String::new();
    let netns_options: &[&str] = [&["--net"][..], &["--user", "--map-root-user", "--net"][..]]
        .into_iter()
        .find(|options| {
            let probe = Command::new(&unshare)
                .args(*options)
                .args(["--", "true"])
                .output()
                .expect("run unshare");
            errors += &String::from_utf8_lossy(&probe.stderr);
            probe.status.success()
        })
        .unwrap_or_else(|| {
            panic!(
                "this test needs a private network namespace (`unshare --net` as root, or \
                 `unshare --user --map-root-user --net`), which failed here: {errors}"
            )
        });

    let local = capture_run("LOCALHOST", &plant, netns_options);
    println!("LOCALHOST: {local}");
    let subnet = capture_run("SUBNET", &plant, netns_options);
    println!("SUBNET: {subnet}");
    for r in [&local, &subnet] {
        assert!(
            strs(&r["nodes_seen"]).iter().any(|n| n == "/plant"),
            "the peer did not discover the plant: {r}"
        );
        assert_eq!(r["node_exit"], 0, "{r}");
    }
    assert!(
        local["loopback"]["frames"].as_u64().unwrap() > 0,
        "no traffic on loopback at all: {local}"
    );
    assert_eq!(
        local["interface"]["frames"], 0,
        "LOCALHOST put packets on the other interface: {local}"
    );
    assert!(
        subnet["interface"]["frames"].as_u64().unwrap() > 0,
        "the control run with SUBNET showed nothing on the other interface, so the capture \
         proves nothing: {subnet}"
    );
}

/// `ros2 node list` with the whole suite running: a Cyclone DDS peer that joins after the
/// graph has formed lists every node of the launch. (The transient-local sample that
/// ros2-client writes when a node starts does not always reach a late Cyclone reader; the
/// nodes re-announce themselves each second, `pneumarm_node::DISCOVERY_REFRESH`.)
#[test]
fn a_late_cyclone_peer_lists_every_node_of_the_running_suite() {
    let _one = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    repo::require_python_modules(&["cyclonedds"]);
    let domain = ROS2_INTEROP.claim();
    let dir = scratch_dir!("interop_suite");
    let run_dir = dir.join("run");
    let _ = std::fs::remove_dir_all(&run_dir);
    let mut launch = NodeProcess::command(release_bin("pneumarm_launch"))
        .args([
            "--real-time",
            "--no-report",
            "--domain",
            &domain.to_string(),
        ])
        .args(["--task-params", "params/ball_task_short.yaml", "--run-dir"])
        .arg(&run_dir)
        .current_dir(repo::repo_root())
        .log_at(dir.join("launch.err"))
        .spawn();
    launch.wait_for_log("graph formed", Duration::from_secs(60));
    let formed = Instant::now();
    // Join late: the nodes' own announcements are long written.
    std::thread::sleep(Duration::from_secs(2));
    let nodes = [
        "/ball_task",
        "/left_arm/impedance_controller",
        "/left_arm/sac_controller",
        "/plant",
        "/pneumarm_launch",
        "/pressure_bridge",
        "/recorder",
        "/right_arm/impedance_controller",
        "/right_arm/sac_controller",
    ];
    let mut peer = Command::new(repo::python());
    peer.arg(repo::repo_path("tests/python/ros2_peer.py"))
        .args([
            "--domain",
            &domain.to_string(),
            "node-list",
            "--timeout",
            "10",
        ])
        .env_remove("CYCLONEDDS_URI");
    for n in nodes {
        peer.args(["--expect", n]);
    }
    let joined = Instant::now();
    let listed = run_bounded(peer, "ros2_peer.py node-list", Duration::from_secs(60));
    println!(
        "$ ros2 node list   (the whole suite, the peer joining {:.1} s after the graph formed; \
         {:.1} s)\n{listed}",
        joined.duration_since(formed).as_secs_f64(),
        joined.elapsed().as_secs_f64()
    );
    let exited = launch.stop(Some("INT"), Duration::from_secs(30)).is_some();
    assert!(exited, "the launch did not stop within 30 s of SIGINT");
    let got: Vec<&str> = listed.lines().collect();
    assert_eq!(got, nodes, "{listed}");
}
