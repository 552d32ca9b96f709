//! Criterion bench of one 10 ms control period of the whole stack for both arms: two
//! impedance controllers (eq. 2, FK, Jacobian, the wrench's rotation into the base frame, the
//! Q-weighted damped J⁺), eight SAC subsystems (two SISO, six 2×2) and the pressure bridge.
//! The states are 256 consecutive periods of a closed-loop run along a Cartesian path, cycled,
//! so every call sees a different, realistic input; the stack's own state evolves as in a run.
//! Also each part alone on the same inputs.
//!
//! `cargo bench -p pneumarm_stack --bench control_period`

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Translation3, Vector3, Vector6};
use pneumarm_bridge::{PressureBridge, ValveBackend};
use pneumarm_impedance::{Reference, SensorWrench};
use pneumarm_model::JointVector;
use pneumarm_plant::{Plant, PlantParams};
use pneumarm_sac::ArmInput;
use pneumarm_stack::{ControlStack, Measurement, StackParams, SIDES};
use std::hint::black_box;

struct Discard;

impl ValveBackend for Discard {
    fn send(&mut self, s: &[f64; 28], _: f64) -> Result<(), String> {
        black_box(s);
        Ok(())
    }
}

struct Sample {
    time_s: f64,
    measurement: Measurement,
    references: [Reference; 2],
}

/// 256 periods of a closed-loop run: both hands 5 cm forward and up in 2.56 s.
fn record() -> (Vec<Sample>, [f64; 28]) {
    let mut plant = Plant::new(PlantParams::shipped()).expect("plant");
    let pressures = plant.chamber_pressures_pa();
    let mut stack = ControlStack::new(&StackParams::shipped(), &pressures).expect("stack");
    let measure = |plant: &Plant| {
        let s = SIDES.map(|s| plant.arm_state(s));
        Measurement {
            theta: [s[0].0, s[1].0],
            theta_dot: [s[0].1, s[1].1],
            wrench: SIDES.map(|s| {
                let w = plant.wrist_wrench(s);
                SensorWrench {
                    force: w.force,
                    torque: w.torque,
                }
            }),
        }
    };
    let m0 = measure(&plant);
    let p0 = [0, 1].map(|a| stack.arms[a].impedance.model().tool_pose(&m0.theta[a]));
    let mut out = Vec::new();
    for k in 0..256 {
        let s = k as f64 / 256.0;
        let references = [0, 1].map(|a| {
            let mut pose = p0[a];
            pose.translation =
                Translation3::from(p0[a].translation.vector + Vector3::new(0.05, 0.0, 0.05) * s);
            let mut twist = Vector6::zeros();
            twist[0] = 0.05 / 2.56;
            twist[2] = 0.05 / 2.56;
            Reference {
                pose,
                twist,
                accel: Vector6::zeros(),
                force_ref: None,
                load_wrench: Vector6::zeros(),
            }
        });
        let m = measure(&plant);
        let r = stack.step(plant.time_s(), &m, &references, &mut Discard);
        plant
            .set_pressure_setpoints(&r.setpoints)
            .expect("set points");
        for _ in 0..10 {
            plant.step();
        }
        out.push(Sample {
            time_s: plant.time_s(),
            measurement: m,
            references,
        });
    }
    (out, pressures)
}

fn bench(c: &mut Criterion) {
    let (samples, pressures) = record();
    let params = StackParams::shipped();
    let mut g = c.benchmark_group("control_period");

    let mut stack = ControlStack::new(&params, &pressures).expect("stack");
    let mut i = 0;
    g.bench_function("both_arms_full_stack", |b| {
        b.iter(|| {
            let s = &samples[i % samples.len()];
            i += 1;
            black_box(stack.step(s.time_s, &s.measurement, &s.references, &mut Discard))
        })
    });

    let mut stack = ControlStack::new(&params, &pressures).expect("stack");
    let mut i = 0;
    g.bench_function("impedance_both_arms", |b| {
        b.iter(|| {
            let s = &samples[i % samples.len()];
            i += 1;
            for a in 0..2 {
                black_box(stack.arms[a].impedance.step(
                    &s.references[a],
                    &s.measurement.wrench[a],
                    &s.measurement.theta[a],
                    0.01,
                ));
            }
        })
    });

    let mut stack = ControlStack::new(&params, &pressures).expect("stack");
    let mut i = 0;
    g.bench_function("sac_eight_subsystems", |b| {
        b.iter(|| {
            let s = &samples[i % samples.len()];
            i += 1;
            for a in 0..2 {
                let arr = |v: &JointVector| -> [f64; 7] { std::array::from_fn(|j| v[j]) };
                let input = ArmInput {
                    theta: arr(&s.measurement.theta[a]),
                    theta_dot: arr(&s.measurement.theta_dot[a]),
                    theta_m: arr(&s.measurement.theta[a]),
                    theta_m_dot: [0.0; 7],
                    torque_feedforward: [0.0; 7],
                };
                black_box(stack.arms[a].sac.step(&input, 0.01));
            }
        })
    });

    let mut bridge = PressureBridge::new(params.bridge.clone(), &pressures);
    let mut t = 0.0f64;
    g.bench_function("bridge", |b| {
        b.iter(|| {
            t += 0.01;
            let cmd = [1000.0 * (t * 3.0).sin(); 14];
            let _ = bridge.command(black_box(&cmd), t);
            black_box(bridge.update(t, 0.01, &mut Discard))
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
