//! The in-process ball task with a trace: one CSV row every `--every` seconds (default 0.1)
//! on stdout, for looking at what the controllers and the ball do.
//!
//! `cargo run --release -p pneumarm_stack --example ball_trace [-- --seed N] [--plant-params FILE] > trace.csv`

use pneumarm_impedance::Reference;
use pneumarm_plant::{Plant, PlantParams};
use pneumarm_stack::ball_run::{measure, NullBackend};
use pneumarm_stack::{ControlStack, StackParams};
use pneumarm_task::{BallTask, TaskParams};

fn main() {
    let every: f64 = std::env::args()
        .skip_while(|a| a != "--every")
        .nth(1)
        .map(|v| v.parse().expect("--every SECONDS"))
        .unwrap_or(0.1);
    let mut pp = match std::env::args()
        .skip_while(|a| a != "--plant-params")
        .nth(1)
    {
        Some(f) => {
            PlantParams::from_yaml(&std::fs::read_to_string(f).expect("--plant-params FILE"))
                .expect("a plant parameter file")
        }
        None => PlantParams::shipped(),
    };
    if let Some(seed) = std::env::args().skip_while(|a| a != "--seed").nth(1) {
        pp.sensor.noise_seed = seed.parse().expect("--seed N");
    }
    let mut plant = Plant::new(pp.clone()).unwrap();
    let mut stack =
        ControlStack::new(&StackParams::shipped(), &plant.chamber_pressures_pa()).unwrap();
    let m0 = measure(&plant);
    let p0 = [0, 1].map(|a| stack.arms[a].impedance.model().tool_pose(&m0.theta[a]));
    let task = BallTask::new(
        TaskParams::shipped(),
        pneumarm_stack::task_ball(&pp),
        &p0[0],
        &p0[1],
    )
    .unwrap();
    let start = plant.ball_pose().translation.vector;
    let steps = (stack.period_s() / plant.dt_s()).round() as usize;
    let mut header = String::from("t,phase,bx,by,bz,cl,cr,stand");
    for side in ["l", "r"] {
        for k in ["fx", "fy", "fz"] {
            header += &format!(",{side}_{k}");
        }
        for k in ["ex", "ey", "ez", "dx", "dy", "dz"] {
            header += &format!(",{side}_{k}");
        }
        for j in 0..7 {
            header += &format!(",{side}_q{j}");
        }
        for j in 0..7 {
            header += &format!(",{side}_w{j}");
        }
    }
    println!("{header}");
    let n = (task.duration_s() / stack.period_s()) as usize;
    let stride = (every / stack.period_s()).round().max(1.0) as usize;
    for k in 0..n {
        let t = plant.time_s();
        let s = task.sample(t);
        let refs = [&s.left, &s.right].map(|h| Reference {
            pose: h.pose,
            twist: h.twist,
            accel: h.accel,
            force_ref: Some(h.force_ref),
            load_wrench: h.load_wrench,
        });
        let m = measure(&plant);
        let r = stack.step(t, &m, &refs, &mut NullBackend);
        plant.set_pressure_setpoints(&r.setpoints).unwrap();
        for _ in 0..steps {
            plant.step();
        }
        if !k.is_multiple_of(stride) {
            continue;
        }
        let b = plant.ball_pose().translation.vector - start;
        let c = plant.ball_contacts();
        let mut row = format!(
            "{t:.2},{:?},{:.2},{:.2},{:.2},{},{},{}",
            s.phase,
            b.x * 1e3,
            b.y * 1e3,
            b.z * 1e3,
            u8::from(c.left_pad),
            u8::from(c.right_pad),
            u8::from(c.stand)
        );
        for a in 0..2 {
            let o = r.impedance[a].expect("impedance ran");
            for i in 0..3 {
                row += &format!(",{:.1}", o.force[i]);
            }
            for i in 0..3 {
                row += &format!(",{:.1}", (o.y[i] - o.y_m[i]) * 1e3);
            }
            for i in 0..3 {
                row += &format!(",{:.1}", (o.y[i] - o.y_d[i]) * 1e3);
            }
            for j in 0..7 {
                row += &format!(",{:.1}", (m.theta[a][j] - o.theta_m[j]) * 1e3);
            }
            let sac = &r.sac[a];
            row += &format!(",{:.3}", sac.s1.u_integral[0]);
            for act in &sac.actuators {
                row += &format!(",{:.3},{:.3}", act.u_integral[0], act.u_integral[1]);
            }
        }
        println!("{row}");
    }
}
