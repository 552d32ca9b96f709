//! The ball-handling task in one process, no DDS: the ball task core, the control stack
//! (both arms' impedance and SAC, the bridge) and the plant core, at the shipped parameters.
//! The separate-process run over DDS (launch_scripts/ball_handling.sh) computes the same
//! thing; this is its fast, in-process twin.

use pneumarm_bridge::ValveBackend;
use pneumarm_impedance::{Reference, SensorWrench};
use pneumarm_plant::{Plant, PlantParams};
use pneumarm_stack::{ControlStack, Measurement, StackParams, SIDES};
use pneumarm_task::{Ball, BallTask, Phase, TaskParams};

struct Null;

impl ValveBackend for Null {
    fn send(&mut self, _: &[f64; 28], _: f64) -> Result<(), String> {
        Ok(())
    }
}

fn measure(plant: &Plant) -> Measurement {
    let s = SIDES.map(|s| plant.arm_state(s));
    let wrench = SIDES.map(|s| {
        let w = plant.wrist_wrench(s);
        SensorWrench {
            force: w.force,
            torque: w.torque,
        }
    });
    Measurement {
        theta: [s[0].0, s[1].0],
        theta_dot: [s[0].1, s[1].1],
        wrench,
    }
}

/// From the lift to the release the ball is carried: both pads touch it throughout, the grip
/// stays within the paper's 60–100 N, each hand's position error e = y − y_m stays within the
/// paper's ±30 mm on x, y and z, the ball rises more than 10 cm, comes back onto its stand and
/// is still there, within 2 cm of its start, at the end.
#[test]
fn the_hands_carry_the_ball_up_and_down_and_put_it_back() {
    let pp = PlantParams::shipped();
    let mut plant = Plant::new(pp.clone()).unwrap();
    let mut stack =
        ControlStack::new(&StackParams::shipped(), &plant.chamber_pressures_pa()).unwrap();
    let m0 = measure(&plant);
    let p0 = [0, 1].map(|a| stack.arms[a].impedance.model().tool_pose(&m0.theta[a]));
    let task = BallTask::new(TaskParams::shipped(), Ball::from_plant(&pp), &p0[0], &p0[1]).unwrap();
    let start = plant.ball_pose().translation.vector;
    let steps = (stack.period_s() / plant.dt_s()).round() as usize;
    let lift = task.phase_span(Phase::Lift).expect("a lift");
    let release = task.phase_span(Phase::Release).expect("a release");
    let (mut grip_min, mut grip_max) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut max_rise, mut lost_contact, mut max_e) = (0.0f64, 0usize, 0.0f64);
    let (mut sq, mut carried) = ([[0.0f64; 3]; 2], 0usize);
    let mut at_release = None;
    for _ in 0..(task.duration_s() / stack.period_s()) as usize {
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
        let r = stack.step(t, &m, &refs, &mut Null);
        plant.set_pressure_setpoints(&r.setpoints).unwrap();
        for _ in 0..steps {
            plant.step();
        }
        let ball = plant.ball_pose().translation.vector;
        if t >= lift.t0 && t < release.t0 {
            let o = r.impedance.map(|o| o.expect("impedance ran"));
            grip_min = grip_min.min(-o[0].force[1]).min(o[1].force[1]);
            grip_max = grip_max.max(-o[0].force[1]).max(o[1].force[1]);
            let c = plant.ball_contacts();
            lost_contact += usize::from(!(c.left_pad && c.right_pad));
            max_rise = max_rise.max(ball.z - start.z);
            for (a, o) in o.iter().enumerate() {
                for i in 0..3 {
                    let e = o.y[i] - o.y_m[i];
                    max_e = max_e.max(e.abs());
                    sq[a][i] += e * e;
                }
            }
            carried += 1;
        }
        if at_release.is_none() && t >= release.t0 {
            at_release = Some(ball);
        }
    }
    let back = at_release.expect("reached the release") - start;
    let end = plant.ball_pose().translation.vector - start;
    println!(
        "carrying {:.0}–{:.0} s: grip {grip_min:.1}–{grip_max:.1} N, rise {:.0} mm, \
         max |e| {:.1} mm, periods without both pads {lost_contact}; at the release the ball \
         is {:.1} mm from its start; at the end {:.1} mm",
        lift.t0,
        release.t0,
        max_rise * 1e3,
        max_e * 1e3,
        back.norm() * 1e3,
        end.norm() * 1e3
    );
    let rms = sq.map(|a| a.map(|v| (v / carried.max(1) as f64).sqrt() * 1e3));
    println!(
        "RMS e while carrying, mm: left x {:.1} y {:.1} z {:.1}; right x {:.1} y {:.1} z {:.1}",
        rms[0][0], rms[0][1], rms[0][2], rms[1][0], rms[1][1], rms[1][2]
    );
    assert_eq!(lost_contact, 0);
    assert!(max_e <= 0.030, "max |e| {max_e} m");
    assert!(
        grip_min >= 60.0 && grip_max <= 100.0,
        "{grip_min} {grip_max}"
    );
    assert!(max_rise > 0.10, "{max_rise}");
    assert!(back.norm() < 0.02, "{back}");
    assert!(end.norm() < 0.02, "{end}");
    assert!(
        plant.ball_contacts().stand,
        "the ball is not on its stand at the end"
    );
}
