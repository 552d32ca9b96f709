//! The Foxglove bridge end to end: `pneumarm_launch --real-time --foxglove PORT` runs the
//! shortened ball task (about 35 s; in real time, as one watches it, and long enough for the
//! client's steps whatever the machine's speed) with the bridge, and a Foxglove WebSocket
//! protocol client of its own (tests/python/foxglove_client.py, Python `websockets`, written
//! from the protocol's specification) connects during the run. It must be offered
//! `foxglove.websocket.v1`, get serverInfo then the advertisements of the suite's topics
//! (`cdr`, `ros2msg` schemas named after the ROS types), receive `/joint_states` and `/tf`
//! after subscribing, framed as the specification says, and both outside decoders
//! (mcap-ros2-support from the advertised schema, rosbags from its Jazzy type store and the
//! suite's .msg files) must read the same 14 named joints and the TF tree of the URDF's
//! moving joints. After it unsubscribes from `/joint_states`, no more of it comes while `/tf`
//! goes on. Late in the run it subscribes to `/robot_description` (latched: the plant
//! published it once, at its start) and `/chamber_pressures`; it must get the URDF as the
//! plant sent it, and so must a second client that subscribes while the first still is (the
//! bridge keeps a latched topic's message for later subscribers). The chamber names that
//! come must be the labels of the layout's pressure plots, index for index. The run itself
//! must still pass (RESULT: passed) with the viewer subscribed. The bridge listens on
//! 127.0.0.1 only unless told otherwise (checked in the kernel's socket table). Beside a
//! plant alone, the client checks the subprotocol negotiation and that the topics of a
//! publisher that leaves are unadvertised. DDS domains (fixed, in pneumarm_testkit's
//! table, claimed while in use): 91 (the run), 92 (the plant alone), 93 (the bridge alone).
//!
//! Needs the release binaries (tests/run.sh builds them, `-p pneumarm_foxglove` among them).

use std::collections::{BTreeMap, BTreeSet};
use std::ffi::OsStr;
use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

use pneumarm_testkit::domain::FOXGLOVE;
use pneumarm_testkit::{repo, scratch_dir, NodeProcess};
use serde_json::Value;

fn bin_dir() -> PathBuf {
    repo::release_bin_dir()
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free TCP port")
}

/// The topics the client must see advertised, with their ROS types (docs/TOPICS.md).
const EXPECTED: &[(&str, &str)] = &[
    ("/joint_states", "sensor_msgs/msg/JointState"),
    ("/tf", "tf2_msgs/msg/TFMessage"),
    ("/tf_static", "tf2_msgs/msg/TFMessage"),
    ("/robot_description", "std_msgs/msg/String"),
    ("/clock", "rosgraph_msgs/msg/Clock"),
    ("/ball/pose", "geometry_msgs/msg/PoseStamped"),
    ("/left_arm/wrench", "geometry_msgs/msg/WrenchStamped"),
    ("/right_arm/wrench", "geometry_msgs/msg/WrenchStamped"),
    ("/chamber_pressures", "pneumarm_msgs/msg/ChamberPressures"),
    ("/pressure_setpoints", "pneumarm_msgs/msg/ChamberPressures"),
    (
        "/left_arm/impedance_state",
        "pneumarm_msgs/msg/ImpedanceState",
    ),
    (
        "/right_arm/impedance_state",
        "pneumarm_msgs/msg/ImpedanceState",
    ),
    (
        "/left_arm/impedance_reference",
        "pneumarm_msgs/msg/ImpedanceReference",
    ),
    (
        "/left_arm/pressure_command",
        "pneumarm_msgs/msg/PressureCommand",
    ),
    ("/task_phase", "pneumarm_msgs/msg/TaskPhase"),
    ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"),
    ("/parameter_events", "rcl_interfaces/msg/ParameterEvent"),
];

/// (parent, child) of every moving joint of the URDF, and base_link → ball.
fn urdf_moving_edges() -> BTreeSet<(String, String)> {
    let robot = urdf_rs::read_from_string(pneumarm_description::URDF).expect("the URDF parses");
    let mut edges: BTreeSet<(String, String)> = robot
        .joints
        .iter()
        .filter(|j| !matches!(j.joint_type, urdf_rs::JointType::Fixed))
        .map(|j| (j.parent.link.clone(), j.child.link.clone()))
        .collect();
    edges.insert(("base_link".into(), "ball".into()));
    edges
}

#[test]
fn foxglove_client_sees_the_suite_and_decodes_joint_states_and_tf() {
    repo::require_python_modules(&["websockets.sync.client", "mcap_ros2.decoder", "rosbags"]);
    let exe = bin_dir().join("pneumarm_launch");
    assert!(
        exe.is_file() && bin_dir().join("foxglove_bridge").is_file(),
        "{} or foxglove_bridge is missing: build the nodes first (tests/run.sh does)",
        exe.display()
    );
    let port = free_port();
    let dir = scratch_dir!("foxglove").join("run");
    let domain = FOXGLOVE.claim_fixed(91);
    let launch_out = dir.with_file_name("launch_stdout.txt");
    let mut launcher = NodeProcess::command(&exe)
        .args([
            "--domain",
            &domain.to_string(),
            "--real-time",
            "--task-params",
        ])
        .arg(repo::repo_path("params/ball_task_short.yaml"))
        .arg("--run-dir")
        .arg(&dir)
        .args(["--foxglove", &port.to_string()])
        .current_dir(repo::repo_root())
        .stdout_at(&launch_out)
        .spawn();

    let required: Vec<&str> = EXPECTED.iter().map(|(t, _)| *t).collect();
    let url = format!("ws://127.0.0.1:{port}");
    let client = Command::new(repo::python())
        .arg(repo::repo_path("tests/python/foxglove_client.py"))
        .args([
            OsStr::new("run"),
            OsStr::new("--url"),
            OsStr::new(&url),
            OsStr::new("--require"),
            OsStr::new(&required.join(",")),
            OsStr::new("--subscribe"),
            OsStr::new("/joint_states,/tf"),
            OsStr::new("--samples"),
            OsStr::new("20"),
            OsStr::new("--late"),
            OsStr::new("/robot_description,/chamber_pressures"),
            OsStr::new("--timeout"),
            OsStr::new("90"),
        ])
        .output()
        .expect("run the Foxglove client");
    let (run_status, run_stderr) = launcher.wait_exit(Duration::from_secs(300));
    let stdout = std::fs::read_to_string(&launch_out).unwrap_or_default();
    let client_out = String::from_utf8_lossy(&client.stdout);
    let client_err = String::from_utf8_lossy(&client.stderr);
    let logs = dir.join("logs");
    let bridge_log = std::fs::read_to_string(logs.join("foxglove_bridge.log")).unwrap_or_default();
    let context = format!(
        "client ({}):\n{client_out}\n{client_err}\nlauncher ({}):\n{stdout}\n{}\nbridge log:\n{bridge_log}",
        client.status,
        run_status,
        run_stderr
    );
    assert!(client.status.success(), "the client failed\n{context}");
    // The run with the bridge and a subscribed client still completes and passes.
    assert_eq!(run_status.code(), Some(0), "{context}");
    assert!(stdout.contains("RESULT: passed"), "{context}");
    assert!(
        stdout.contains(&format!("ws://127.0.0.1:{port}")),
        "the launcher prints the URL\n{context}"
    );
    let c: Value = serde_json::from_str(client_out.trim()).expect("the client prints JSON");

    // The handshake and the first messages.
    assert_eq!(c["subprotocol"], "foxglove.websocket.v1", "{c}");
    assert_eq!(
        c["first_ops"],
        serde_json::json!(["serverInfo", "advertise"])
    );
    let caps = c["server_info"]["capabilities"].as_array().unwrap();
    assert!(caps.iter().any(|v| v == "time"), "simulated time: {caps:?}");
    assert!(
        c["time_messages"].as_u64().unwrap() > 0 && c["time_monotonic"] == true,
        "{c}"
    );
    assert_eq!(
        c["statuses"],
        serde_json::json!([]),
        "no warnings from the server"
    );
    assert_eq!(c["unknown_subscription_messages"], 0);
    assert_eq!(
        c["short_binary_messages"], 0,
        "every binary message framed as the spec says"
    );
    assert_eq!(
        c["second_client_first_ops"],
        serde_json::json!(["serverInfo", "advertise"]),
        "{c}"
    );

    // Every expected topic advertised once, with the protocol's fields for ROS 2.
    let channels: BTreeMap<String, &Value> = c["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|ch| (ch["topic"].as_str().unwrap().to_string(), ch))
        .collect();
    for (topic, ty) in EXPECTED {
        let ch = channels
            .get(*topic)
            .unwrap_or_else(|| panic!("{topic} not advertised: {c}"));
        assert_eq!(ch["encoding"], "cdr", "{topic}");
        assert_eq!(ch["schemaEncoding"], "ros2msg", "{topic}");
        assert_eq!(ch["schemaName"], *ty, "{topic}");
        assert!(ch["schema_bytes"].as_u64().unwrap() > 0, "{topic}");
    }
    println!(
        "{} channels advertised: {}",
        channels.len(),
        channels.keys().cloned().collect::<Vec<_>>().join(" ")
    );

    // /joint_states: 14 named joints, read alike by both outside decoders.
    let js = &c["decoded"]["/joint_states"];
    assert_eq!(js["decoders_agree"], true, "{js}");
    assert_cdr_le(js, "/joint_states");
    let msgs = js["messages"].as_array().unwrap();
    assert!(msgs.len() >= 20, "{} joint states received", msgs.len());
    let expected_joints: BTreeSet<String> = ["left", "right"]
        .iter()
        .flat_map(|side| {
            [
                "shoulder_rot",
                "shoulder_bend",
                "shoulder_roll",
                "elbow_bend",
                "elbow_roll",
                "wrist_bend",
                "wrist_roll",
            ]
            .map(|j| format!("{side}_{j}"))
        })
        .collect();
    let mut last_stamp = -1.0;
    for m in msgs {
        let msg = &m["message"];
        let names: Vec<String> = msg["name"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n.as_str().unwrap().to_string())
            .collect();
        assert_eq!(names.len(), 14, "{msg}");
        assert_eq!(
            names.iter().cloned().collect::<BTreeSet<_>>(),
            expected_joints
        );
        let pos = msg["position"].as_array().unwrap();
        assert_eq!(pos.len(), 14);
        assert!(pos.iter().all(|p| p.as_f64().is_some_and(f64::is_finite)));
        let stamp = msg["header"]["stamp"]["sec"].as_f64().unwrap()
            + msg["header"]["stamp"]["nanosec"].as_f64().unwrap() * 1e-9;
        assert!(
            stamp > last_stamp,
            "stamps increase: {stamp} after {last_stamp}"
        );
        last_stamp = stamp;
        // The Message Data timestamp is simulated time (the newest /clock), near the stamp.
        let ts = m["timestamp_ns"].as_f64().unwrap() * 1e-9;
        assert!(
            (ts - stamp).abs() < 1.0,
            "timestamp {ts} s for stamp {stamp} s"
        );
    }

    // /tf: the URDF's moving joints as parent → child, and the ball; read alike by both.
    let tf = &c["decoded"]["/tf"];
    assert_eq!(tf["decoders_agree"], true, "{tf}");
    assert_cdr_le(tf, "/tf");
    let mut edges = BTreeSet::new();
    for m in tf["messages"].as_array().unwrap() {
        for t in m["message"]["transforms"].as_array().unwrap() {
            edges.insert((
                t["header"]["frame_id"].as_str().unwrap().to_string(),
                t["child_frame_id"].as_str().unwrap().to_string(),
            ));
            let q = &t["transform"]["rotation"];
            let n: f64 = ["x", "y", "z", "w"]
                .iter()
                .map(|k| q[*k].as_f64().unwrap().powi(2))
                .sum();
            assert!((n - 1.0).abs() < 1e-6, "a unit quaternion: {t}");
        }
    }
    assert_eq!(edges, urdf_moving_edges(), "the TF tree of /tf");
    // A tree: each child has one parent, and every frame leads up to base_link.
    let parent: BTreeMap<&str, &str> = edges
        .iter()
        .map(|(p, c)| (c.as_str(), p.as_str()))
        .collect();
    assert_eq!(parent.len(), edges.len(), "one parent per frame");
    for child in parent.keys() {
        let (mut f, mut hops) = (*child, 0);
        while let Some(p) = parent.get(f) {
            f = p;
            hops += 1;
            assert!(hops <= edges.len(), "a cycle through {child}");
        }
        assert_eq!(f, "base_link", "{child} hangs off {f}");
    }

    // Unsubscribing stops that topic and only that one.
    assert_eq!(c["unsubscribed"], "/joint_states");
    assert_eq!(c["received_after_unsubscribe"]["/joint_states"], 0, "{c}");
    assert!(
        c["received_after_unsubscribe"]["/tf"].as_u64().unwrap() > 0,
        "the run was still going: /tf goes on: {c}"
    );

    // Late: the latched URDF as the plant published it, decoded alike by both decoders, to
    // the first client (a new DDS reader of the bridge) and to a second one (the bridge's
    // reader had had it already).
    for who in ["late", "second_client"] {
        let rd = &c[who]["/robot_description"];
        assert_eq!(rd["decoders_agree"], true, "{who}: {rd}");
        let msgs = rd["messages"]
            .as_array()
            .unwrap_or_else(|| panic!("{who}: {c}"));
        assert_eq!(
            msgs.len(),
            1,
            "{who}: /robot_description not delivered: {c}"
        );
        assert!(
            msgs[0]["message"]["data"] == pneumarm_description::URDF,
            "{who}: /robot_description is not the plant's URDF"
        );
    }
    // The chamber names in the layout's pressure plots, index for index.
    let cp = &c["late"]["/chamber_pressures"];
    assert_eq!(cp["decoders_agree"], true, "{cp}");
    let names: Vec<&str> = cp["messages"][0]["message"]["name"]
        .as_array()
        .unwrap_or_else(|| panic!("/chamber_pressures not delivered: {c}"))
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    assert_eq!(names.len(), 28, "{names:?}");
    let labels = layout_pressure_labels();
    assert_eq!(labels.len(), 28, "every chamber plotted once: {labels:?}");
    for (i, label) in &labels {
        assert_eq!(
            names.get(*i),
            Some(&label.as_str()),
            "pressure_pa[{i}] is labelled {label}"
        );
    }
    assert_eq!(
        c["statuses"],
        serde_json::json!([]),
        "no warnings from the server"
    );

    // The bridge subscribed in DDS only to what the client asked for, and only while asked.
    assert!(
        bridge_log.contains(&format!(
            "Foxglove WebSocket server on ws://127.0.0.1:{port}"
        )),
        "{bridge_log}"
    );
    assert!(
        bridge_log.contains("subscribed to /joint_states"),
        "{bridge_log}"
    );
    assert!(bridge_log.contains("subscribed to /tf "), "{bridge_log}");
    assert!(
        bridge_log.contains("unsubscribed from /joint_states"),
        "{bridge_log}"
    );
    assert!(
        bridge_log
            .contains("subscribed to /robot_description (std_msgs/msg/String, transient local)"),
        "{bridge_log}"
    );
    for never in ["/air_supply", "/left_arm/sac_state", "/tf_static"] {
        assert!(
            !bridge_log.contains(&format!("subscribed to {never} ")),
            "{bridge_log}"
        );
    }
}

/// Every payload of a decoded topic starts with the CDR encapsulation header of little-endian
/// plain CDR (representation 0x0001, options 0), as a ROS 2 writer sends it and as the
/// `cdr` message encoding means: the bytes are forwarded as they came.
fn assert_cdr_le(decoded: &Value, topic: &str) {
    assert_eq!(
        decoded["cdr_headers"],
        serde_json::json!(["00010000"]),
        "{topic}: encapsulation headers"
    );
}

/// (index into `pressure_pa`, label) of every path of the layout's pressure plots.
fn layout_pressure_labels() -> Vec<(usize, String)> {
    let text = std::fs::read_to_string(repo::repo_path("launch_scripts/foxglove_layout.json"))
        .expect("launch_scripts/foxglove_layout.json");
    let layout: Value = serde_json::from_str(&text).expect("the layout is JSON");
    let mut out = Vec::new();
    for config in layout["configById"].as_object().unwrap().values() {
        for p in config["paths"].as_array().into_iter().flatten() {
            let value = p["value"].as_str().unwrap();
            if let Some(i) = value.strip_prefix("/chamber_pressures.pressure_pa[") {
                let i: usize = i.trim_end_matches(']').parse().expect("an index");
                out.push((i, p["label"].as_str().expect("a label").to_string()));
            }
        }
    }
    out.sort();
    out
}

/// Alone, with no `--address`, the bridge listens on 127.0.0.1 only: the kernel's table of
/// listening TCP sockets (`/proc/net/tcp`, `/proc/net/tcp6`) shows its port on 127.0.0.1 and
/// nowhere else. SIGINT stops it cleanly.
#[test]
fn the_bridge_listens_on_loopback_only_by_default() {
    let exe = bin_dir().join("foxglove_bridge");
    assert!(
        exe.is_file(),
        "{} is missing: build the nodes first",
        exe.display()
    );
    let domain = FOXGLOVE.claim_fixed(93);
    let mut child = NodeProcess::command(&exe)
        .args(["--port", "0"])
        .domain(&domain)
        .stdout_to_log()
        .spawn();
    // Its start-up line names the address it listens on (with the port the kernel chose).
    let line = child.wait_for_log(
        "Foxglove WebSocket server on ws://",
        Duration::from_secs(30),
    );
    let (_, rest) = line
        .split_once("Foxglove WebSocket server on ws://")
        .unwrap();
    let url = rest.split_whitespace().next().unwrap().to_string();
    let (host, port) = url.rsplit_once(':').unwrap();
    let port: u16 = port.parse().unwrap();
    assert_eq!(host, "127.0.0.1", "{url}");
    // /proc/net/tcp: `sl local_address rem_address st …`, the address as hex of the
    // in-memory u32 (127.0.0.1 on little endian: 0100007F), the port as hex; st 0A = LISTEN.
    let listening = |file: &str| -> Vec<String> {
        std::fs::read_to_string(file)
            .unwrap_or_default()
            .lines()
            .skip(1)
            .filter_map(|l| {
                let f: Vec<&str> = l.split_whitespace().collect();
                let (addr, p) = f.get(1)?.rsplit_once(':')?;
                (f.get(3) == Some(&"0A") && u16::from_str_radix(p, 16).ok()? == port)
                    .then(|| addr.to_string())
            })
            .collect()
    };
    let v4 = listening("/proc/net/tcp");
    let v6 = listening("/proc/net/tcp6");
    let (status, _) = child.interrupt();
    assert_eq!(v4, ["0100007F"], "listening on 127.0.0.1 only (IPv4)");
    assert!(v6.is_empty(), "not listening on IPv6: {v6:?}");
    assert!(status.success(), "SIGINT stops it cleanly: {status}");
}

/// The plant's topics in stepped mode with no controller (it re-publishes its state twice a
/// second until the first set point): two volatile, two latched (transient local).
const PLANT_TOPICS: &[&str] = &["/joint_states", "/tf", "/robot_description", "/tf_static"];

/// A publisher leaves the graph: the bridge withdraws its topics. The bridge alone (wall
/// time) and a plant in stepped mode run on a domain of their own; the client (its
/// `withdraw` mode) first checks the subprotocol negotiation: offered an unknown subprotocol
/// and then `foxglove.websocket.v1`, the server selects the latter; a handshake that offers
/// only another one, or none, is refused (HTTP 400). It subscribes to four of the plant's
/// topics and gets messages of each, stamped with the wall clock (no `time` capability, no
/// Time messages), then stops the plant with SIGINT: every one of its channels must be
/// unadvertised (the plant's clean exit takes its DDS endpoints with it), nothing of a
/// withdrawn channel may come after, and a subscribe to a withdrawn channel id is answered
/// with a warning status.
#[test]
fn the_bridge_withdraws_the_topics_of_a_publisher_that_left() {
    repo::require_python_modules(&["websockets.sync.client", "mcap_ros2.decoder", "rosbags"]);
    let (bridge_exe, plant_exe) = (bin_dir().join("foxglove_bridge"), bin_dir().join("plant"));
    assert!(
        bridge_exe.is_file() && plant_exe.is_file(),
        "{} or plant is missing: build the nodes first (tests/run.sh does)",
        bridge_exe.display()
    );
    let domain = FOXGLOVE.claim_fixed(92);
    let dir = scratch_dir!("foxglove-withdraw");
    let port = free_port();
    let mut bridge = NodeProcess::command(&bridge_exe)
        .args(["--port", &port.to_string()])
        .domain(&domain)
        .log_at(dir.join("foxglove_bridge.log"))
        .spawn();
    let mut plant = NodeProcess::command(&plant_exe)
        .arg("--stepped")
        .domain(&domain)
        .log_at(dir.join("plant.log"))
        .spawn();
    let client = Command::new(repo::python())
        .arg(repo::repo_path("tests/python/foxglove_client.py"))
        .args(["withdraw", "--url", &format!("ws://127.0.0.1:{port}")])
        .args(["--watch", &PLANT_TOPICS.join(",")])
        .args(["--kill", &plant.pid().to_string()])
        .args([
            "--samples",
            "1",
            "--withdraw-timeout",
            "20",
            "--timeout",
            "60",
        ])
        .output()
        .expect("run the Foxglove client");
    let within = Duration::from_secs(10);
    // The client stopped the plant; the bridge gets SIGINT here.
    let plant_status = plant.stop(None, within).and_then(|s| s.code());
    let bridge_status = bridge.stop(Some("INT"), within).and_then(|s| s.code());
    let client_out = String::from_utf8_lossy(&client.stdout);
    let context = format!(
        "client ({}):\n{client_out}\n{}\nplant ({plant_status:?}):\n{}\nbridge \
         ({bridge_status:?}):\n{}",
        client.status,
        String::from_utf8_lossy(&client.stderr),
        plant.log_text(),
        bridge.log_text()
    );
    assert!(client.status.success(), "the client failed\n{context}");
    let c: Value = serde_json::from_str(client_out.trim()).expect("the client prints JSON");

    // Negotiation.
    assert_eq!(c["subprotocol"], "foxglove.websocket.v1", "{c}");
    for refused in ["handshake_other_only", "handshake_none"] {
        assert_eq!(c[refused]["accepted"], false, "{refused}: {c}");
        assert_eq!(c[refused]["http_status"], 400, "{refused}: {c}");
    }
    assert_eq!(
        c["first_ops"],
        serde_json::json!(["serverInfo", "advertise"])
    );

    // Wall time: no `time` capability, no Time messages; the receive timestamps are this
    // host's clock.
    assert_eq!(
        c["server_info"]["capabilities"],
        serde_json::json!([]),
        "{c}"
    );
    assert_eq!(c["time_messages"], 0, "{c}");
    let offset = c["max_abs_clock_offset_s"].as_f64().expect("messages came");
    assert!(
        offset < 2.0,
        "receive timestamps {offset} s off the wall clock"
    );
    assert_eq!(c["short_binary_messages"], 0);

    // Messages of each topic came, decoded alike by both outside decoders.
    for topic in PLANT_TOPICS {
        let d = &c["decoded"][*topic];
        assert!(
            !d["messages"].as_array().unwrap().is_empty(),
            "{topic}: nothing received: {c}"
        );
        assert_eq!(d["decoders_agree"], true, "{topic}: {d}");
        assert_cdr_le(d, topic);
    }
    assert_eq!(
        c["decoded"]["/robot_description"]["messages"][0]["message"]["data"],
        pneumarm_description::URDF
    );

    // The plant went: all its channels withdrawn, the watched ones among them, with nothing
    // of them after; nothing is left advertised (the plant was the only publisher).
    assert_eq!(
        plant_status,
        Some(0),
        "the plant stops cleanly on SIGINT\n{context}"
    );
    for topic in PLANT_TOPICS {
        let after = c["withdrawn"][*topic]
            .as_f64()
            .unwrap_or_else(|| panic!("{topic} not unadvertised: {c}"));
        println!("{topic} unadvertised {after:.3} s after the plant's SIGINT");
        assert_eq!(c["received_after_unadvertise"][*topic], 0, "{topic}: {c}");
    }
    assert_eq!(c["still_advertised"], serde_json::json!([]), "{c}");
    assert!(
        !c["withdrawn_other"].as_array().unwrap().is_empty(),
        "the plant's other topics too: {c}"
    );
    let status = &c["status_for_withdrawn_channel"];
    assert_eq!(status.as_array().map(Vec::len), Some(1), "{c}");
    assert_eq!(status[0]["level"], 1, "a warning: {status}");
    assert_eq!(c["statuses_before"], serde_json::json!([]), "{c}");

    assert_eq!(
        bridge_status,
        Some(0),
        "the bridge stops cleanly on SIGINT\n{context}"
    );
    let log = bridge.log_text();
    assert!(
        log.contains("/joint_states: no publisher any more; withdrawn"),
        "{log}"
    );
}

/// Every message path of the shipped layout names a topic of the suite with its type's field
/// (and an index within a fixed array), or the output of one of the layout's own user
/// scripts, whose inputs are topics of the suite: a renamed topic or field shows up here, not
/// as an empty plot in Foxglove.
#[test]
fn the_foxglove_layout_refers_to_the_suites_topics_and_fields() {
    let text = std::fs::read_to_string(repo::repo_path("launch_scripts/foxglove_layout.json"))
        .expect("launch_scripts/foxglove_layout.json");
    let layout: Value = serde_json::from_str(&text).expect("the layout is JSON");
    let types: BTreeMap<&str, &str> = EXPECTED.iter().copied().collect();
    let field_type = |ty: &str, field: &str| -> Option<&'static str> {
        pneumarm_interfaces::type_info(ty)?
            .fields
            .iter()
            .find(|f| f.name == field)
            .map(|f| f.ros_type)
    };

    // The user scripts: their inputs are the suite's topics, their outputs what plots use.
    let mut outputs = BTreeSet::new();
    for (id, script) in layout["userNodes"].as_object().expect("userNodes") {
        let src = script["sourceCode"].as_str().unwrap();
        let quoted = |key: &str| -> Vec<String> {
            let line = src
                .lines()
                .find(|l| l.starts_with(&format!("export const {key} =")))
                .unwrap_or_else(|| panic!("{id}: no `export const {key}`"));
            line.split('"')
                .skip(1)
                .step_by(2)
                .map(String::from)
                .collect()
        };
        for input in quoted("inputs") {
            let ty = types
                .get(input.as_str())
                .unwrap_or_else(|| panic!("{id}: input {input} is not a topic of the suite"));
            // The fields the script reads off event.message.
            for part in src.split("event.message.").skip(1) {
                let field: String = part
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                assert!(
                    field_type(ty, &field).is_some(),
                    "{id}: {ty} has no field {field}"
                );
            }
            for part in src.split("const { ").skip(1) {
                let names = part.split(" }").next().unwrap();
                if part.contains("} = event.message") {
                    for field in names.split(',').map(str::trim) {
                        assert!(field_type(ty, field).is_some(), "{id}: {ty} has no {field}");
                    }
                }
            }
        }
        outputs.extend(quoted("output"));
    }
    assert!(outputs.contains("/studio_script/ball"));

    let mut plotted = 0;
    for (panel, config) in layout["configById"].as_object().unwrap() {
        if let Some(topics) = config["topics"].as_object() {
            for t in topics.keys() {
                assert!(
                    types.contains_key(t.as_str()) || outputs.contains(t),
                    "{panel}: {t} is neither a topic of the suite nor a script's output"
                );
            }
        }
        for p in config["paths"].as_array().into_iter().flatten() {
            let value = p["value"].as_str().unwrap();
            let (topic, rest) = value.split_once('.').expect("a path is /topic.field");
            plotted += 1;
            if outputs.contains(topic) {
                continue;
            }
            let ty = types
                .get(topic)
                .unwrap_or_else(|| panic!("{panel}: {topic} is not a topic of the suite"));
            let (field, index) = match rest.split_once('[') {
                Some((f, i)) => (f, Some(i.trim_end_matches(']').parse::<usize>().unwrap())),
                None => (rest, None),
            };
            let ros_type = field_type(ty, field)
                .unwrap_or_else(|| panic!("{panel}: {ty} has no field {field}"));
            if let (Some(i), Some(len)) = (
                index,
                ros_type
                    .strip_suffix(']')
                    .and_then(|t| t.rsplit_once('['))
                    .and_then(|(_, n)| n.parse::<usize>().ok()),
            ) {
                assert!(i < len, "{panel}: {value} beyond {ros_type}");
            }
        }
    }
    assert!(plotted >= 20, "{plotted} plotted paths");
}
