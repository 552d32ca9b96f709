//! The core: a bag of several of the suite's message types, written with `BagWriter` and read
//! back with `Bag`: every message, its times and order per topic, the metadata (type hashes
//! included) and the info; the messages of each chunk in log-time order.

mod common;

use pneumarm_interfaces::geometry_msgs::{PoseStamped, WrenchStamped};
use pneumarm_interfaces::pneumarm_msgs::{ChamberPressures, ImpedanceState, SacState, TaskPhase};
use pneumarm_interfaces::rosgraph_msgs::Clock;
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::String as RosString;
use pneumarm_interfaces::tf2_msgs::TFMessage;
use pneumarm_interfaces::{type_info, RosMessage, Sample, SampleSource};
use pneumarm_recorder::metadata::MetadataFile;
use pneumarm_recorder::{
    bag_info, offered_qos_profiles, recover, reindex, Bag, BagWriter, OfferedQos, TopicId,
    WriterOptions,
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
    assert_eq!(info.type_hash, T::TYPE_HASH);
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
        // The RIHS01 hash of the type, as Jazzy's recorder writes it, equal to the channel's.
        assert_eq!(
            t.topic_metadata.type_description_hash,
            type_info(&info.type_name).unwrap().type_hash,
            "{}",
            info.name
        );
        assert!(t
            .topic_metadata
            .type_description_hash
            .starts_with("RIHS01_"));
        assert_eq!(t.topic_metadata.type_description_hash, info.type_hash);
    }
    let yaml = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
    assert!(yaml.contains(
        "type_description_hash: RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
    ));
    check_chunks(&summary.mcap_path);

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

/// Every chunk's messages are in log-time order, though the test writes each step's messages
/// out of it (`/clock`, seed 2, before `/joint_states`, seed 1); every channel carries the
/// `offered_qos_profiles` and `topic_type_hash` metadata.
fn check_chunks(path: &std::path::Path) {
    let bytes = std::fs::read(path).unwrap();
    let mut chunks = 0;
    let mut messages = 0;
    let mut channels = 0;
    let mut check_channel = |ch: &mcap::records::Channel| {
        channels += 1;
        assert!(
            ch.metadata.contains_key("offered_qos_profiles"),
            "{}",
            ch.topic
        );
        let hash = &ch.metadata["topic_type_hash"];
        assert!(
            hash.starts_with("RIHS01_") && hash.len() == 7 + 64,
            "{hash}"
        );
    };
    for record in mcap::read::LinearReader::new(&bytes).unwrap() {
        match record.unwrap() {
            mcap::records::Record::Chunk { header, data } => {
                chunks += 1;
                let mut times = Vec::new();
                for inner in mcap::read::ChunkReader::new(header, &data).unwrap() {
                    match inner.unwrap() {
                        mcap::records::Record::Message { header, .. } => {
                            times.push(header.log_time)
                        }
                        mcap::records::Record::Channel(ch) => check_channel(&ch),
                        _ => {}
                    }
                }
                assert!(
                    times.windows(2).all(|w| w[0] <= w[1]),
                    "chunk {chunks}: log times out of order: {times:?}"
                );
                messages += times.len();
            }
            mcap::records::Record::Channel(ch) => check_channel(&ch),
            _ => {}
        }
    }
    assert!(chunks > 10, "{chunks} chunks");
    assert_eq!(messages as u64, 9 * PER_TOPIC + 1);
    assert!(channels >= 11, "{channels} channel records");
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

#[test]
fn chunks_sorted_by_log_time_and_kept_by_recover() {
    let dir = common::scratch_dir("bag_order").join("order");
    let mut bag = BagWriter::create(&dir, WriterOptions::default()).unwrap();
    let a = bag
        .add_topic_of::<JointState>("/joint_states", &[OfferedQos::ros_default()])
        .unwrap();
    let b = bag
        .add_topic_of::<Clock>("/clock", &[OfferedQos::clock()])
        .unwrap();
    let clock = |ns: u64| Clock {
        clock: pneumarm_interfaces::builtin_interfaces::Time {
            sec: 0,
            nanosec: ns as u32,
        },
    };
    // One chunk written out of log-time order; the next one reaches back before its end.
    bag.write(a, 200, 200, &common::joint_state(0)).unwrap();
    bag.write(b, 100, 100, &clock(100)).unwrap();
    bag.write(a, 300, 300, &common::joint_state(1)).unwrap();
    bag.write(b, 300, 300, &clock(300)).unwrap();
    bag.flush().unwrap();
    bag.write(b, 250, 250, &clock(250)).unwrap();
    bag.write(a, 400, 400, &common::joint_state(2)).unwrap();
    bag.flush().unwrap();
    // A killed writer: the chunks are in the file, the summary and footer are not.
    std::mem::forget(bag);

    let killed = Bag::open(&dir).unwrap();
    assert!(!killed.is_complete());
    let order = |bag: &Bag| -> Vec<(String, u64)> {
        bag.messages()
            .iter()
            .map(|m| (bag.topics()[m.topic].name.clone(), m.log_time_ns))
            .collect()
    };
    let want: Vec<(String, u64)> = [
        ("/clock", 100),
        ("/joint_states", 200),
        // Equal log times keep the order written.
        ("/joint_states", 300),
        ("/clock", 300),
        ("/clock", 250),
        ("/joint_states", 400),
    ]
    .iter()
    .map(|(t, ns)| (t.to_string(), *ns))
    .collect();
    assert_eq!(order(&killed), want);

    let r = recover(&dir).unwrap();
    assert!(r.rewritten);
    let again = Bag::open(&dir).unwrap();
    assert!(again.is_complete());
    assert_eq!(order(&again), want);
    assert_eq!(again.messages(), killed.messages());
    assert_eq!(again.topics(), killed.topics());
    assert_eq!(again.topic("/clock").unwrap().type_hash, Clock::TYPE_HASH);
    let meta = MetadataFile::read(&dir.join("metadata.yaml")).unwrap();
    for t in &meta.rosbag2_bagfile_information.topics_with_message_count {
        let want = type_info(&t.topic_metadata.type_name).unwrap().type_hash;
        assert_eq!(t.topic_metadata.type_description_hash, want);
    }
}

/// `reindex` rebuilds a lost metadata.yaml from the MCAP file: the same as the recorder wrote
/// (topics with type, QoS, hash and count, the file, the start and the duration); a bag
/// directory without MCAP files is an error.
#[test]
fn reindex_rebuilds_the_metadata_the_writer_wrote() {
    let dir = common::scratch_dir("bag_reindex").join("bag");
    let options = WriterOptions {
        chunk_size: 4096,
        ..WriterOptions::default()
    };
    let mut bag = BagWriter::create(&dir, options).unwrap();
    let js = bag
        .add_topic_of::<JointState>("/joint_states", &[OfferedQos::ros_default()])
        .unwrap();
    let clock = bag
        .add_topic_of::<Clock>("/clock", &[OfferedQos::clock()])
        .unwrap();
    for k in 0..300u64 {
        let t = 1_000_000_000 + k * 10_000_000;
        bag.write(js, t, t, &common::joint_state(k)).unwrap();
        if k % 3 == 0 {
            let c = Clock {
                clock: pneumarm_interfaces::builtin_interfaces::Time {
                    sec: (t / 1_000_000_000) as i32,
                    nanosec: (t % 1_000_000_000) as u32,
                },
            };
            bag.write(clock, t, t, &c).unwrap();
        }
    }
    drop(bag);
    let meta = dir.join("metadata.yaml");
    let written = MetadataFile::read(&meta).unwrap();
    std::fs::remove_file(&meta).unwrap();
    let rebuilt = reindex(&dir).unwrap();
    assert_eq!(rebuilt, written);
    assert_eq!(MetadataFile::read(&meta).unwrap(), written);
    let b = &rebuilt.rosbag2_bagfile_information;
    assert_eq!(b.message_count, 400);
    let hash = &b.topics_with_message_count[0]
        .topic_metadata
        .type_description_hash;
    assert!(hash.starts_with("RIHS01_"), "{hash}");
    // Nothing to index.
    let empty = common::scratch_dir("bag_reindex_empty").join("bag");
    std::fs::create_dir_all(&empty).unwrap();
    assert!(reindex(&empty).is_err());
}
