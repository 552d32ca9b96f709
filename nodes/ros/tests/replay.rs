//! Replay: a recorded lock-step run's inputs, fed through a node's loop outside any
//! process (the library's loop, the same code the node binary runs between its DDS endpoints),
//! give the run's recorded outputs bit for bit: the same messages, in the same order, with the
//! same CDR bytes.
//!
//! The run is recorded once per test binary: `pneumarm_launch` in lock-step for a few seconds
//! of simulated time, every node a process over DDS (localhost only), on a claimed domain.
//! Needs the release binaries (tests/run.sh builds them: `cargo build --release --locked
//! --bins -p pneumarm_ros -p pneumarm_recorder -p pneumarm_report -p pneumarm_launch`).

use std::sync::OnceLock;
use std::time::Duration;

use pneumarm_interfaces::{to_cdr, RosMessage};
use pneumarm_node::{NodeIdentity, Parameters, RosArgs};
use pneumarm_recorder::Bag;
use pneumarm_testkit::domain::REPLAY;
use pneumarm_testkit::{repo, scratch_dir, NodeProcess};

/// Simulated seconds recorded: the grasp and the start of the lift.
const RECORDED_S: &str = "12";

/// The bag of one lock-step run, recorded on first use.
fn recorded() -> &'static Bag {
    static BAG: OnceLock<Bag> = OnceLock::new();
    BAG.get_or_init(|| {
        let domain = REPLAY.claim();
        let scratch = scratch_dir!("replay");
        let dir = scratch.join("run");
        let mut launcher = NodeProcess::command(repo::release_bin("pneumarm_launch"))
            .arg("--run-dir")
            .arg(&dir)
            .args(["--domain", &domain.to_string()])
            .args(["--duration", RECORDED_S, "--no-report"])
            .current_dir(repo::repo_root())
            .log_at(scratch.join("launch.txt"))
            .stdout_at(scratch.join("stdout.txt"))
            .spawn();
        let (status, log) = launcher.wait_exit(Duration::from_secs(300));
        assert!(status.success(), "the recorded run failed: {status}\n{log}");
        let bag = Bag::open(dir.join("bag")).expect("the run's bag");
        assert!(bag.is_complete(), "{:?}", bag.truncation());
        bag
    })
}

/// The parameters of node `name` in `ns` as the launcher starts it (its built-in file,
/// `use_sim_time`, then `extra`).
fn parameters(name: &str, ns: &str, defaults: &str, extra: &[&str]) -> Parameters {
    let mut args = vec!["--ros-args", "-p", "use_sim_time:=true"];
    for e in extra {
        args.extend(["-p", e]);
    }
    let args = RosArgs::parse(args.into_iter().map(String::from)).expect("arguments");
    let node = NodeIdentity::new(name, ns).expect("node name");
    Parameters::load_with_defaults(&node, &args, "built-in", defaults).expect("parameters")
}

/// The recorded CDR bytes of `topic`.
fn recorded_bytes(bag: &Bag, topic: &str) -> Vec<Vec<u8>> {
    bag.topic_messages(topic).map(|m| m.data.clone()).collect()
}

/// `ours` (encoded) against the bag's `topic`: the same messages bit for bit. The bag's first
/// messages may be missing (the recorder matched the writer a moment after its first sample)
/// and its last ones (the launcher stops the nodes with the last periods in flight): `ours`
/// must contain the recorded ones as one unbroken run.
fn assert_replayed<T: RosMessage>(topic: &str, ours: &[T]) {
    let theirs = recorded_bytes(recorded(), topic);
    let ours: Vec<Vec<u8>> = ours.iter().map(|m| to_cdr(m).expect("encodes")).collect();
    assert!(
        theirs.len() > 500,
        "{topic}: only {} recorded",
        theirs.len()
    );
    let first = ours
        .iter()
        .position(|m| *m == theirs[0])
        .unwrap_or_else(|| panic!("{topic}: the first recorded message is not among ours"));
    assert!(first <= 3, "{topic}: the bag starts {first} messages in");
    let n = theirs.len().min(ours.len() - first);
    assert!(
        theirs.len() - n <= 3,
        "{topic}: {} recorded, {n} replayed",
        theirs.len()
    );
    if let Some(i) = (0..n).find(|&i| ours[first + i] != theirs[i]) {
        panic!("{topic}: message {i} of the bag differs from the replay's");
    }
    println!(
        "{topic}: {n} messages replayed bit for bit (of {} ours)",
        ours.len()
    );
}

/// The messages of `topic`, decoded, with their log times, each made an input by `f`.
fn inputs_of<T: RosMessage, I>(bag: &Bag, topic: &str, f: impl Fn(T) -> I) -> Vec<(u64, I)> {
    bag.decode::<T>(topic)
        .unwrap_or_else(|e| panic!("{topic}: {e}"))
        .into_iter()
        .map(|d| (d.log_time_ns, f(d.message)))
        .collect()
}

#[test]
fn the_sac_controllers_replay_their_bag_bit_for_bit() {
    use pneumarm_ros::sac::{config, Input, Loop};

    let bag = recorded();
    for (ns, arm) in [("/left_arm", "arm:=left"), ("/right_arm", "arm:=right")] {
        let p = parameters(
            "sac_controller",
            ns,
            pneumarm_sac::params::DEFAULT_YAML,
            &[arm],
        );
        let mut lp = Loop::new(config::load(&p).expect("config")).expect("loop");
        // The inputs in the order they were recorded, as the node takes them.
        let mut inputs = inputs_of(bag, "/chamber_pressures", Input::Pressures);
        inputs.extend(inputs_of(bag, "/joint_states", Input::Joints));
        inputs.extend(inputs_of(
            bag,
            &format!("{ns}/impedance_state"),
            Input::Impedance,
        ));
        inputs.sort_by_key(|(t, _)| *t);
        let (mut commands, mut states) = (Vec::new(), Vec::new());
        for (_, m) in &inputs {
            lp.buffer(m, None);
            for (c, s) in lp.take_complete() {
                commands.push(c);
                // Lock-step: the loop does not wait for the bridge, every step has its state.
                states.push(s.expect("a step's state"));
            }
        }
        assert_eq!(lp.counts().reference_holds, 0, "{ns}: holds in the replay");
        assert_replayed(&format!("{ns}/pressure_command"), &commands);
        assert_replayed(&format!("{ns}/sac_state"), &states);
    }
}

#[test]
fn the_ball_task_replays_its_bag_bit_for_bit() {
    use pneumarm_interfaces::pneumarm_msgs::ImpedanceState;
    use pneumarm_ros::task::{config, Loop, Watched};

    /// One input of the task node.
    enum In {
        Joints(pneumarm_interfaces::sensor_msgs::JointState),
        Watched(Watched),
    }
    let bag = recorded();
    let p = parameters("ball_task", "/", pneumarm_task::params::DEFAULT_YAML, &[]);
    let mut lp = Loop::new(config::load(&p).expect("config")).expect("loop");
    let mut inputs = inputs_of(bag, "/joint_states", In::Joints);
    inputs.extend(inputs_of(bag, "/pressure_bridge/state", |m| {
        In::Watched(Watched::Bridge(m))
    }));
    for (arm, topic) in ["/left_arm/impedance_state", "/right_arm/impedance_state"]
        .into_iter()
        .enumerate()
    {
        inputs.extend(inputs_of(bag, topic, |m: ImpedanceState| {
            In::Watched(Watched::Impedance(arm, m.header.stamp))
        }));
    }
    inputs.sort_by_key(|(t, _)| *t);
    let (mut left, mut right, mut phases) = (Vec::new(), Vec::new(), Vec::new());
    for (_, m) in inputs {
        match m {
            In::Watched(w) => lp.watch(&w),
            In::Joints(js) => {
                if let Some(out) = lp.lock_step(&js, None) {
                    let [l, r] = out.references;
                    left.push(l);
                    right.push(r);
                    phases.push(out.phase);
                }
            }
        }
    }
    assert_eq!(lp.counts().waits, 0, "the task waited in the replay");
    assert_replayed("/left_arm/impedance_reference", &left);
    assert_replayed("/right_arm/impedance_reference", &right);
    assert_replayed("/task_phase", &phases);
}

#[test]
fn the_pressure_bridge_replays_its_bag_bit_for_bit() {
    use pneumarm_ros::bridge::{config, Input, Loop, MessageBackend};

    let bag = recorded();
    let p = parameters("pressure_bridge", "/", pneumarm_bridge::DEFAULT_YAML, &[]);
    let mut lp = Loop::new(config::load(&p).expect("config"), MessageBackend::default());
    let mut inputs = inputs_of(bag, "/chamber_pressures", Input::Pressures);
    for (arm, topic) in ["/left_arm/pressure_command", "/right_arm/pressure_command"]
        .into_iter()
        .enumerate()
    {
        inputs.extend(inputs_of(bag, topic, |m| Input::Command(arm, m)));
    }
    inputs.sort_by_key(|(t, _)| *t);
    let mut states = Vec::new();
    for (_, m) in &inputs {
        lp.buffer(m, None);
        states.extend(lp.take_complete());
    }
    assert_eq!(lp.core_counts().holds, 0, "holds in the replay");
    assert_replayed("/pressure_setpoints", &lp.backend().sent);
    assert_replayed("/pressure_bridge/state", &states);
}

#[test]
fn the_impedance_controllers_replay_their_bag_bit_for_bit() {
    use pneumarm_ros::impedance::{config, Input, Loop};

    let bag = recorded();
    for ns in ["/left_arm", "/right_arm"] {
        let p = parameters(
            "impedance_controller",
            ns,
            pneumarm_impedance::params::DEFAULT_YAML,
            &[],
        );
        let mut lp = Loop::new(config::load(&p).expect("config")).expect("loop");
        // The inputs in the order they were recorded, as the node takes them.
        let mut inputs = inputs_of(bag, "/joint_states", Input::Joints);
        inputs.extend(inputs_of(bag, &format!("{ns}/wrench"), Input::Wrench));
        inputs.extend(inputs_of(
            bag,
            &format!("{ns}/impedance_reference"),
            Input::Reference,
        ));
        inputs.sort_by_key(|(t, _)| *t);
        let mut out = Vec::new();
        for (_, m) in &inputs {
            lp.buffer(m, None);
            out.extend(lp.take_complete());
        }
        assert_eq!(lp.counts().holds, 0, "{ns}: holds in the replay");
        assert_replayed(&format!("{ns}/impedance_state"), &out);
        // The check can fail: a slightly other null-space gain gives other states.
        let p = parameters(
            "impedance_controller",
            ns,
            pneumarm_impedance::params::DEFAULT_YAML,
            &["null_space_gain_per_s:=1.01"],
        );
        let mut other = Loop::new(config::load(&p).expect("config")).expect("loop");
        let mut out = Vec::new();
        for (_, m) in &inputs {
            other.buffer(m, None);
            out.extend(other.take_complete());
        }
        let theirs = recorded_bytes(bag, &format!("{ns}/impedance_state"));
        assert!(
            out.iter()
                .zip(&theirs)
                .any(|(m, b)| to_cdr(m).expect("encodes") != *b),
            "{ns}: another gain replayed the same states"
        );
    }
}
