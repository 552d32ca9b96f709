//! The `pressure_bridge` binary as a ROS 2 node: started as a child process, localhost only,
//! on a domain of this test's own, fed chamber pressures and pressure commands (in parts, as
//! several SAC processes send them) by this test process; its set points are checked against
//! the core run here on the same commands. Every wait is bounded; the child is killed by its
//! PID if a test fails.

use std::process::Command;
use std::time::{Duration, Instant};

use pneumarm_bridge::{BridgeParams, PressureBridge, RecordingBackend, CHAMBERS, CYLINDERS};
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::pneumarm_msgs::{BridgeState, ChamberPressures, PressureCommand};
use pneumarm_interfaces::std_msgs::Header;
use pneumarm_node::time::{secs_from_time, time_from_secs};
use pneumarm_node::{qos, DdsConfig, Node, Publisher, RosArgs, Subscription};
use pneumarm_testkit::domain::BRIDGE_NODE;
use pneumarm_testkit::{assert_no_own_errors, NodeProcess};

const WAIT: Duration = Duration::from_secs(15);
const BRIDGE: &str = env!("CARGO_BIN_EXE_pressure_bridge");

fn header(stamp: &Time) -> Header {
    Header {
        stamp: stamp.clone(),
        frame_id: String::new(),
    }
}

fn chamber_names() -> Vec<String> {
    let mut out = Vec::new();
    for side in ["left_", "right_"] {
        for (j, lines) in [(1, 2), (2, 4), (3, 4), (4, 4)] {
            for k in 1..=lines {
                out.push(format!("{side}s{j}_p{k}"));
            }
        }
    }
    out
}

fn cylinder_names() -> Vec<String> {
    ["left_", "right_"]
        .iter()
        .flat_map(|s| (1..=7).map(move |n| format!("{s}c{n}")))
        .collect()
}

/// Chamber pressures P0 ∓ ΔPc per cylinder, plant order, listed in reverse (the node picks
/// by name).
fn pressures_msg(stamp: &Time, p: &[f64; CHAMBERS]) -> ChamberPressures {
    ChamberPressures {
        header: header(stamp),
        name: chamber_names().into_iter().rev().collect(),
        pressure_pa: p.iter().rev().copied().collect(),
    }
}

fn from_delta_p(p0: f64, dp: &[f64; CYLINDERS]) -> [f64; CHAMBERS] {
    std::array::from_fn(|i| {
        if i % 2 == 0 {
            p0 - dp[i / 2]
        } else {
            p0 + dp[i / 2]
        }
    })
}

/// The set points of a message in plant order.
fn in_plant_order(m: &ChamberPressures) -> [f64; CHAMBERS] {
    let names = chamber_names();
    assert_eq!(m.name.len(), CHAMBERS);
    std::array::from_fn(|i| {
        let j = m.name.iter().position(|n| *n == names[i]).expect("chamber");
        m.pressure_pa[j]
    })
}

struct Fake<'n> {
    left: Publisher<'n, PressureCommand>,
    right: Publisher<'n, PressureCommand>,
    pressures: Publisher<'n, ChamberPressures>,
    setpoints: Subscription<'n, ChamberPressures>,
    state: Subscription<'n, BridgeState>,
}

fn fake_node(domain: u16) -> Node {
    Node::builder("fake_sac")
        .args(RosArgs::parse(["--ros-args"]).unwrap())
        .dds(DdsConfig::localhost(domain))
        .build()
        .unwrap()
}

impl<'n> Fake<'n> {
    fn new(node: &'n Node) -> Fake<'n> {
        Fake {
            left: node
                .publisher("/left_arm/pressure_command", qos::ros_default())
                .unwrap(),
            right: node
                .publisher("/right_arm/pressure_command", qos::ros_default())
                .unwrap(),
            pressures: node
                .publisher("/chamber_pressures", qos::ros_default())
                .unwrap(),
            setpoints: node
                .subscription("/pressure_setpoints", qos::ros_default())
                .unwrap(),
            state: node
                .subscription("/pressure_bridge/state", qos::ros_default())
                .unwrap(),
        }
    }

    /// Sends ΔPc for stamp t: the left arm whole, the right arm in two parts (as two SAC
    /// processes would), in reverse cylinder order within each part.
    fn command(&self, stamp: &Time, dp: &[f64; CYLINDERS]) {
        let names = cylinder_names();
        let part = |range: std::ops::Range<usize>| PressureCommand {
            header: header(stamp),
            cylinder: range.clone().rev().map(|i| names[i].clone()).collect(),
            delta_p_pa: range.rev().map(|i| dp[i]).collect(),
        };
        self.left.publish(part(0..7)).unwrap();
        self.right.publish(part(10..14)).unwrap();
        self.right.publish(part(7..10)).unwrap();
    }
}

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

fn assert_close(got: &[f64; CHAMBERS], want: &[f64; CHAMBERS], at: &str) {
    for i in 0..CHAMBERS {
        assert!(
            (got[i] - want[i]).abs() <= 1e-6,
            "{at}: chamber {i}: {} vs {}",
            got[i],
            want[i]
        );
    }
}

#[test]
fn lock_step_set_points_follow_merged_commands_and_bad_ones_are_refused() {
    let domain = BRIDGE_NODE.claim();
    let mut child = NodeProcess::start(BRIDGE, &domain, &["--lock-step"], &[]);
    let node = fake_node(domain.id());
    let fake = Fake::new(&node);
    let params = BridgeParams::shipped();
    let p0 = params.p0_pa;
    let initial = from_delta_p(p0, &std::array::from_fn(|c| 1_000.0 * c as f64));
    let mut core = PressureBridge::new(params.clone(), &initial);
    let mut rec = RecordingBackend::default();
    let dp_at = |k: u32| -> [f64; CYLINDERS] {
        std::array::from_fn(|c| 20_000.0 * ((k as f64 * 0.3 + c as f64).sin()))
    };
    let stamp_of = |k: u32| time_from_secs(2.0 + 0.01 * k as f64);

    // t0, sent again until answered (before discovery, messages may be lost).
    let t0 = stamp_of(0);
    let start = Instant::now();
    let first = loop {
        assert!(
            start.elapsed() < WAIT,
            "no set points:\n{}",
            child.log_text()
        );
        assert!(child.exited().is_none(), "{}", child.log_text());
        fake.pressures
            .publish(pressures_msg(&t0, &initial))
            .unwrap();
        fake.command(&t0, &dp_at(0));
        let deadline = Instant::now() + Duration::from_millis(300);
        if let Some(m) = stamped(&fake.setpoints, &t0, |m| &m.header.stamp, deadline) {
            break m;
        }
    };
    core.command(&dp_at(0), 2.0).unwrap();
    let want = core.update(2.0, 0.01, &mut rec);
    assert_close(&in_plant_order(&first), &want, "t0");
    // Within the rate limit the set points are P0 ∓ ΔPc.
    assert_close(&want, &from_delta_p(p0, &dp_at(0)), "eq. 13");

    let mut t_prev = 2.0;
    let mut step = |k: u32, dp: &[f64; CYLINDERS], core: &mut PressureBridge| {
        let stamp = stamp_of(k);
        fake.command(&stamp, dp);
        let deadline = Instant::now() + Duration::from_secs(5);
        let m = stamped(&fake.setpoints, &stamp, |m| &m.header.stamp, deadline)
            .unwrap_or_else(|| panic!("no set points for {k}:\n{}", child.log_text()));
        let s = stamped(&fake.state, &stamp, |m| &m.header.stamp, deadline).expect("state");
        let t = secs_from_time(&stamp);
        let _ = core.command(dp, t);
        let want = core.update(t, t - t_prev, &mut rec);
        t_prev = t;
        assert_close(&in_plant_order(&m), &want, &format!("step {k}"));
        (m, s)
    };
    for k in 1..=20 {
        let (m, s) = step(k, &dp_at(k), &mut core);
        assert_close(&in_plant_order(&m), &from_delta_p(p0, &dp_at(k)), "eq. 13");
        assert_eq!(s.mode, BridgeState::ACTIVE);
        assert_eq!(s.accepted, k as u64 + 1);
    }
    // NaN, out of range, names and values of different lengths: each message refused whole
    // before it is merged, so stamps 21, 22 and 23 never complete; stamp 24 does.
    let mut bad = dp_at(21);
    bad[9] = f64::NAN;
    fake.command(&stamp_of(21), &bad);
    let mut bad = dp_at(22);
    bad[3] = 1.0e6;
    fake.command(&stamp_of(22), &bad);
    let names = cylinder_names();
    fake.left
        .publish(PressureCommand {
            header: header(&stamp_of(23)),
            cylinder: names[..7].to_vec(),
            delta_p_pa: vec![0.0; 6],
        })
        .unwrap();
    fake.right
        .publish(PressureCommand {
            header: header(&stamp_of(23)),
            cylinder: names[7..].to_vec(),
            delta_p_pa: vec![0.0; 7],
        })
        .unwrap();
    let (m, s) = step(24, &dp_at(24), &mut core);
    assert_eq!(s.rejected, 3, "{s:?}");
    assert_eq!(s.mode, BridgeState::ACTIVE);
    assert_eq!(s.setpoints_pa.len(), CHAMBERS);
    assert_eq!(m.header.stamp, stamp_of(24));
    assert!(
        fake.setpoints
            .take_all()
            .iter()
            .all(|m| [21, 22, 23].iter().all(|k| m.header.stamp != stamp_of(*k))),
        "set points for a refused stamp"
    );
    // A second writer on the left topic, NaN for the same stamp as the real command (first
    // and after it): refused alone; the real command goes through (no denial of service).
    let nan_writer = |k: u32| PressureCommand {
        header: header(&stamp_of(k)),
        cylinder: vec!["left_c1".into()],
        delta_p_pa: vec![f64::NAN],
    };
    fake.left.publish(nan_writer(25)).unwrap();
    let (m, s) = step(25, &dp_at(25), &mut core);
    assert_close(&in_plant_order(&m), &from_delta_p(p0, &dp_at(25)), "t25");
    fake.left.publish(nan_writer(26)).unwrap();
    let (m, s2) = step(26, &dp_at(26), &mut core);
    assert_close(&in_plant_order(&m), &from_delta_p(p0, &dp_at(26)), "t26");
    assert_eq!((s.rejected, s2.rejected), (4, 5), "{s2:?}");
    // The right topic may not command the left arm.
    fake.right
        .publish(PressureCommand {
            header: header(&stamp_of(27)),
            cylinder: vec!["left_c1".into()],
            delta_p_pa: vec![0.0],
        })
        .unwrap();
    let (_, s) = step(27, &dp_at(27), &mut core);
    assert_eq!(s.rejected, 6, "{s:?}");
    assert!(child.exited().is_none(), "{}", child.log_text());
    let (status, log) = child.terminate();
    eprintln!("pressure_bridge's log:\n{log}");
    assert!(status.success(), "{status}: {log}");
    assert!(log.contains("stopping: updates"), "{log}");
    for kind in [
        "(not finite)",
        "(out of range)",
        "(wrong length)",
        "(other arm)",
    ] {
        assert!(log.contains(kind), "{kind}: {log}");
    }
    assert_no_own_errors(&log);
}

#[test]
fn real_time_starts_bumpless_then_holds_and_vents_to_p0_when_commands_stop() {
    let domain = BRIDGE_NODE.claim();
    let mut child = NodeProcess::start(BRIDGE, &domain, &[], &[]);
    let node = fake_node(domain.id());
    let fake = Fake::new(&node);
    let params = BridgeParams::shipped();
    let p0 = params.p0_pa;
    let dp: [f64; CYLINDERS] = std::array::from_fn(|c| 20_000.0 + 1_000.0 * c as f64);
    let initial = from_delta_p(p0, &dp);

    // Pressures and commands (the measured ΔPc, so the set points stay) every 10 ms until
    // set points have come for 1 s.
    let start = Instant::now();
    let mut got: Vec<ChamberPressures> = Vec::new();
    let mut states: Vec<BridgeState> = Vec::new();
    let mut first_at: Option<Instant> = None;
    let mut sent = std::collections::BTreeSet::new();
    while first_at.is_none_or(|t| t.elapsed() < Duration::from_secs(1)) {
        assert!(
            start.elapsed() < WAIT,
            "no set points:\n{}",
            child.log_text()
        );
        let now = pneumarm_node::time::wall_now();
        fake.pressures
            .publish(pressures_msg(&now, &initial))
            .unwrap();
        fake.command(&now, &dp);
        sent.insert((now.sec, now.nanosec));
        let new = fake.setpoints.take_all();
        if !new.is_empty() && first_at.is_none() {
            first_at = Some(Instant::now());
        }
        got.extend(new);
        states.extend(fake.state.take_all());
        std::thread::sleep(Duration::from_millis(10));
    }
    // Bumpless: the first set points are the measured pressures, and stay.
    assert_close(&in_plant_order(&got[0]), &initial, "first set points");
    for m in &got {
        assert_close(&in_plant_order(m), &initial, "while commanded");
    }
    // Each complete command goes to the valves at once, stamped with it (not on the next
    // tick of the bridge's own timer, which would add up to a period to the loop's delay).
    let forwarded = got
        .iter()
        .filter(|m| sent.contains(&(m.header.stamp.sec, m.header.stamp.nanosec)))
        .count();
    assert!(
        forwarded * 10 >= got.len() * 9,
        "{forwarded} of {} set points stamped as a command",
        got.len()
    );
    let last_active = states.last().expect("states").clone();
    assert_eq!(last_active.mode, BridgeState::ACTIVE, "{last_active:?}");
    assert!(last_active.accepted > 10, "{last_active:?}");

    // Commands stop: HOLDING, then VENTING, set points ramping to P0.
    let stopped = Instant::now();
    let mut modes = Vec::new();
    let mut last_sp: Option<[f64; CHAMBERS]> = None;
    loop {
        assert!(
            stopped.elapsed() < Duration::from_secs(8),
            "not vented: modes {modes:?}, set points {last_sp:?}"
        );
        for s in fake.state.take_all() {
            if modes.last() != Some(&s.mode) {
                modes.push(s.mode);
            }
        }
        for m in fake.setpoints.take_all() {
            let sp = in_plant_order(&m);
            if let Some(prev) = last_sp {
                for i in 0..CHAMBERS {
                    // Never away from P0 once the commands have stopped.
                    assert!((sp[i] - p0).abs() <= (prev[i] - p0).abs() + 1e-6);
                }
            }
            last_sp = Some(sp);
        }
        if last_sp.is_some_and(|sp| sp.iter().all(|p| (p - p0).abs() < 1e-6)) {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    // Venting took at least the vent timeout and about max|ΔPc| / vent rate.
    assert!(stopped.elapsed().as_secs_f64() >= params.vent_timeout_s);
    let modes: Vec<u8> = modes
        .into_iter()
        .skip_while(|m| *m == BridgeState::ACTIVE)
        .collect();
    assert_eq!(modes, vec![BridgeState::HOLDING, BridgeState::VENTING]);
    std::thread::sleep(Duration::from_millis(100));
    let s = fake.state.take_all().pop().expect("state");
    assert_eq!(
        (s.holds, s.vents),
        (last_active.holds + 1, last_active.vents + 1),
        "{s:?}"
    );
    assert!(child.exited().is_none());
    let (status, log) = child.terminate();
    eprintln!("pressure_bridge's log:\n{log}");
    assert!(status.success(), "{status}: {log}");
    assert!(log.contains("stopping: updates"), "{log}");
    assert_no_own_errors(&log);
}

/// Real time, one arm's controller goes silent while the other's commands go on: the bridge
/// holds `hold_timeout_s` after the silent arm's last command (within three periods of tick
/// and transport), not later. The other arm's newer parts are merged with the silent arm's
/// last ones while those are fresh, but they do not restart the watchdog: it counts from the
/// last moment every cylinder had been commanded.
#[test]
fn real_time_holds_on_time_when_one_arm_goes_silent() {
    let domain = BRIDGE_NODE.claim();
    let mut child = NodeProcess::start(BRIDGE, &domain, &[], &[]);
    let node = fake_node(domain.id());
    let fake = Fake::new(&node);
    let params = BridgeParams::shipped();
    let dp: [f64; CYLINDERS] = std::array::from_fn(|c| 15_000.0 + 500.0 * c as f64);
    let initial = from_delta_p(params.p0_pa, &dp);
    let names = cylinder_names();
    let right_only = |stamp: &Time| PressureCommand {
        header: header(stamp),
        cylinder: names[7..].to_vec(),
        delta_p_pa: dp[7..].to_vec(),
    };
    let start = Instant::now();
    let mut first_at: Option<Instant> = None;
    let mut states: Vec<BridgeState> = Vec::new();
    // Both arms until set points have come for 0.5 s.
    let mut last_left = None;
    while first_at.is_none_or(|t| t.elapsed() < Duration::from_millis(500)) {
        assert!(
            start.elapsed() < WAIT,
            "no set points:\n{}",
            child.log_text()
        );
        let now = pneumarm_node::time::wall_now();
        fake.pressures
            .publish(pressures_msg(&now, &initial))
            .unwrap();
        fake.command(&now, &dp);
        last_left = Some(now);
        if !fake.setpoints.take_all().is_empty() && first_at.is_none() {
            first_at = Some(Instant::now());
        }
        states.extend(fake.state.take_all());
        std::thread::sleep(Duration::from_millis(10));
    }
    assert_eq!(states.last().map(|s| s.mode), Some(BridgeState::ACTIVE));
    let last_left = secs_from_time(&last_left.unwrap());
    // Then the right arm alone, for a second.
    let silent = Instant::now();
    let mut holding: Option<f64> = None;
    while silent.elapsed() < Duration::from_secs(1) {
        let now = pneumarm_node::time::wall_now();
        fake.pressures
            .publish(pressures_msg(&now, &initial))
            .unwrap();
        fake.right.publish(right_only(&now)).unwrap();
        for s in fake.state.take_all() {
            assert_ne!(s.mode, BridgeState::VENTING, "vented within a second");
            if s.mode == BridgeState::HOLDING && holding.is_none() {
                holding = Some(secs_from_time(&s.header.stamp));
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let holding = holding.expect("the bridge never held with one arm silent");
    let after = holding - last_left;
    eprintln!(
        "HOLDING {:.1} ms after the left arm's last command (hold_timeout_s {} s)",
        after * 1e3,
        params.hold_timeout_s
    );
    assert!(
        after >= params.hold_timeout_s - 0.002 && after <= params.hold_timeout_s + 0.03,
        "HOLDING {after} s after the silent arm's last command"
    );
    let (status, log) = child.terminate();
    assert!(status.success(), "{status}: {log}");
    assert_no_own_errors(&log);
}

/// Lock-step with an emergency stop: `/emergency_stop` true turns the state to STOPPED while
/// the set points for every complete stamp still come (the plant keeps advancing), ramping to
/// P0 at the vent rate though commands go on; false restarts from the chamber pressures
/// published after it, and the commands are followed again from there, rate-limited.
#[test]
fn lock_step_emergency_stop_vents_keeps_stepping_and_resumes_from_measured() {
    let domain = BRIDGE_NODE.claim();
    let mut child = NodeProcess::start(BRIDGE, &domain, &["--lock-step"], &[]);
    let node = fake_node(domain.id());
    let fake = Fake::new(&node);
    let estop: Publisher<'_, pneumarm_interfaces::std_msgs::Bool> = node
        .publisher("/emergency_stop", qos::ros_default())
        .unwrap();
    let params = BridgeParams::shipped();
    let p0 = params.p0_pa;
    let dt = 0.01;
    let dp = [100_000.0; CYLINDERS];
    let stamp_of = |k: u32| time_from_secs(5.0 + dt * k as f64);
    let mut k = 0;
    // One lock-step round: pressures and commands for stamp k; the set points and state for
    // it (None while the bridge has not started).
    let round = |k: u32, pressures: &[f64; CHAMBERS], wait: Duration| {
        let stamp = stamp_of(k);
        fake.pressures
            .publish(pressures_msg(&stamp, pressures))
            .unwrap();
        fake.command(&stamp, &dp);
        let deadline = Instant::now() + wait;
        let m = stamped(&fake.setpoints, &stamp, |m| &m.header.stamp, deadline)?;
        let s = stamped(&fake.state, &stamp, |m| &m.header.stamp, deadline).expect("state");
        Some((in_plant_order(&m), s))
    };
    let start = Instant::now();
    let at_p0 = [p0; CHAMBERS];
    while round(k, &at_p0, Duration::from_millis(300)).is_none() {
        assert!(
            start.elapsed() < WAIT,
            "no set points:\n{}",
            child.log_text()
        );
        k += 1;
    }
    // Commanded: P0 ∓ ΔPc within a few rate-limited steps.
    let mut last = None;
    for _ in 0..10 {
        k += 1;
        last = round(k, &at_p0, WAIT);
    }
    let (sp, s) = last.expect("set points");
    assert_eq!(s.mode, BridgeState::ACTIVE);
    assert_close(&sp, &from_delta_p(p0, &dp), "commanded");

    // Stop: sent every round until the state says so; set points still come every round.
    let mut stopped = Vec::new();
    while stopped.len() < 60 {
        estop
            .publish(pneumarm_interfaces::std_msgs::Bool { data: true })
            .unwrap();
        k += 1;
        let (sp, s) = round(k, &at_p0, WAIT)
            .unwrap_or_else(|| panic!("no set points while stopping:\n{}", child.log_text()));
        if s.mode == BridgeState::STOPPED {
            stopped.push(sp);
        } else {
            assert!(stopped.is_empty(), "STOPPED did not latch: {s:?}");
            assert!(k < 200, "never STOPPED:\n{}", child.log_text());
        }
    }
    let step = params.vent_rate_pa_per_s * dt;
    let mut prev = from_delta_p(p0, &dp);
    for sp in &stopped {
        for i in 0..CHAMBERS {
            let moved = (prev[i] - p0).abs() - (sp[i] - p0).abs();
            assert!(moved > 0.0 || (sp[i] - p0).abs() < 1e-6, "toward P0");
            assert!(
                moved <= step + 1e-6,
                "at the vent rate: {moved} Pa in {dt} s"
            );
        }
        prev = *sp;
    }
    assert!(
        stopped[59].iter().all(|p| (p - p0).abs() < 1e-6),
        "at P0 after 0.6 s stopped: {:?}",
        stopped[59]
    );

    // Release, then measured pressures away from P0: the restart takes them.
    let measured: [f64; CHAMBERS] = std::array::from_fn(|i| p0 + 500.0 * (i as f64 - 14.0));
    let mut resumed = None;
    for _ in 0..100 {
        estop
            .publish(pneumarm_interfaces::std_msgs::Bool { data: false })
            .unwrap();
        k += 1;
        let (sp, s) = round(k, &measured, WAIT).expect("set points");
        if s.mode == BridgeState::ACTIVE {
            resumed = Some(sp);
            break;
        }
        assert_eq!(s.mode, BridgeState::STOPPED);
        assert_close(&sp, &at_p0, "still stopped");
    }
    let sp = resumed.unwrap_or_else(|| panic!("never released:\n{}", child.log_text()));
    let target = from_delta_p(p0, &dp);
    let rate_step = params.rate_limit_pa_per_s * dt;
    for i in 0..CHAMBERS {
        let want = measured[i] + (target[i] - measured[i]).clamp(-rate_step, rate_step);
        assert!(
            (sp[i] - want).abs() < 1e-6,
            "chamber {i}: {} after the release, want {want} (from the measured {})",
            sp[i],
            measured[i]
        );
    }
    let (status, log) = child.terminate();
    eprintln!("pressure_bridge's log:\n{log}");
    assert!(status.success(), "{status}: {log}");
    assert!(log.contains("emergency stops 1"), "{log}");
    assert_no_own_errors(&log);
}

#[test]
fn an_unknown_backend_or_bad_value_exits_2_naming_the_key() {
    let domain = BRIDGE_NODE.claim();
    for (args, key) in [
        (["-p", "backend:=valve_boards"], "key backend"),
        (["-p", "p0_pa:=1.0"], "key p0_pa"),
        (["-p", "vent_rate_pa_per_s:=x"], "key vent_rate_pa_per_s"),
    ] {
        let mut child = NodeProcess::start(BRIDGE, &domain, &[], &args);
        let (status, log) = child.wait_exit(Duration::from_secs(10));
        assert_eq!(status.code(), Some(2), "{args:?}: {log}");
        assert!(log.contains(key), "{args:?}: {log}");
        assert!(log.contains("node pressure_bridge"), "{log}");
    }
    let out = Command::new(env!("CARGO_BIN_EXE_pressure_bridge"))
        .arg("--help")
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("/pressure_setpoints"));
}

/// Real time under sim time, and the plant freezes: `/clock` stops at 5 s and the commands
/// with it. The watchdog runs on the wall clock, so the bridge still holds, then vents, in
/// the wall time its parameters say (hold after `hold_timeout_s`, vent after `vent_timeout_s`).
#[test]
fn real_time_watchdog_fires_on_the_wall_clock_when_the_simulated_clock_stops() {
    use pneumarm_interfaces::rosgraph_msgs::Clock;
    let domain = BRIDGE_NODE.claim();
    let mut child = NodeProcess::start(BRIDGE, &domain, &[], &["-p", "use_sim_time:=true"]);
    let node = fake_node(domain.id());
    let fake = Fake::new(&node);
    let clock = node.publisher::<Clock>("/clock", qos::clock()).unwrap();
    let params = BridgeParams::shipped();
    let dp = [30_000.0; CYLINDERS];
    let initial = from_delta_p(params.p0_pa, &dp);
    // Simulated time runs with the commands until set points have come for 0.5 s.
    let start = Instant::now();
    let mut first_at: Option<Instant> = None;
    let mut k = 0u32;
    let mut stamp = time_from_secs(4.0);
    while first_at.is_none_or(|t| t.elapsed() < Duration::from_millis(500)) {
        assert!(
            start.elapsed() < WAIT,
            "no set points:\n{}",
            child.log_text()
        );
        stamp = time_from_secs(4.0 + 0.01 * k as f64);
        clock
            .publish(Clock {
                clock: stamp.clone(),
            })
            .unwrap();
        fake.pressures
            .publish(pressures_msg(&stamp, &initial))
            .unwrap();
        fake.command(&stamp, &dp);
        if !fake.setpoints.take_all().is_empty() && first_at.is_none() {
            first_at = Some(Instant::now());
        }
        k += 1;
        std::thread::sleep(Duration::from_millis(10));
    }
    // Frozen: /clock stays where it was, no more commands.
    let frozen = Instant::now();
    let mut modes: Vec<(u8, f64)> = Vec::new();
    while frozen.elapsed().as_secs_f64() < params.vent_timeout_s + 0.5 {
        clock
            .publish(Clock {
                clock: stamp.clone(),
            })
            .unwrap();
        for s in fake.state.take_all() {
            if modes.last().map(|m| m.0) != Some(s.mode) {
                modes.push((s.mode, frozen.elapsed().as_secs_f64()));
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let seq: Vec<u8> = modes
        .iter()
        .map(|m| m.0)
        .skip_while(|m| *m == BridgeState::ACTIVE)
        .collect();
    assert_eq!(
        seq,
        vec![BridgeState::HOLDING, BridgeState::VENTING],
        "{modes:?}"
    );
    let at = |mode| modes.iter().find(|m| m.0 == mode).map(|m| m.1).unwrap();
    let (hold, vent) = (at(BridgeState::HOLDING), at(BridgeState::VENTING));
    assert!(
        hold >= params.hold_timeout_s - 0.02 && hold < params.hold_timeout_s + 0.1,
        "holding after {hold} s"
    );
    assert!(
        vent >= params.vent_timeout_s - 0.02 && vent < params.vent_timeout_s + 0.2,
        "venting after {vent} s"
    );
    let (status, log) = child.terminate();
    assert!(status.success(), "{status}: {log}");
    assert_no_own_errors(&log);
}
