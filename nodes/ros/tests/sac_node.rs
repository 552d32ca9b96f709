//! The `sac_controller` binary as a ROS 2 node: started as a child process, localhost only, on
//! a domain of this test's own, fed joint states, impedance states and chamber pressures by
//! this test process; its pressure commands are checked against the core run here on the
//! same inputs (with the same bumpless preset). Every wait is bounded; the child is killed by
//! its PID if a test fails.

use std::time::{Duration, Instant};

use nalgebra::SVector;
use pneumarm_description::Side;
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::pneumarm_msgs::{
    BridgeState, ChamberPressures, ImpedanceState, PressureCommand, SacState,
};
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::Header;
use pneumarm_node::time::time_from_secs;
use pneumarm_node::{qos, DdsConfig, Node, Publisher, RosArgs, Subscription};
use pneumarm_sac::{ArmInput, ArmSac, SacConfig, SacInput};
use pneumarm_testkit::domain::SAC_NODE;
use pneumarm_testkit::{assert_no_own_errors, NodeProcess};

const SAC: &str = env!("CARGO_BIN_EXE_sac_controller");
const WAIT: Duration = Duration::from_secs(15);
const P0: f64 = 493_325.0;

fn header(stamp: &Time) -> Header {
    Header {
        stamp: stamp.clone(),
        frame_id: String::new(),
    }
}

/// Joint angles and rates of the left arm at step k (the right arm's are listed first, at
/// other values: the node picks by name).
fn joints_at(k: u32) -> ([f64; 7], [f64; 7]) {
    let t = k as f64 * 0.01;
    (
        std::array::from_fn(|i| 0.1 * i as f64 - 0.2 + 0.03 * (3.0 * t + i as f64).sin()),
        std::array::from_fn(|i| 0.09 * (3.0 * t + i as f64).cos()),
    )
}

fn targets_at(k: u32) -> ([f64; 7], [f64; 7]) {
    let t = k as f64 * 0.01;
    (
        std::array::from_fn(|i| 0.1 * i as f64 - 0.15 + 0.02 * t),
        [0.02; 7],
    )
}

/// The impedance controller's joint torque feedforward at step k, N·m.
fn feedforward_at(k: u32) -> [f64; 7] {
    let t = k as f64 * 0.01;
    std::array::from_fn(|i| 2.0 * i as f64 - 5.0 + t)
}

fn joint_state(stamp: &Time, q: &[f64; 7], qd: &[f64; 7]) -> JointState {
    let mut name = Vec::new();
    let mut position = Vec::new();
    let mut velocity = Vec::new();
    for side in [Side::Right, Side::Left] {
        for (i, n) in side.joint_names().into_iter().enumerate() {
            name.push(n);
            let (p, v) = if side == Side::Left {
                (q[i], qd[i])
            } else {
                (-1.0, 0.5)
            };
            position.push(p);
            velocity.push(v);
        }
    }
    JointState {
        header: header(stamp),
        effort: vec![0.0; name.len()],
        name,
        position,
        velocity,
    }
}

fn impedance_state(stamp: &Time, qm: &[f64; 7], qmd: &[f64; 7], ff: &[f64; 7]) -> ImpedanceState {
    // Listed in reverse: the node picks by name.
    let names = Side::Left.joint_names();
    ImpedanceState {
        header: header(stamp),
        joint_names: names.iter().rev().cloned().collect(),
        theta_m: qm.iter().rev().copied().collect(),
        theta_m_dot: qmd.iter().rev().copied().collect(),
        joint_torque_feedforward: ff.iter().rev().copied().collect(),
        ..Default::default()
    }
}

/// ΔPc per left cylinder at the take-over.
fn measured_delta_p() -> [f64; 7] {
    std::array::from_fn(|c| 12_000.0 * c as f64 - 30_000.0)
}

/// Both arms' chambers in plant order: the left at P0 ∓ ΔPc, the right at P0.
fn chamber_pressures(stamp: &Time) -> ChamberPressures {
    let dp = measured_delta_p();
    let mut name = Vec::new();
    let mut pressure_pa = Vec::new();
    for side in Side::BOTH {
        let mut c = 0;
        for (j, lines) in [(1, 2), (2, 4), (3, 4), (4, 4)] {
            for k in 1..=lines {
                name.push(format!("{}s{j}_p{k}", side.prefix()));
                let d = if side == Side::Left { dp[c / 2] } else { 0.0 };
                pressure_pa.push(if c % 2 == 0 { P0 - d } else { P0 + d });
                c += 1;
            }
        }
    }
    ChamberPressures {
        header: header(stamp),
        name,
        pressure_pa,
    }
}

struct Fake<'n> {
    joints: Publisher<'n, JointState>,
    impedance: Publisher<'n, ImpedanceState>,
    pressures: Publisher<'n, ChamberPressures>,
    commands: Subscription<'n, PressureCommand>,
    states: Subscription<'n, SacState>,
}

fn fake_node(domain: u16) -> Node {
    Node::builder("fake_inputs")
        .args(RosArgs::parse(["--ros-args"]).unwrap())
        .dds(DdsConfig::localhost(domain))
        .build()
        .unwrap()
}

impl<'n> Fake<'n> {
    fn new(node: &'n Node) -> Fake<'n> {
        Fake {
            joints: node.publisher("/joint_states", qos::ros_default()).unwrap(),
            impedance: node
                .publisher("/left_arm/impedance_state", qos::ros_default())
                .unwrap(),
            pressures: node
                .publisher("/chamber_pressures", qos::ros_default())
                .unwrap(),
            commands: node
                .subscription("/left_arm/pressure_command", qos::ros_default())
                .unwrap(),
            states: node
                .subscription("/left_arm/sac_state", qos::ros_default())
                .unwrap(),
        }
    }

    fn send(&self, k: u32, stamp: &Time) {
        let (q, qd) = joints_at(k);
        let (qm, qmd) = targets_at(k);
        self.joints.publish(joint_state(stamp, &q, &qd)).unwrap();
        self.impedance
            .publish(impedance_state(stamp, &qm, &qmd, &feedforward_at(k)))
            .unwrap();
    }
}

/// Takes from `sub` into `all` until a message stamped `t` comes (returned), within
/// `deadline`.
fn stamped<T: pneumarm_interfaces::RosMessage + Clone>(
    sub: &Subscription<'_, T>,
    all: &mut Vec<T>,
    t: &Time,
    stamp: impl Fn(&T) -> &Time,
    deadline: Instant,
) -> Option<T> {
    loop {
        while let Some(m) = sub.take() {
            all.push(m.clone());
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

/// The core as the node runs it: the left arm, preset to the measured ΔPc.
fn expected_core() -> ArmSac {
    let mut sac = ArmSac::new(SacConfig::shipped().arm(Side::Left)).unwrap();
    assert!(sac.preset_output(&measured_delta_p()));
    sac
}

fn input_at(k: u32) -> ArmInput {
    let (theta, theta_dot) = joints_at(k);
    let (theta_m, theta_m_dot) = targets_at(k);
    ArmInput {
        theta,
        theta_dot,
        theta_m,
        theta_m_dot,
        torque_feedforward: feedforward_at(k),
    }
}

fn check_command(msg: &PressureCommand, names: &[&str], expected: &[f64], at: &str) {
    assert_eq!(
        msg.cylinder,
        names.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
        "{at}"
    );
    assert_eq!(msg.delta_p_pa.len(), expected.len(), "{at}");
    for (g, e) in msg.delta_p_pa.iter().zip(expected) {
        assert!(g.is_finite(), "{at}: {:?}", msg.delta_p_pa);
        assert!(
            (g - e).abs() <= 1e-6,
            "{at}: {:?} vs {expected:?}",
            msg.delta_p_pa
        );
    }
}

/// Sends the inputs for stamp t0 (and the chamber pressures) until the node answers.
fn first_answer(
    fake: &Fake<'_>,
    child: &mut NodeProcess,
    t0: &Time,
    all: &mut Vec<PressureCommand>,
) -> PressureCommand {
    let start = Instant::now();
    loop {
        assert!(
            start.elapsed() < WAIT,
            "no answer to the first inputs:\n{}",
            child.log_text()
        );
        assert!(child.exited().is_none(), "exited:\n{}", child.log_text());
        fake.pressures.publish(chamber_pressures(t0)).unwrap();
        fake.send(0, t0);
        let deadline = Instant::now() + Duration::from_millis(300);
        if let Some(m) = stamped(&fake.commands, all, t0, |m| &m.header.stamp, deadline) {
            return m;
        }
    }
}

#[test]
fn lock_step_publishes_one_command_per_stamp_equal_to_the_core_with_the_preset() {
    let domain = SAC_NODE.claim();
    let mut child = NodeProcess::start(
        SAC,
        &domain,
        &["--lock-step"],
        // Alone, without a pressure bridge: stepping whatever it would say.
        &[
            "-r",
            "__ns:=/left_arm",
            "-p",
            "arm:=left",
            "-p",
            "wait_for_bridge:=false",
        ],
    );
    let node = fake_node(domain.id());
    let fake = Fake::new(&node);
    let mut core = expected_core();
    let names = [
        "left_c1", "left_c2", "left_c3", "left_c4", "left_c5", "left_c6", "left_c7",
    ];
    let stamp_of = |k: u32| time_from_secs(5.0 + 0.01 * k as f64);

    let mut all = Vec::new();
    let mut states = Vec::new();
    let first = first_answer(&fake, &mut child, &stamp_of(0), &mut all);
    let o = core.step(&input_at(0), 0.01);
    check_command(&first, &names, &o.delta_p_pa, "t0");
    // The preset: the first output is (nearly) the measured ΔPc, not zero.
    for (g, m) in o.delta_p_pa.iter().zip(measured_delta_p()) {
        assert!((g - m).abs() < 5_000.0, "{:?}", o.delta_p_pa);
    }
    let st = stamped(
        &fake.states,
        &mut states,
        &stamp_of(0),
        |m| &m.header.stamp,
        Instant::now() + Duration::from_secs(5),
    )
    .expect("sac_state for t0");
    assert_eq!(
        st.subsystems
            .iter()
            .map(|s| s.subsystem)
            .collect::<Vec<_>>(),
        vec![1, 2, 3, 4]
    );
    assert_eq!(
        st.subsystems[1].joint_names,
        ["left_shoulder_bend", "left_shoulder_roll"]
    );
    assert_eq!(
        (st.subsystems[1].gain_rows, st.subsystems[1].gain_cols),
        (2, 6)
    );
    assert_eq!(st.subsystems[1].gain_i.len(), 12);
    assert_eq!(st.subsystems[2].u, first.delta_p_pa[3..5].to_vec());

    // Then one step per stamp, each answered before the next; every one matches the core.
    for k in 1..=40 {
        let stamp = stamp_of(k);
        fake.send(k, &stamp);
        let deadline = Instant::now() + Duration::from_secs(5);
        let m = stamped(
            &fake.commands,
            &mut all,
            &stamp,
            |m| &m.header.stamp,
            deadline,
        )
        .unwrap_or_else(|| panic!("no command for step {k}:\n{}", child.log_text()));
        let o = core.step(&input_at(k), 0.01);
        check_command(&m, &names, &o.delta_p_pa, &format!("step {k}"));
        let s = stamped(
            &fake.states,
            &mut states,
            &stamp,
            |m| &m.header.stamp,
            deadline,
        )
        .expect("sac_state");
        assert_eq!(s.subsystems[0].u, vec![o.delta_p_pa[0]]);
        assert_eq!(s.subsystems[0].e, vec![o.s1.e[0]]);
    }
    // A stamp older than the last processed is ignored.
    fake.send(3, &stamp_of(3));
    std::thread::sleep(Duration::from_millis(300));
    all.extend(fake.commands.take_all());
    let mut stamps: Vec<(i32, u32)> = all
        .iter()
        .map(|m| (m.header.stamp.sec, m.header.stamp.nanosec))
        .collect();
    let n = stamps.len();
    stamps.dedup();
    assert_eq!(stamps.len(), n, "a stamp answered twice");
    assert_eq!(n, 41, "one command per stamp");
    assert!(child.exited().is_none());
    let (status, log) = child.terminate();
    eprintln!("sac_controller's log:\n{log}");
    assert!(status.success(), "exited with {status}:\n{log}");
    assert!(log.contains("stopping: steps 41"), "{log}");
    assert_no_own_errors(&log);
}

/// The bridge's state for stamp `t`: `mode`, the left arm's chambers at P0 ∓ ΔPc of
/// [`bridge_delta_p`], the right's at P0.
fn bridge_state(t: &Time, mode: u8) -> BridgeState {
    let dp = bridge_delta_p();
    let mut setpoints_pa = Vec::new();
    for side in Side::BOTH {
        for c in 0..14 {
            let d = if side == Side::Left { dp[c / 2] } else { 0.0 };
            setpoints_pa.push(if c % 2 == 0 { P0 - d } else { P0 + d });
        }
    }
    BridgeState {
        header: header(t),
        mode,
        setpoints_pa,
        ..Default::default()
    }
}

/// The ΔPc the bridge's set points apply to the left arm (not the measured ones).
fn bridge_delta_p() -> [f64; 7] {
    std::array::from_fn(|c| 8_000.0 * c as f64 - 20_000.0)
}

/// Beside a real-time plant (a clock, no `--no-clock`) the node waits for the bridge: while
/// the bridge's state says HOLDING it commands the ΔPc the bridge's set points apply and
/// publishes no `sac_state` (tracking: nothing integrated or adapted); once the state says
/// ACTIVE it steps, its first command is the applied ΔPc (bumpless), and every command is
/// the core's after the same tracking (`ArmSac::track`, then `step`).
#[test]
fn waiting_for_the_bridge_it_tracks_its_set_points_then_takes_over_bumplessly() {
    let domain = SAC_NODE.claim();
    let mut child = NodeProcess::start(
        SAC,
        &domain,
        &["--lock-step"],
        &["-r", "__ns:=/left_arm", "-p", "arm:=left"],
    );
    let node = fake_node(domain.id());
    let fake = Fake::new(&node);
    let bridge = node
        .publisher::<BridgeState>("/pressure_bridge/state", qos::ros_default())
        .unwrap();
    let names = [
        "left_c1", "left_c2", "left_c3", "left_c4", "left_c5", "left_c6", "left_c7",
    ];
    let stamp_of = |k: u32| time_from_secs(5.0 + 0.01 * k as f64);
    let applied = bridge_delta_p();
    // HOLDING from before the first input on.
    for _ in 0..50 {
        bridge
            .publish(bridge_state(&stamp_of(0), BridgeState::HOLDING))
            .unwrap();
        std::thread::sleep(Duration::from_millis(10));
    }
    let (mut all, mut states) = (Vec::new(), Vec::new());
    let first = first_answer(&fake, &mut child, &stamp_of(0), &mut all);
    let tracked_measured = |m: &PressureCommand| {
        m.delta_p_pa
            .iter()
            .zip(measured_delta_p())
            .all(|(g, e)| (g - e).abs() <= 1e-6)
    };
    // The bridge's state could have come after the first inputs: then the measured ΔPc.
    if !tracked_measured(&first) {
        check_command(&first, &names, &applied, "t0");
    }
    const HOLDING_UNTIL: u32 = 20;
    for k in 1..=HOLDING_UNTIL {
        let stamp = stamp_of(k);
        bridge
            .publish(bridge_state(&stamp, BridgeState::HOLDING))
            .unwrap();
        fake.send(k, &stamp);
        let m = stamped(
            &fake.commands,
            &mut all,
            &stamp,
            |m| &m.header.stamp,
            Instant::now() + Duration::from_secs(5),
        )
        .unwrap_or_else(|| panic!("no command for {k}:\n{}", child.log_text()));
        if k > 5 || !tracked_measured(&m) {
            check_command(&m, &names, &applied, &format!("tracking, {k}"));
        }
    }
    std::thread::sleep(Duration::from_millis(200));
    states.extend(fake.states.take_all());
    assert!(
        states.is_empty(),
        "no sac_state while tracking: {}",
        states.len()
    );

    // ACTIVE: it steps, from the applied ΔPc on, as the core does after tracking.
    let mut core = ArmSac::new(SacConfig::shipped().arm(Side::Left)).unwrap();
    assert!(core.preset_output(&measured_delta_p()));
    assert_eq!(core.track(&applied), Some(applied));
    bridge
        .publish(bridge_state(
            &stamp_of(HOLDING_UNTIL + 1),
            BridgeState::ACTIVE,
        ))
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    for k in HOLDING_UNTIL + 1..=HOLDING_UNTIL + 20 {
        let stamp = stamp_of(k);
        bridge
            .publish(bridge_state(&stamp, BridgeState::ACTIVE))
            .unwrap();
        fake.send(k, &stamp);
        let deadline = Instant::now() + Duration::from_secs(5);
        let m = stamped(
            &fake.commands,
            &mut all,
            &stamp,
            |m| &m.header.stamp,
            deadline,
        )
        .unwrap_or_else(|| panic!("no command for {k}:\n{}", child.log_text()));
        let o = core.step(&input_at(k), 0.01);
        if k == HOLDING_UNTIL + 1 {
            for (g, e) in o.delta_p_pa.iter().zip(applied) {
                assert!((g - e).abs() < 1e-6, "bumpless: {:?}", o.delta_p_pa);
            }
        }
        check_command(&m, &names, &o.delta_p_pa, &format!("step {k}"));
        stamped(
            &fake.states,
            &mut states,
            &stamp,
            |m| &m.header.stamp,
            deadline,
        )
        .unwrap_or_else(|| panic!("no sac_state for {k}"));
    }
    let (status, log) = child.terminate();
    eprintln!("sac_controller's log:\n{log}");
    assert!(status.success(), "exited with {status}:\n{log}");
    assert!(log.contains("the pressure bridge is HOLDING"), "{log}");
    assert!(log.contains("taking over bumplessly"), "{log}");
    assert!(log.contains("stopping: steps 20,"), "{log}");
    assert!(log.contains("take-overs 1,"), "{log}");
    assert_no_own_errors(&log);
}

#[test]
fn one_subsystem_commands_only_its_cylinders_and_survives_nan_joint_states() {
    let domain = SAC_NODE.claim();
    let mut child = NodeProcess::start(
        SAC,
        &domain,
        &["--lock-step"],
        &[
            "-r",
            "__ns:=/left_arm",
            "-p",
            "arm:=left",
            "-p",
            "subsystems:=[2]",
            "-p",
            "wait_for_bridge:=false",
        ],
    );
    let node = fake_node(domain.id());
    let fake = Fake::new(&node);
    let diagnostics = node
        .subscription::<pneumarm_interfaces::diagnostic_msgs::DiagnosticArray>(
            "/diagnostics",
            qos::reliable(10),
        )
        .unwrap();
    let mut core = expected_core();
    let stamp_of = |k: u32| time_from_secs(0.01 * k as f64);
    let step2 = |core: &mut ArmSac, k: u32| {
        let i = input_at(k);
        let p = |v: &[f64; 7]| SVector::<f64, 2>::new(v[1], v[2]);
        core.actuators[0]
            .step(
                &SacInput {
                    theta: p(&i.theta),
                    theta_dot: p(&i.theta_dot),
                    theta_m: p(&i.theta_m),
                    theta_m_dot: p(&i.theta_m_dot),
                    torque_feedforward: p(&i.torque_feedforward),
                },
                0.01,
            )
            .delta_p_pa
    };
    let mut all = Vec::new();
    let first = first_answer(&fake, &mut child, &stamp_of(0), &mut all);
    let o = step2(&mut core, 0);
    check_command(&first, &["left_c2", "left_c3"], o.as_slice(), "t0");
    for k in 1..=5 {
        fake.send(k, &stamp_of(k));
        let m = stamped(
            &fake.commands,
            &mut all,
            &stamp_of(k),
            |m| &m.header.stamp,
            Instant::now() + Duration::from_secs(5),
        )
        .expect("command");
        check_command(
            &m,
            &["left_c2", "left_c3"],
            step2(&mut core, k).as_slice(),
            "k",
        );
    }
    // A NaN joint state (and a joint state without the arm's names) for stamp 6: rejected,
    // no step; stamp 7 is answered as if 6 had not been.
    let (mut q, qd) = joints_at(6);
    q[1] = f64::NAN;
    fake.joints
        .publish(joint_state(&stamp_of(6), &q, &qd))
        .unwrap();
    let mut no_names = joint_state(&stamp_of(6), &q, &qd);
    no_names.name.truncate(7);
    no_names.position.truncate(7);
    no_names.velocity.truncate(7);
    fake.joints.publish(no_names).unwrap();
    let (qm, qmd) = targets_at(6);
    fake.impedance
        .publish(impedance_state(&stamp_of(6), &qm, &qmd, &feedforward_at(6)))
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    fake.send(7, &stamp_of(7));
    let m = stamped(
        &fake.commands,
        &mut all,
        &stamp_of(7),
        |m| &m.header.stamp,
        Instant::now() + Duration::from_secs(5),
    )
    .unwrap_or_else(|| panic!("no command after the NaN:\n{}", child.log_text()));
    check_command(
        &m,
        &["left_c2", "left_c3"],
        step2(&mut core, 7).as_slice(),
        "after NaN",
    );
    // Finite nonsense for stamp 8: joints at 1e6 rad, θ_m at 1e6 rad. Implausible for this
    // arm (its description's limits): rejected, no step.
    let (mut q, qd) = joints_at(8);
    q[2] = 1e6;
    fake.joints
        .publish(joint_state(&stamp_of(8), &q, &qd))
        .unwrap();
    let (mut qm, qmd) = targets_at(8);
    qm[2] = 1e6;
    fake.impedance
        .publish(impedance_state(&stamp_of(8), &qm, &qmd, &feedforward_at(8)))
        .unwrap();
    // A complete pair stamped 1000 s after the node's clock: refused as from the future, so
    // it does not make every real stamp after it stale.
    let future = time_from_secs(
        pneumarm_node::time::secs_from_time(&pneumarm_node::time::wall_now()) + 1000.0,
    );
    fake.send(8, &future);
    std::thread::sleep(Duration::from_millis(300));
    fake.send(9, &stamp_of(9));
    let m = stamped(
        &fake.commands,
        &mut all,
        &stamp_of(9),
        |m| &m.header.stamp,
        Instant::now() + Duration::from_secs(5),
    )
    .unwrap_or_else(|| panic!("no command after the nonsense:\n{}", child.log_text()));
    check_command(
        &m,
        &["left_c2", "left_c3"],
        step2(&mut core, 9).as_slice(),
        "after the nonsense",
    );
    assert!(
        all.iter()
            .all(|m| m.delta_p_pa.iter().all(|v| v.is_finite())
                && m.header.stamp != stamp_of(6)
                && m.header.stamp != stamp_of(8)
                && m.header.stamp != future),
        "{all:?}"
    );
    // The counters by kind on /diagnostics, as ROS 2 tools read them (once a second).
    let deadline = Instant::now() + Duration::from_secs(3);
    let mut counted = None;
    while counted.is_none() && Instant::now() < deadline {
        for a in diagnostics.take_all() {
            for st in a
                .status
                .iter()
                .filter(|s| s.name == "/left_arm/sac_controller")
            {
                let get = |k: &str| {
                    st.values
                        .iter()
                        .find(|v| v.key == k)
                        .map(|v| v.value.clone())
                };
                if get("rejected joint_states implausible").as_deref() == Some("1") {
                    counted = Some((
                        st.level,
                        get("future stamps"),
                        get("rejected impedance_state implausible"),
                    ));
                }
            }
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let (level, future, implausible) = counted.expect("the counters on /diagnostics");
    assert_eq!(
        level,
        pneumarm_interfaces::diagnostic_msgs::DiagnosticStatus::WARN
    );
    assert_eq!(future.as_deref(), Some("2"));
    assert_eq!(implausible.as_deref(), Some("1"));
    assert!(child.exited().is_none(), "{}", child.log_text());
    let (status, log) = child.terminate();
    assert!(status.success(), "{log}");
    assert!(log.contains("rejected joint states 3"), "{log}");
    assert!(log.contains("impedance states 1,"), "{log}");
    assert!(log.contains("future stamps 2,"), "{log}");
    assert!(log.contains("(implausible)"), "{log}");
    assert_no_own_errors(&log);
}

#[test]
fn bad_parameters_exit_2_naming_the_key() {
    let domain = SAC_NODE.claim();
    let dir = std::env::temp_dir();
    let bad_file = dir.join(format!("pneumarm_sac_bad_{}.yaml", std::process::id()));
    std::fs::write(
        &bad_file,
        "/**:\n  ros__parameters:\n    left:\n      s3:\n        sigma_per_s: -1.0\n",
    )
    .unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                "-p".into(),
                "arm:=left".into(),
                "-p".into(),
                "left.s2.sigma_per_s:=-0.5".into(),
            ],
            "left.s2.sigma_per_s",
        ),
        (vec!["-p".into(), "arm:=middle".into()], "key arm"),
        (vec![], "key arm"),
        (
            vec![
                "-p".into(),
                "arm:=left".into(),
                "-p".into(),
                "subsystems:=[2, 5]".into(),
            ],
            "key subsystems",
        ),
        (
            vec![
                "-p".into(),
                "arm:=right".into(),
                "-p".into(),
                "compensator.s2.k:=[1.0]".into(),
            ],
            "compensator.s2.k",
        ),
        (
            vec![
                "-p".into(),
                "arm:=left".into(),
                "-p".into(),
                "left.s1.gain:=1.0".into(),
            ],
            "left.s1.gain",
        ),
        (
            vec![
                "-p".into(),
                "arm:=left".into(),
                "--params-file".into(),
                bad_file.display().to_string(),
            ],
            "left.s3.sigma_per_s",
        ),
    ];
    for (args, key) in cases {
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let mut child = NodeProcess::start(SAC, &domain, &[], &refs);
        let (status, log) = child.wait_exit(Duration::from_secs(10));
        assert_eq!(status.code(), Some(2), "{args:?}: {log}");
        assert!(log.contains(key), "{args:?}: {log}");
        assert!(log.contains("node sac_controller"), "{args:?}: {log}");
        if key.contains("s3") {
            assert!(log.contains("pneumarm_sac_bad_"), "names the file: {log}");
        }
    }
    let _ = std::fs::remove_file(&bad_file);
}
