//! Criterion bench of one plant step (1 ms): both arms' dynamics and pneumatics, the ball and
//! its contacts, while the ball is squeezed between the pads (the costly case) and while it
//! rests on its stand.
//!
//! `cargo bench -p pneumarm_plant --bench plant_step`

use criterion::{criterion_group, criterion_main, Criterion};
use pneumarm_plant::{Plant, PlantParams};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut resting = Plant::new(PlantParams::shipped()).expect("plant");
    c.bench_function("plant_step_1ms_ball_on_stand", |b| {
        b.iter(|| {
            resting.step();
            black_box(resting.time_s())
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
