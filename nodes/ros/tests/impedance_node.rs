//! The `impedance_controller` binary as a ROS 2 node: started as a child process, localhost
//! only, on a DDS domain of this test's own, fed joint states, wrenches and references by a
//! fake plant and task in this test process; its states are checked against the core run
//! here on the same inputs. Every wait is bounded; the child is killed by its PID if a test
//! fails.

use std::process::Command;
use std::time::{Duration, Instant};

use nalgebra::{
    Matrix3, Quaternion as NaQuaternion, Rotation3, Translation3, UnitQuaternion, Vector3,
};
use pneumarm_impedance::{
    ImpedanceController, ImpedanceOutput, ImpedanceParams, Reference, SensorWrench, TaskVector,
};
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::geometry_msgs::{
    Point, Pose as PoseMsg, Quaternion, Twist, Vector3 as V3, Wrench, WrenchStamped,
};
use pneumarm_interfaces::pneumarm_msgs::{BridgeState, ImpedanceReference, ImpedanceState};
use pneumarm_interfaces::rosgraph_msgs::Clock;
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::Header;
use pneumarm_model::{ArmModel, IkOptions, JointVector, Pose, Side};
use pneumarm_node::time::{secs_from_time, time_from_secs};
use pneumarm_node::{qos, DdsConfig, Node, Publisher, RosArgs, Subscription};
use pneumarm_testkit::domain::IMPEDANCE_NODE;
use pneumarm_testkit::{assert_no_own_errors, Domain, NodeProcess};

const IMPEDANCE: &str = env!("CARGO_BIN_EXE_impedance_controller");
const WAIT: Duration = Duration::from_secs(15);

/// The hand beside a ball centred at (x, 0, z), pad facing the centre.
fn beside_ball(side: Side, x: f64, z: f64) -> Pose {
    let s = if side == Side::Left { 1.0 } else { -1.0 };
    let n = Vector3::new(0.0, -s, 0.0);
    let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
        Vector3::x(),
        n.cross(&Vector3::x()),
        n,
    ]));
    Pose::from_parts(Translation3::new(x, s * 0.2, z), rot)
}

/// Joint angles of `side` with the hand beside the ball.
fn joints(side: Side) -> JointVector {
    let model = ArmModel::from_description(side).unwrap();
    let mut seed =
        JointVector::from_column_slice(&[1.308, 0.534, -1.048, -1.495, -0.652, -0.788, 1.042]);
    for i in 0..7 {
        let l = model.limits()[i];
        seed[i] = seed[i].clamp(l.lower, l.upper);
    }
    model
        .inverse_kinematics(&beside_ball(side, 0.7, 0.4), &seed, &IkOptions::default())
        .expect("IK")
        .q
}

fn header(stamp: &Time, frame: &str) -> Header {
    Header {
        stamp: stamp.clone(),
        frame_id: frame.to_string(),
    }
}

/// All 14 joints, the right arm's listed first (the node picks by name).
fn joint_state(stamp: &Time, q: &[JointVector; 2]) -> JointState {
    let mut name = Vec::new();
    let mut position = Vec::new();
    for side in [Side::Right, Side::Left] {
        for (i, n) in side.joint_names().into_iter().enumerate() {
            name.push(n);
            position.push(q[side as usize][i]);
        }
    }
    JointState {
        header: header(stamp, ""),
        velocity: vec![0.0; name.len()],
        effort: vec![0.0; name.len()],
        name,
        position,
    }
}

/// The sensor reading that means the tool-centre wrench `w` (base frame) at joints q.
fn sensor_reading(model: &ArmModel, side: Side, q: &JointVector, w: &TaskVector) -> SensorWrench {
    let s = model.frame_pose(q, model.frame_id(&side.sensor_frame()).unwrap());
    let t = model.tool_pose(q);
    let f = Vector3::new(w[0], w[1], w[2]);
    let m_sensor =
        Vector3::new(w[3], w[4], w[5]) - (s.translation.vector - t.translation.vector).cross(&f);
    SensorWrench {
        force: s.rotation.inverse() * f,
        torque: s.rotation.inverse() * m_sensor,
    }
}

fn wrench_msg(stamp: &Time, side: Side, w: &SensorWrench) -> WrenchStamped {
    WrenchStamped {
        header: header(stamp, &side.sensor_frame()),
        wrench: Wrench {
            force: V3 {
                x: w.force.x,
                y: w.force.y,
                z: w.force.z,
            },
            torque: V3 {
                x: w.torque.x,
                y: w.torque.y,
                z: w.torque.z,
            },
        },
    }
}

/// A reference moving on a 5 cm circle in the y-z plane in 4 s from `start`.
fn moving(start: &Pose, t: f64, force_ref: TaskVector) -> Reference {
    let w = 2.0 * std::f64::consts::PI / 4.0;
    let a = 0.05;
    let off = Vector3::new(0.0, a * (w * t).sin(), a * (1.0 - (w * t).cos()));
    let vel = Vector3::new(0.0, a * w * (w * t).cos(), a * w * (w * t).sin());
    let acc = Vector3::new(0.0, -a * w * w * (w * t).sin(), a * w * w * (w * t).cos());
    Reference {
        pose: Pose::from_parts(
            Translation3::from(start.translation.vector + off),
            start.rotation,
        ),
        twist: TaskVector::new(vel.x, vel.y, vel.z, 0.0, 0.0, 0.0),
        accel: TaskVector::new(acc.x, acc.y, acc.z, 0.0, 0.0, 0.0),
        force_ref: Some(force_ref),
        // Half a 3.7 kg ball: exercises the feedforward path through the messages.
        load_wrench: TaskVector::new(0.0, 0.0, 18.1, 0.0, 0.0, 0.0),
    }
}

fn v3(x: f64, y: f64, z: f64) -> V3 {
    V3 { x, y, z }
}

fn reference_msg(stamp: &Time, r: &Reference) -> ImpedanceReference {
    let p = r.pose.translation.vector;
    let q = UnitQuaternion::from_rotation_matrix(&r.pose.rotation);
    let f = r.force_ref.unwrap();
    ImpedanceReference {
        header: header(stamp, "base_link"),
        pose: PoseMsg {
            position: Point {
                x: p.x,
                y: p.y,
                z: p.z,
            },
            orientation: Quaternion {
                x: q.i,
                y: q.j,
                z: q.k,
                w: q.w,
            },
        },
        twist: Twist {
            linear: v3(r.twist[0], r.twist[1], r.twist[2]),
            angular: v3(r.twist[3], r.twist[4], r.twist[5]),
        },
        force_ref: Wrench {
            force: v3(f[0], f[1], f[2]),
            torque: v3(f[3], f[4], f[5]),
        },
        accel: std::array::from_fn(|i| r.accel[i]),
        load_wrench: Wrench {
            force: v3(r.load_wrench[0], r.load_wrench[1], r.load_wrench[2]),
            torque: v3(r.load_wrench[3], r.load_wrench[4], r.load_wrench[5]),
        },
    }
}

/// The reference as it arrives: through the message's quaternion.
fn as_received(msg: &ImpedanceReference) -> Reference {
    let o = &msg.pose.orientation;
    let p = &msg.pose.position;
    let (v, w) = (&msg.twist.linear, &msg.twist.angular);
    let (f, m) = (&msg.force_ref.force, &msg.force_ref.torque);
    let (lf, lm) = (&msg.load_wrench.force, &msg.load_wrench.torque);
    Reference {
        pose: Pose::from_parts(
            Translation3::new(p.x, p.y, p.z),
            UnitQuaternion::from_quaternion(NaQuaternion::new(o.w, o.x, o.y, o.z))
                .to_rotation_matrix(),
        ),
        twist: TaskVector::new(v.x, v.y, v.z, w.x, w.y, w.z),
        accel: TaskVector::from_column_slice(&msg.accel),
        force_ref: Some(TaskVector::new(f.x, f.y, f.z, m.x, m.y, m.z)),
        load_wrench: TaskVector::new(lf.x, lf.y, lf.z, lm.x, lm.y, lm.z),
    }
}

/// The fake plant and task: this test's endpoints, in the node's namespace.
struct Peer<'n> {
    joints: Publisher<'n, JointState>,
    wrench: Publisher<'n, WrenchStamped>,
    reference: Publisher<'n, ImpedanceReference>,
    state: Subscription<'n, ImpedanceState>,
}

fn peer_node(domain: u16, namespace: &str) -> Node {
    Node::builder("fake_plant")
        .args(RosArgs::parse(["--ros-args", "-r", &format!("__ns:={namespace}")]).unwrap())
        .dds(DdsConfig::localhost(domain))
        .build()
        .unwrap()
}

impl<'n> Peer<'n> {
    fn new(node: &'n Node) -> Peer<'n> {
        Peer {
            joints: node.publisher("/joint_states", qos::ros_default()).unwrap(),
            wrench: node.publisher("wrench", qos::ros_default()).unwrap(),
            reference: node
                .publisher("impedance_reference", qos::ros_default())
                .unwrap(),
            state: node
                .subscription("impedance_state", qos::ros_default())
                .unwrap(),
        }
    }

    fn send(&self, js: JointState, w: WrenchStamped, r: ImpedanceReference) {
        self.joints.publish(js).unwrap();
        self.wrench.publish(w).unwrap();
        self.reference.publish(r).unwrap();
    }

    /// The state stamped `t` (older ones skipped), within `within`.
    fn state_at(&self, t: &Time, within: Duration) -> Option<ImpedanceState> {
        let deadline = Instant::now() + within;
        loop {
            while let Some(m) = self.state.take() {
                if m.header.stamp == *t {
                    return Some(m);
                }
            }
            if Instant::now() > deadline {
                return None;
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }
}

fn all_finite(m: &ImpedanceState) -> bool {
    [&m.y_d, &m.y_m, &m.y_e, &m.y, &m.force, &m.force_ref]
        .iter()
        .all(|v| v.iter().all(|x| x.is_finite()))
        && m.theta_m
            .iter()
            .chain(&m.theta_m_dot)
            .chain(&m.joint_torque_feedforward)
            .all(|x| x.is_finite())
        && m.pinv_damping.is_finite()
}

fn close(a: &[f64], b: &[f64], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}");
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() <= tol, "{what}: {a:?} vs {b:?}");
    }
}

/// The message carries exactly the core's output.
fn same_as_core(m: &ImpedanceState, out: &ImpedanceOutput, side: Side, what: &str) {
    assert_eq!(m.header.frame_id, "base_link");
    assert_eq!(m.joint_names, side.joint_names().to_vec());
    assert_eq!(
        m.impedance_axis,
        ImpedanceParams::shipped(side).impedance_axis
    );
    let tol = 1e-12;
    close(&m.y_d, out.y_d.as_slice(), tol, &format!("{what} y_d"));
    close(&m.y_m, out.y_m.as_slice(), tol, &format!("{what} y_m"));
    close(&m.y_e, out.y_e.as_slice(), tol, &format!("{what} y_e"));
    close(&m.y, out.y.as_slice(), tol, &format!("{what} y"));
    close(
        &m.force,
        out.force.as_slice(),
        1e-9,
        &format!("{what} force"),
    );
    close(
        &m.force_ref,
        out.force_ref.as_slice(),
        tol,
        &format!("{what} F*"),
    );
    close(
        &m.theta_m,
        out.theta_m.as_slice(),
        tol,
        &format!("{what} theta_m"),
    );
    close(
        &m.theta_m_dot,
        out.theta_m_dot.as_slice(),
        1e-9,
        &format!("{what} theta_m_dot"),
    );
    close(
        &m.joint_torque_feedforward,
        out.joint_torque_feedforward.as_slice(),
        1e-9,
        &format!("{what} joint_torque_feedforward"),
    );
    assert!((m.pinv_damping - out.pinv_damping).abs() <= tol, "{what}");
}

/// Everything a lock-step test needs for the left arm.
struct Setup {
    side: Side,
    q: [JointVector; 2],
    model: ArmModel,
    start: Pose,
    f_star: TaskVector,
    reading: SensorWrench,
    core: ImpedanceController,
}

fn setup(side: Side) -> Setup {
    let q = [joints(Side::Left), joints(Side::Right)];
    let model = ArmModel::from_description(side).unwrap();
    let qs = q[side as usize];
    let start = model.tool_pose(&qs);
    let fy = if side == Side::Left { -90.0 } else { 90.0 };
    let f_star = TaskVector::new(0.0, fy, 0.0, 0.0, 0.0, 0.0);
    let reading = sensor_reading(&model, side, &qs, &f_star);
    let core = ImpedanceController::new(
        ImpedanceParams::shipped(side),
        model.clone(),
        &side.sensor_frame(),
    )
    .unwrap();
    Setup {
        side,
        q,
        model,
        start,
        f_star,
        reading,
        core,
    }
}

/// Sends the inputs stamped `stamp` until the state for it comes (the first ones may go out
/// before discovery has matched the endpoints); steps the test's core once for it.
fn first_exchange(
    peer: &Peer<'_>,
    s: &mut Setup,
    child: &mut NodeProcess,
    stamp: &Time,
) -> ImpedanceOutput {
    let r = moving(&s.start, 0.0, s.f_star);
    let rmsg = reference_msg(stamp, &r);
    let begin = Instant::now();
    let got = loop {
        assert!(
            begin.elapsed() < WAIT,
            "no answer to the first inputs:\n{}",
            child.log_text()
        );
        assert!(child.exited().is_none(), "exited:\n{}", child.log_text());
        peer.send(
            joint_state(stamp, &s.q),
            wrench_msg(stamp, s.side, &s.reading),
            rmsg.clone(),
        );
        if let Some(m) = peer.state_at(stamp, Duration::from_millis(300)) {
            break m;
        }
    };
    let dt = s.core.params().control_period_s;
    let out = s
        .core
        .step(&as_received(&rmsg), &s.reading, &s.q[s.side as usize], dt);
    same_as_core(&got, &out, s.side, "first");
    // Let the answers to the repeats drain.
    std::thread::sleep(Duration::from_millis(300));
    peer.state.take_all();
    out
}

/// The left arm's node in lock-step on `domain`.
fn left_lock_step(domain: &Domain) -> NodeProcess {
    NodeProcess::start(
        IMPEDANCE,
        domain,
        &["--lock-step"],
        // Alone, without a pressure bridge: stepping whatever it would say.
        &["-r", "__ns:=/left_arm", "-p", "wait_for_bridge:=false"],
    )
}

#[test]
fn lock_step_answers_every_stamp_with_the_cores_state_and_follows_the_reference() {
    let domain = IMPEDANCE_NODE.claim();
    let mut child = left_lock_step(&domain);
    let node = peer_node(domain.id(), "/left_arm");
    let peer = Peer::new(&node);
    assert_eq!(peer.state.topic(), "/left_arm/impedance_state");
    let mut s = setup(Side::Left);
    let dt = s.core.params().control_period_s;
    first_exchange(&peer, &mut s, &mut child, &time_from_secs(0.0));

    // 1.5 s of the 4 s circle; F = F*, so y_m = y_d and θ_m follows the reference.
    let mut last = None;
    for k in 1..=150u32 {
        let stamp = time_from_secs(k as f64 * dt);
        let t = secs_from_time(&stamp);
        let r = moving(&s.start, t, s.f_star);
        let rmsg = reference_msg(&stamp, &r);
        peer.send(
            joint_state(&stamp, &s.q),
            wrench_msg(&stamp, s.side, &s.reading),
            rmsg.clone(),
        );
        let got = peer
            .state_at(&stamp, Duration::from_secs(5))
            .unwrap_or_else(|| panic!("no state for t = {t}:\n{}", child.log_text()));
        let out = s.core.step(&as_received(&rmsg), &s.reading, &s.q[0], dt);
        same_as_core(&got, &out, s.side, &format!("t = {t}"));
        assert!(
            got.y_e.iter().all(|e| e.abs() < 1e-9),
            "t = {t}: y_e {:?}",
            got.y_e
        );
        // θ_m's hand pose is on the reference.
        let theta = JointVector::from_column_slice(&got.theta_m);
        let hand = s.model.tool_pose(&theta).translation.vector;
        let err = (hand - r.pose.translation.vector).norm();
        assert!(err < 3e-3, "t = {t}: fk(theta_m) {err} m from y_d");
        last = Some((hand, r.pose.translation.vector));
    }
    // It moved: the reference went far from the start, and θ_m with it.
    let (hand, y_d) = last.unwrap();
    assert!((y_d - s.start.translation.vector).norm() > 0.04);
    assert!((hand - s.start.translation.vector).norm() > 0.04);
    // One state per stamp: nothing more came.
    std::thread::sleep(Duration::from_millis(200));
    assert!(peer.state.take_all().is_empty());

    let (status, log) = child.terminate();
    eprintln!("impedance_controller's log:\n{log}");
    assert!(status.success(), "exited with {status}:\n{log}");
    assert!(log.contains("stopping: steps 151,"), "{log}");
    assert_no_own_errors(&log);
}

/// Beside a real-time plant (a clock, no `--no-clock`) the node waits for the bridge: while
/// the bridge's state says HOLDING each step starts from the measured arm (the core's
/// `start` before its step), so θ_m stays at the held arm while the reference moves on; once
/// the state says ACTIVE it steps on as the core does, from there.
#[test]
fn waiting_for_the_bridge_it_starts_from_the_measured_arm_until_the_bridge_follows() {
    let domain = IMPEDANCE_NODE.claim();
    let mut child = NodeProcess::start(
        IMPEDANCE,
        &domain,
        &["--lock-step"],
        &["-r", "__ns:=/left_arm"],
    );
    let node = peer_node(domain.id(), "/left_arm");
    let peer = Peer::new(&node);
    let bridge = node
        .publisher::<BridgeState>("/pressure_bridge/state", qos::ros_default())
        .unwrap();
    let state = |t: &Time, mode: u8| BridgeState {
        header: Header {
            stamp: t.clone(),
            frame_id: String::new(),
        },
        mode,
        ..Default::default()
    };
    let mut s = setup(Side::Left);
    let dt = s.core.params().control_period_s;
    let t0 = time_from_secs(0.0);
    bridge.publish(state(&t0, BridgeState::HOLDING)).unwrap();
    first_exchange(&peer, &mut s, &mut child, &t0);
    for _ in 0..10 {
        bridge.publish(state(&t0, BridgeState::HOLDING)).unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    const HOLDING_UNTIL: u32 = 60;
    let q = s.q[0];
    let mut moved = 0.0f64;
    for k in 1..=HOLDING_UNTIL + 60 {
        let stamp = time_from_secs(k as f64 * dt);
        let t = secs_from_time(&stamp);
        let holding = k <= HOLDING_UNTIL;
        let mode = if holding {
            BridgeState::HOLDING
        } else {
            BridgeState::ACTIVE
        };
        bridge.publish(state(&stamp, mode)).unwrap();
        if k == HOLDING_UNTIL + 1 {
            std::thread::sleep(Duration::from_millis(300));
        }
        let r = moving(&s.start, t, s.f_star);
        let rmsg = reference_msg(&stamp, &r);
        peer.send(
            joint_state(&stamp, &s.q),
            wrench_msg(&stamp, s.side, &s.reading),
            rmsg.clone(),
        );
        let got = peer
            .state_at(&stamp, Duration::from_secs(5))
            .unwrap_or_else(|| panic!("no state for t = {t}:\n{}", child.log_text()));
        let received = as_received(&rmsg);
        if holding {
            s.core.start(&q, &received);
        }
        let out = s.core.step(&received, &s.reading, &q, dt);
        same_as_core(&got, &out, s.side, &format!("t = {t}"));
        let off = (JointVector::from_column_slice(&got.theta_m) - q).amax();
        if holding {
            assert!(off < 0.01, "t = {t}: theta_m {off} rad from the held arm");
            moved = moved.max((r.pose.translation.vector - s.start.translation.vector).norm());
        }
    }
    assert!(moved > 0.015, "the reference moved {moved} m while held");
    let (status, log) = child.terminate();
    eprintln!("impedance_controller's log:\n{log}");
    assert!(status.success(), "exited with {status}:\n{log}");
    // From t0 (no state yet, or HOLDING) to the last HOLDING one.
    assert!(log.contains("starting from the measured arm"), "{log}");
    assert!(
        log.contains("the pressure bridge follows the commands"),
        "{log}"
    );
    assert!(log.contains("started again for the bridge 61,"), "{log}");
    assert_no_own_errors(&log);
}

#[test]
fn bad_inputs_are_rejected_and_held_without_nan_and_old_stamps_are_ignored() {
    let domain = IMPEDANCE_NODE.claim();
    let mut child = left_lock_step(&domain);
    let node = peer_node(domain.id(), "/left_arm");
    let peer = Peer::new(&node);
    let mut s = setup(Side::Left);
    let dt = s.core.params().control_period_s;
    let t0 = time_from_secs(10.0);
    let previous = first_exchange(&peer, &mut s, &mut child, &t0);
    let r = moving(&s.start, 0.0, s.f_star);

    let stamps: Vec<Time> = (1..=10)
        .map(|k| time_from_secs(10.0 + k as f64 * dt))
        .collect();
    let good_js = |t: &Time| joint_state(t, &s.q);
    let good_w = |t: &Time| wrench_msg(t, s.side, &s.reading);
    let good_r = |t: &Time| reference_msg(t, &r);
    // t1: a NaN joint angle of this arm.
    let mut js = good_js(&stamps[0]);
    let i = js.name.iter().position(|n| n == "left_elbow_bend").unwrap();
    js.position[i] = f64::NAN;
    peer.send(js, good_w(&stamps[0]), good_r(&stamps[0]));
    // t2: only the right arm's joints.
    let mut js = good_js(&stamps[1]);
    js.name.truncate(7);
    js.position.truncate(7);
    js.velocity.truncate(7);
    js.effort.truncate(7);
    assert!(js.name.iter().all(|n| n.starts_with("right_")));
    peer.send(js, good_w(&stamps[1]), good_r(&stamps[1]));
    // t3: a NaN in the reference's position, and an infinite force.
    let mut rm = good_r(&stamps[2]);
    rm.pose.position.z = f64::NAN;
    let mut wm = good_w(&stamps[2]);
    wm.wrench.force.y = f64::INFINITY;
    peer.send(good_js(&stamps[2]), wm, rm);
    for (k, t) in stamps[..3].iter().enumerate() {
        let got = peer
            .state_at(t, Duration::from_secs(5))
            .unwrap_or_else(|| panic!("no hold for bad input {k}:\n{}", child.log_text()));
        assert!(all_finite(&got), "{got:?}");
        // Held: the last targets, at rest.
        close(
            &got.theta_m,
            previous.theta_m.as_slice(),
            0.0,
            "held theta_m",
        );
        assert!(got.theta_m_dot.iter().all(|v| *v == 0.0));
    }
    assert!(child.exited().is_none(), "{}", child.log_text());

    // t4: good again; the core stepped only for t0 and t4.
    let t4 = &stamps[3];
    let rmsg = good_r(t4);
    peer.send(good_js(t4), good_w(t4), rmsg.clone());
    let got = peer
        .state_at(t4, Duration::from_secs(5))
        .unwrap_or_else(|| panic!("no state after the bad ones:\n{}", child.log_text()));
    let out = s.core.step(&as_received(&rmsg), &s.reading, &s.q[0], dt);
    same_as_core(&got, &out, s.side, "after bad inputs");

    // Inputs stamped before t4 (t0) are ignored: no answer.
    peer.send(good_js(&t0), good_w(&t0), good_r(&t0));
    assert!(peer.state_at(&t0, Duration::from_millis(500)).is_none());
    // t5 still works.
    let t5 = &stamps[4];
    peer.send(good_js(t5), good_w(t5), good_r(t5));
    assert!(
        peer.state_at(t5, Duration::from_secs(5)).is_some(),
        "{}",
        child.log_text()
    );

    // Finite nonsense, one kind per stamp, each implausible for this arm (its description's
    // limits, the sensor's range, the workspace): held like the NaNs. t6: a joint at 1e6 rad;
    // t7: a 1e12 N force; t8: a reference 1e6 m away; t9: a quaternion of norm 2.
    let mut js = good_js(&stamps[5]);
    js.position[i] = 1e6;
    peer.send(js, good_w(&stamps[5]), good_r(&stamps[5]));
    let mut wm = good_w(&stamps[6]);
    wm.wrench.force.x = 1e12;
    peer.send(good_js(&stamps[6]), wm, good_r(&stamps[6]));
    let mut rm = good_r(&stamps[7]);
    rm.pose.position.x = 1e6;
    peer.send(good_js(&stamps[7]), good_w(&stamps[7]), rm);
    let mut rm = good_r(&stamps[8]);
    rm.pose.orientation.w *= 2.0;
    rm.pose.orientation.x *= 2.0;
    rm.pose.orientation.y *= 2.0;
    rm.pose.orientation.z *= 2.0;
    peer.send(good_js(&stamps[8]), good_w(&stamps[8]), rm);
    for (k, t) in stamps[5..9].iter().enumerate() {
        let got = peer
            .state_at(t, Duration::from_secs(5))
            .unwrap_or_else(|| panic!("no hold for nonsense {k}:\n{}", child.log_text()));
        assert!(all_finite(&got), "{got:?}");
        assert!(got.theta_m_dot.iter().all(|v| *v == 0.0));
    }
    // A complete set stamped 1000 s after the node's clock: refused as from the future (no
    // answer), and it does not make the real stamps after it stale.
    let future = time_from_secs(secs_from_time(&pneumarm_node::time::wall_now()) + 1000.0);
    peer.send(good_js(&future), good_w(&future), good_r(&future));
    assert!(peer.state_at(&future, Duration::from_millis(500)).is_none());
    let t10 = &stamps[9];
    peer.send(good_js(t10), good_w(t10), good_r(t10));
    assert!(
        peer.state_at(t10, Duration::from_secs(5)).is_some(),
        "no state after the future stamp:\n{}",
        child.log_text()
    );

    let (status, log) = child.terminate();
    eprintln!("impedance_controller's log:\n{log}");
    assert!(status.success(), "exited with {status}:\n{log}");
    assert!(log.contains("holds 7,"), "{log}");
    assert!(
        log.contains("rejected joint_states 3 wrench 2 reference 3,"),
        "{log}"
    );
    assert!(log.contains("out of order 3, future 3,"), "{log}");
    for kind in [
        "(not finite)",
        "(missing name)",
        "(implausible)",
        "(not a rotation)",
        "(stamp in the future)",
    ] {
        assert!(log.contains(kind), "{kind}: {log}");
    }
    assert_no_own_errors(&log);
}

#[test]
fn real_time_steps_on_the_simulated_clock_and_holds_when_inputs_go_stale() {
    let domain = IMPEDANCE_NODE.claim();
    let mut child = NodeProcess::start(
        IMPEDANCE,
        &domain,
        &[],
        &[
            "-r",
            "__ns:=/right_arm",
            "-p",
            "use_sim_time:=true",
            "-p",
            "wait_for_bridge:=false",
        ],
    );
    let node = peer_node(domain.id(), "/right_arm");
    let peer = Peer::new(&node);
    let clock = node.publisher::<Clock>("/clock", qos::clock()).unwrap();
    let s = setup(Side::Right);

    // Simulated time from 50 s at the wall clock's pace; inputs every 10 ms until 52 s, then
    // none (the clock goes on).
    let sim0 = 50.0;
    let wall0 = Instant::now();
    let mut last_input = 0.0;
    let mut got: Vec<ImpedanceState> = Vec::new();
    loop {
        let now = sim0 + wall0.elapsed().as_secs_f64();
        clock
            .publish(Clock {
                clock: time_from_secs(now),
            })
            .unwrap();
        if now < sim0 + 2.0 && now - last_input >= 0.01 {
            let stamp = time_from_secs(now);
            // At rest where the hand is (a moving one would start the model off y_d, as the
            // first reference the node sees is a later one than the first sent).
            let r = moving(&s.start, 0.0, s.f_star);
            peer.send(
                joint_state(&stamp, &s.q),
                wrench_msg(&stamp, s.side, &s.reading),
                reference_msg(&stamp, &r),
            );
            last_input = now;
        }
        got.extend(peer.state.take_all());
        assert!(child.exited().is_none(), "exited:\n{}", child.log_text());
        if now > sim0 + 3.0 {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let (status, log) = child.terminate();
    eprintln!("impedance_controller's log:\n{log}");
    assert!(status.success(), "exited with {status}:\n{log}");
    assert!(got.len() > 50, "{} states:\n{log}", got.len());
    let stamps: Vec<f64> = got
        .iter()
        .map(|m| secs_from_time(&m.header.stamp))
        .collect();
    for w in stamps.windows(2) {
        let d = w[1] - w[0];
        assert!(d > 0.0 && d < 0.2, "stamps {} then {}", w[0], w[1]);
    }
    let mean = (stamps.last().unwrap() - stamps[0]) / (stamps.len() - 1) as f64;
    assert!((0.009..0.02).contains(&mean), "mean period {mean}");
    // Stamped with the simulated clock; none once the inputs are older than 0.1 s.
    assert!(stamps[0] >= sim0, "{}", stamps[0]);
    let stop = *stamps.last().unwrap();
    assert!(
        stop <= last_input + 0.1 + 0.03,
        "stepped at {stop}, inputs until {last_input}"
    );
    for m in &got {
        assert!(all_finite(m));
        assert_eq!(m.joint_names, Side::Right.joint_names().to_vec());
        assert!(m.y_e.iter().all(|e| e.abs() < 1e-9), "{:?}", m.y_e);
        // θ_m stays near the measured joints (it moves only in the null space).
        let dq = (JointVector::from_column_slice(&m.theta_m) - s.q[1]).amax();
        assert!(dq < 0.5, "{dq}");
    }
    let holds: u64 = log
        .split("holds ")
        .nth(1)
        .and_then(|r| r.split(',').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no hold count:\n{log}"));
    assert!(holds >= 30, "{holds} holds:\n{log}");
    assert!(log.contains("holding at t ="), "{log}");
    assert_no_own_errors(&log);
}

fn config_failure(ros_args: &[&str]) -> String {
    let domain = IMPEDANCE_NODE.claim();
    let mut child = NodeProcess::start(IMPEDANCE, &domain, &[], ros_args);
    let (status, log) = child.wait_exit(WAIT);
    assert_eq!(status.code(), Some(2), "{log}");
    log
}

#[test]
fn bad_parameters_exit_with_code_2_naming_file_node_and_key() {
    // A wrong-length vector on the command line.
    let log = config_failure(&[
        "-r",
        "__ns:=/left_arm",
        "-p",
        "mass:=[100.0, 750.0, 5000.0]",
    ]);
    assert!(log.contains("command line (-p mass:="), "{log}");
    assert!(log.contains("node /left_arm/impedance_controller"), "{log}");
    assert!(log.contains("key mass"), "{log}");

    // A negative damping in a parameters file.
    let path = std::env::temp_dir().join(format!(
        "pneumarm_impedance_bad_{}.yaml",
        std::process::id()
    ));
    let yaml = pneumarm_impedance::params::DEFAULT_YAML
        .replace("damping: [900.0, 2130.0", "damping: [-900.0, 2130.0");
    assert_ne!(yaml, pneumarm_impedance::params::DEFAULT_YAML);
    std::fs::write(&path, yaml).unwrap();
    let log = config_failure(&[
        "-r",
        "__ns:=/right_arm",
        "--params-file",
        path.to_str().unwrap(),
    ]);
    let _ = std::fs::remove_file(&path);
    assert!(log.contains(path.to_str().unwrap()), "{log}");
    assert!(
        log.contains("node /right_arm/impedance_controller"),
        "{log}"
    );
    assert!(log.contains("key damping"), "{log}");
    assert!(log.contains("-900"), "{log}");

    // A node's own parameter out of range.
    let log = config_failure(&["-r", "__ns:=/left_arm", "-p", "input_timeout_s:=-1.0"]);
    assert!(log.contains("key input_timeout_s"), "{log}");

    // No namespace: no section for /impedance_controller.
    let log = config_failure(&[]);
    assert!(
        log.contains("node impedance_controller: no controller parameters"),
        "{log}"
    );
    assert!(log.contains("__ns:=/left_arm"), "{log}");
}

#[test]
fn help_prints_usage() {
    let out = Command::new(env!("CARGO_BIN_EXE_impedance_controller"))
        .arg("--help")
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.starts_with("usage: impedance_controller"), "{text}");
    assert!(text.contains("--lock-step") && text.contains("input_timeout_s"));
}
