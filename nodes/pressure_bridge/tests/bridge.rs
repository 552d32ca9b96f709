//! The bridge core: eq. (13), limits, refusals and the watchdog.

use pneumarm_bridge::{
    BridgeParams, CommandError, Mode, PressureBridge, RecordingBackend, CHAMBERS, CYLINDERS,
};

fn bridge() -> (PressureBridge, BridgeParams) {
    let p = BridgeParams::shipped();
    (PressureBridge::new(p.clone(), &[p.p0_pa; CHAMBERS]), p)
}

/// A command ΔPc gives P1 = P0 − ΔPc and P2 = P0 + ΔPc on its cylinder (eq. 13), reached at
/// the rate limit.
#[test]
fn commands_map_to_chamber_pairs_by_eq_13() {
    let (mut b, p) = bridge();
    let mut be = RecordingBackend::default();
    let mut cmd = [0.0; CYLINDERS];
    cmd[3] = 50_000.0;
    cmd[10] = -120_000.0;
    b.command(&cmd, 0.0).unwrap();
    let dt = 0.01;
    for k in 1..=10 {
        b.update(k as f64 * dt, dt, &mut be);
    }
    let sp = b.setpoints();
    assert_eq!(sp[6], p.p0_pa - 50_000.0);
    assert_eq!(sp[7], p.p0_pa + 50_000.0);
    assert_eq!(sp[20], p.p0_pa + 120_000.0);
    assert_eq!(sp[21], p.p0_pa - 120_000.0);
    // Rate: the first update moves at most rate·dt.
    let first = be.sent[0].1;
    assert!((first[21] - p.p0_pa).abs() <= p.rate_limit_pa_per_s * dt + 1e-9);
    assert_eq!(be.sent.len(), 10);
}

/// NaN, infinite, wrong-length and out-of-range commands are refused and counted; the set
/// points stay where they were.
#[test]
fn bad_commands_are_refused_and_counted() {
    let (mut b, p) = bridge();
    let mut be = RecordingBackend::default();
    let good = [1000.0; CYLINDERS];
    b.command(&good, 0.0).unwrap();
    b.update(0.01, 0.01, &mut be);
    let before = *b.setpoints();
    let mut nan = good;
    nan[2] = f64::NAN;
    let mut inf = good;
    inf[4] = f64::NEG_INFINITY;
    let mut big = good;
    big[1] = p.max_delta_p_pa * 1.01;
    assert_eq!(
        b.command(&good[..13], 0.02),
        Err(CommandError::WrongLength(13))
    );
    assert_eq!(b.command(&nan, 0.02), Err(CommandError::NotFinite(2)));
    assert_eq!(b.command(&inf, 0.02), Err(CommandError::NotFinite(4)));
    assert!(matches!(
        b.command(&big, 0.02),
        Err(CommandError::OutOfRange { index: 1, .. })
    ));
    assert_eq!(b.counters().rejected, 4);
    b.update(0.02, 0.01, &mut be);
    assert_eq!(*b.setpoints(), before);
    assert!(b.setpoints().iter().all(|v| v.is_finite()));
}

/// The watchdog: a gap longer than hold_timeout holds the set points; one longer than
/// vent_timeout ramps every chamber to P0 (balanced cylinders, no torque) at the vent rate;
/// a new command resumes without a jump.
#[test]
fn watchdog_holds_then_vents_to_p0() {
    let (mut b, p) = bridge();
    let mut be = RecordingBackend::default();
    let cmd = [200_000.0; CYLINDERS];
    let dt = 0.01;
    let mut t = 0.0;
    for _ in 0..20 {
        b.command(&cmd, t).unwrap();
        t += dt;
        b.update(t, dt, &mut be);
    }
    let engaged = *b.setpoints();
    assert_eq!(engaged[1], p.p0_pa + 200_000.0);
    // Commands stop.
    let last_cmd = t - dt;
    let mut saw_hold = false;
    while t < last_cmd + p.vent_timeout_s - dt {
        t += dt;
        b.update(t, dt, &mut be);
        if t - last_cmd > p.hold_timeout_s + 1e-9 {
            assert_eq!(b.mode(), Mode::Holding);
            assert_eq!(*b.setpoints(), engaged, "held unchanged");
            saw_hold = true;
        }
    }
    assert!(saw_hold);
    for _ in 0..400 {
        t += dt;
        let before = *b.setpoints();
        b.update(t, dt, &mut be);
        assert_eq!(b.mode(), Mode::Venting);
        for (a, c) in before.iter().zip(b.setpoints()) {
            assert!(
                (a - c).abs() <= p.vent_rate_pa_per_s * dt + 1e-9,
                "ramps, no jump"
            );
        }
    }
    assert!(
        b.setpoints().iter().all(|v| (v - p.p0_pa).abs() < 1e-6),
        "every chamber at P0"
    );
    assert_eq!(b.counters().holds, 1);
    assert_eq!(b.counters().vents, 1);
    // A command resumes from P0, rate-limited.
    b.command(&cmd, t).unwrap();
    b.update(t + dt, dt, &mut be);
    assert_eq!(b.mode(), Mode::Active);
    assert!((b.setpoints()[1] - p.p0_pa).abs() <= p.rate_limit_pa_per_s * dt + 1e-9);
}

/// A bridge that never gets a command holds its initial set points (the pressures that hold
/// the arm at start) and does not vent, however long none comes: no controller has gone.
/// After its first command, silence vents as always; after a release, the rule starts again.
#[test]
fn a_bridge_without_commands_holds_until_the_first_and_vents_only_after_one() {
    let p = BridgeParams::shipped();
    let start = [p.p0_pa + 10_000.0; CHAMBERS];
    let mut b = PressureBridge::new(p.clone(), &start);
    let mut be = RecordingBackend::default();
    let dt = 0.01;
    let mut t = 0.0;
    while t < 5.0 * p.vent_timeout_s {
        b.update(t, dt, &mut be);
        assert_eq!(*b.setpoints(), start, "at {t} s");
        if t > p.hold_timeout_s + dt {
            assert_eq!(b.mode(), Mode::Holding, "at {t} s");
        }
        t += dt;
    }
    assert!(!b.commanded());
    assert_eq!(b.counters().vents, 0);
    // One command, then silence: hold, then vent.
    b.command(&[0.0; CYLINDERS], t).unwrap();
    assert!(b.commanded());
    let commanded_at = t;
    while t < commanded_at + p.vent_timeout_s + 10.0 * dt {
        t += dt;
        b.update(t, dt, &mut be);
    }
    assert_eq!(b.mode(), Mode::Venting);
    assert_eq!(b.counters().vents, 1);
    // Stopped and released: no command since, so it holds the measured pressures again.
    b.emergency_stop();
    b.update(t, dt, &mut be);
    let measured = *b.setpoints();
    b.release(&measured);
    assert!(!b.commanded());
    let released_at = t;
    while t < released_at + 3.0 * p.vent_timeout_s {
        t += dt;
        b.update(t, dt, &mut be);
    }
    assert_eq!(b.mode(), Mode::Holding);
    assert_eq!(*b.setpoints(), measured);
    assert_eq!(b.counters().vents, 1);
}

/// The emergency stop ramps every chamber to P0 exactly as venting does (same rate, same
/// goal) while commands keep coming, ignores those commands (counted, not refused), latches
/// through a repeated stop and through the watchdog, and after release restarts from the
/// pressures measured then: the first update is at the measured pressures moved by at most
/// rate·dt toward the next command, not a jump back to the pre-stop set points.
#[test]
fn emergency_stop_vents_ignores_commands_and_resumes_from_measured() {
    let (mut b, p) = bridge();
    let mut be = RecordingBackend::default();
    let cmd = [150_000.0; CYLINDERS];
    let dt = 0.01;
    let mut t = 0.0;
    for _ in 0..20 {
        b.command(&cmd, t).unwrap();
        t += dt;
        b.update(t, dt, &mut be);
    }
    assert_eq!(b.setpoints()[1], p.p0_pa + 150_000.0);
    let accepted = b.counters().accepted;

    // A twin that vents by its watchdog, to compare the stop's ramp with.
    let mut venting = b.clone();
    let mut tv = t;
    let vent_start = loop {
        let before = *venting.setpoints();
        tv += dt;
        venting.update(tv, dt, &mut RecordingBackend::default());
        if venting.mode() == Mode::Venting {
            break before;
        }
    };

    b.emergency_stop();
    b.emergency_stop();
    assert!(b.stopped());
    assert_eq!(
        b.counters().stops,
        1,
        "a repeated stop is not counted again"
    );
    let mut sp = *b.setpoints();
    assert_eq!(
        sp, vent_start,
        "both start the ramp from the same set points"
    );
    for k in 0..400 {
        assert_eq!(b.command(&cmd, t), Err(CommandError::Stopped));
        t += dt;
        b.update(t, dt, &mut be);
        if k > 0 {
            tv += dt;
            venting.update(tv, dt, &mut RecordingBackend::default());
        }
        assert_eq!(b.mode(), Mode::Stopped, "latched, step {k}");
        assert_eq!(
            b.setpoints(),
            venting.setpoints(),
            "the venting ramp, step {k}"
        );
        for (a, c) in sp.iter().zip(b.setpoints()) {
            assert!((a - c).abs() <= p.vent_rate_pa_per_s * dt + 1e-9);
        }
        sp = *b.setpoints();
    }
    assert!(b.setpoints().iter().all(|v| (v - p.p0_pa).abs() < 1e-6));
    let c = b.counters();
    assert_eq!(c.accepted, accepted, "no command taken while stopped");
    assert_eq!(c.ignored_while_stopped, 400);
    assert_eq!(c.rejected, 0, "ignored commands are not bad commands");
    assert_eq!(c.vents, 0, "the watchdog did not take over the stop");

    // Release: the valves (say) are somewhere else than the set points; start from there.
    let mut measured = [p.p0_pa; CHAMBERS];
    measured[5] = p.p0_pa + 30_000.0;
    measured[6] = f64::NAN;
    measured[7] = 2.0 * p.supply_pa;
    b.release(&measured);
    assert_eq!(b.mode(), Mode::Active);
    assert_eq!(b.setpoints()[5], p.p0_pa + 30_000.0);
    assert_eq!(b.setpoints()[6], p.p0_pa, "non-finite measured: P0");
    assert_eq!(b.setpoints()[7], p.supply_pa, "clamped into range");
    b.command(&cmd, t).unwrap();
    t += dt;
    b.update(t, dt, &mut be);
    let step = p.rate_limit_pa_per_s * dt;
    assert!((b.setpoints()[5] - (p.p0_pa + 30_000.0)).abs() <= step + 1e-9);
    assert!((b.setpoints()[1] - p.p0_pa).abs() <= step + 1e-9);
    for _ in 0..100 {
        b.command(&cmd, t).unwrap();
        t += dt;
        b.update(t, dt, &mut be);
    }
    assert_eq!(
        b.setpoints()[1],
        p.p0_pa + 150_000.0,
        "follows commands again"
    );
    assert_eq!(b.counters().accepted, accepted + 101);
    // A release when not stopped changes nothing.
    let before = *b.setpoints();
    b.release(&[p.p0_pa; CHAMBERS]);
    assert_eq!(*b.setpoints(), before);
}

/// Released, the watchdog starts afresh, as at start: it does not vent at once because the
/// last command was before the stop, and until a command comes it holds the measured
/// pressures; after one, silence vents in vent_timeout.
#[test]
fn release_restarts_the_watchdog() {
    let (mut b, p) = bridge();
    let mut be = RecordingBackend::default();
    let dt = 0.01;
    b.command(&[1000.0; CYLINDERS], 0.0).unwrap();
    b.update(dt, dt, &mut be);
    b.emergency_stop();
    let mut t = dt;
    for _ in 0..200 {
        t += dt;
        b.update(t, dt, &mut be);
    }
    b.release(&[p.p0_pa; CHAMBERS]);
    t += dt;
    b.update(t, dt, &mut be);
    assert_eq!(
        b.mode(),
        Mode::Active,
        "1.9 s after the last command, yet active"
    );
    let released = t;
    while t < released + p.hold_timeout_s - dt {
        t += dt;
        b.update(t, dt, &mut be);
        assert_eq!(b.mode(), Mode::Active);
    }
    // No command since the release: it holds the measured pressures as at start, however
    // long; a command, then silence, and the watchdog vents from the command on.
    while t < released + 2.0 * p.vent_timeout_s {
        t += dt;
        b.update(t, dt, &mut be);
    }
    assert_eq!(b.mode(), Mode::Holding);
    assert_eq!(*b.setpoints(), [p.p0_pa; CHAMBERS]);
    b.command(&[1000.0; CYLINDERS], t).unwrap();
    let commanded = t;
    while t < commanded + p.vent_timeout_s - dt {
        t += dt;
        b.update(t, dt, &mut be);
        assert_ne!(
            b.mode(),
            Mode::Venting,
            "{} s after the command",
            t - commanded
        );
    }
    while t < commanded + p.vent_timeout_s + 2.0 * dt {
        t += dt;
        b.update(t, dt, &mut be);
    }
    assert_eq!(b.mode(), Mode::Venting);
}

/// The declarations are the parameters: params/pressure_bridge.yaml holds exactly the
/// declared defaults, and every declared default passes the checks.
#[test]
fn the_shipped_file_holds_the_declared_defaults() {
    assert_eq!(BridgeParams::shipped(), BridgeParams::declared_defaults());
    let names: Vec<&str> = BridgeParams::PARAMS.iter().map(|p| p.name).collect();
    assert_eq!(
        names,
        [
            "atmosphere_pa",
            "supply_pa",
            "p0_pa",
            "max_delta_p_pa",
            "rate_limit_pa_per_s",
            "hold_timeout_s",
            "vent_timeout_s",
            "vent_rate_pa_per_s",
            "link_window_s",
            "link_max_missing_fraction"
        ]
    );
    assert!(BridgeParams::PARAMS.iter().all(|p| p.read_only));
    let node = pneumarm_bridge::NodeParams::declared_defaults();
    assert_eq!(node.check_ranges(), Ok(()));
    assert_eq!(node, pneumarm_bridge::NodeParams::default());
}

/// A refused value comes back as the parameter's name and the values involved.
#[test]
fn refused_parameters_hold_the_offending_values() {
    use pneumarm_bridge::CheckError;
    let p = BridgeParams::shipped();
    let e = BridgeParams {
        max_delta_p_pa: -5.0,
        ..p.clone()
    }
    .validated()
    .unwrap_err();
    assert!(
        matches!(&e, CheckError::OutOfRange { name, value, .. }
            if name == "max_delta_p_pa" && *value == -5.0),
        "{e:?}"
    );
    assert_eq!(e.to_string(), "max_delta_p_pa: -5: must be positive");
    let e = BridgeParams {
        p0_pa: 900_000.0,
        ..p.clone()
    }
    .validated()
    .unwrap_err();
    assert_eq!(
        e,
        CheckError::NotBelow {
            name: "p0_pa".into(),
            value: 900_000.0,
            bound_name: "supply_pa".into(),
            bound: p.supply_pa,
        }
    );
    let e = BridgeParams {
        vent_timeout_s: 0.01,
        ..p.clone()
    }
    .validated()
    .unwrap_err();
    assert!(
        matches!(&e, CheckError::NotAbove { name, bound_name, .. }
            if name == "vent_timeout_s" && bound_name == "hold_timeout_s"),
        "{e:?}"
    );
    let e = BridgeParams {
        link_window_s: 0.02,
        ..p.clone()
    }
    .validated()
    .unwrap_err();
    assert!(
        matches!(&e, CheckError::NotAbove { name, value, bound_name, .. }
            if name == "link_window_s" && *value == 0.02 && bound_name == "hold_timeout_s"),
        "{e:?}"
    );
    let e = BridgeParams {
        link_max_missing_fraction: 1.5,
        ..p.clone()
    }
    .validated()
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "link_max_missing_fraction: 1.5: must be in (0, 1]"
    );
    let e = BridgeParams {
        supply_pa: f64::NAN,
        ..p
    }
    .validated()
    .unwrap_err();
    assert_eq!(e.name(), "supply_pa");
    // From a file: the same, inside the library's error.
    let text = pneumarm_bridge::DEFAULT_YAML.replace("p0_pa: 493325.0", "p0_pa: 50000.0");
    match BridgeParams::from_yaml(&text) {
        Err(pneumarm_bridge::ParamError::Invalid(CheckError::NotAbove { name, value, .. })) => {
            assert_eq!((name.as_str(), value), ("p0_pa", 50_000.0))
        }
        other => panic!("{other:?}"),
    }
}

/// Runs `b` for `periods` control periods from `t0`, commanding in the periods where
/// `commanded(k)`; the time after the last.
fn run_periods(
    b: &mut PressureBridge,
    t0: f64,
    periods: usize,
    commanded: impl Fn(usize) -> bool,
    cmd: &[f64; CYLINDERS],
) -> f64 {
    let dt = 0.01;
    let mut t = t0;
    let mut be = RecordingBackend::default();
    for k in 0..periods {
        if commanded(k) {
            let _ = b.command(cmd, t);
        }
        t += dt;
        b.update(t, dt, &mut be);
    }
    t
}

/// The link supervision: one period in ten without a new command (a 10 % lossy link one way,
/// more than the 2 % link of the two-host runs shows) goes on for a minute; one in four
/// (more than the 10 % link shows) stops the bridge within the window, latched: the set points
/// ramp to P0 as in an emergency stop, commands are ignored and counted, until a release
/// starts it again.
#[test]
fn a_lossy_link_stops_the_bridge_and_vents() {
    let (mut b, p) = bridge();
    assert_eq!((p.link_window_s, p.link_max_missing_fraction), (1.0, 0.15));
    let cmd = [20_000.0; CYLINDERS];
    let t = run_periods(&mut b, 0.0, 6000, |k| k % 10 != 3, &cmd);
    assert_eq!(b.mode(), Mode::Active);
    assert_eq!(b.counters().link_stops, 0);
    assert_eq!(b.link_lost_fraction(), None);

    let mut stopped_at = None;
    let mut t = t;
    let dt = 0.01;
    let mut be = RecordingBackend::default();
    for k in 0..300 {
        if k % 4 != 0 {
            let _ = b.command(&cmd, t);
        }
        t += dt;
        b.update(t, dt, &mut be);
        if b.mode() == Mode::LinkLost && stopped_at.is_none() {
            stopped_at = Some(k);
        }
    }
    // Within one window: the window slides, so the new losses add to the old ones.
    let k = stopped_at.expect("stopped");
    assert!(k <= 100, "stopped after {k} periods");
    let f = b
        .link_lost_fraction()
        .expect("the fraction that stopped it");
    assert!(f > 0.15 && f < 0.35, "{f}");
    assert_eq!(b.counters().link_stops, 1);
    // From the stop on, every set point moves towards P0 at the venting rate, never away.
    for w in be.sent[k..].windows(2) {
        for (a, c) in w[0].1.iter().zip(&w[1].1) {
            assert!((c - a).abs() <= p.vent_rate_pa_per_s * dt + 1e-9);
            assert!((c - p.p0_pa).abs() <= (a - p.p0_pa).abs());
        }
    }
    assert!(be.sent[k].1 != be.sent[k + 5].1, "it ramps");
    let ignored = b.counters().ignored_while_stopped;
    assert!(ignored as usize >= (300 - k) / 2, "{ignored}");
    assert_eq!(b.command(&cmd, t), Err(CommandError::LinkLost));
    assert_eq!(
        b.counters().rejected,
        0,
        "ignored commands are not bad ones"
    );
    // Latched however long good commands come.
    let t = run_periods(&mut b, t, 500, |_| true, &cmd);
    assert_eq!(b.mode(), Mode::LinkLost);
    assert!(b.setpoints().iter().all(|v| (v - p.p0_pa).abs() < 1e-6));
    assert_eq!(b.counters().vents, 0, "the link's stop, not the watchdog's");

    b.release(&[p.p0_pa; CHAMBERS]);
    assert_eq!(b.mode(), Mode::Active);
    assert_eq!(b.link_lost_fraction(), None);
    run_periods(&mut b, t, 500, |_| true, &cmd);
    assert_eq!(b.mode(), Mode::Active);
    assert_eq!(b.counters().link_stops, 1);
}

/// A controller gone is the watchdog's, not a lossy link: silences of 1 s (held) and of 3 s
/// (vented), each followed by commands every period, never stop the bridge for the link.
#[test]
fn a_silent_controller_is_the_watchdogs_not_a_lost_link() {
    let (mut b, p) = bridge();
    let cmd = [20_000.0; CYLINDERS];
    let mut t = run_periods(&mut b, 0.0, 200, |_| true, &cmd);
    for (silence, expect) in [(100, Mode::Holding), (300, Mode::Venting)] {
        t = run_periods(&mut b, t, silence, |_| false, &cmd);
        assert_eq!(b.mode(), expect, "after {silence} silent periods");
        t = run_periods(&mut b, t, 300, |_| true, &cmd);
        assert_eq!(b.mode(), Mode::Active);
    }
    assert_eq!(b.counters().link_stops, 0);
    assert!(p.vent_timeout_s < 3.0 && p.vent_timeout_s > 1.0);
}
