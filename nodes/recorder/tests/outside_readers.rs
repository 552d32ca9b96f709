//! A bag of every type the recorder records, read by outside readers: PyPI `mcap` with
//! `mcap-ros2-support` decodes every message from the MCAP file; `rosbags`' AnyReader opens
//! the bag directory, builds the types (the custom `pneumarm_msgs` ones included) from the
//! ros2msg schemas in the file, and decodes every message. Both must equal what was written.
//! Every topic's `type_description_hash` in metadata.yaml (and `topic_type_hash` of its
//! channel) must be rosbags' RIHS01 hash of its type, from its ROS2_JAZZY store for the standard
//! types and from the `.msg` files for `pneumarm_msgs`; AnyReader, which checks those hashes
//! against the types it builds from the file, must open the bag without a warning.
//! See tests/python/recorder_bags.py.

mod common;

use std::collections::BTreeMap;

use pneumarm_interfaces::geometry_msgs::{PoseStamped, WrenchStamped};
use pneumarm_interfaces::pneumarm_msgs::{
    AirSupply, ChamberPressures, ImpedanceReference, ImpedanceState, PressureCommand, SacState,
    TaskPhase,
};
use pneumarm_interfaces::rosgraph_msgs::Clock;
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::String as RosString;
use pneumarm_interfaces::tf2_msgs::TFMessage;
use pneumarm_interfaces::{RosMessage, Sample, SampleSource};
use pneumarm_recorder::{BagWriter, OfferedQos, WriterOptions};
use pneumarm_testkit::repo;
use serde_json::{json, Value};

const PER_TOPIC: u64 = 25;

/// Writes `PER_TOPIC` samples of `T` on `topic` and records them as expected JSON.
fn add<T: RosMessage + Sample>(
    bag: &mut BagWriter,
    expected: &mut BTreeMap<String, Value>,
    topic: &str,
    qos: OfferedQos,
    seed: u64,
) {
    let id = bag.add_topic_of::<T>(topic, &[qos]).unwrap();
    let mut msgs = Vec::new();
    for k in 0..PER_TOPIC {
        let msg = T::sample(&mut SampleSource::new(seed * 1000 + k));
        let log = 1_000_000_000 + k * 10_000_000 + seed;
        let publish = k * 10_000_000;
        bag.write(id, log, publish, &msg).unwrap();
        msgs.push(json!({
            "log_time": log,
            "publish_time": publish,
            "value": serde_json::to_value(&msg).unwrap(),
        }));
    }
    expected.insert(
        topic.to_string(),
        json!({"type": T::type_name(), "messages": msgs}),
    );
}

#[test]
fn mcap_and_rosbags_decode_every_message() {
    repo::require_python_modules(&[
        "mcap",
        "mcap_ros2.decoder",
        "rosbags.highlevel",
        "ruamel.yaml",
    ]);
    let scratch = common::scratch_dir("outside_readers");
    let dir = scratch.join("bag");
    let options = WriterOptions {
        chunk_size: 8192,
        ..WriterOptions::default()
    };
    let mut bag = BagWriter::create(&dir, options).unwrap();
    let mut exp = BTreeMap::new();
    let d = OfferedQos::ros_default();
    add::<Clock>(&mut bag, &mut exp, "/clock", OfferedQos::clock(), 1);
    add::<JointState>(&mut bag, &mut exp, "/joint_states", d, 2);
    add::<WrenchStamped>(&mut bag, &mut exp, "/left_arm/wrench", d, 3);
    add::<ChamberPressures>(&mut bag, &mut exp, "/chamber_pressures", d, 4);
    add::<PoseStamped>(&mut bag, &mut exp, "/ball/pose", d, 5);
    add::<TFMessage>(&mut bag, &mut exp, "/tf", d, 6);
    add::<RosString>(
        &mut bag,
        &mut exp,
        "/robot_description",
        OfferedQos::latched(),
        7,
    );
    add::<ImpedanceReference>(&mut bag, &mut exp, "/left_arm/impedance_reference", d, 8);
    add::<TaskPhase>(&mut bag, &mut exp, "/task_phase", d, 9);
    add::<ImpedanceState>(&mut bag, &mut exp, "/right_arm/impedance_state", d, 10);
    add::<PressureCommand>(&mut bag, &mut exp, "/right_arm/pressure_command", d, 11);
    add::<SacState>(&mut bag, &mut exp, "/left_arm/sac_state", d, 12);
    add::<AirSupply>(&mut bag, &mut exp, "/air_supply", d, 13);
    let summary = bag.finish().unwrap();
    let total = summary.message_count;
    assert_eq!(total, 13 * PER_TOPIC);
    println!("bag: {total} messages, {} bytes", summary.file_size);

    let expected = scratch.join("expected.json");
    std::fs::write(
        &expected,
        serde_json::to_string(&json!({ "topics": exp })).unwrap(),
    )
    .unwrap();
    let msgs_dir = repo::repo_root().join("msgs");
    let check = |what: &str| {
        let out = repo::run_python_script(
            "recorder_bags.py",
            &[
                "check".as_ref(),
                dir.as_os_str(),
                expected.as_os_str(),
                msgs_dir.as_os_str(),
            ],
        );
        let stdout = String::from_utf8_lossy(&out.stdout);
        println!("{what}:\n{stdout}");
        assert!(!stdout.contains("FAIL"), "{what}: {stdout}");
        assert!(
            stdout.contains(&format!("mcap: {total} messages decoded and equal")),
            "{what}: {stdout}"
        );
        assert!(
            stdout.contains(&format!("rosbags: {total} messages decoded and equal")),
            "{what}: {stdout}"
        );
        assert!(
            stdout.contains("type hashes: 13 topics equal rosbags RIHS01"),
            "{what}: {stdout}"
        );
    };
    check("as recorded");
    // `pneumarm bag reindex`: the metadata rebuilt from the MCAP file reads the same.
    std::fs::remove_file(dir.join("metadata.yaml")).unwrap();
    pneumarm_recorder::reindex(&dir).unwrap();
    check("metadata.yaml removed, then reindexed");
}
