//! Properties of one SAC step and of the state it keeps: bad input never passes on, the output
//! stays in range, the integral does not wind up, gain changes are bumpless, the reference
//! model is exact, runs are deterministic, and the two readings of the paper's coordinates give
//! the same commands.

mod support;

use nalgebra::{SVector, Vector1, Vector2};
use pneumarm_sac::{
    ArmInput, ArmSac, ChannelMap, Hold, SacConfig, SacInput, SacMimo, SacSubsystem, Side,
    SubsystemParams, KGF_PER_CM2_PA,
};
use support::{no_disturbance, run, Plant};

fn elbow() -> SubsystemParams<2, 6> {
    SacConfig::shipped()
        .with_paper_lead()
        .without_friction_compensation()
        .left
        .s2_to_s4[1]
}

fn input(theta: [f64; 2], theta_m: [f64; 2], theta_m_dot: [f64; 2]) -> SacInput<2> {
    SacInput {
        theta: Vector2::from(theta),
        theta_dot: Vector2::zeros(),
        theta_m: Vector2::from(theta_m),
        theta_m_dot: Vector2::from(theta_m_dot),
        torque_feedforward: Vector2::zeros(),
    }
}

/// NaN or infinite inputs, and a dt that is NaN, zero or negative, hold the last output
/// (flagged `held`), leave the state untouched and are counted; huge finite inputs whose
/// products overflow are caught the same way. The command is never NaN.
#[test]
fn bad_input_holds_the_last_output_and_is_counted() {
    let mut sac = SacMimo::new(elbow()).unwrap();
    let good = input([0.1, 0.0], [0.1, 0.0], [0.0, 0.0]);
    sac.step(&good, 0.01);
    let moved = input([0.1, 0.0], [0.2, 0.05], [0.0, 0.0]);
    let last = sac.step(&moved, 0.01);
    assert!(last.delta_p_pa.iter().all(|p| p.is_finite() && *p != 0.0));
    let state = sac.clone();
    let bad = [
        (input([f64::NAN, 0.0], [0.2, 0.05], [0.0, 0.0]), 0.01),
        (input([0.1, 0.0], [f64::INFINITY, 0.05], [0.0, 0.0]), 0.01),
        (
            input([0.1, 0.0], [0.2, 0.05], [0.0, f64::NEG_INFINITY]),
            0.01,
        ),
        (
            SacInput {
                theta_dot: Vector2::new(0.0, f64::NAN),
                ..moved
            },
            0.01,
        ),
        (moved, f64::NAN),
        (moved, 0.0),
        (moved, -0.01),
        (moved, f64::INFINITY),
        (input([1e200, 0.0], [0.2, 0.05], [0.0, 0.0]), 0.01),
    ];
    for (k, (inp, dt)) in bad.iter().enumerate() {
        let o = sac.step(inp, *dt);
        assert!(o.held, "case {k}");
        assert_eq!(o.delta_p_pa, last.delta_p_pa, "case {k}");
    }
    let c = sac.counters();
    assert_eq!(c.non_finite_inputs, 4);
    assert_eq!(c.bad_dt, 4);
    assert_eq!(c.non_finite_internal, 1);
    // Gains and integral untouched: the next good step is the one the clone takes, except
    // that the five steps with finite dt lengthened the gap to 0.06 s.
    let mut reference = state;
    let a = sac.step(&moved, 0.01);
    let b = reference.step(&moved, 0.06);
    assert!(!a.held);
    assert!((a.delta_p_pa - b.delta_p_pa).amax() <= 1e-9 * b.delta_p_pa.amax());
    assert!((a.gain_i - b.gain_i).amax() <= 1e-12 * b.gain_i.amax());
}

/// With the range cut to ±30 kPa and a constant load taking 60 % of it, a 0.8 rad step of
/// θ_m saturates the command. It stays within ±ΔPc_max on every cylinder, the integral alone
/// never asks for more than the range (‖98 066.5·T_u K_H w‖∞ ≤ ΔPc_max), the integration is
/// dropped while it would deepen the saturation, and once the joint arrives the overshoot is
/// small (under 4 % here) and the error decays to zero (2e-4 rad after 35 s; the tail is
/// the integrator's slow mode): no wind-up.
#[test]
fn saturation_clamps_the_command_and_the_integral_does_not_wind_up() {
    let mut p = SacConfig::shipped()
        .with_paper_lead()
        .without_friction_compensation()
        .left
        .s2_to_s4[0];
    p.delta_p_max_pa = 30_000.0;
    p.adaptation.leak_target = pneumarm_sac::LeakTarget::InitialGain;
    let max = p.delta_p_max_pa;
    let capacity = 2.0 * p.nominal.twin_cylinder_torque_per_pa_nm_per_pa * max;
    let mut sac = SacSubsystem::new(p).unwrap();
    let mut plant = Plant::nominal(&p);
    let target = |t: f64| {
        if t < 0.02 {
            (Vector2::new(0.0, 0.0), Vector2::zeros())
        } else {
            (Vector2::new(0.8, 0.0), Vector2::zeros())
        }
    };
    let load =
        move |_: f64, _: &SVector<f64, 2>, _: &SVector<f64, 2>| Vector2::new(-0.6 * capacity, 0.0);
    let r = run(&mut sac, &mut plant, &target, &load, 40.0);
    let g = p.map.input * p.compensator.k * KGF_PER_CM2_PA;
    for o in &r.out {
        assert!(o.delta_p_pa.amax() <= max);
        assert!((g * o.u_integral).amax() <= max * (1.0 + 1e-12));
    }
    let c = sac.counters();
    println!("{c:?}");
    assert!(c.saturated_steps > 10, "{c:?}");
    assert!(c.integrator_frozen_steps > 0, "{c:?}");
    let overshoot = r.theta.iter().map(|t| t[0] - 0.8).fold(0.0, f64::max);
    let final_err = r.tracking_error(35.0).0.max();
    println!("overshoot {overshoot:.4} rad of 0.8; final error {final_err:.2e} rad");
    assert!(overshoot < 0.1 * 0.8, "{overshoot}");
    assert!(final_err < 5e-4, "{final_err}");
}

/// Changing Γ_P (×10), Γ_I, σ and i between two steps does not jump the output: K = K_P + K_I
/// at the last (e, z) is the same before and after the change (K_I absorbs the change of
/// K_P). The next command differs from an unchanged controller's only by the new gains acting
/// on one period's change of (e, z), a fraction of the jump (−e zᵀΔΓ_P)·z a naive switch of
/// Γ_P would add. A change out of range is refused whole.
#[test]
fn gain_changes_are_bumpless() {
    let p = elbow();
    let mut sac = SacSubsystem::new(p).unwrap();
    let mut plant = Plant::nominal(&p);
    let w = 0.5 * std::f64::consts::PI;
    let target = |t: f64| {
        (
            Vector2::new(0.4 * (w * t).sin(), 0.2 * (w * t).cos()),
            Vector2::new(0.4 * w * (w * t).cos(), -0.2 * w * (w * t).sin()),
        )
    };
    let r = run(&mut sac, &mut plant, &target, &no_disturbance, 3.0);
    let last = *r.out.last().unwrap();
    let mut changed = sac.clone();
    let mut new = p.adaptation;
    new.gamma_p *= 10.0;
    new.gamma_i *= 0.5;
    new.sigma_per_s = 0.05;
    new.integrator_gain *= 3.0;
    changed.set_adaptation(new).unwrap();
    let k_before = sac.gain();
    assert!((changed.gain() - k_before).amax() <= 1e-12 * k_before.amax());
    assert!((k_before - last.gain()).amax() <= 1e-12 * k_before.amax());
    let (th_m, th_m_dot) = target(3.0);
    let inp = SacInput {
        theta: plant.theta,
        theta_dot: plant.omega,
        theta_m: th_m,
        theta_m_dot: th_m_dot,
        torque_feedforward: Vector2::zeros(),
    };
    let a = sac.step(&inp, 0.01);
    let b = changed.step(&inp, 0.01);
    // The naive jump: Γ_P swapped without compensation, at the last (e, z).
    let z = SVector::<f64, 6>::from_fn(|i, _| match i / 2 {
        0 => last.e[i],
        1 => last.x_r[i - 2],
        _ => last.u_r[i - 4],
    });
    let dk = SVector::<f64, 6>::from_fn(|i, _| -9.0 * p.adaptation.gamma_p[i] * z[i]);
    let naive = last.e * (dk.dot(&z));
    let naive_pa = (p.map.input * (p.compensator.k * naive) * KGF_PER_CM2_PA).amax();
    let diff = (a.delta_p_pa - b.delta_p_pa).amax();
    println!("after the change: |ΔPc difference| {diff:.3e} Pa, naive jump {naive_pa:.3e} Pa");
    assert!(diff < 0.25 * naive_pa, "{diff} vs {naive_pa}");
    // Out of range: refused, nothing changes.
    let before = changed.clone();
    let mut bad = new;
    bad.sigma_per_s = -1.0;
    assert!(changed.set_adaptation(bad).is_err());
    assert_eq!(changed, before);
}

/// Replacing every online-changeable parameter while running (`set_params`: H(s)'s K_H ×2 and
/// D_H ×1.5, Γ_P ×10, Γ_I ×0.5, σ, i ×2, ΔPc_max, τ_f) does not jump the output: the command's
/// change over the period of the switch is within the largest per-period change of the half
/// second before it, and far below the jump a naive switch of K_H alone would give. The new
/// gains do act afterwards; a change out of range is refused whole.
#[test]
fn parameter_changes_while_running_are_bumpless() {
    // Without the friction compensation, whose sign switches as the sine's rate crosses zero.
    let mut p = elbow();
    p.friction_compensation_gain = 0.0;
    let mut sac = SacSubsystem::new(p).unwrap();
    let mut plant = Plant::nominal(&p);
    let w = 0.5 * std::f64::consts::PI;
    let target = |t: f64| {
        (
            Vector2::new(0.4 * (w * t).sin(), 0.2 * (w * t).cos()),
            Vector2::new(0.4 * w * (w * t).cos(), -0.2 * w * (w * t).sin()),
        )
    };
    run(&mut sac, &mut plant, &target, &no_disturbance, 3.0);
    let mut new = p;
    new.compensator.k *= 2.0;
    new.compensator.d_s *= 1.5;
    new.adaptation.gamma_p *= 10.0;
    new.adaptation.gamma_i *= 0.5;
    new.adaptation.sigma_per_s = 0.05;
    new.adaptation.integrator_gain *= 2.0;
    new.delta_p_max_pa = 380_000.0;
    new.derivative_filter_time_constant_s = 0.008;
    let mut unchanged = sac.clone();
    let mut plant_unchanged = plant.clone();
    let (period, substeps) = (0.01, 100);
    let (switch, steps) = (50, 150);
    let mut outputs = Vec::new();
    let mut naive_pa = 0.0;
    for k in 0..steps {
        let t = 3.0 + k as f64 * period;
        if k == switch {
            let last = *sac.last_output();
            let s = last.u_sac + last.u_integral;
            naive_pa =
                (p.map.input * ((new.compensator.k - p.compensator.k) * s)).amax() * KGF_PER_CM2_PA;
            sac.set_params(new).unwrap();
            assert_eq!(sac.params(), &new);
        }
        let (th_m, th_m_dot) = target(t);
        let o = sac.step(
            &SacInput {
                theta: plant.theta,
                theta_dot: plant.omega,
                theta_m: th_m,
                theta_m_dot: th_m_dot,
                torque_feedforward: Vector2::zeros(),
            },
            period,
        );
        plant.advance(t, period, substeps, &o.delta_p_pa, &no_disturbance);
        outputs.push(o.delta_p_pa);
        let u = unchanged.step(
            &SacInput {
                theta: plant_unchanged.theta,
                theta_dot: plant_unchanged.omega,
                theta_m: th_m,
                theta_m_dot: th_m_dot,
                torque_feedforward: Vector2::zeros(),
            },
            period,
        );
        plant_unchanged.advance(t, period, substeps, &u.delta_p_pa, &no_disturbance);
    }
    let change = |k: usize| (outputs[k] - outputs[k - 1]).amax();
    let normal = (1..switch).map(change).fold(0.0, f64::max);
    let at_switch = change(switch);
    println!(
        "ΔPc change over the switch {at_switch:.1} Pa; largest per-period change before it \
         {normal:.1} Pa; a naive K_H switch would jump {naive_pa:.1} Pa"
    );
    // The new H has twice the gain, so one period's change of its input moves the output up
    // to twice as much as before the switch; a bump would be the naive jump, 15-25 times that.
    assert!(at_switch <= 2.0 * 1.2 * normal, "{at_switch} vs {normal}");
    assert!(at_switch < 0.1 * naive_pa, "{at_switch} vs {naive_pa}");
    // The new parameters act: the two runs part.
    let parted = (outputs[steps - 1] - unchanged.last_output().delta_p_pa).amax();
    assert!(parted > 10.0, "{parted}");
    // Out of range: refused, nothing changes.
    let before = sac.clone();
    let mut bad = new;
    bad.compensator.d_s *= -1.0; // breaks Condition 3
    assert!(sac.set_params(bad).is_err());
    assert_eq!(sac, before);
}

/// With the first-order hold the discrete reference model is exact for a ramp: y_r = θ_m at
/// every sample (to rounding) once started on θ_m. The zero-order hold lags by about half a
/// period times the rate (here 5 ms × 0.5 rad/s = 2.5 mrad).
#[test]
fn reference_model_follows_a_ramp_exactly_with_first_order_hold() {
    for hold in [Hold::FirstOrder, Hold::ZeroOrder] {
        let mut p = elbow();
        p.reference.hold = hold;
        let mut sac = SacSubsystem::new(p).unwrap();
        let mut worst: f64 = 0.0;
        for k in 0..300 {
            let t = k as f64 * 0.01;
            let th_m = [0.5 * t - 0.2, -0.3 * t + 0.1];
            // The plant is not simulated: θ = θ_m (only the model is examined).
            let o = sac.step(&input(th_m, th_m, [0.5, -0.3]), 0.01);
            let y_m = p.map.output * Vector2::from(th_m);
            worst = worst.max((o.y_r - y_m).amax());
        }
        println!("{hold:?}: max |y_r − θ_m| on a ramp {worst:.3e} rad");
        match hold {
            Hold::FirstOrder => assert!(worst < 1e-12, "{worst}"),
            Hold::ZeroOrder => assert!((worst - 0.0025).abs() < 1e-4, "{worst}"),
        }
    }
}

/// The first step starts the reference model on the measured output (x_r = y), so a
/// controller switched on away from θ_m commands nothing at once and glides there with the
/// model's 0.5 s time constant; reset() returns to that state with K_I = K(0).
#[test]
fn start_and_reset_are_bumpless() {
    let p = elbow();
    let mut sac = SacSubsystem::new(p).unwrap();
    let o = sac.step(&input([0.1, -0.1], [0.3, 0.0], [0.0, 0.0]), 0.01);
    assert_eq!(o.delta_p_pa, Vector2::zeros());
    assert_eq!(o.e, Vector2::zeros());
    // K_I = K(0), leaked over the first period.
    let lambda = (-p.adaptation.sigma_per_s * 0.01).exp();
    assert!((o.gain_i - p.initial_gain * lambda).amax() < 1e-12);
    for _ in 0..50 {
        sac.step(&input([0.1, -0.1], [0.3, 0.0], [0.0, 0.0]), 0.01);
    }
    assert!(sac.last_output().delta_p_pa.amax() > 0.0);
    sac.reset();
    let fresh = SacSubsystem::new(p).unwrap();
    assert_eq!(sac.last_output(), fresh.last_output());
    let a = sac.step(&input([0.2, 0.1], [0.0, 0.0], [0.0, 0.0]), 0.01);
    let b = SacSubsystem::new(p)
        .unwrap()
        .step(&input([0.2, 0.1], [0.0, 0.0], [0.0, 0.0]), 0.01);
    assert_eq!(a, b);
}

/// A gap of more than ten periods without a good input restarts the reference model at the
/// measurement (counted) instead of integrating across it.
#[test]
fn long_gap_restarts_the_reference_model() {
    let mut sac = SacMimo::new(elbow()).unwrap();
    for _ in 0..20 {
        sac.step(&input([0.1, 0.0], [0.2, 0.0], [0.0, 0.0]), 0.01);
    }
    let bad = input([f64::NAN, 0.0], [0.2, 0.0], [0.0, 0.0]);
    for _ in 0..5 {
        sac.step(&bad, 0.01);
    }
    sac.step(&input([0.1, 0.0], [0.2, 0.0], [0.0, 0.0]), 0.01);
    assert_eq!(sac.counters().restarts, 0);
    for _ in 0..11 {
        sac.step(&bad, 0.01);
    }
    let o = sac.step(&input([0.15, 0.0], [0.2, 0.0], [0.0, 0.0]), 0.01);
    assert_eq!(sac.counters().restarts, 1);
    assert_eq!(o.e, Vector2::zeros());
}

/// The two readings of the paper's coordinates, y_p = [−θ_r, θ_b] with u_p = [ΔPc2, ΔPc1]
/// (shipped) and y_p = [θ_r, θ_b] with u_p = [ΔPc1, ΔPc2], are the same controller: the
/// differential's symmetry R̃·P = diag(1, −1)·R̃ and the sign symmetry of the SAC law give
/// identical commands over a closed-loop run.
#[test]
fn both_readings_of_the_paper_coordinates_give_the_same_commands() {
    let p = SacConfig::shipped()
        .with_paper_lead()
        .without_friction_compensation()
        .right
        .s2_to_s4[0];
    let mut q = p;
    q.map = ChannelMap::paper_alternative();
    let target = |t: f64| {
        (
            Vector2::new(0.3 * (1.3 * t).sin(), 0.2 * (0.9 * t).cos()),
            Vector2::new(0.39 * (1.3 * t).cos(), -0.18 * (0.9 * t).sin()),
        )
    };
    let load = |_: f64, _: &SVector<f64, 2>, _: &SVector<f64, 2>| Vector2::new(2.0, -3.0);
    let mut sa = SacSubsystem::new(p).unwrap();
    let mut pa = Plant::nominal(&p);
    let ra = run(&mut sa, &mut pa, &target, &load, 10.0);
    let mut sb = SacSubsystem::new(q).unwrap();
    let mut pb = Plant::nominal(&q);
    let rb = run(&mut sb, &mut pb, &target, &load, 10.0);
    let worst = ra
        .out
        .iter()
        .zip(&rb.out)
        .map(|(a, b)| (a.delta_p_pa - b.delta_p_pa).amax())
        .fold(0.0, f64::max);
    println!("max |ΔPc(paper) − ΔPc(alternative)| = {worst:.3e} Pa");
    assert!(worst <= 1e-6, "{worst}");
}

/// Two runs from the same parameters and inputs give bit-identical outputs.
#[test]
fn runs_are_deterministic() {
    let cfg = SacConfig::shipped()
        .with_paper_lead()
        .without_friction_compensation();
    let go = || {
        let mut arm = ArmSac::new(cfg.arm(Side::Right)).unwrap();
        let mut out = Vec::new();
        for k in 0..500 {
            let t = k as f64 * 0.01;
            let theta: [f64; 7] = std::array::from_fn(|j| 0.1 * (t + j as f64).sin());
            let theta_m: [f64; 7] = std::array::from_fn(|j| 0.12 * (0.9 * t + j as f64).sin());
            out.push(arm.step(
                &ArmInput {
                    theta,
                    theta_dot: [0.0; 7],
                    theta_m,
                    theta_m_dot: [0.0; 7],
                    torque_feedforward: [0.0; 7],
                },
                0.01,
            ));
        }
        out
    };
    assert_eq!(go(), go());
}

/// The arm wrapper routes joints and cylinders as the plant numbers them: subsystem k ≥ 2
/// takes joints (1+2k', 2+2k') as (θ_b, θ_r) and drives cylinders (1+2k', 2+2k') as
/// (c1, c2), k' = k − 2; the shoulder takes joint 0 and drives cylinder 0.
#[test]
fn arm_routes_joints_and_cylinders_as_the_plant() {
    let cfg = SacConfig::shipped()
        .with_paper_lead()
        .without_friction_compensation();
    let mut arm = ArmSac::new(cfg.arm(Side::Left)).unwrap();
    let mut alone_s1 = SacSubsystem::new(cfg.left.s1).unwrap();
    let mut alone: Vec<SacMimo> = cfg
        .left
        .s2_to_s4
        .iter()
        .map(|p| SacSubsystem::new(*p).unwrap())
        .collect();
    for k in 0..50 {
        let t = k as f64 * 0.01;
        let theta: [f64; 7] = std::array::from_fn(|j| 0.05 * j as f64);
        let theta_m: [f64; 7] =
            std::array::from_fn(|j| 0.05 * j as f64 + 0.02 * (t + j as f64).sin());
        let o = arm.step(
            &ArmInput {
                theta,
                theta_dot: [0.0; 7],
                theta_m,
                theta_m_dot: [0.0; 7],
                torque_feedforward: [0.0; 7],
            },
            0.01,
        );
        let s1 = alone_s1.step(
            &SacInput {
                theta: Vector1::new(theta[0]),
                theta_dot: Vector1::zeros(),
                theta_m: Vector1::new(theta_m[0]),
                theta_m_dot: Vector1::zeros(),
                torque_feedforward: Vector1::zeros(),
            },
            0.01,
        );
        assert_eq!(o.delta_p_pa[0], s1.delta_p_pa[0]);
        for (i, a) in alone.iter_mut().enumerate() {
            let (b, r) = (1 + 2 * i, 2 + 2 * i);
            let s = a.step(
                &input([theta[b], theta[r]], [theta_m[b], theta_m[r]], [0.0, 0.0]),
                0.01,
            );
            assert_eq!(
                [o.delta_p_pa[b], o.delta_p_pa[r]],
                [s.delta_p_pa[0], s.delta_p_pa[1]]
            );
        }
    }
}

/// The torque feedforward adds g·R̃⁻¹τ to ΔPc and nothing else: the nominal plant's R̃ turns
/// the added pressures back into exactly τ (τ_b = A·r(ΔPc1 + ΔPc2), τ_r = A·r(ΔPc2 − ΔPc1)),
/// and the adaptive state (K_I, the integral) is that of a twin run without it. With gain 0
/// the output is the paper's law alone.
#[test]
fn torque_feedforward_adds_the_nominal_inverse_of_r_tilde_outside_the_law() {
    let p = elbow();
    assert_eq!(p.torque_feedforward_gain, 1.0, "shipped in full");
    let mut plain = SacMimo::new(p).unwrap();
    let mut fed = SacMimo::new(p).unwrap();
    let tau = Vector2::new(6.0, -2.5);
    let ar = p.nominal.twin_cylinder_torque_per_pa_nm_per_pa;
    for k in 0..50 {
        let t = k as f64 * 0.01;
        let base = input(
            [0.1 + 0.02 * t, -0.05],
            [0.12 + 0.03 * t, -0.04],
            [0.03, 0.0],
        );
        let a = plain.step(&base, 0.01);
        let b = fed.step(
            &SacInput {
                torque_feedforward: tau,
                ..base
            },
            0.01,
        );
        assert!(!a.saturated && !b.saturated);
        let added = b.delta_p_pa - a.delta_p_pa;
        assert!(
            (added - (b.feedforward_pa - a.feedforward_pa)).amax() < 1e-9,
            "step {k}"
        );
        let back = Vector2::new(ar * (added[0] + added[1]), ar * (added[1] - added[0]));
        assert!((back - tau).amax() < 1e-6, "step {k}: {back:?}");
        assert_eq!(a.gain_i, b.gain_i, "step {k}");
        assert_eq!(a.u_integral, b.u_integral, "step {k}");
    }
    let mut off = p;
    off.torque_feedforward_gain = 0.0;
    let mut none = SacMimo::new(off).unwrap();
    let mut twin = SacMimo::new(off).unwrap();
    let base = input([0.1, -0.05], [0.12, -0.04], [0.0, 0.0]);
    let a = none.step(&base, 0.01);
    let b = twin.step(
        &SacInput {
            torque_feedforward: tau,
            ..base
        },
        0.01,
    );
    assert_eq!(a.delta_p_pa, b.delta_p_pa);
    let mut bad = p;
    bad.torque_feedforward_gain = 2.5;
    assert!(SacMimo::new(bad).is_err());
    // Online: a new gain (and nominal plant) takes effect at the next step.
    let mut fed_on = SacMimo::new(p).unwrap();
    fed_on.step(
        &SacInput {
            torque_feedforward: tau,
            ..base
        },
        0.01,
    );
    fed_on.set_params(off).unwrap();
    let after = fed_on.step(
        &SacInput {
            torque_feedforward: tau,
            ..base
        },
        0.01,
    );
    assert_eq!(after.feedforward_pa, Vector2::zeros());

    // A bumpless take-over stays bumpless with a feedforward: the first output after a preset
    // is the preset, the feedforward being taken out of the integral at that step.
    let held = Vector2::new(40_000.0, -15_000.0);
    let mut taken = SacMimo::new(p).unwrap();
    assert!(taken.preset_output(&held));
    let at_rest = input([0.1, -0.05], [0.1, -0.05], [0.0, 0.0]);
    let first = taken.step(
        &SacInput {
            torque_feedforward: tau,
            ..at_rest
        },
        0.01,
    );
    assert!((first.feedforward_pa).amax() > 1_000.0);
    assert!(
        (first.delta_p_pa - held).amax() < 1.0,
        "{:?}",
        first.delta_p_pa
    );
}

/// The Coulomb friction compensation: at the shoulder g·F_s/(A·r)·tanh(θ̇_m/v); on a 2-DOF
/// actuator each cylinder follows its own sprocket's target rate φ̇ = θ̇_b ∓ θ̇_r, plus the
/// output joints' friction through R̃⁻¹. None at rest on target, none with gain 0, and it is
/// outside the adaptive law (the gains and the integral are those of the plain law); a joint
/// at rest off its target is pushed towards it (the wanted rate θ̇_m + λ·(θ_m − θ)). Shipped
/// at 0.8 on s1–s3 and 0.4 on the wrist, λ = 5/s (params/sac.yaml).
#[test]
fn coulomb_compensation_follows_the_sprockets_target_rates() {
    let shipped = SacConfig::shipped();
    assert_eq!(
        shipped.arm(Side::Left).s2_to_s4[1].friction_compensation_gain,
        0.8,
        "shipped on s3"
    );
    let cfg = SacConfig::shipped()
        .with_paper_lead()
        .without_friction_compensation();
    let arm = cfg.arm(Side::Left);
    let mut p = arm.s2_to_s4[1];
    p.friction_compensation_gain = 0.8;
    let (g, v) = (
        p.friction_compensation_gain,
        p.friction_compensation_velocity_rad_per_s,
    );
    let n = p.nominal;
    let ar = n.twin_cylinder_torque_per_pa_nm_per_pa;
    let mut off = p;
    off.friction_compensation_gain = 0.0;
    let (wb, wr) = (0.03, -0.01);
    let base = input([0.1, -0.05], [0.1, -0.05], [wb, wr]);
    let a = SacMimo::new(off).unwrap().step(&base, 0.01);
    let b = SacMimo::new(p).unwrap().step(&base, 0.01);
    let added = b.delta_p_pa - a.delta_p_pa;
    assert!((added - b.feedforward_pa).amax() < 1e-9);
    assert_eq!(a.gain_i, b.gain_i);
    assert_eq!(a.u_integral, b.u_integral);
    // In joint torque, τ = R̃ ΔPc: both sprockets' friction (R̃ of their shares) plus the
    // output joints' own.
    let tau = Vector2::new(ar * (added[0] + added[1]), ar * (added[1] - added[0]));
    let tanh = |w: f64| (w / v).tanh();
    let (s1, s2) = (wb - wr, wb + wr);
    let want = Vector2::new(
        g * n.sprocket_coulomb_nm * (tanh(s1) + tanh(s2)) + g * n.output_coulomb_nm * tanh(wb),
        g * n.sprocket_coulomb_nm * (tanh(s2) - tanh(s1)) + g * n.output_coulomb_nm * tanh(wr),
    );
    assert!((tau - want).amax() < 1e-9, "{tau:?} vs {want:?}");
    // Each cylinder pushes along its own sprocket's rate.
    assert!(added[0] > 0.0 && added[1] > 0.0, "{added:?}");
    // At rest: nothing.
    let rest = SacMimo::new(p)
        .unwrap()
        .step(&input([0.1, -0.05], [0.1, -0.05], [0.0, 0.0]), 0.01);
    assert_eq!(rest.feedforward_pa, Vector2::zeros());
    // The shoulder: one sprocket, no output friction.
    let mut s1p = arm.s1;
    s1p.friction_compensation_gain = 0.8;
    let w = 0.004;
    let o = SacSubsystem::<1, 3>::new(s1p).unwrap().step(
        &SacInput {
            theta: nalgebra::Vector1::new(0.2),
            theta_dot: nalgebra::Vector1::zeros(),
            theta_m: nalgebra::Vector1::new(0.2),
            theta_m_dot: nalgebra::Vector1::new(w),
            torque_feedforward: nalgebra::Vector1::zeros(),
        },
        0.01,
    );
    let n1 = s1p.nominal;
    let want1 = s1p.friction_compensation_gain * n1.sprocket_coulomb_nm
        / n1.twin_cylinder_torque_per_pa_nm_per_pa
        * (w / s1p.friction_compensation_velocity_rad_per_s).tanh();
    assert!((o.feedforward_pa[0] - want1).abs() < 1e-6, "{o:?}");
    // A joint at rest behind its target (held by its seals) is pushed towards it: the wanted
    // rate is θ̇_m + λ·(θ_m − θ).
    let lambda = s1p.friction_compensation_error_rate_per_s;
    assert!(lambda > 0.0, "shipped with the error term");
    for e in [0.003, -0.01] {
        let o = SacSubsystem::<1, 3>::new(s1p).unwrap().step(
            &SacInput {
                theta: nalgebra::Vector1::new(0.2),
                theta_dot: nalgebra::Vector1::zeros(),
                theta_m: nalgebra::Vector1::new(0.2 + e),
                theta_m_dot: nalgebra::Vector1::zeros(),
                torque_feedforward: nalgebra::Vector1::zeros(),
            },
            0.01,
        );
        let want = s1p.friction_compensation_gain * n1.sprocket_coulomb_nm
            / n1.twin_cylinder_torque_per_pa_nm_per_pa
            * (lambda * e / s1p.friction_compensation_velocity_rad_per_s).tanh();
        assert!((o.feedforward_pa[0] - want).abs() < 1e-6, "{e}: {o:?}");
        assert_eq!(o.feedforward_pa[0].signum(), e.signum());
    }
}

/// While the valves do not follow, tracking integrates and adapts nothing: an arm held still
/// 0.1 rad short of θ_m for 3 s, stepped, winds the integral and K_I up; tracked instead,
/// K_I stays where it was learned and the command is the applied ΔPc. The step after
/// tracking takes over bumplessly: it restarts the reference model at the measurement
/// (e = 0), its command is the applied ΔPc exactly (with a torque feedforward, too), and it
/// is counted as a take-over, not as a restart after a gap.
#[test]
fn tracking_neither_winds_up_nor_jumps_at_the_take_over() {
    let mut p = elbow();
    p.torque_feedforward_gain = 1.0;
    let held = SacInput {
        torque_feedforward: Vector2::new(1.5, -2.0),
        ..input([0.1, 0.0], [0.2, 0.05], [0.0, 0.0])
    };
    let mut learned = SacMimo::new(p).unwrap();
    for _ in 0..50 {
        learned.step(&input([0.1, 0.0], [0.12, 0.01], [0.0, 0.0]), 0.01);
    }
    let k_learned = learned.last_output().gain_i;

    let mut stepped = learned.clone();
    for _ in 0..300 {
        stepped.step(&held, 0.01);
    }
    let wound = stepped.last_output();
    assert!(
        (wound.gain_i - k_learned).amax() > 1.0 && wound.u_integral.amax() > 0.5,
        "stepping on the held arm winds up: ΔK_I {:.3}, integral {:?}",
        (wound.gain_i - k_learned).amax(),
        wound.u_integral
    );

    let mut tracked = learned.clone();
    let applied = Vector2::new(30e3, -45e3);
    for _ in 0..300 {
        assert_eq!(tracked.track(&applied), Some(applied));
    }
    assert_eq!(tracked.counters().tracking_periods, 300);
    let o = tracked.step(&held, 0.01);
    assert_eq!(o.e, Vector2::zeros());
    // The model restarted at the measurement, in the channels [−θ_r, θ_b].
    assert_eq!(o.x_r, Vector2::new(0.0, 0.1));
    for (got, want) in o.delta_p_pa.iter().zip(applied.iter()) {
        assert!((got - want).abs() < 1e-6, "{got} vs {want}");
    }
    assert!(o.feedforward_pa.amax() > 100.0, "{:?}", o.feedforward_pa);
    // K_I as learned, but for the one step's leak towards zero (e = 0: no adaptation).
    assert_eq!(p.adaptation.leak_target, pneumarm_sac::LeakTarget::Zero);
    let lambda = (-p.adaptation.sigma_per_s * 0.01).exp();
    assert!(
        (o.gain_i - k_learned * lambda).amax() < 1e-9,
        "K_I kept through tracking: {} vs {}",
        o.gain_i,
        k_learned
    );
    let c = tracked.counters();
    assert_eq!((c.take_overs, c.restarts), (1, 0));
    // Out of range is limited as the output is; non-finite changes nothing.
    assert_eq!(
        tracked.track(&Vector2::new(1e6, 0.0)),
        Some(Vector2::new(p.delta_p_max_pa, 0.0))
    );
    let before = tracked.clone();
    assert_eq!(tracked.track(&Vector2::new(f64::NAN, 0.0)), None);
    assert_eq!(tracked, before);
}
