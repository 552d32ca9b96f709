//! One control period of an arm's SAC: all four subsystems (the shoulder's SISO loop and three
//! 2×2 loops), with the shipped parameters, on a moving target so that every branch of the
//! step (adaptation, integral, filter, clamp checks) runs.

use criterion::{criterion_group, criterion_main, Criterion};
use pneumarm_sac::{ArmInput, ArmSac, SacConfig, Side};
use std::hint::black_box;

fn arm_step(c: &mut Criterion) {
    let cfg = SacConfig::shipped();
    let mut arm = ArmSac::new(cfg.arm(Side::Left)).unwrap();
    // A 10 s recording of inputs, replayed in a loop (its generation is not timed).
    let inputs: Vec<ArmInput> = (0..1000)
        .map(|k| {
            let t = k as f64 * 0.01;
            ArmInput {
                theta: std::array::from_fn(|j| 0.1 * (t + j as f64).sin()),
                theta_dot: std::array::from_fn(|j| 0.1 * (t + j as f64).cos()),
                theta_m: std::array::from_fn(|j| 0.11 * (t + 0.05 + j as f64).sin()),
                theta_m_dot: std::array::from_fn(|j| 0.11 * (t + 0.05 + j as f64).cos()),
                torque_feedforward: [0.0; 7],
            }
        })
        .collect();
    let mut k = 0usize;
    c.bench_function("sac_arm_step_4_subsystems", |b| {
        b.iter(|| {
            k = (k + 1) % inputs.len();
            black_box(arm.step(black_box(&inputs[k]), black_box(0.01)))
        })
    });
}

criterion_group!(benches, arm_step);
criterion_main!(benches);
