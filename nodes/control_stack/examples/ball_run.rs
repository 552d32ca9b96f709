//! One in-process ball task with the shipped parameters (or a plant file): its summary line.
//!
//! `cargo run --release -p pneumarm_stack --example ball_run [-- --plant-params FILE] [--seed N] [--seeds N] [--paper-structure] [--delay-ms MIN,MAX] [--loss P] [--outage S] [--no-wait-for-bridge] [--task-params FILE]`
//!
//! `--delay-ms` adds a loop delay from the measurement to the valves, drawn per period (the
//! real-time case; see `ball_run::LoopDelay`). `--loss P` (0..1) and `--outage S` put a
//! lossy link between the plant's side and the controllers' (two hosts; see
//! `ball_run::Link`), over which the controllers wait for the bridge as the nodes do, unless
//! `--no-wait-for-bridge`.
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
    let mut tp = match value("--task-params") {
        // An overlay of the built-in file, as the node reads it (keys not given keep theirs).
        Some(f) => {
            fn merge(a: &mut serde_norway::Value, b: serde_norway::Value) {
                match (a, b) {
                    (serde_norway::Value::Mapping(a), serde_norway::Value::Mapping(b)) => {
                        for (k, v) in b {
                            match a.get_mut(&k) {
                                Some(old) => merge(old, v),
                                None => {
                                    a.insert(k, v);
                                }
                            }
                        }
                    }
                    (a, b) => *a = b,
                }
            }
            let mut base: serde_norway::Value =
                serde_norway::from_str(pneumarm_task::params::DEFAULT_YAML).unwrap();
            merge(
                &mut base,
                serde_norway::from_str(&std::fs::read_to_string(&f).unwrap()).unwrap(),
            );
            TaskParams::from_yaml(&serde_norway::to_string(&base).unwrap()).unwrap()
        }
        None => TaskParams::shipped(),
    };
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
    let delay = value("--delay-ms").map_or(ball_run::LoopDelay::NONE, |v| {
        let (a, b) = v.split_once(',').unwrap_or((&v, &v));
        ball_run::LoopDelay {
            min_s: a.parse::<f64>().unwrap() * 1e-3,
            max_s: b.parse::<f64>().unwrap() * 1e-3,
            seed: 0,
        }
    });
    let loss: f64 = value("--loss").map_or(0.0, |v| v.parse().unwrap());
    let outage_s: f64 = value("--outage").map_or(0.0, |v| v.parse().unwrap());
    let wait_for_bridge =
        (loss > 0.0 || outage_s > 0.0) && !args.iter().any(|a| a == "--no-wait-for-bridge");
    let mut ok = 0;
    for k in 0..seeds {
        pp.sensor.noise_seed = first + k;
        let t = std::time::Instant::now();
        let r = ball_run::run_with_link(
            &pp,
            &sp,
            &tp,
            &ball_run::LoopDelay {
                seed: pp.sensor.noise_seed,
                ..delay
            },
            &ball_run::Link {
                loss,
                outage_s,
                seed: pp.sensor.noise_seed,
                wait_for_bridge,
            },
        )
        .unwrap();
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
