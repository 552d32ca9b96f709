//! The core: a bag of several of the suite's message types, written with `BagWriter` and read
//! back with `Bag`: every message, its times and order per topic, the metadata and the info.

mod common;

use pneumarm_interfaces::geometry_msgs::{PoseStamped, WrenchStamped};
use pneumarm_interfaces::pneumarm_msgs::{ChamberPressures, ImpedanceState, SacState, TaskPhase};
use pneumarm_interfaces::rosgraph_msgs::Clock;
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::String as RosString;
use pneumarm_interfaces::tf2_msgs::TFMessage;
use pneumarm_interfaces::{RosMessage, Sample, SampleSource};
use pneumarm_recorder::metadata::MetadataFile;
use pneumarm_recorder::{
    bag_info, offered_qos_profiles, recover, Bag, BagWriter, OfferedQos, TopicId, WriterOptions,
};

/// Messages per topic: enough for several chunks of 4 KiB.
const PER_TOPIC: u64 = 150;

struct Written<T> {
    topic: &'static str,
    id: TopicId,
    msgs: Vec<(u64, u64, T)>,
}

fn samples<T: RosMessage + Sample>(
    bag: &mut BagWriter,
    topic: &'static str,
    qos: OfferedQos,
    seed: u64,
) -> Written<T> {
    let id = bag.add_topic_of::<T>(topic, &[qos]).unwrap();
    let msgs = (0..PER_TOPIC)
        .map(|k| {
            let msg = T::sample(&mut SampleSource::new(seed * 10_000 + k));
            // Log times interleave the topics; publish times differ from them.
            (k * 10_000_000 + seed, k * 10_000_000, msg)
        })
        .collect();
    Written { topic, id, msgs }
}

fn write_all<T: RosMessage>(bag: &mut BagWriter, w: &Written<T>, k: usize) {
    let (log, publish, msg) = &w.msgs[k];
    bag.write(w.id, *log, *publish, msg).unwrap();
}

fn check<T: RosMessage>(bag: &Bag, w: &Written<T>) {
    let got = bag.decode::<T>(w.topic).unwrap();
    assert_eq!(got.len(), w.msgs.len(), "{}", w.topic);
    for (i, (d, (log, publish, msg))) in got.iter().zip(&w.msgs).enumerate() {
        assert_eq!(&d.message, msg, "{} message {i}", w.topic);
        assert_eq!(d.log_time_ns, *log, "{} message {i}", w.topic);
        assert_eq!(d.publish_time_ns, *publish, "{} message {i}", w.topic);
        assert_eq!(d.sequence as usize, i + 1, "{} message {i}", w.topic);
    }
    let info = bag.topic(w.topic).unwrap();
    assert_eq!(info.type_name, T::type_name());
    assert_eq!(info.schema, T::SCHEMA);
    assert_eq!(info.message_encoding, "cdr");
    assert_eq!(info.message_count, w.msgs.len() as u64);
}

#[test]
fn writes_and_reads_back_every_message() {
    let dir = common::scratch_dir("bag_roundtrip").join("run");
    let options = WriterOptions {
        chunk_size: 4096,
        ..WriterOptions::default()
    };
    let mut bag = BagWriter::create(&dir, options).unwrap();
    // metadata.yaml exists from the start.
    let first = MetadataFile::read(&dir.join("metadata.yaml")).unwrap();
    assert_eq!(first.rosbag2_bagfile_information.message_count, 0);

    let js = samples::<JointState>(&mut bag, "/joint_states", OfferedQos::ros_default(), 1);
    let clock = samples::<Clock>(&mut bag, "/clock", OfferedQos::clock(), 2);
    let wrench =
        samples::<WrenchStamped>(&mut bag, "/left_arm/wrench", OfferedQos::ros_default(), 3);
    let pose = samples::<PoseStamped>(&mut bag, "/ball/pose", OfferedQos::ros_default(), 4);
    let tf = samples::<TFMessage>(&mut bag, "/tf", OfferedQos::ros_default(), 5);
    let cp =
        samples::<ChamberPressures>(&mut bag, "/chamber_pressures", OfferedQos::ros_default(), 6);
    let imp = samples::<ImpedanceState>(
        &mut bag,
        "/left_arm/impedance_state",
        OfferedQos::ros_default(),
        7,
    );
    let sac = samples::<SacState>(
        &mut bag,
        "/right_arm/sac_state",
        OfferedQos::ros_default(),
        8,
    );
    let phase = samples::<TaskPhase>(&mut bag, "/task_phase", OfferedQos::ros_default(), 9);
    let mut desc = samples::<RosString>(&mut bag, "/robot_description", OfferedQos::latched(), 10);
    desc.msgs.truncate(1);
    // A topic that gets nothing.
    bag.add_topic_of::<TaskPhase>("/silent", &[OfferedQos::ros_default()])
        .unwrap();

    // Adding the same topic again gives the same id; another type under its name is refused.
    assert_eq!(
        bag.add_topic_of::<JointState>("/joint_states", &[OfferedQos::ros_default()])
            .unwrap(),
        js.id
    );
    assert!(bag
        .add_topic_of::<Clock>("/joint_states", &[OfferedQos::ros_default()])
        .is_err());
    // Writing a message of the wrong type is refused and writes nothing.
    assert!(bag.write(js.id, 0, 0, &Clock::default()).is_err());

    write_all(&mut bag, &desc, 0);
    for k in 0..PER_TOPIC as usize {
        write_all(&mut bag, &clock, k);
        write_all(&mut bag, &js, k);
        write_all(&mut bag, &wrench, k);
        write_all(&mut bag, &pose, k);
        write_all(&mut bag, &tf, k);
        write_all(&mut bag, &cp, k);
        write_all(&mut bag, &imp, k);
        write_all(&mut bag, &sac, k);
        write_all(&mut bag, &phase, k);
        if k == 40 {
            bag.flush().unwrap();
        }
    }
    let total = 9 * PER_TOPIC + 1;
    assert_eq!(bag.message_count(), total);
    let summary = bag.finish().unwrap();
    assert_eq!(summary.message_count, total);
    assert_eq!(summary.topics.len(), 11);
    println!(
        "wrote {} messages on {} topics: {} bytes",
        summary.message_count,
        summary.topics.len(),
        summary.file_size
    );

    let bag = Bag::open(&dir).unwrap();
    assert!(bag.is_complete(), "{:?}", bag.truncation());
    assert_eq!(bag.messages().len() as u64, total);
    check(&bag, &js);
    check(&bag, &clock);
    check(&bag, &wrench);
    check(&bag, &pose);
    check(&bag, &tf);
    check(&bag, &cp);
    check(&bag, &imp);
    check(&bag, &sac);
    check(&bag, &phase);
    check(&bag, &desc);
    assert_eq!(bag.topic("/silent").unwrap().message_count, 0);
    assert!(bag.decode::<TaskPhase>("/silent").unwrap().is_empty());
    // Decoding as the wrong type is an error, not garbage.
    assert!(bag.decode::<Clock>("/joint_states").is_err());
    // The channel carries the same QoS string as metadata.yaml.
    assert_eq!(
        bag.topic("/clock").unwrap().offered_qos_profiles,
        offered_qos_profiles(&[OfferedQos::clock()])
    );

    // metadata.yaml, version 8, agrees with the file.
    let meta = MetadataFile::read(&dir.join("metadata.yaml")).unwrap();
    let m = &meta.rosbag2_bagfile_information;
    assert_eq!(m.version, 8);
    assert_eq!(m.storage_identifier, "mcap");
    assert_eq!(m.message_count, total);
    assert_eq!(m.relative_file_paths, vec!["run_0.mcap".to_string()]);
    assert_eq!(m.compression_format, "");
    assert_eq!(m.compression_mode, "");
    let (start, end) = summary.time_range.unwrap();
    assert_eq!(start, 1);
    assert_eq!(end, (PER_TOPIC - 1) * 10_000_000 + 9);
    assert_eq!(m.starting_time.nanoseconds_since_epoch, start);
    assert_eq!(m.duration.nanoseconds, end - start);
    assert_eq!(m.files.len(), 1);
    assert_eq!(m.files[0].message_count, total);
    for t in &m.topics_with_message_count {
        let info = bag.topic(&t.topic_metadata.name).unwrap();
        assert_eq!(t.message_count, info.message_count, "{}", info.name);
        assert_eq!(t.topic_metadata.type_name, info.type_name);
        assert_eq!(t.topic_metadata.serialization_format, "cdr");
        assert_eq!(
            t.topic_metadata.offered_qos_profiles, info.offered_qos_profiles,
            "{}",
            info.name
        );
    }

    // The info, as `ros2 bag info` prints it.
    let info = bag_info(&dir).unwrap();
    assert_eq!(info.message_count, total);
    assert_eq!(info.duration_ns, end - start);
    assert_eq!(info.chunk_compression, "zstd");
    let text = info.to_string();
    println!("{text}");
    assert!(text.contains("Files:             run_0.mcap"));
    assert!(text.contains("Storage id:        mcap"));
    assert!(text.contains(&format!("Messages:          {total}")));
    assert!(text.lines().any(|l| l.contains("Topic: /joint_states ")
        && l.contains("| Type: sensor_msgs/msg/JointState | Count: 150 |")));
    assert!(text.contains("Duration:          1.490000008s"));

    // The bare .mcap opens too, and a complete bag is left alone by recover.
    let bare = Bag::open(&summary.mcap_path).unwrap();
    assert_eq!(bare.messages(), bag.messages());
    let r = recover(&dir).unwrap();
    assert!(!r.rewritten);
    assert_eq!(r.message_count, total);

    // An existing bag is never overwritten.
    assert!(BagWriter::create(&dir, WriterOptions::default()).is_err());
}

#[test]
fn uncompressed_bags_read_back_too() {
    let dir = common::scratch_dir("bag_plain").join("plain");
    let options = WriterOptions {
        compress: false,
        ..WriterOptions::default()
    };
    let mut bag = BagWriter::create(&dir, options).unwrap();
    let id = bag
        .add_topic_of::<JointState>("/joint_states", &[OfferedQos::ros_default()])
        .unwrap();
    for k in 0..100 {
        bag.write(id, k, k, &common::joint_state(k)).unwrap();
    }
    drop(bag); // finishes the file
    let bag = Bag::open(&dir).unwrap();
    assert!(bag.is_complete());
    let got = bag.decode::<JointState>("/joint_states").unwrap();
    assert_eq!(got.len(), 100);
    assert!(got
        .iter()
        .enumerate()
        .all(|(k, d)| d.message == common::joint_state(k as u64)));
    assert_eq!(bag.info().chunk_compression, "none");
}
