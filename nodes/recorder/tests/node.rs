//! The `recorder` node against a publisher in this process: N messages on each of two
//! topics, then SIGINT; the bag must hold all of them, in order, with their content, and the
//! report must say nothing was lost. And under `use_sim_time`, the log times are the
//! simulated stamps. DDS stays on localhost (ROS_AUTOMATIC_DISCOVERY_RANGE), on domains of
//! the tests' own so that other tests do not mix in.

mod common;

use std::path::Path;
use std::time::{Duration, Instant};

use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::pneumarm_msgs::PressureCommand;
use pneumarm_interfaces::rosgraph_msgs::Clock;
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::{Header, String as RosString};
use pneumarm_node::{qos, DdsConfig, Node, RosArgs};
use pneumarm_recorder::metadata::MetadataFile;
use pneumarm_recorder::Bag;
use pneumarm_testkit::domain::RECORDER_NODE;
use pneumarm_testkit::{Domain, NodeProcess};
use serde_json::Value;

/// Messages per topic.
const N: u64 = 300;

/// Frame id of the messages sent before the recorder is known to have matched.
const WARMUP: &str = "warmup";

/// Starts the recorder on `domain` with `args` (after `--output DIR`).
fn start_recorder(dir: &Path, domain: &Domain, args: &[&str]) -> NodeProcess {
    NodeProcess::command(env!("CARGO_BIN_EXE_recorder"))
        .domain(domain)
        .arg("--output")
        .arg(dir)
        .args(args)
        .spawn()
}

/// SIGINT, then its log; panics unless it exits with success.
fn stop_recorder(recorder: &mut NodeProcess) -> String {
    let (status, stderr) = recorder.interrupt();
    assert!(status.success(), "recorder exit {status}:\n{stderr}");
    stderr
}

fn publisher_node(domain: u16) -> Node {
    Node::builder("recorder_test_publisher")
        .args(RosArgs::parse(Vec::<String>::new()).unwrap())
        .dds(DdsConfig::localhost(domain))
        .build()
        .unwrap()
}

/// The count of `topic` in the bag's metadata.yaml (rewritten after every chunk).
fn count_in_metadata(dir: &Path, topic: &str) -> u64 {
    MetadataFile::read(&dir.join("metadata.yaml"))
        .ok()
        .and_then(|m| {
            m.rosbag2_bagfile_information
                .topics_with_message_count
                .iter()
                .find(|t| t.topic_metadata.name == topic)
                .map(|t| t.message_count)
        })
        .unwrap_or(0)
}

fn warmup_command() -> PressureCommand {
    PressureCommand {
        header: Header {
            stamp: Time::default(),
            frame_id: WARMUP.to_string(),
        },
        ..PressureCommand::default()
    }
}

fn pressure_command(k: u64) -> PressureCommand {
    PressureCommand {
        header: Header {
            stamp: common::step_time(k),
            frame_id: "base_link".to_string(),
        },
        cylinder: (1..=7).map(|c| format!("left_c{c}")).collect(),
        delta_p_pa: (0..7).map(|c| k as f64 * 100.0 + c as f64).collect(),
    }
}

#[test]
fn records_every_message_of_two_topics() {
    let scratch = common::scratch_dir("recorder_node");
    let dir = scratch.join("bag");
    let domain = RECORDER_NODE.claim();
    let mut recorder = start_recorder(
        &dir,
        &domain,
        &[
            "--topics",
            "/joint_states,/left_arm/pressure_command",
            "--ros-args",
            "-p",
            "flush_period_s:=0.1",
        ],
    );
    let node = publisher_node(domain.id());
    let js = node
        .publisher::<JointState>("/joint_states", qos::ros_default())
        .unwrap();
    let pc = node
        .publisher::<PressureCommand>("/left_arm/pressure_command", qos::ros_default())
        .unwrap();

    // Until the recorder has recorded something on both topics, it may not have matched:
    // send warm-up messages (told apart by their frame id) and watch its metadata.yaml.
    let start = Instant::now();
    let mut warm = 0u64;
    while count_in_metadata(&dir, "/joint_states") == 0
        || count_in_metadata(&dir, "/left_arm/pressure_command") == 0
    {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "the recorder recorded nothing within 30 s"
        );
        let mut m = common::joint_state(0);
        m.header.frame_id = WARMUP.to_string();
        js.publish(m).unwrap();
        pc.publish(warmup_command()).unwrap();
        warm += 1;
        std::thread::sleep(Duration::from_millis(50));
    }
    println!(
        "recorder matched after {warm} warm-up rounds ({:?})",
        start.elapsed()
    );

    for k in 0..N {
        js.publish(common::joint_state(k)).unwrap();
        pc.publish(pressure_command(k)).unwrap();
        // Paced so that the reliable send window never fills.
        std::thread::sleep(Duration::from_millis(2));
    }
    assert_eq!(js.failures() + pc.failures(), 0);
    // Until the recorder has it all (its metadata.yaml counts every flushed message).
    let wait = Instant::now();
    while count_in_metadata(&dir, "/joint_states") < N + 1
        || count_in_metadata(&dir, "/left_arm/pressure_command") < N + 1
    {
        if wait.elapsed() > Duration::from_secs(20) {
            break; // the checks below say what is missing
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let stderr = stop_recorder(&mut recorder);
    println!("recorder log:\n{stderr}");
    drop(pc);
    drop(js);
    drop(node);

    let bag = Bag::open(&dir).unwrap();
    assert!(bag.is_complete(), "{:?}", bag.truncation());
    println!("{}", bag.info());
    // Every recorded topic carries its type's RIHS01 hash, in the channel and metadata.yaml.
    let meta = bag.metadata().unwrap();
    for t in &meta.rosbag2_bagfile_information.topics_with_message_count {
        let m = &t.topic_metadata;
        let want = pneumarm_interfaces::type_info(&m.type_name)
            .unwrap()
            .type_hash;
        assert_eq!(m.type_description_hash, want, "{}", m.name);
        assert_eq!(bag.topic(&m.name).unwrap().type_hash, want, "{}", m.name);
    }
    let states: Vec<_> = bag
        .decode::<JointState>("/joint_states")
        .unwrap()
        .into_iter()
        .filter(|d| d.message.header.frame_id != WARMUP)
        .collect();
    assert_eq!(states.len() as u64, N, "joint states recorded");
    for (k, d) in states.iter().enumerate() {
        let want = common::joint_state(k as u64);
        assert_eq!(d.message, want, "joint state {k}");
        // Wall time: the publish time is the header stamp, the log time the receive time.
        assert_eq!(d.publish_time_ns, 10_000_000 * (k as u64 + 1));
        assert!(d.log_time_ns > 1_600_000_000_000_000_000);
    }
    let commands: Vec<_> = bag
        .decode::<PressureCommand>("/left_arm/pressure_command")
        .unwrap()
        .into_iter()
        .filter(|d| d.message.header.frame_id != WARMUP)
        .collect();
    assert_eq!(commands.len() as u64, N, "pressure commands recorded");
    for (k, d) in commands.iter().enumerate() {
        assert_eq!(
            d.message,
            pressure_command(k as u64),
            "pressure command {k}"
        );
    }

    // The report: nothing lost, counts as in the bag.
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("recorder_report.json")).unwrap())
            .unwrap();
    println!("{}", serde_json::to_string_pretty(&report).unwrap());
    assert_eq!(report["known_lost"], 0);
    assert_eq!(
        report["messages"].as_u64().unwrap(),
        bag.messages().len() as u64
    );
    for t in report["topics"].as_array().unwrap() {
        assert_eq!(t["lost_in_gaps"], 0, "{t}");
        assert_eq!(t["undecodable"], 0, "{t}");
        assert_eq!(t["publishers_seen"], 1, "{t}");
    }
    assert!(stderr.contains("none known lost"), "{stderr}");
}

#[test]
fn sim_time_log_times_are_the_stamps() {
    let scratch = common::scratch_dir("recorder_sim");
    let dir = scratch.join("bag");
    let domain = RECORDER_NODE.claim();
    let mut recorder = start_recorder(
        &dir,
        &domain,
        &[
            "--topics",
            "/clock,/joint_states,/robot_description",
            "--ros-args",
            "-p",
            "use_sim_time:=true",
            "-p",
            "flush_period_s:=0.1",
        ],
    );
    let node = publisher_node(domain.id());
    let clock = node.publisher::<Clock>("/clock", qos::clock()).unwrap();
    let js = node
        .publisher::<JointState>("/joint_states", qos::ros_default())
        .unwrap();
    let desc = node
        .publisher::<RosString>("/robot_description", qos::transient_local_latched())
        .unwrap();
    let start = Instant::now();
    while count_in_metadata(&dir, "/joint_states") == 0 {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "nothing recorded in 30 s"
        );
        let mut m = common::joint_state(0);
        m.header.frame_id = WARMUP.to_string();
        js.publish(m).unwrap();
        std::thread::sleep(Duration::from_millis(50));
    }
    // As the plant does in lock-step: /clock = t_k, then the state stamped t_k.
    for k in 0..N {
        clock
            .publish(Clock {
                clock: common::step_time(k),
            })
            .unwrap();
        js.publish(common::joint_state(k)).unwrap();
        if k == N / 2 {
            desc.publish(RosString {
                data: "<robot/>".to_string(),
            })
            .unwrap();
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let wait = Instant::now();
    while count_in_metadata(&dir, "/joint_states") < N + 1
        || count_in_metadata(&dir, "/robot_description") < 1
    {
        if wait.elapsed() > Duration::from_secs(20) {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let stderr = stop_recorder(&mut recorder);
    drop((clock, js, desc));
    drop(node);

    let bag = Bag::open(&dir).unwrap();
    assert!(bag.is_complete(), "{:?}\n{stderr}", bag.truncation());
    println!("{}", bag.info());
    let states: Vec<_> = bag
        .decode::<JointState>("/joint_states")
        .unwrap()
        .into_iter()
        .filter(|d| d.message.header.frame_id != WARMUP)
        .collect();
    assert_eq!(states.len() as u64, N, "{stderr}");
    for (k, d) in states.iter().enumerate() {
        assert_eq!(d.message, common::joint_state(k as u64));
        // Simulated time: log and publish time are the stamp, whatever the wall clock did.
        let t = 10_000_000 * (k as u64 + 1);
        assert_eq!(
            (d.log_time_ns, d.publish_time_ns),
            (t, t),
            "joint state {k}"
        );
    }
    // /clock is best effort: what arrived is logged at its own time, in order.
    let clocks = bag.decode::<Clock>("/clock").unwrap();
    assert!(!clocks.is_empty());
    for d in &clocks {
        let t = pneumarm_recorder::time_to_ns(&d.message.clock).unwrap();
        assert_eq!((d.log_time_ns, d.publish_time_ns), (t, t));
    }
    assert!(clocks
        .windows(2)
        .all(|w| w[0].log_time_ns < w[1].log_time_ns));
    // The unstamped description is logged at the newest /clock it had seen: a step of the run.
    let desc = bag.decode::<RosString>("/robot_description").unwrap();
    assert_eq!(desc.len(), 1, "{stderr}");
    assert_eq!(desc[0].message.data, "<robot/>");
    let t = desc[0].log_time_ns;
    assert!(
        t > 0 && t <= 10_000_000 * N && t.is_multiple_of(10_000_000),
        "{t}"
    );
    println!(
        "sim time: {} joint states at their stamps, {} of {N} clocks (best effort), \
         description at {t} ns",
        states.len(),
        clocks.len()
    );
}
