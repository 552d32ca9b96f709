//! A writer killed with SIGKILL mid-run: its bag must read back up to its last chunk, with
//! nothing before that lost, with our reader and with PyPI mcap's streaming reader; rosbags
//! needs the footer and opens it after `recover`.
//!
//! The test binary is its own child: run with `--child DIR` it writes joint states into a bag
//! at DIR as a recorder would (64 KiB chunks, flushed every 0.5 s), printing the index of each
//! message once `write` returned. The parent kills it after a few thousand and counts the
//! lines it printed: the messages written before the kill. (A plain `main`, `harness =
//! false`, so that the child is no test of its own.)

mod common;

use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::time::{Duration, Instant};

use pneumarm_interfaces::rosgraph_msgs::Clock;
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::to_cdr;
use pneumarm_recorder::metadata::MetadataFile;
use pneumarm_recorder::{recover, Bag, BagWriter, OfferedQos, WriterOptions};
use pneumarm_testkit::{repo, NodeProcess};
use serde_json::Value;

/// Messages the parent waits for before it kills the child.
const KILL_AFTER: u64 = 6_000;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--child") {
        child(Path::new(&args[i + 1]));
        return;
    }
    // `cargo test -- --list` and filters: this file has one test.
    if args.iter().any(|a| a == "--list") {
        println!("killed_writer_leaves_a_readable_bag: test");
        return;
    }
    killed_writer_leaves_a_readable_bag();
    println!("test killed_writer_leaves_a_readable_bag ... ok");
}

/// Writes joint states (and a clock every tenth) until killed.
fn child(dir: &Path) {
    let mut bag = BagWriter::create(dir, WriterOptions::default()).unwrap();
    let js = bag
        .add_topic_of::<JointState>("/joint_states", &[OfferedQos::ros_default()])
        .unwrap();
    let clock = bag
        .add_topic_of::<Clock>("/clock", &[OfferedQos::clock()])
        .unwrap();
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    for k in 0.. {
        let msg = common::joint_state(k);
        let t = pneumarm_recorder::time_to_ns(&msg.header.stamp).unwrap();
        if k.is_multiple_of(10) {
            let c = Clock {
                clock: msg.header.stamp.clone(),
            };
            bag.write(clock, t, t, &c).unwrap();
        }
        bag.write(js, t, t, &msg).unwrap();
        writeln!(out, "{k}").unwrap();
        out.flush().unwrap();
        // About 5000 messages a second: a kill lands mid-chunk, between timed flushes.
        std::thread::sleep(Duration::from_micros(200));
    }
}

fn killed_writer_leaves_a_readable_bag() {
    repo::require_python_modules(&[
        "mcap.stream_reader",
        "mcap_ros2.decoder",
        "rosbags.highlevel",
    ]);
    let dir = common::scratch_dir("kill").join("killed");
    let mut child = NodeProcess::command(std::env::current_exe().unwrap())
        .arg("--child")
        .arg(&dir)
        .piped()
        .spawn();
    let mut lines = BufReader::new(child.take_stdout()).lines();
    let started = Instant::now();
    let mut printed = 0u64;
    while printed < KILL_AFTER {
        let line = lines
            .next()
            .expect("child output ended early")
            .expect("child output");
        assert_eq!(line.parse::<u64>().unwrap(), printed);
        printed += 1;
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "child too slow"
        );
    }
    child.kill(); // SIGKILL, then reaped
    let status = child.exited().expect("reaped");
    assert!(!status.success(), "{status}:\n{}", child.log_text());
    // The lines it printed before it died: each message was written before its line.
    for line in lines {
        let line = line.unwrap();
        assert_eq!(line.parse::<u64>().unwrap(), printed);
        printed += 1;
    }
    let written = printed; // joint states whose write() returned before the kill (±1 in flight)

    // Our reader: an incomplete file, every message of every complete chunk.
    let bag = Bag::open(&dir).unwrap();
    assert!(!bag.is_complete());
    println!("our reader stopped at: {}", bag.truncation().unwrap());
    let got = bag.decode::<JointState>("/joint_states").unwrap();
    let read = got.len() as u64;
    for (k, d) in got.iter().enumerate() {
        assert_eq!(d.message, common::joint_state(k as u64), "message {k}");
    }
    let clocks = bag.decode::<Clock>("/clock").unwrap();
    // A clock goes in before every tenth joint state; the chunk may end between the two.
    let want_clocks = read.div_ceil(10);
    assert!((want_clocks..=want_clocks + 1).contains(&(clocks.len() as u64)));
    for (i, c) in clocks.iter().enumerate() {
        assert_eq!(c.message.clock, common::step_time(10 * i as u64));
    }
    let record = 31 + to_cdr(&common::joint_state(0)).unwrap().len() as u64;
    // A chunk closes once it passes 64 KiB: it holds at most this many joint states.
    let per_chunk = 64 * 1024 / record + 2;
    let lost = written + 1 - read;
    let mcap = dir.join("killed_0.mcap");
    let size = std::fs::metadata(&mcap).unwrap().len();
    println!(
        "SIGKILL after {written} joint states written: {read} read back, {} lost \
         (a chunk holds up to {per_chunk}); file {size} bytes",
        written - read.min(written)
    );
    assert!(read <= written + 1);
    assert!(read > 0);
    assert!(
        lost <= per_chunk + 1,
        "lost {lost} > one chunk ({per_chunk})"
    );

    // metadata.yaml is there (rewritten after every chunk) and names the topics; it counts
    // what the file holds, or one chunk less if the kill fell between the two writes.
    let meta = MetadataFile::read(&dir.join("metadata.yaml")).unwrap();
    let m = &meta.rosbag2_bagfile_information;
    assert_eq!(m.relative_file_paths, vec!["killed_0.mcap".to_string()]);
    assert_eq!(m.topics_with_message_count.len(), 2);
    let in_file = bag.messages().len() as u64;
    assert!(m.message_count <= in_file);
    assert!(in_file - m.message_count <= per_chunk + per_chunk / 10 + 1);
    println!(
        "metadata.yaml at the kill: {} messages (the file holds {})",
        m.message_count,
        bag.messages().len()
    );

    // PyPI mcap's streaming reader gets the same messages, then hits the end.
    let out = repo::run_python_script("recorder_bags.py", &["stream".as_ref(), mcap.as_os_str()]);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    println!(
        "mcap stream reader: {} joint states, ended by {}",
        v["counts"]["/joint_states"], v["error"]
    );
    let indices: Vec<u64> = v["joint_indices"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap())
        .collect();
    assert_eq!(indices, (0..read).collect::<Vec<_>>());
    assert_eq!(v["counts"]["/clock"].as_u64().unwrap(), clocks.len() as u64);

    // rosbags needs the footer: it refuses the killed file...
    let out = repo::run_python_script("recorder_bags.py", &["rosbags".as_ref(), dir.as_os_str()]);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    println!("rosbags on the killed bag: {}", v["error"]);
    assert_eq!(v["opened"], Value::Bool(false));

    // ...and reads every message after recover.
    let r = recover(&dir).unwrap();
    assert!(r.rewritten);
    assert_eq!(r.message_count, bag.messages().len() as u64);
    let again = Bag::open(&dir).unwrap();
    assert!(again.is_complete());
    assert_eq!(again.messages(), bag.messages());
    // The type hashes survive the rewrite (rosbags, below, checks them against the types).
    assert_eq!(again.topics(), bag.topics());
    assert!(again
        .topics()
        .iter()
        .all(|t| t.type_hash.starts_with("RIHS01_")));
    let out = repo::run_python_script("recorder_bags.py", &["rosbags".as_ref(), dir.as_os_str()]);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["opened"], Value::Bool(true), "{v}");
    let indices: Vec<u64> = v["joint_indices"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap())
        .collect();
    assert_eq!(indices, (0..read).collect::<Vec<_>>());
    println!("rosbags after recover: {} joint states", indices.len());
}
