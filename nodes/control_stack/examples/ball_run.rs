//! One in-process ball task with the shipped parameters (or a plant file): its summary line.
//!
//! `cargo run --release -p pneumarm_stack --example ball_run [-- --plant-params FILE] [--seed N] [--paper-structure]`
use pneumarm_plant::PlantParams;
use pneumarm_stack::{ball_run, StackParams};
use pneumarm_task::TaskParams;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let value = |k: &str| {
        args.iter()
            .position(|a| a == k)
            .map(|i| args[i + 1].clone())
    };
    let mut pp = match value("--plant-params") {
        Some(f) => PlantParams::from_yaml(&std::fs::read_to_string(&f).unwrap()).unwrap(),
        None => PlantParams::shipped(),
    };
    if let Some(s) = value("--seed") {
        pp.sensor.noise_seed = s.parse().unwrap();
    }
    let mut sp = StackParams::shipped();
    if let Some(d) = value("--lead") {
        let d: f64 = d.parse().unwrap();
        for arm in [&mut sp.sac.left, &mut sp.sac.right] {
            arm.s1.compensator.d_s = arm.s1.compensator.d_s.map(|v| v.signum() * d);
            for s in arm.s2_to_s4.iter_mut() {
                s.compensator.d_s = s.compensator.d_s.map(|v| v.signum() * d);
            }
        }
    }
    if let Some(g) = value("--friction-comp") {
        let g: f64 = g.parse().unwrap();
        for arm in [&mut sp.sac.left, &mut sp.sac.right] {
            arm.s1.friction_compensation_gain = g;
            for s in arm.s2_to_s4.iter_mut().take(2) {
                s.friction_compensation_gain = g;
            }
        }
    }
    let mut tp = TaskParams::shipped();
    if let Some(v) = value("--load-share") {
        tp.load_feedforward.share = v.parse().unwrap();
    }
    if let Some(v) = value("--fc-velocity") {
        let v: f64 = v.parse().unwrap();
        for arm in [&mut sp.sac.left, &mut sp.sac.right] {
            arm.s1.friction_compensation_velocity_rad_per_s = v;
            for s in arm.s2_to_s4.iter_mut() {
                s.friction_compensation_velocity_rad_per_s = v;
            }
        }
    }
    if let Some(v) = value("--fc-error") {
        let v: f64 = v.parse().unwrap();
        for arm in [&mut sp.sac.left, &mut sp.sac.right] {
            arm.s1.friction_compensation_error_rate_per_s = v;
            for s in arm.s2_to_s4.iter_mut() {
                s.friction_compensation_error_rate_per_s = v;
            }
        }
    }
    if let Some(v) = value("--s4-friction-comp") {
        for arm in [&mut sp.sac.left, &mut sp.sac.right] {
            arm.s2_to_s4[2].friction_compensation_gain = v.parse().unwrap();
        }
    }
    if args.iter().any(|a| a == "--paper-structure") {
        sp = sp.paper_structure();
        tp = tp.paper_structure();
    }
    let seeds: u64 = value("--seeds").map_or(1, |s| s.parse().unwrap());
    let first = value("--first-seed").map_or(pp.sensor.noise_seed, |s| s.parse().unwrap());
    let mut ok = 0;
    for k in 0..seeds {
        pp.sensor.noise_seed = first + k;
        let t = std::time::Instant::now();
        let r = ball_run::run(&pp, &sp, &tp).unwrap();
        println!(
            "seed {}: {} ({:.2} s compute)",
            pp.sensor.noise_seed,
            r.summary_line(),
            t.elapsed().as_secs_f64()
        );
        for f in r.failures() {
            println!("  failed: {f}");
        }
        ok += usize::from(r.failures().is_empty());
    }
    println!("{ok} of {seeds} met every criterion");
}
