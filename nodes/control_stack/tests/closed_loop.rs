//! The control stack against the plant core, in one process, no DDS: the SAC, impedance and
//! bridge cores at the 10 ms control period, the plant at its 1 ms step with its 60 ms
//! pressure lag, friction, gravity and full arm dynamics. Figures are printed (run with
//! `--nocapture`) and bounded.

use nalgebra::{Translation3, Vector3, Vector6};
use pneumarm_bridge::ValveBackend;
use pneumarm_impedance::Reference;
use pneumarm_model::{rotation_vector, JointVector, Pose};
use pneumarm_plant::{Plant, PlantParams};
use pneumarm_stack::ball_run::measure;
use pneumarm_stack::{ControlStack, StackParams, StepReport};

/// The plant takes the set points directly; the backend only counts.
#[derive(Default)]
struct Counting(u64);

impl ValveBackend for Counting {
    fn send(&mut self, _: &[f64; 28], _: f64) -> Result<(), String> {
        self.0 += 1;
        Ok(())
    }
}

/// The shipped plant with the former pressure model: each chamber an ideal pressure source
/// behind a 60 ms lag, no air in the cylinders.
fn plant_with_lag_model() -> Plant {
    let mut pp = PlantParams::shipped();
    pp.pneumatics.model = pneumarm_plant::PressureModel::FirstOrderLag;
    Plant::new(pp).unwrap()
}

/// The shipped controllers with the paper's H(s) lead (1 ms on the shoulder, 10 ms on the
/// 2-DOF actuators) instead of ours (60 ms).
fn paper_lead(mut sp: StackParams) -> StackParams {
    for arm in [&mut sp.sac.left, &mut sp.sac.right] {
        arm.s1.compensator.d_s = pneumarm_sac::SubsystemParams::<1, 3>::paper_lead();
        for s in arm.s2_to_s4.iter_mut() {
            s.compensator.d_s = pneumarm_sac::SubsystemParams::<2, 6>::paper_lead();
        }
    }
    sp
}

/// Advances the plant one control period under the report's set points.
fn apply(plant: &mut Plant, stack: &ControlStack, r: &StepReport) {
    plant.set_pressure_setpoints(&r.setpoints).unwrap();
    let steps = (stack.period_s() / plant.dt_s()).round() as usize;
    for _ in 0..steps {
        plant.step();
    }
}

/// Holds joint targets 0.1 rad away from the start pose on every joint of both arms for
/// `seconds`; returns the worst |θ − θ_m| per joint over the last 10 s, and the stack.
fn hold(plant: &mut Plant, seconds: f64) -> ([f64; 14], ControlStack) {
    hold_with(plant, &StackParams::shipped(), seconds)
}

/// [`hold`] with the given controller parameters.
fn hold_with(plant: &mut Plant, sp: &StackParams, seconds: f64) -> ([f64; 14], ControlStack) {
    let mut stack =
        ControlStack::new(sp, &plant.chamber_pressures_pa()).expect("shipped parameters");
    let start = measure(plant);
    let offset = JointVector::from_column_slice(&[0.1, -0.1, 0.1, 0.1, -0.1, 0.1, 0.1]);
    let targets = [0, 1].map(|a| (start.theta[a] + offset, JointVector::zeros()));
    let mut worst = [0.0f64; 14];
    let mut backend = Counting::default();
    let periods = (seconds / stack.period_s()).round() as usize;
    for k in 0..periods {
        let m = measure(plant);
        let r = stack.step_joint_targets(plant.time_s(), &m, &targets, &mut backend);
        apply(plant, &stack, &r);
        if (k as f64) * stack.period_s() >= seconds - 10.0 {
            for a in 0..2 {
                for j in 0..7 {
                    let e = (m.theta[a][j] - targets[a].0[j]).abs();
                    worst[7 * a + j] = worst[7 * a + j].max(e);
                }
            }
        }
    }
    assert_eq!(backend.0, periods as u64);
    (worst, stack)
}

fn mrad(v: &[f64]) -> Vec<f64> {
    v.iter().map(|x| (x * 1e4).round() / 10.0).collect()
}

/// SAC alone (joint targets given) holds a pose 0.1 rad from the start on all 14 joints
/// against gravity: the integrators take over the load. On the physical plant the seals'
/// breakaway leaves a stick-slip hunting of the right elbow and wrist (up to 33 mrad over
/// 20–30 s; the right arm's gains differ from the left's, whose joints stay within 4 mrad),
/// so the bound is 40 mrad; without saturation.
#[test]
fn sac_holds_fixed_joint_targets_against_gravity() {
    let mut plant = Plant::new(PlantParams::shipped()).unwrap();
    let (worst, stack) = hold(&mut plant, 30.0);
    println!(
        "worst |θ − θ_m| over 20–30 s, mrad: left {:?} right {:?}",
        mrad(&worst[..7]),
        mrad(&worst[7..])
    );
    assert!(worst.iter().all(|&e| e < 0.04), "{worst:?}");
    for arm in &stack.arms {
        for c in arm.sac.counters() {
            assert_eq!(c.saturated_steps, 0, "{c:?}");
        }
    }
}

/// Assumption 1 fails without the air: on a plant whose chambers are ideal pressure sources
/// behind the paper's 60 ms lag (the former model, seals-only damping), the paper's gains with
/// the paper's 10 ms lead of H(s) diverge holding fixed targets, because the lag takes more
/// phase at the loops' crossover than the lead gives back (DERIVATION.md 9.3).
#[test]
fn the_papers_lead_diverges_behind_an_ideal_60_ms_pressure_lag() {
    let mut plant = plant_with_lag_model();
    let (worst, _) = hold_with(&mut plant, &paper_lead(StackParams::shipped()), 20.0);
    let max = worst.iter().cloned().fold(0.0, f64::max);
    println!("lag model, paper's lead: worst |θ − θ_m| {max:.3} rad");
    assert!(max > 0.5, "{worst:?}");
}

/// Taking over an arm that holds itself is bumpless: the first set points equal the
/// measured pressures, and with θ_m = θ at start nothing moves.
#[test]
fn take_over_is_bumpless() {
    let mut plant = Plant::new(PlantParams::shipped()).unwrap();
    let p0 = plant.chamber_pressures_pa();
    let mut stack = ControlStack::new(&StackParams::shipped(), &p0).unwrap();
    let start = measure(&plant);
    let targets = [0, 1].map(|a| (start.theta[a], JointVector::zeros()));
    let mut backend = Counting::default();
    let mut moved = 0.0f64;
    for k in 0..100 {
        let m = measure(&plant);
        let r = stack.step_joint_targets(plant.time_s(), &m, &targets, &mut backend);
        if k == 0 {
            for (a, b) in r.setpoints.iter().zip(p0) {
                assert!((a - b).abs() < 1e-6 * b, "{a} vs {b}");
            }
        }
        apply(&mut plant, &stack, &r);
        for a in 0..2 {
            moved = moved.max((measure(&plant).theta[a] - start.theta[a]).amax());
        }
    }
    println!(
        "largest joint motion over the first second: {:.2e} rad",
        moved
    );
    assert!(moved < 2e-3, "{moved}");
}

fn min_jerk(t: f64) -> (f64, f64, f64) {
    let t = t.clamp(0.0, 1.0);
    (
        t * t * t * (10.0 - 15.0 * t + 6.0 * t * t),
        30.0 * t * t * (1.0 - t) * (1.0 - t),
        60.0 * t * (1.0 - t) * (1.0 - 2.0 * t),
    )
}

/// Impedance plus SAC carry both hands along a slow Cartesian path in free space (F* = 0,
/// so y_m = y_d): 6 cm forward and 8 cm up in 8 s, minimum jerk, then back, orientation
/// constant. Hand error |y − y_d| (position) and the orientation error are bounded.
#[test]
fn impedance_and_sac_carry_the_hands_along_a_slow_cartesian_path() {
    let mut plant = Plant::new(PlantParams::shipped()).unwrap();
    let mut stack = ControlStack::new(&StackParams::shipped(), &plant.chamber_pressures_pa())
        .expect("shipped parameters");
    let m0 = measure(&plant);
    let p0: [Pose; 2] = [0, 1].map(|a| stack.arms[a].impedance.model().tool_pose(&m0.theta[a]));
    let d = Vector3::new(0.06, 0.0, 0.08);
    let (t_settle, t_move) = (1.0, 8.0);
    let mut backend = Counting::default();
    let (mut max_e, mut sum2, mut n) = ([0.0f64; 2], [0.0; 2], 0usize);
    let mut max_rot = 0.0f64;
    let mut max_joint = 0.0f64;
    let mut damped = 0usize;
    for _ in 0..((t_settle + 2.0 * t_move + 1.0) / stack.period_s()) as usize {
        let t = plant.time_s();
        let (s, sd, sdd) = if t < t_settle + t_move {
            min_jerk((t - t_settle) / t_move)
        } else {
            let (a, b, c) = min_jerk((t - t_settle - t_move) / t_move);
            (1.0 - a, -b, -c)
        };
        let refs = [0, 1].map(|a| {
            let mut pose = p0[a];
            pose.translation = Translation3::from(p0[a].translation.vector + d * s);
            let mut twist = Vector6::zeros();
            twist.fixed_rows_mut::<3>(0).copy_from(&(d * (sd / t_move)));
            let mut accel = Vector6::zeros();
            accel
                .fixed_rows_mut::<3>(0)
                .copy_from(&(d * (sdd / (t_move * t_move))));
            Reference {
                pose,
                twist,
                accel,
                force_ref: Some(Vector6::zeros()),
                load_wrench: Vector6::zeros(),
            }
        });
        let m = measure(&plant);
        let r = stack.step(t, &m, &refs, &mut backend);
        apply(&mut plant, &stack, &r);
        for a in 0..2 {
            let y = stack.arms[a].impedance.model().tool_pose(&m.theta[a]);
            let e = (y.translation.vector - refs[a].pose.translation.vector).norm();
            max_e[a] = max_e[a].max(e);
            sum2[a] += e * e;
            let rot = y.rotation.inverse() * refs[a].pose.rotation;
            max_rot = max_rot.max(rotation_vector(rot.matrix()).norm());
            let o = r.impedance[a].expect("impedance ran");
            max_joint = max_joint.max((m.theta[a] - o.theta_m).amax());
            damped += usize::from(o.pinv_damping > 0.0);
        }
        n += 1;
    }
    let rms = sum2.map(|s| (s / n as f64).sqrt());
    println!(
        "hand |y − y_d|: left max {:.1} mm rms {:.1} mm, right max {:.1} mm rms {:.1} mm; \
         orientation max {:.1} mrad; |θ − θ_m| max {:.1} mrad; J⁺ damped in {damped} periods",
        max_e[0] * 1e3,
        rms[0] * 1e3,
        max_e[1] * 1e3,
        rms[1] * 1e3,
        max_rot * 1e3,
        max_joint * 1e3
    );
    assert!(max_e.iter().all(|&e| e < 0.030), "{max_e:?}");
    assert!(rms.iter().all(|&e| e < 0.010), "{rms:?}");
    assert!(max_rot < 0.1, "{max_rot}");
}

/// The bridge clamps the set points to the pressures the plant's valves can reach: the shipped
/// bridge and plant files name the same atmosphere, supply and P0 (the bridge once clamped at
/// 0.885 MPa against a 0.801 MPa supply, so a saturated set point was out of the valves' reach).
#[test]
fn bridge_and_plant_agree_on_the_air_supply() {
    let bridge = pneumarm_bridge::BridgeParams::shipped();
    let air = PlantParams::shipped().pneumatics;
    assert_eq!(bridge.atmosphere_pa, air.atmosphere_pa);
    assert_eq!(bridge.supply_pa, air.supply_pa);
    assert_eq!(bridge.p0_pa, air.p0_pa);
}
