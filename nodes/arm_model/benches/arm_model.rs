//! Criterion benches of one arm's model quantities, over 1024 pre-drawn states within the
//! joint limits (cycled, so no single input stays cached), as the Pinocchio bench in
//! `benches/pinocchio/` does for the same URDF.
//!
//! `cargo bench -p pneumarm_model --bench arm_model`

use criterion::{criterion_group, criterion_main, Criterion};
use pneumarm_model::{ArmModel, JointVector, Side};
use std::hint::black_box;

const STATES: usize = 1024;

fn states(arm: &ArmModel) -> Vec<(JointVector, JointVector, JointVector)> {
    let mut s: u64 = 0x5EED;
    let mut next = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..STATES)
        .map(|_| {
            let q = JointVector::from_fn(|i, _| {
                let l = arm.limits()[i];
                l.lower + (l.upper - l.lower) * next()
            });
            let v = JointVector::from_fn(|_, _| 4.0 * next() - 2.0);
            let a = JointVector::from_fn(|_, _| 10.0 * next() - 5.0);
            (q, v, a)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let arm = ArmModel::from_description(Side::Left).expect("model");
    let data = states(&arm);
    let mut group = c.benchmark_group("left_arm");
    macro_rules! cycle {
        ($name:literal, |$q:ident, $v:ident, $a:ident| $body:expr) => {
            group.bench_function($name, |b| {
                let mut k = 0;
                b.iter(|| {
                    let ($q, $v, $a) = &data[k & (STATES - 1)];
                    k += 1;
                    let _ = ($v, $a);
                    black_box($body)
                })
            });
        };
    }
    cycle!("tool_pose", |q, v, a| arm.tool_pose(black_box(q)));
    cycle!("jacobian", |q, v, a| arm.jacobian(black_box(q)));
    cycle!("mass_matrix", |q, v, a| arm.mass_matrix(black_box(q)));
    cycle!("gravity", |q, v, a| arm.gravity(black_box(q)));
    cycle!("rnea", |q, v, a| arm.inverse_dynamics(
        black_box(q),
        black_box(v),
        black_box(a)
    ));
    cycle!("nonlinear_effects", |q, v, a| arm
        .nonlinear_effects(black_box(q), black_box(v)));
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
