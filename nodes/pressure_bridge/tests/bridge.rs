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

/// A bridge that never gets a command holds its initial set points (e.g. the pressures that
/// hold the arm at start) for vent_timeout, then vents to P0.
#[test]
fn a_bridge_without_commands_holds_then_vents() {
    let p = BridgeParams::shipped();
    let start = [p.p0_pa + 10_000.0; CHAMBERS];
    let mut b = PressureBridge::new(p.clone(), &start);
    let mut be = RecordingBackend::default();
    let dt = 0.01;
    let mut t = 0.0;
    while t < p.vent_timeout_s - dt {
        b.update(t, dt, &mut be);
        assert_eq!(*b.setpoints(), start);
        t += dt;
    }
    for _ in 0..10 {
        t += dt;
        b.update(t, dt, &mut be);
    }
    assert_eq!(b.mode(), Mode::Venting);
    assert!(b.setpoints()[0] < start[0]);
}
