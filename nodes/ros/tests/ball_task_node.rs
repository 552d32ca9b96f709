//! The `ball_task` binary as a ROS 2 node: started as a child process, localhost only, on a
//! domain and in a namespace of this test's own, fed joint states (and /clock) by a fake
//! plant in this test process; its references and phases are checked against the core. Every
//! wait is bounded; the child is stopped by its PID if the test fails.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::pneumarm_msgs::{ImpedanceReference, TaskPhase};
use pneumarm_interfaces::rosgraph_msgs::Clock;
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::Header;
use pneumarm_model::{ArmModel, JointVector};
use pneumarm_node::time::{secs_from_time, time_from_secs};
use pneumarm_node::{qos, DdsConfig, Node, RosArgs, Subscription};
use pneumarm_plant::PlantParams;
use pneumarm_task::{Ball, BallTask, Phase, Side, TaskParams};
use pneumarm_testkit::domain::BALL_TASK_NODE;
use pneumarm_testkit::{assert_no_own_errors, Domain, NodeProcess};

const TASK: &str = env!("CARGO_BIN_EXE_ball_task");
const WAIT: Duration = Duration::from_secs(20);

/// The node in `namespace`, with the shipped parameters file, then `ros_args`.
fn task_node(
    domain: &Domain,
    namespace: &str,
    own_args: &[&str],
    ros_args: &[&str],
) -> NodeProcess {
    let params = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../params/ball_task.yaml");
    let ns = format!("__ns:={namespace}");
    let head = ["-r", &ns, "--params-file", params.to_str().unwrap()];
    NodeProcess::start(TASK, domain, own_args, &[&head[..], ros_args].concat())
}

fn fake_plant(domain: u16, namespace: &str) -> Node {
    Node::builder("fake_plant")
        .args(RosArgs::parse(["--ros-args", "-r", &format!("__ns:={namespace}")]).unwrap())
        .dds(DdsConfig::localhost(domain))
        .build()
        .unwrap()
}

fn start_joints() -> JointVector {
    JointVector::from(PlantParams::shipped().initial_joint_positions_rad)
}

/// Both arms at the plant's initial joints, the right arm's listed first (the node picks by
/// name).
fn joint_state(stamp: Time) -> JointState {
    let q = start_joints();
    let mut name = Vec::new();
    let mut position = Vec::new();
    for side in [Side::Right, Side::Left] {
        for (i, n) in side.joint_names().into_iter().enumerate() {
            name.push(n);
            position.push(q[i]);
        }
    }
    JointState {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        velocity: vec![0.0; name.len()],
        effort: vec![0.0; name.len()],
        name,
        position,
    }
}

/// The core as the node should run it, started from the same joints.
fn expected_task(params: TaskParams) -> BallTask {
    let q = start_joints();
    let l = ArmModel::from_description(Side::Left)
        .unwrap()
        .tool_pose(&q);
    let r = ArmModel::from_description(Side::Right)
        .unwrap()
        .tool_pose(&q);
    BallTask::new(params, Ball::shipped(), &l, &r).unwrap()
}

fn check_reference(msg: &ImpedanceReference, task: &BallTask, t: f64, side: Side) {
    assert_eq!(msg.header.frame_id, "base_link");
    let s = task.sample(t);
    let h = s.hand(side);
    let p = h.pose.translation.vector;
    let got = [
        msg.pose.position.x,
        msg.pose.position.y,
        msg.pose.position.z,
    ];
    for i in 0..3 {
        assert!(
            (got[i] - p[i]).abs() < 1e-9,
            "{side:?} at {t}: {got:?} vs {p:?}"
        );
    }
    let f = [
        msg.force_ref.force.x,
        msg.force_ref.force.y,
        msg.force_ref.force.z,
    ];
    for i in 0..3 {
        assert!(
            (f[i] - h.force_ref[i]).abs() < 1e-9,
            "{side:?} at {t}: {f:?}"
        );
    }
    let v = [msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z];
    for i in 0..3 {
        assert!((v[i] - h.twist[i]).abs() < 1e-9, "{side:?} at {t}: {v:?}");
        assert!((msg.accel[i] - h.accel[i]).abs() < 1e-9, "{side:?} at {t}");
    }
    let q = &msg.pose.orientation;
    assert!(((q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt() - 1.0).abs() < 1e-9);
}

/// Takes from `sub` until a message stamped `t` (older ones skipped), within `WAIT`.
fn stamped<T: pneumarm_interfaces::RosMessage>(
    sub: &Subscription<'_, T>,
    t: &Time,
    stamp: impl Fn(&T) -> &Time,
    deadline: Instant,
) -> Option<T> {
    loop {
        while let Some(m) = sub.take() {
            if stamp(&m) == t {
                return Some(m);
            }
        }
        if Instant::now() > deadline {
            return None;
        }
        std::thread::sleep(Duration::from_micros(200));
    }
}

#[test]
fn lock_step_answers_every_joint_state_with_references_stamped_alike() {
    let domain = BALL_TASK_NODE.claim();
    let namespace = format!("/ball_task_lock_test_{}", std::process::id());
    let mut child = task_node(
        &domain,
        &namespace,
        &["--lock-step"],
        &["-p", "done_hold_s:=0.3"],
    );
    let node = fake_plant(domain.id(), &namespace);
    let joints = node
        .publisher::<JointState>("joint_states", qos::ros_default())
        .unwrap();
    let refs = [
        node.subscription::<ImpedanceReference>("left_arm/impedance_reference", qos::ros_default())
            .unwrap(),
        node.subscription::<ImpedanceReference>(
            "right_arm/impedance_reference",
            qos::ros_default(),
        )
        .unwrap(),
    ];
    let phase = node
        .subscription::<TaskPhase>("task_phase", qos::ros_default())
        .unwrap();
    assert_eq!(
        refs[0].topic(),
        format!("{namespace}/left_arm/impedance_reference")
    );
    let task = expected_task(TaskParams::shipped());

    // The first joint state (t = 0) starts the task; sent again until every answer came
    // (the first ones may go out before discovery has matched the endpoints).
    let t0 = time_from_secs(0.0);
    let start = Instant::now();
    loop {
        assert!(
            start.elapsed() < WAIT,
            "no answer to the first joint state:\n{}",
            child.log_text()
        );
        assert!(
            child.exited().is_none(),
            "ball_task exited:\n{}",
            child.log_text()
        );
        joints.publish(joint_state(t0.clone())).unwrap();
        let deadline = Instant::now() + Duration::from_millis(300);
        let l = stamped(&refs[0], &t0, |m| &m.header.stamp, deadline);
        let r = stamped(&refs[1], &t0, |m| &m.header.stamp, deadline);
        let p = stamped(&phase, &t0, |m| &m.header.stamp, deadline);
        if let (Some(l), Some(r), Some(p)) = (l, r, p) {
            check_reference(&l, &task, 0.0, Side::Left);
            check_reference(&r, &task, 0.0, Side::Right);
            assert_eq!(p.phase, TaskPhase::APPROACH);
            break;
        }
    }
    // Let the repeats of t = 0 drain.
    std::thread::sleep(Duration::from_millis(200));
    for s in &refs {
        s.take_all();
    }
    phase.take_all();

    // Then one joint state every 0.1 s of simulated time, each answered before the next.
    let dt = 0.1;
    let mut phases = vec![TaskPhase::APPROACH];
    let mut answered = 0;
    let mut k = 1u32;
    let status = loop {
        let stamp = time_from_secs(k as f64 * dt);
        // The node's time is the stamp's.
        let t = secs_from_time(&stamp);
        if k == 5 {
            // One stamped 1000 s after the node's clock: refused (it would jump the task to
            // DONE), the phases below still come in order.
            let future = secs_from_time(&pneumarm_node::time::wall_now()) + 1000.0;
            joints.publish(joint_state(time_from_secs(future))).unwrap();
        }
        joints.publish(joint_state(stamp.clone())).unwrap();
        let deadline = Instant::now() + Duration::from_secs(5);
        let l = stamped(&refs[0], &stamp, |m| &m.header.stamp, deadline);
        let r = stamped(&refs[1], &stamp, |m| &m.header.stamp, deadline);
        let p = stamped(&phase, &stamp, |m| &m.header.stamp, deadline);
        match (l, r, p) {
            (Some(l), Some(r), Some(p)) => {
                check_reference(&l, &task, t, Side::Left);
                check_reference(&r, &task, t, Side::Right);
                let s = task.sample(t);
                assert_eq!(p.phase, s.phase.code(), "at {t}");
                assert_eq!(p.label, s.phase.label());
                assert!((secs_from_time(&p.phase_start) - s.phase_start_s).abs() < 1e-9);
                assert!((p.progress - s.progress).abs() < 1e-12);
                if *phases.last().unwrap() != p.phase {
                    phases.push(p.phase);
                }
                answered += 1;
            }
            _ => {
                // Unanswered: only because the node has finished.
                let (status, log) = child.wait_exit(Duration::from_secs(10));
                assert!(
                    t > task.duration_s() + 0.3,
                    "no answer at {t} s (exited {status}):\n{log}"
                );
                break status;
            }
        }
        assert!(
            t < task.duration_s() + 5.0,
            "still running at {t} s:\n{}",
            child.log_text()
        );
        k += 1;
    };
    let log = child.log_text();
    eprintln!("ball_task's log:\n{log}");
    assert!(status.success(), "ball_task exited with {status}:\n{log}");
    assert_eq!(phases, (1..=7).collect::<Vec<u8>>(), "{log}");
    assert!(
        answered as f64 >= task.duration_s() / dt,
        "{answered} answers"
    );
    assert!(log.contains(", future 1,"), "{log}");
    assert_no_own_errors(&log);
}

fn short_params_file(dir: &Path) -> PathBuf {
    let yaml = pneumarm_task::params::DEFAULT_YAML
        .replace("hold_s: 2.0", "hold_s: 0.0")
        .replace("move_s: 8.0", "move_s: 0.3")
        .replace("close_s: 6.0", "close_s: 0.3")
        .replace("force_ramp_s: 5.0", "force_ramp_s: 0.3")
        .replace("hold_s: 3.0", "hold_s: 0.3")
        .replace("ramp_s: 2.0", "ramp_s: 0.3")
        .replace("settle_s: 1.0", "settle_s: 0.0")
        .replace("heights_m: [0.12, 0.04, 0.12]", "heights_m: [0.1]")
        .replace("move_s: [10.0, 8.0, 8.0]", "move_s: [0.3]")
        .replace("hold_s: [4.0, 3.0, 5.0]", "hold_s: [0.0]")
        .replace("move_s: 12.0", "move_s: 0.3")
        .replace("hold_s: 6.0", "hold_s: 0.0")
        .replace("open_s: 3.0", "open_s: 0.3")
        .replace("move_s: 4.0", "move_s: 0.3");
    let path = dir.join(format!(
        "pneumarm_ball_task_short_{}.yaml",
        std::process::id()
    ));
    std::fs::write(&path, yaml).unwrap();
    path
}

#[test]
fn real_time_follows_the_simulated_clock_from_the_first_joint_state_and_exits_after_done() {
    let domain = BALL_TASK_NODE.claim();
    let namespace = format!("/ball_task_rt_test_{}", std::process::id());
    let short = short_params_file(&std::env::temp_dir());
    let params = TaskParams::from_yaml(&std::fs::read_to_string(&short).unwrap()).unwrap();
    let task = expected_task(params);
    assert!(
        (task.duration_s() - 2.7).abs() < 1e-9,
        "{}",
        task.duration_s()
    );
    let mut child = task_node(
        &domain,
        &namespace,
        &[],
        &[
            "--params-file",
            short.to_str().unwrap(),
            "-p",
            "use_sim_time:=true",
            "-p",
            "done_hold_s:=0.2",
        ],
    );
    let node = fake_plant(domain.id(), &namespace);
    let clock = node.publisher::<Clock>("/clock", qos::clock()).unwrap();
    let joints = node
        .publisher::<JointState>("joint_states", qos::ros_default())
        .unwrap();
    let left = node
        .subscription::<ImpedanceReference>("left_arm/impedance_reference", qos::ros_default())
        .unwrap();
    let phase = node
        .subscription::<TaskPhase>("task_phase", qos::ros_default())
        .unwrap();

    // Simulated time starts at 100 s and runs at the wall clock's pace; joint states every
    // 10 ms from 102 s on, so the task starts there (or a little later, when the node has
    // discovered this publisher).
    let sim0 = 100.0;
    let wall0 = Instant::now();
    let mut last_js = 0.0;
    let mut got_left: Vec<ImpedanceReference> = Vec::new();
    let mut got_phase: Vec<TaskPhase> = Vec::new();
    let status = loop {
        let now = sim0 + wall0.elapsed().as_secs_f64();
        clock
            .publish(Clock {
                clock: time_from_secs(now),
            })
            .unwrap();
        if now >= sim0 + 2.0 && now - last_js >= 0.01 {
            joints.publish(joint_state(time_from_secs(now))).unwrap();
            last_js = now;
        }
        got_left.extend(left.take_all());
        got_phase.extend(phase.take_all());
        if let Some(s) = child.exited() {
            break s;
        }
        assert!(
            wall0.elapsed() < WAIT,
            "ball_task still running:\n{}",
            child.log_text()
        );
        std::thread::sleep(Duration::from_millis(2));
    };
    let log = child.log_text();
    let _ = std::fs::remove_file(&short);
    eprintln!("ball_task's log:\n{log}");
    assert!(status.success(), "ball_task exited with {status}:\n{log}");
    assert!(
        !got_left.is_empty() && !got_phase.is_empty(),
        "nothing received:\n{log}"
    );

    // Every reference is stamped with simulated time after the first joint state, about
    // 10 ms apart, and is the core's reference for its stamp minus the start.
    let t_start = secs_from_time(&got_phase[0].phase_start);
    assert!(
        t_start >= sim0 + 2.0 - 1e-9 && t_start < sim0 + 10.0,
        "start {t_start}"
    );
    let stamps: Vec<f64> = got_left
        .iter()
        .map(|m| secs_from_time(&m.header.stamp))
        .collect();
    for w in stamps.windows(2) {
        let d = w[1] - w[0];
        assert!(d > 0.0 && d < 0.2, "stamps {} then {}", w[0], w[1]);
    }
    let mean = (stamps.last().unwrap() - stamps[0]) / (stamps.len() - 1) as f64;
    assert!((0.009..0.02).contains(&mean), "mean period {mean}");
    for m in &got_left {
        let t = secs_from_time(&m.header.stamp) - t_start;
        check_reference(m, &task, t, Side::Left);
    }
    // The phases in order, each seen, DONE last.
    let mut seq: Vec<u8> = Vec::new();
    for p in &got_phase {
        if seq.last() != Some(&p.phase) {
            seq.push(p.phase);
        }
    }
    assert_eq!(seq, (1..=7).collect::<Vec<u8>>(), "{log}");
    let done = got_phase
        .iter()
        .find(|p| p.phase == TaskPhase::DONE)
        .unwrap();
    assert!(
        (secs_from_time(&done.phase_start) - (t_start + task.duration_s())).abs() < 1e-6,
        "{done:?}"
    );
    assert_eq!(
        task.sample(task.duration_s()).phase,
        Phase::Done,
        "the core agrees"
    );
    assert_no_own_errors(&log);
}

#[test]
fn sigterm_stops_it_cleanly_while_it_runs() {
    let domain = BALL_TASK_NODE.claim();
    let namespace = format!("/ball_task_term_test_{}", std::process::id());
    let mut child = task_node(&domain, &namespace, &[], &[]);
    let node = fake_plant(domain.id(), &namespace);
    let joints = node
        .publisher::<JointState>("joint_states", qos::ros_default())
        .unwrap();
    let left = node
        .subscription::<ImpedanceReference>("left_arm/impedance_reference", qos::ros_default())
        .unwrap();
    // Running on the system clock once joint states come.
    let start = Instant::now();
    let mut received = 0;
    while received < 20 {
        assert!(
            start.elapsed() < WAIT,
            "no references:\n{}",
            child.log_text()
        );
        joints
            .publish(joint_state(pneumarm_node::time::wall_now()))
            .unwrap();
        received += left.take_all().len();
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(child.exited().is_none());
    let (status, log) = child.terminate();
    assert!(status.success(), "exited with {status}:\n{log}");
    assert!(log.contains("stopping: references published"), "{log}");
    assert_no_own_errors(&log);
}

/// `--lock-step --no-clock` under sim time, as the launcher's lock-step experiment runs the
/// chain: no `/clock` reader (none is published here either), the stamps are the node's
/// time: each joint state answered stamped alike, and one stamped 1000 s after the newest
/// taken refused as from the future (it would jump the task to DONE).
#[test]
fn lock_step_without_a_clock_judges_the_future_by_the_newest_stamp() {
    let domain = BALL_TASK_NODE.claim();
    let namespace = format!("/ball_task_noclock_test_{}", std::process::id());
    let mut child = task_node(
        &domain,
        &namespace,
        &["--lock-step", "--no-clock"],
        &["-p", "use_sim_time:=true"],
    );
    let node = fake_plant(domain.id(), &namespace);
    let mut graph = pneumarm_node::graph::GraphWatcher::new(&node).unwrap();
    let joints = node
        .publisher::<JointState>("joint_states", qos::ros_default())
        .unwrap();
    let left = node
        .subscription::<ImpedanceReference>("left_arm/impedance_reference", qos::ros_default())
        .unwrap();
    let task = expected_task(TaskParams::shipped());
    // Until the first answer (discovery).
    let t0 = time_from_secs(0.0);
    let start = Instant::now();
    while stamped(&left, &t0, |m| &m.header.stamp, Instant::now()).is_none() {
        assert!(
            start.elapsed() < WAIT && child.exited().is_none(),
            "no answer to the first joint state:\n{}",
            child.log_text()
        );
        joints.publish(joint_state(t0.clone())).unwrap();
        std::thread::sleep(Duration::from_millis(100));
    }
    for k in 1..=20u32 {
        let t = k as f64 * 0.1;
        if k == 5 {
            joints
                .publish(joint_state(time_from_secs(t + 1000.0)))
                .unwrap();
        }
        let stamp = time_from_secs(t);
        joints.publish(joint_state(stamp.clone())).unwrap();
        let deadline = Instant::now() + Duration::from_secs(5);
        let l = stamped(&left, &stamp, |m| &m.header.stamp, deadline)
            .unwrap_or_else(|| panic!("no answer at {t} s:\n{}", child.log_text()));
        check_reference(&l, &task, t, Side::Left);
    }
    // The graph as the task's participant announced it: its joint state reader, no /clock one.
    let deadline = Instant::now() + Duration::from_secs(5);
    while Instant::now() < deadline {
        graph.update();
        if graph.node_names().iter().any(|n| n.ends_with("/ball_task")) {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let readers = |topic: &str| graph.topic(topic).map_or(0, |t| t.subscriptions.len());
    assert!(
        readers(&format!("{namespace}/joint_states")) >= 1,
        "{:?}",
        graph.topics()
    );
    assert_eq!(readers("/clock"), 0, "{:?}", graph.topics());
    let (status, log) = child.terminate();
    assert!(status.success(), "ball_task exited with {status}:\n{log}");
    assert!(log.contains(", future 1,"), "{log}");
    assert_no_own_errors(&log);
}

/// `--lock-step --linger`, as the launcher runs the task: once DONE has been held, the node
/// does not exit but says so on `/diagnostics` (its status, message `finished`, key
/// `finished_at`: the last stamp it answered) and stays, until SIGINT ends it cleanly.
#[test]
fn lingering_it_announces_its_end_and_stays_until_interrupted() {
    use pneumarm_interfaces::diagnostic_msgs::DiagnosticArray;
    let domain = BALL_TASK_NODE.claim();
    let namespace = format!("/ball_task_linger_test_{}", std::process::id());
    let short = short_params_file(&std::env::temp_dir());
    let params = TaskParams::from_yaml(&std::fs::read_to_string(&short).unwrap()).unwrap();
    let task = expected_task(params);
    let mut child = task_node(
        &domain,
        &namespace,
        &["--lock-step", "--linger"],
        &[
            "--params-file",
            short.to_str().unwrap(),
            "-p",
            "done_hold_s:=0.2",
        ],
    );
    let node = fake_plant(domain.id(), &namespace);
    let joints = node
        .publisher::<JointState>("joint_states", qos::ros_default())
        .unwrap();
    let phase = node
        .subscription::<TaskPhase>("task_phase", qos::ros_default())
        .unwrap();
    // /diagnostics is absolute: the node's status is named after it, namespace and all.
    let diagnostics = node
        .subscription::<DiagnosticArray>("/diagnostics", qos::reliable(10))
        .unwrap();
    let ours = format!("{namespace}/ball_task");

    // Joint states until one goes unanswered: the first sent again until it is (discovery).
    let dt = 0.1;
    let mut k = 0u32;
    let mut last_answered = None;
    let start = Instant::now();
    loop {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "{}",
            child.log_text()
        );
        let stamp = time_from_secs(f64::from(k) * dt);
        joints.publish(joint_state(stamp.clone())).unwrap();
        let wait = if last_answered.is_none() { 300 } else { 3000 };
        let deadline = Instant::now() + Duration::from_millis(wait);
        match stamped(&phase, &stamp, |m| &m.header.stamp, deadline) {
            Some(_) => {
                last_answered = Some(stamp);
                k += 1;
            }
            None if last_answered.is_none() => continue,
            None => break,
        }
        assert!(
            f64::from(k) * dt < task.duration_s() + 5.0,
            "still answering at {} s:\n{}",
            f64::from(k) * dt,
            child.log_text()
        );
    }
    let last = last_answered.unwrap();
    assert!(
        secs_from_time(&last) > task.duration_s(),
        "unanswered at {} s, before the task's end at {} s:\n{}",
        f64::from(k) * dt,
        task.duration_s(),
        child.log_text()
    );

    // Announced, and still there a second later.
    let deadline = Instant::now() + Duration::from_secs(5);
    let finished = loop {
        let found = diagnostics.take_all().into_iter().find_map(|m| {
            m.status
                .into_iter()
                .find(|s| s.name == ours && s.message == "finished")
        });
        if let Some(s) = found {
            break s;
        }
        assert!(
            Instant::now() < deadline,
            "no finished status:\n{}",
            child.log_text()
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    let at: Vec<_> = finished
        .values
        .iter()
        .filter(|kv| kv.key == pneumarm_node::runtime::FINISHED_AT)
        .collect();
    assert_eq!(at.len(), 1, "{finished:?}");
    assert_eq!(
        at[0].value,
        format!("{}.{:09}", last.sec, last.nanosec),
        "the last stamp answered"
    );
    std::thread::sleep(Duration::from_secs(1));
    assert!(
        child.exited().is_none(),
        "it left instead of lingering:\n{}",
        child.log_text()
    );
    let (status, log) = child.interrupt();
    assert!(status.success(), "exited with {status}:\n{log}");
    assert!(log.contains("finished at t = "), "{log}");
    assert!(log.contains("stopping: references published"), "{log}");
    assert_no_own_errors(&log);
}
