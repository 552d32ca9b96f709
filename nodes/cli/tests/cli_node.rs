//! The `pneumarm` tool against a live plant: the release `plant` binary started as a child
//! process (localhost only, a domain and namespace of this test's own, stopped by its PID),
//! and `pneumarm node list`, `topic list -t`, `topic echo`, `topic hz` and `topic pub` run
//! on it as a user runs them; `bag info` on a bag written here with the recorder library.
//! Exit statuses are checked too. Every wait is bounded.
//!
//! The plant must be built in release first (tests/run.sh does it):
//! `cargo build --release --bins -p pneumarm_ros`.

use std::path::PathBuf;
use std::time::{Duration, Instant};

mod common;
use common::{ok, pneumarm, pneumarm_with, state_dir};

use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::pneumarm_msgs::{AirSupply, ChamberPressures};
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::{Header, String as RosString};
use pneumarm_recorder::{BagWriter, OfferedQos, WriterOptions};
use pneumarm_testkit::domain::CLI_NODE;
use pneumarm_testkit::{release_bin, repo_root, Domain, NodeProcess};

/// The release plant in `namespace`, killed if the test ends before it stopped it.
fn start_plant(domain: &Domain, namespace: &str) -> NodeProcess {
    let ns = format!("__ns:={namespace}");
    let params = repo_root().join("params/plant.yaml");
    let ros = [
        "-r",
        &ns,
        "--params-file",
        params.to_str().unwrap(),
        // Set points stamped anywhere in the first 1000 s of simulated time are fresh, so
        // that one typed on the command line (stamp 0) is taken.
        "-p",
        "setpoint_timeout_s:=1000.0",
    ];
    // --duration: an orphan stops by itself.
    NodeProcess::start(release_bin("plant"), domain, &["--duration", "120"], &ros)
}

/// The messages of `topic echo` output: YAML documents each followed by `---`.
fn echoed<T: serde::de::DeserializeOwned>(stdout: &str) -> Vec<T> {
    stdout
        .split("---\n")
        .filter(|d| !d.trim().is_empty())
        .map(|d| serde_norway::from_str(d).unwrap_or_else(|e| panic!("not a message: {e}\n{d}")))
        .collect()
}

fn count(log: &str, what: &str) -> u64 {
    let line = log
        .lines()
        .find(|l| l.contains("stopping at t ="))
        .unwrap_or_else(|| panic!("no final report in the plant's log:\n{log}"));
    let rest = &line[line
        .find(what)
        .unwrap_or_else(|| panic!("no {what:?} in {line}"))
        + what.len()..];
    rest.trim_start()
        .split(|c: char| !c.is_ascii_digit())
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count after {what:?} in {line}"))
}

#[test]
fn the_tool_lists_echoes_measures_and_publishes_on_a_live_plant() {
    let claim = CLI_NODE.claim();
    let domain = claim.id();
    let ns = format!("/cli_test_{}", std::process::id());
    let mut plant = start_plant(&claim, &ns);
    let js_topic = format!("{ns}/joint_states");

    // echo first: it waits (up to its spin time) for the plant to be discovered.
    let started = Instant::now();
    let out = ok(
        domain,
        &["topic", "echo", &js_topic, "--once", "--spin-time", "20"],
    );
    let msgs: Vec<JointState> = echoed(&out);
    assert_eq!(msgs.len(), 1, "{out}");
    assert_eq!(msgs[0].name.len(), 14, "{out}");
    assert_eq!(msgs[0].position.len(), 14, "{out}");
    assert!(out.starts_with("header:\n  stamp:\n    sec: "), "{out}");
    assert!(out.contains("\nname:\n- left_shoulder_rot\n"), "{out}");
    eprintln!("first echo after {:.2} s", started.elapsed().as_secs_f64());

    // The same topic by its relative name in the plant's namespace (--ros-args), twice.
    let out = ok(
        domain,
        &[
            "topic",
            "echo",
            "joint_states",
            "-n",
            "2",
            "--ros-args",
            "-r",
            &format!("__ns:={ns}"),
        ],
    );
    let two: Vec<JointState> = echoed(&out);
    assert_eq!(two.len(), 2, "{out}");

    let nodes = ok(domain, &["node", "list", "--spin-time", "1.5"]);
    assert!(nodes.lines().any(|l| l == format!("{ns}/plant")), "{nodes}");
    assert!(
        !nodes.contains("_pneumarm_cli_"),
        "the tool's own node is hidden:\n{nodes}"
    );

    let topics = ok(domain, &["topic", "list", "-t", "--spin-time", "1.5"]);
    for line in [
        format!("{ns}/joint_states [sensor_msgs/msg/JointState]"),
        format!("{ns}/chamber_pressures [pneumarm_msgs/msg/ChamberPressures]"),
        format!("{ns}/air_supply [pneumarm_msgs/msg/AirSupply]"),
        format!("{ns}/pressure_setpoints [pneumarm_msgs/msg/ChamberPressures]"),
        format!("{ns}/robot_description [std_msgs/msg/String]"),
    ] {
        assert!(
            topics.lines().any(|l| l == line),
            "no {line:?} in\n{topics}"
        );
    }
    let names = ok(domain, &["topic", "list", "--spin-time", "1.0"]);
    assert!(names.lines().any(|l| l == js_topic), "{names}");
    let mut sorted: Vec<&str> = names.lines().collect();
    sorted.sort();
    assert_eq!(names.lines().collect::<Vec<_>>(), sorted);

    // The latched URDF, to a late subscriber: echo picks transient local from the publisher.
    let out = ok(
        domain,
        &[
            "topic",
            "echo",
            &format!("{ns}/robot_description"),
            "--once",
            "--timeout",
            "10",
        ],
    );
    let urdf: Vec<RosString> = echoed(&out);
    assert!(
        urdf[0].data.starts_with("<?xml") || urdf[0].data.contains("<robot"),
        "{out}"
    );
    assert!(
        urdf[0].data.ends_with("..."),
        "cut after 128 characters: {out}"
    );
    assert_eq!(urdf[0].data.chars().count(), 131, "{out}");

    // The plant publishes its state every 10 ms of wall time.
    let out = ok(domain, &["topic", "hz", &js_topic, "--duration", "3"]);
    let rate: f64 = out
        .lines()
        .filter_map(|l| l.strip_prefix("average rate: "))
        .next_back()
        .unwrap_or_else(|| panic!("no rate in\n{out}"))
        .parse()
        .unwrap();
    assert!((80.0..120.0).contains(&rate), "rate {rate} Hz:\n{out}");
    assert!(
        out.contains("\tmin: ") && out.contains(" window: "),
        "{out}"
    );

    // Set points from the command line: the measured pressures with one chamber raised by
    // 0.5 bar. The plant takes them and that chamber's pressure follows.
    let p_topic = format!("{ns}/chamber_pressures");
    let measured: Vec<ChamberPressures> =
        echoed(&ok(domain, &["topic", "echo", &p_topic, "--once"]));
    let measured = &measured[0];
    assert_eq!(measured.name.len(), 28);
    let k = 3;
    let target = measured.pressure_pa[k] + 0.5e5;
    let mut pressures = measured.pressure_pa.clone();
    pressures[k] = target;
    let setpoint = ChamberPressures {
        header: Header {
            stamp: Time { sec: 0, nanosec: 0 },
            frame_id: String::new(),
        },
        name: measured.name.clone(),
        pressure_pa: pressures,
    };
    // As a user types it: flow YAML with the fields (the stamp left at its default).
    let yaml = format!(
        "{{name: [{}], pressure_pa: [{}]}}",
        setpoint.name.join(", "),
        setpoint
            .pressure_pa
            .iter()
            .map(|p| p.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let out = ok(
        domain,
        &[
            "topic",
            "pub",
            &format!("{ns}/pressure_setpoints"),
            "pneumarm_msgs/msg/ChamberPressures",
            &yaml,
            "-t",
            "3",
            "-r",
            "10",
        ],
    );
    assert!(
        out.contains("publishing #3: pneumarm_msgs/msg/ChamberPressures"),
        "{out}"
    );
    std::thread::sleep(Duration::from_millis(500));
    let after: Vec<ChamberPressures> = echoed(&ok(domain, &["topic", "echo", &p_topic, "--once"]));
    let reached = after[0].pressure_pa[k];
    assert!(
        (reached - target).abs() < 0.1e5,
        "{}: {} Pa before, set point {target} Pa, {reached} Pa after",
        measured.name[k],
        measured.pressure_pa[k]
    );
    // Filling that chamber drew air from the supply.
    let air: Vec<AirSupply> = echoed(&ok(
        domain,
        &["topic", "echo", &format!("{ns}/air_supply"), "--once"],
    ));
    assert_eq!(air[0].supply_pressure_pa, 801_325.0, "{air:?}");
    assert!(air[0].consumed_normal_litres > 0.0, "{air:?}");

    // Failures: an unknown topic is a runtime failure (1), bad usage is 2.
    let r = pneumarm(
        domain,
        &[
            "topic",
            "echo",
            &format!("{ns}/nothing_here"),
            "--spin-time",
            "0.5",
        ],
    );
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains("nothing_here"), "{}", r.stderr);
    let r = pneumarm(domain, &["topic", "hz"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("missing TOPIC") && r.stderr.contains("usage: pneumarm topic hz"));
    let r = pneumarm(domain, &["topic", "pub", "/x", "nope_msgs/msg/Nope", "{}"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    let r = pneumarm(
        domain,
        &["topic", "pub", "/x", "std_msgs/msg/Bool", "{dat: true}"],
    );
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("no field `dat`"), "{}", r.stderr);

    let (status, log) = plant.terminate();
    assert!(status.success(), "plant exited with {status}:\n{log}");
    assert!(count(&log, "accepted") >= 1, "{log}");
    eprintln!("whole test {:.1} s", started.elapsed().as_secs_f64());
}

/// Whether `line` is a log line of the DDS layer (`[LEVEL] [time] [node] [rustdds::…]: …`).
fn dds_line(line: &str) -> bool {
    line.contains("] [rustdds") || line.contains("] [ros2_client")
}

/// The DDS layer's log messages stay off the terminal: a command that fails prints its one
/// line of error on stderr and nothing else, whether it failed before joining DDS (a
/// mistyped field of `topic pub`) or after (`topic echo` of a topic nobody publishes); the
/// DDS layer's lines are in the tool's log file. `--verbose` and `RUST_LOG` bring them back.
#[test]
fn the_dds_layers_messages_go_to_the_log_file_not_the_terminal() {
    let claim = CLI_NODE.claim();
    let domain = claim.id();
    let log_file = state_dir().join("pneumarm").join("cli.log");
    let lines = |s: &str| s.lines().map(String::from).collect::<Vec<_>>();

    let r = pneumarm(
        domain,
        &["topic", "pub", "/x", "std_msgs/msg/Bool", "{dat: true}"],
    );
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert_eq!(
        lines(&r.stderr),
        ["pneumarm: error: std_msgs/msg/Bool has no field `dat` (its fields: data)"],
        "one line of error, nothing else"
    );

    // Joins DDS, waits for a publisher, fails. RustDDS logs its shut-down at info: with
    // rustdds at info, that line is in the log file, not on the terminal.
    let echo = [
        "topic",
        "echo",
        "/pneumarm_nothing_here",
        "--spin-time",
        "0.3",
    ];
    let _ = std::fs::remove_file(&log_file);
    let mut args = echo.to_vec();
    args.extend(["--ros-args", "--log-level", "rustdds:=info"]);
    let r = pneumarm(domain, &args);
    assert_eq!(r.code, 1, "{}", r.stderr);
    let err = lines(&r.stderr);
    assert_eq!(
        err.len(),
        1,
        "one line of error, nothing else:\n{}",
        r.stderr
    );
    assert!(
        err[0].starts_with("pneumarm: error: /pneumarm_nothing_here: no publisher"),
        "{}",
        r.stderr
    );
    let logged = std::fs::read_to_string(&log_file)
        .unwrap_or_else(|e| panic!("{}: {e}", log_file.display()));
    assert!(
        logged.lines().any(|l| dds_line(l)
            && l.contains("[rustdds::dds::participant]: ===== RustDDS shutting down")),
        "the DDS layer's lines are not in the log file:\n{logged}"
    );

    // Without --log-level, at the DDS layer's usual level: still nothing of it here.
    let r = pneumarm(domain, &echo);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert_eq!(lines(&r.stderr).len(), 1, "{}", r.stderr);

    // --verbose: the DDS layer's lines on stderr too, the error still the last line.
    let mut args = vec!["--verbose"];
    args.extend(echo);
    args.extend(["--ros-args", "--log-level", "rustdds:=info"]);
    let r = pneumarm(domain, &args);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.lines().any(dds_line), "{}", r.stderr);
    assert!(
        r.stderr
            .lines()
            .last()
            .is_some_and(|l| l.starts_with("pneumarm: error: /pneumarm_nothing_here")),
        "{}",
        r.stderr
    );

    // RUST_LOG=TARGET=LEVEL: that target's lines on stderr, at that level.
    let r = pneumarm_with(domain, &echo, &[("RUST_LOG", "rustdds=info")]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    let dds: Vec<&str> = r.stderr.lines().filter(|l| dds_line(l)).collect();
    assert!(
        dds.iter().any(|l| l.contains("RustDDS shutting down")),
        "{}",
        r.stderr
    );
    assert!(dds.iter().all(|l| l.contains("] [rustdds")), "{}", r.stderr);
}

#[test]
fn bag_info_and_help_need_no_dds() {
    let dir =
        PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("cli_bag_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut bag = BagWriter::create(&dir, WriterOptions::default()).unwrap();
    let chatter = bag
        .add_topic_of::<RosString>("/chatter", &[OfferedQos::ros_default()])
        .unwrap();
    let joints = bag
        .add_topic_of::<JointState>("/joint_states", &[OfferedQos::ros_default()])
        .unwrap();
    let t0: u64 = 1_700_000_000_000_000_000;
    for i in 0..3u64 {
        let m = RosString {
            data: format!("hello {i}"),
        };
        bag.write(chatter, t0 + i * 500_000_000, t0, &m).unwrap();
    }
    for i in 0..2u64 {
        bag.write(
            joints,
            t0 + 250_000_000 + i * 1_000_000_000,
            t0,
            &JointState::default(),
        )
        .unwrap();
    }
    bag.finish().unwrap();

    let out = ok(0, &["bag", "info", dir.to_str().unwrap()]);
    let line = |key: &str| {
        out.lines()
            .find(|l| l.starts_with(key))
            .unwrap_or_else(|| panic!("no {key:?} in\n{out}"))
            .to_string()
    };
    assert_eq!(line("Messages:"), "Messages:          5");
    assert_eq!(line("Duration:"), "Duration:          1.250000000s");
    assert!(
        line("Start:").contains("Nov 14 2023 22:13:20.000000000"),
        "{out}"
    );
    assert!(line("Files:").ends_with(".mcap"), "{out}");
    assert!(out.contains("Topic: /chatter      | Type: std_msgs/msg/String | Count: 3 | Serialization Format: cdr"), "{out}");
    assert!(out.contains("Topic: /joint_states | Type: sensor_msgs/msg/JointState | Count: 2 | Serialization Format: cdr"), "{out}");

    let r = pneumarm(0, &["bag", "info", &dir.join("nope").to_string_lossy()]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains("nope"), "{}", r.stderr);

    // `bag reindex`, as `ros2 bag reindex`: metadata.yaml rebuilt from the .mcap file, and
    // `bag info` reads the same from it.
    let meta = dir.join("metadata.yaml");
    let recorded = std::fs::read_to_string(&meta).unwrap();
    std::fs::remove_file(&meta).unwrap();
    let re = ok(0, &["bag", "reindex", dir.to_str().unwrap()]);
    assert!(re.contains("5 messages on 2 topics in 1 file(s)"), "{re}");
    assert_eq!(std::fs::read_to_string(&meta).unwrap(), recorded);
    assert_eq!(ok(0, &["bag", "info", dir.to_str().unwrap()]), out);
    let r = pneumarm(0, &["bag", "reindex", &dir.join("nope").to_string_lossy()]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    std::fs::remove_dir_all(&dir).unwrap();

    let help = ok(0, &["--help"]);
    for cmd in [
        "node list",
        "topic list",
        "topic echo",
        "topic hz",
        "topic pub",
        "bag info",
        "param",
    ] {
        assert!(help.contains(cmd), "{cmd} not in\n{help}");
    }
    for sub in [
        &["node", "list", "--help"][..],
        &["topic", "echo", "-h"],
        &["topic", "hz", "--help"],
        &["topic", "pub", "--help"],
        &["topic", "list", "--help"],
        &["bag", "info", "--help"],
        &["param", "get", "--help"],
    ] {
        let text = ok(0, sub);
        assert!(text.starts_with("usage: pneumarm "), "{sub:?}: {text}");
    }
    let r = pneumarm(0, &[]);
    assert_eq!(r.code, 2);
}
