//! Criterion benches of the plant step (1 ms: both arms' dynamics and pneumatics, the ball and
//! its contacts): with the ball resting on its stand, and squeezed between the two pads (both
//! pad contacts active, the costly case), each timed over 100 consecutive steps from the same
//! prepared state.
//!
//! `cargo bench -p pneumarm_plant --bench plant_step`

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use nalgebra::{Matrix3, Rotation3, Translation3, Vector3};
use pneumarm_model::{IkOptions, JointVector};
use pneumarm_plant::{Plant, PlantParams, Side};
use std::hint::black_box;

const STEPS: u64 = 100;

/// Both hands 2 mm into the ball's sides.
fn squeezed() -> Plant {
    let mut plant = Plant::new(PlantParams::shipped()).expect("plant");
    let c = plant.ball().position;
    let r = plant.ball().radius;
    for side in Side::BOTH {
        let s = if side == Side::Left { 1.0 } else { -1.0 };
        let n = Vector3::new(0.0, -s, 0.0);
        let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
            Vector3::x(),
            n.cross(&Vector3::x()),
            n,
        ]));
        let target = nalgebra::IsometryMatrix3::from_parts(
            Translation3::new(c.x, s * (r - 0.002), c.z),
            rot,
        );
        let seed = JointVector::from_column_slice(&plant.params().initial_joint_positions_rad);
        let q = plant
            .arm_model(side)
            .inverse_kinematics(&target, &seed, &IkOptions::default())
            .expect("IK")
            .q;
        plant.set_arm_state(side, &q, &JointVector::zeros());
    }
    plant.step();
    let contacts = plant.ball_contacts();
    assert!(
        contacts.left_pad && contacts.right_pad,
        "both pads touch: {contacts:?}"
    );
    plant
}

fn bench(c: &mut Criterion) {
    let resting = Plant::new(PlantParams::shipped()).expect("plant");
    let squeezed = squeezed();
    let mut group = c.benchmark_group("plant");
    group.throughput(Throughput::Elements(STEPS));
    for (name, start) in [
        ("ball_on_stand_100_steps", &resting),
        ("ball_squeezed_100_steps", &squeezed),
    ] {
        group.bench_function(name, |b| {
            b.iter_batched(
                || start.clone(),
                |mut p| {
                    for _ in 0..STEPS {
                        p.step();
                    }
                    black_box(p.time_s())
                },
                BatchSize::SmallInput,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
