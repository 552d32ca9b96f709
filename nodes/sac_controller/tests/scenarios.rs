//! Closed-loop scenarios: the SAC at 10 ms on the linear subsystem plant of the derived form
//! (eq. 14 without interactions: M̃ θ̈ = −V θ̇ + R̃ ΔPc + τ_d), nominal inertias from the
//! shipped URDF at the plant's initial pose (params/sac.yaml `nominal_plant`), simulated by
//! RK4 at 0.1 ms with the command held between control periods. Pressure follows its command
//! at once (Assumption 1) unless a test says otherwise.

mod support;

use nalgebra::{SVector, Vector1, Vector2};
use pneumarm_sac::{LeakTarget, SacConfig, SacSubsystem, Side, SubsystemParams};
use std::f64::consts::PI;
use support::{no_disturbance, run, Plant};

/// The shipped parameters without the Coulomb friction compensation: the linear plant here
/// has no Coulomb friction, and these scenarios are about the paper's law.
fn frictionless() -> SacConfig {
    let mut cfg = SacConfig::shipped()
        .with_paper_lead()
        .without_friction_compensation();
    for arm in [&mut cfg.left, &mut cfg.right] {
        arm.s1.friction_compensation_gain = 0.0;
        for a in &mut arm.s2_to_s4 {
            a.friction_compensation_gain = 0.0;
        }
    }
    cfg
}

/// Smooth targets for a 2-DOF actuator: bend 0.3 + 0.3 sin(πt/2), roll −0.2 + 0.2 sin(0.35πt).
fn smooth_target(t: f64) -> (SVector<f64, 2>, SVector<f64, 2>) {
    let w = 0.5 * PI;
    (
        Vector2::new(0.3 + 0.3 * (w * t).sin(), -0.2 + 0.2 * (0.7 * w * t).sin()),
        Vector2::new(0.3 * w * (w * t).cos(), 0.2 * 0.7 * w * (0.7 * w * t).cos()),
    )
}

fn actuators() -> Vec<(String, SubsystemParams<2, 6>)> {
    let cfg = frictionless();
    let mut v = Vec::new();
    for arm in Side::BOTH {
        for (k, p) in cfg.arm(arm).s2_to_s4.iter().enumerate() {
            v.push((format!("{}.s{}", arm.name(), k + 2), *p));
        }
    }
    v
}

/// (a) Model following. With the paper's gains, each 2-DOF actuator of both arms follows the
/// reference model (hence θ_m: y_r = θ_m exactly here, since the model starts on θ_m and its
/// input is held first-order) on smooth targets of 0.2–0.3 rad at 0.18–0.25 Hz. The error is
/// set by where the σ-modification balances the adaptation, |K| ≈ Γ_I e²/σ, so it is a few
/// hundredths of a rad; leaking K_I towards K(0) instead of zero keeps the initial stiffness
/// and roughly halves it. Printed: max and RMS of e = y − y_r per channel [−θ_r, θ_b] after
/// the first 5 s.
#[test]
fn output_follows_reference_model_for_smooth_targets() {
    for (name, p) in actuators() {
        for leak in [LeakTarget::Zero, LeakTarget::InitialGain] {
            let mut p = p;
            p.adaptation.leak_target = leak;
            let mut sac = SacSubsystem::new(p).unwrap();
            let mut plant = Plant::nominal(&p);
            let r = run(&mut sac, &mut plant, &smooth_target, &no_disturbance, 30.0);
            let (max, rms) = r.model_error(5.0);
            let (tmax, _) = r.tracking_error(5.0);
            println!(
                "{name} leak {leak:?}: e max [{:.4}, {:.4}] rms [{:.4}, {:.4}] rad; \
                 |θ − θ_m| max [{:.4}, {:.4}]",
                max[0], max[1], rms[0], rms[1], tmax[0], tmax[1]
            );
            assert!(max.max() < 0.08, "{name}: {max}");
            assert!(rms.max() < 0.03, "{name}: {rms}");
            // y_r = θ_m: the model-following and tracking errors agree.
            assert!(
                (tmax.max() - max.max()).abs() < 2e-3,
                "{name}: {tmax} vs {max}"
            );
            assert_eq!(sac.counters().saturated_steps, 0);
            if leak == LeakTarget::InitialGain {
                assert!(max.max() < 0.05, "{name}: {max}");
            }
        }
    }
}

/// (b) σ-modification. Under a bounded disturbance torque (a bias plus two sinusoids, about
/// 0.3 kgf/cm² worth) and the smooth targets, K_I stays bounded with the paper's σ: its
/// largest norm over 300–400 s is no larger than over 100–200 s. With σ = 0 nothing bounds
/// it: −e zᵀΓ_I has a sign-definite e² term, so |K_I| only grows (shoulder actuator s2), and
/// on the light elbow and wrist (s3, s4) the growing gain drives the sampled loop unstable
/// into saturation.
#[test]
fn sigma_modification_keeps_gains_bounded_under_bounded_disturbance() {
    let cfg = frictionless();
    for (k, p) in cfg.left.s2_to_s4.iter().enumerate() {
        let mut norms = Vec::new();
        for sigma_on in [true, false] {
            let mut p = *p;
            if !sigma_on {
                p.adaptation.sigma_per_s = 0.0;
            }
            let d = p.nominal.twin_cylinder_torque_per_pa_nm_per_pa * 2.0 * 30_000.0;
            let dist = move |t: f64, _: &SVector<f64, 2>, _: &SVector<f64, 2>| {
                Vector2::new(d * (3.1 * t).sin() + 0.5 * d, d * (1.7 * t).cos())
            };
            let mut sac = SacSubsystem::new(p).unwrap();
            let mut plant = Plant::nominal(&p);
            let r = run(&mut sac, &mut plant, &smooth_target, &dist, 400.0);
            let n: Vec<f64> = (0..4)
                .map(|q| r.max_gain_norm(100.0 * q as f64, 100.0 * (q + 1) as f64))
                .collect();
            println!(
                "left.s{} sigma {}: max |K_I| per 100 s {:.2?}, saturated steps {}",
                k + 2,
                if sigma_on {
                    p.adaptation.sigma_per_s
                } else {
                    0.0
                },
                n,
                sac.counters().saturated_steps
            );
            norms.push(n);
        }
        let (with, without) = (&norms[0], &norms[1]);
        assert!(with[3] <= with[1] * 1.02, "s{}: {with:?}", k + 2);
        assert!(with[3] < 20.0, "s{}: {with:?}", k + 2);
        // Without σ the gain keeps growing, and ends far above the σ-modified one.
        assert!(without[3] > without[1] * 1.1, "s{}: {without:?}", k + 2);
        assert!(without[3] > 3.0 * with[3], "s{}: {without:?}", k + 2);
    }
}

/// (c) Integrator against friction. A constant torque (here 0.2 kgf/cm² worth on each joint:
/// 10 N·m on the shoulder actuator, 3.2 on the elbow, 1.0 on the wrist) leaves a steady error
/// under SAC alone (i = 0), since K z must supply it from a nonzero e; D(s) with the paper's i
/// integrates it away. Two cases: holding a pose against a constant load, and a ramp
/// (0.1 and −0.05 rad/s) against Coulomb friction, constant while the joint moves one way.
/// Run with K_I leaking towards K(0) on all three actuators; with the paper's leak towards
/// zero the same holds on the wrist (s4), while s2 and s3 are covered by
/// `paper_leak_to_zero_leaves_an_unstable_integral_loop_at_rest`.
#[test]
fn integrator_removes_steady_error_of_constant_friction_torque() {
    let cfg = frictionless();
    let mut cases: Vec<(String, SubsystemParams<2, 6>)> = Vec::new();
    for (k, p) in cfg.left.s2_to_s4.iter().enumerate() {
        let mut q = *p;
        q.adaptation.leak_target = LeakTarget::InitialGain;
        cases.push((format!("left.s{} leak K(0)", k + 2), q));
    }
    cases.push(("left.s4 leak 0 (paper)".into(), cfg.left.s2_to_s4[2]));
    for (name, p) in cases {
        let f = p.nominal.twin_cylinder_torque_per_pa_nm_per_pa * 2.0 * 0.2 * 98_066.5;
        let mut steady = Vec::new();
        for with_integrator in [false, true] {
            let mut q = p;
            if !with_integrator {
                q.adaptation.integrator_gain = SVector::zeros();
            }
            // Hold against a constant load.
            let mut sac = SacSubsystem::new(q).unwrap();
            let mut plant = Plant::nominal(&q);
            let hold = |_: f64| (Vector2::new(0.3, -0.2), Vector2::zeros());
            let load = move |_: f64, _: &SVector<f64, 2>, _: &SVector<f64, 2>| Vector2::new(-f, f);
            let r = run(&mut sac, &mut plant, &hold, &load, 60.0);
            let hold_err = r.tracking_error(50.0).0.max();
            // Ramp against Coulomb friction (smoothed over 1 mrad/s).
            let mut sac = SacSubsystem::new(q).unwrap();
            let mut plant = Plant::nominal(&q);
            let ramp = |t: f64| {
                (
                    Vector2::new(-1.0 + 0.1 * t, 0.5 - 0.05 * t),
                    Vector2::new(0.1, -0.05),
                )
            };
            let coulomb = move |_: f64, _: &SVector<f64, 2>, om: &SVector<f64, 2>| {
                om.map(|v| -f * (v / 1e-3).tanh())
            };
            let r = run(&mut sac, &mut plant, &ramp, &coulomb, 20.0);
            let ramp_err = r.tracking_error(15.0).0.max();
            println!(
                "{name}, torque {f:.2} N·m, i {}: steady |θ − θ_m| holding {hold_err:.2e} rad, \
                 on the ramp {ramp_err:.2e} rad",
                if with_integrator { "paper" } else { "0" },
            );
            steady.push((hold_err, ramp_err));
        }
        let (without, with) = (steady[0], steady[1]);
        assert!(without.0 > 0.01 && without.1 > 0.01, "{name}: {without:?}");
        assert!(with.0 < 1e-4, "{name}: {with:?}");
        assert!(
            with.1 < 5e-3 && with.1 < 0.2 * without.1,
            "{name}: {with:?}"
        );
    }
}

/// The paper's σ-modification pulls K_I to zero when e = 0, so at rest the joint is left to
/// the integrator alone, and an integral-only loop on a mass is unstable (for one channel,
/// m s³ + c s² + 0.01 G i s + G i with G i = 246 N·m/(rad·s) on the shoulder actuator's roll:
/// Routh needs c·0.01 G i > m·G i, 3.4 < 128). The error grows until the adaptation raises K
/// again: a bursting limit cycle of a few hundredths of a rad on s2 (both channels) and s3's
/// bend, after a 0.05 rad step, long after it should have settled. Leaking towards K(0)
/// keeps the stiffness and settles to 1e-9 rad. (A characterisation of the paper's law, kept
/// as the default in params/sac.yaml; see DERIVATION.md.)
#[test]
fn paper_leak_to_zero_leaves_an_unstable_integral_loop_at_rest() {
    let p = frictionless().left.s2_to_s4[0];
    let step = |t: f64| {
        if t < 0.005 {
            (Vector2::new(0.3, -0.2), Vector2::zeros())
        } else {
            (Vector2::new(0.35, -0.15), Vector2::zeros())
        }
    };
    let mut errs = Vec::new();
    for leak in [LeakTarget::Zero, LeakTarget::InitialGain] {
        let mut q = p;
        q.adaptation.leak_target = leak;
        let mut sac = SacSubsystem::new(q).unwrap();
        let mut plant = Plant::nominal(&q);
        let r = run(&mut sac, &mut plant, &step, &no_disturbance, 120.0);
        let err = r.tracking_error(60.0).0;
        println!(
            "left.s2 leak {leak:?}: max |θ − θ_m| over 60–120 s [{:.2e}, {:.2e}] rad, \
             max |K_I| over 100–120 s {:.2}",
            err[0],
            err[1],
            r.max_gain_norm(100.0, 120.0)
        );
        errs.push(err.max());
    }
    assert!(errs[0] > 0.01, "{errs:?}");
    assert!(errs[1] < 1e-6, "{errs:?}");
}

/// The paper's shoulder compensator H = 1 + 0.001 s (zero at −1000 rad/s, beyond the
/// 314 rad/s Nyquist rate of 10 ms) gives the nominal shoulder (M̃ = 2.64 kg·m²,
/// V = 0.8 N·m·s/rad) almost no damping: with K = −8 the loop is m s² + (c + 0.001 G)s + G,
/// G = 200 N·m/rad, ζ ≈ 0.02, less than the half-sample delay of the hold takes away. The
/// loop oscillates, the adaptation raises K (raising the frequency), and it ends in
/// saturation. With d1 = 0.01 (the magnitude the paper uses for j ≥ 2) it tracks the smooth
/// target to 0.02 rad.
#[test]
fn paper_shoulder_compensator_is_too_weak_for_the_nominal_shoulder() {
    let p = frictionless().left.s1;
    let w = 0.5 * PI;
    let target = |t: f64| {
        (
            Vector1::new(0.5 + 0.3 * (w * t).sin()),
            Vector1::new(0.3 * w * (w * t).cos()),
        )
    };
    let mut result = Vec::new();
    for d1 in [0.001, 0.01] {
        let mut q = p;
        q.compensator.d_s[(0, 0)] = d1;
        let mut sac = SacSubsystem::new(q).unwrap();
        let mut plant = Plant::nominal(&q);
        let r = run(&mut sac, &mut plant, &target, &no_disturbance, 30.0);
        let (max, rms) = r.model_error(5.0);
        println!(
            "left.s1 d1 = {d1}: e max {:.4} rms {:.4} rad, max |K_I| (25–30 s) {:.1}, \
             saturated steps {}",
            max[0],
            rms[0],
            r.max_gain_norm(25.0, 30.0),
            sac.counters().saturated_steps
        );
        result.push((max[0], sac.counters().saturated_steps));
    }
    assert!(result[0].0 > 0.3 && result[0].1 > 1000, "{result:?}");
    assert!(result[1].0 < 0.03 && result[1].1 == 0, "{result:?}");
}

/// Assumption 1 matters: with the plant's first-order pressure lag (60 ms, the paper's
/// measurement, as params/plant.yaml models it) the compensated plant is no longer of
/// relative degree one, and the paper's gains on our nominal inertias (loop frequencies
/// 9–90 rad/s against the lag's 17 rad/s) diverge: the adaptation raises K without bound
/// and the loop saturates. A known limit, checked as a fact: if it stops diverging (a change
/// of gains, lag or inertias), this test says so and the note on Assumption 1 must change.
#[test]
fn the_paper_gains_diverge_under_the_plants_pressure_lag() {
    for (name, p) in actuators() {
        let mut sac = SacSubsystem::new(p).unwrap();
        let mut plant = Plant::nominal(&p);
        plant.pressure_lag_s = Some(0.06);
        let r = run(&mut sac, &mut plant, &smooth_target, &no_disturbance, 30.0);
        let (max, _) = r.tracking_error(5.0);
        println!(
            "{name} with a 60 ms pressure lag: |θ − θ_m| max [{:.3}, {:.3}] rad, \
             max |K_I| {:.1}, saturated steps {}",
            max[0],
            max[1],
            r.max_gain_norm(25.0, 30.0),
            sac.counters().saturated_steps
        );
        assert!(
            max[0].max(max[1]) > 0.5,
            "{name}: no longer diverges ({max:?})"
        );
        assert!(
            sac.counters().saturated_steps > 1000,
            "{name}: no longer saturates"
        );
    }
}
