//! The ball-handling task in one process, no DDS: the task core, the control stack and the
//! plant core, in lock-step, with the paper's criteria measured on the way. The same
//! computation as the nodes over DDS (launch_scripts/ball_handling.sh), for tests, sweeps
//! over seeds and parameters, and plots.

use crate::{ControlStack, Measurement, StackParams, ARM_CYLINDERS, ARM_JOINTS, SIDES};
use pneumarm_bridge::ValveBackend;
use pneumarm_impedance::{Reference, SensorWrench};
use pneumarm_model::JointVector;
use pneumarm_plant::{Plant, PlantParams};
use pneumarm_sac::ArmInput;
use pneumarm_task::{BallTask, Phase, TaskParams};

/// The paper's criteria while the ball is carried (lift to release), and ours for the end.
pub mod criteria {
    /// Grip along y, N: the paper's Fig. 11 range.
    pub const GRIP_N: (f64, f64) = (60.0, 100.0);
    /// Each component of e = y − y_m, m: the paper's Fig. 10 (±30 mm).
    pub const MAX_ERROR_M: f64 = 0.030;
    /// The ball back within this distance of its start, m.
    pub const BALL_BACK_M: f64 = 0.02;
    /// The ball must rise at least this much in the lift, m.
    pub const MIN_RISE_M: f64 = 0.10;
}

/// A valve backend that sends nothing (the plant takes the set points directly).
pub struct NullBackend;

impl ValveBackend for NullBackend {
    fn send(&mut self, _: &[f64; 28], _: f64) -> Result<(), String> {
        Ok(())
    }
}

/// What the plant's sensors give the controllers.
pub fn measure(plant: &Plant) -> Measurement {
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

/// The outcome of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct BallRunResult {
    /// The plant reported the ball dropped.
    pub dropped: bool,
    /// Control periods between lift and release in which a pad did not touch the ball.
    pub periods_without_both_pads: usize,
    /// Grip along y while carrying, min and max over both hands, N.
    pub grip_n: (f64, f64),
    /// Max |e| per arm [left, right] and axis [x, y, z] while carrying, m.
    pub max_error_m: [[f64; 3]; 2],
    /// RMS e per arm and axis while carrying, m.
    pub rms_error_m: [[f64; 3]; 2],
    /// When the largest |e| component occurred, s.
    pub max_error_time_s: f64,
    /// The ball's largest rise above its start while carrying, m.
    pub max_rise_m: f64,
    /// The ball's distance from its start at the release, m.
    pub back_at_release_m: f64,
    /// The ball's distance from its start at the end, m.
    pub back_at_end_m: f64,
    /// The ball rests on its stand at the end.
    pub on_stand_at_end: bool,
    /// The largest |ΔPc| command of any twin cylinder, Pa.
    pub max_command_pa: f64,
    /// Air drawn from the supply over the task, normal litres.
    pub air_normal_litres: f64,
    /// Simulated time, s.
    pub duration_s: f64,
}

impl BallRunResult {
    /// The largest |e| component of either arm, m.
    pub fn max_error(&self) -> f64 {
        self.max_error_m
            .iter()
            .flatten()
            .fold(0.0f64, |a, &b| a.max(b))
    }

    /// Held: not dropped and both pads on the ball from the lift to the release.
    pub fn held(&self) -> bool {
        !self.dropped && self.periods_without_both_pads == 0
    }

    /// The criteria the run missed, each in a few words with its value (empty: all met).
    pub fn failures(&self) -> Vec<String> {
        let mut f = Vec::new();
        if self.dropped {
            f.push("ball dropped".to_string());
        }
        if self.periods_without_both_pads > 0 {
            f.push(format!(
                "a pad off the ball in {} periods while carrying",
                self.periods_without_both_pads
            ));
        }
        let (lo, hi) = criteria::GRIP_N;
        if self.grip_n.0 < lo || self.grip_n.1 > hi {
            f.push(format!(
                "grip {:.1}-{:.1} N outside {lo}-{hi} N",
                self.grip_n.0, self.grip_n.1
            ));
        }
        if self.max_error() > criteria::MAX_ERROR_M {
            f.push(format!(
                "max |e| {:.1} mm > {:.0} mm at {:.1} s",
                self.max_error() * 1e3,
                criteria::MAX_ERROR_M * 1e3,
                self.max_error_time_s
            ));
        }
        if self.max_rise_m < criteria::MIN_RISE_M {
            f.push(format!("ball rose only {:.0} mm", self.max_rise_m * 1e3));
        }
        if self.back_at_release_m > criteria::BALL_BACK_M
            || self.back_at_end_m > criteria::BALL_BACK_M
        {
            f.push(format!(
                "ball {:.1} mm (release) / {:.1} mm (end) from its start",
                self.back_at_release_m * 1e3,
                self.back_at_end_m * 1e3
            ));
        }
        if !self.on_stand_at_end {
            f.push("ball not on its stand at the end".to_string());
        }
        f
    }

    /// One line for a log.
    pub fn summary_line(&self) -> String {
        let m = self.max_error_m.map(|a| a.map(|v| v * 1e3));
        let r = self.rms_error_m.map(|a| a.map(|v| v * 1e3));
        format!(
            "{}: grip {:.1}-{:.1} N, max |e| mm L [{:.1} {:.1} {:.1}] R [{:.1} {:.1} {:.1}] \
             (at {:.1} s), RMS mm L [{:.1} {:.1} {:.1}] R [{:.1} {:.1} {:.1}], rise {:.0} mm, \
             back {:.1}/{:.1} mm, max |dPc| {:.0} kPa, air {:.0} Nl",
            if self.held() { "held" } else { "NOT held" },
            self.grip_n.0,
            self.grip_n.1,
            m[0][0],
            m[0][1],
            m[0][2],
            m[1][0],
            m[1][1],
            m[1][2],
            self.max_error_time_s,
            r[0][0],
            r[0][1],
            r[0][2],
            r[1][0],
            r[1][1],
            r[1][2],
            self.max_rise_m * 1e3,
            self.back_at_release_m * 1e3,
            self.back_at_end_m * 1e3,
            self.max_command_pa / 1e3,
            self.air_normal_litres
        )
    }
}

/// The time from a measurement to the plant's valves taking the set points computed from
/// it, beyond the control period's own sample and hold. In lock-step (here and over DDS) it
/// is zero; in real time each node runs on its own timer, so a measurement waits up to a
/// period at the impedance controller, at SAC and at the bridge, and the delay varies from
/// period to period. Drawn per period, uniform in whole plant steps (1 ms) between `min_s`
/// and `max_s`, from `seed`; set points are never reordered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopDelay {
    /// Shortest delay, s.
    pub min_s: f64,
    /// Longest delay, s.
    pub max_s: f64,
    /// Seed of the draw.
    pub seed: u64,
}

impl LoopDelay {
    /// No delay: the set points act from the step after the measurement, as in lock-step.
    pub const NONE: LoopDelay = LoopDelay {
        min_s: 0.0,
        max_s: 0.0,
        seed: 0,
    };
}

/// Runs the whole task with these parameters. Errors: a part refused its parameters.
pub fn run(
    plant_params: &PlantParams,
    stack_params: &StackParams,
    task_params: &TaskParams,
) -> Result<BallRunResult, String> {
    run_with_delay(plant_params, stack_params, task_params, &LoopDelay::NONE)
}

/// [`run`] with a loop delay between the controllers and the valves (the real-time case).
pub fn run_with_delay(
    plant_params: &PlantParams,
    stack_params: &StackParams,
    task_params: &TaskParams,
    delay: &LoopDelay,
) -> Result<BallRunResult, String> {
    run_with_link(plant_params, stack_params, task_params, delay, &Link::NONE)
}

/// The link between the robot's side (plant, bridge) and the control computer's (task,
/// controllers) in a real-time run over two hosts: every message that crosses it lost with
/// probability `loss`, independently (the joint states and wrench to each impedance
/// controller and to each SAC, each arm's command to the bridge), and, for the first
/// `outage_s` of the run, every command lost (discovery over a lossy link can take seconds
/// before the first command reaches the bridge, while the controllers already get the
/// plant's states). A controller that misses its input steps on the last one it has, as the
/// nodes do; a lost command leaves the bridge with the arm's previous one.
///
/// With `wait_for_bridge` the controllers and the task wait for the bridge as the nodes do
/// beside a real-time plant (`pneumarm_ros::follow`): while it does not follow (no command
/// yet, holding, venting) SAC tracks its set points (`ArmSac::track`, which is what it then
/// commands), the impedance controller starts from the measured arm each period and the
/// task's time stands still (ball_task waits while the bridge is not ACTIVE).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// Probability of each message's loss, 0..1.
    pub loss: f64,
    /// No command reaches the bridge before this, s.
    pub outage_s: f64,
    /// Seed of the draws.
    pub seed: u64,
    /// Whether the controllers and the task wait for the bridge.
    pub wait_for_bridge: bool,
}

impl Link {
    /// No link: everything arrives, as in lock-step (where the plant waits for the set points
    /// and nothing waits for the bridge).
    pub const NONE: Link = Link {
        loss: 0.0,
        outage_s: 0.0,
        seed: 0,
        wait_for_bridge: false,
    };
}

/// [`run_with_delay`] over a [`Link`].
pub fn run_with_link(
    plant_params: &PlantParams,
    stack_params: &StackParams,
    task_params: &TaskParams,
    delay: &LoopDelay,
    link: &Link,
) -> Result<BallRunResult, String> {
    if !(delay.min_s >= 0.0 && delay.max_s >= delay.min_s && delay.max_s < 1.0) {
        return Err(format!(
            "loop delay {}..{} s: needs 0 <= min <= max < 1 s",
            delay.min_s, delay.max_s
        ));
    }
    if !((0.0..1.0).contains(&link.loss) && link.outage_s >= 0.0 && link.outage_s.is_finite()) {
        return Err(format!(
            "link: loss {} needs 0 <= loss < 1, outage {} s >= 0",
            link.loss, link.outage_s
        ));
    }
    let mut plant = Plant::new(plant_params.clone()).map_err(|e| e.to_string())?;
    let mut stack = ControlStack::new(stack_params, &plant.chamber_pressures_pa())
        .map_err(|e| e.to_string())?;
    let m0 = measure(&plant);
    let p0 = [0, 1].map(|a| stack.arms[a].impedance.model().tool_pose(&m0.theta[a]));
    let task = BallTask::new(
        task_params.clone(),
        crate::task_ball(plant_params),
        &p0[0],
        &p0[1],
    )
    .map_err(|e| e.to_string())?;
    let start = plant.ball_pose().translation.vector;
    let steps = (stack.period_s() / plant.dt_s()).round() as usize;
    let lift = task.phase_span(Phase::Lift).ok_or("the task has no lift")?;
    let release = task
        .phase_span(Phase::Release)
        .ok_or("the task has no release")?;
    let mut grip = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut max_rise, mut lost, mut max_t) = (0.0f64, 0usize, 0.0);
    // The largest |e| component so far, either arm (when it occurred: max_t).
    let mut overall = 0.0f64;
    let mut max_e = [[0.0f64; 3]; 2];
    let (mut sq, mut carried) = ([[0.0f64; 3]; 2], 0usize);
    let mut at_release = None;
    let mut max_command = 0.0f64;
    let mut backend = NullBackend;
    let dt = plant.dt_s();
    let h = stack.period_s();
    let (d_lo, d_hi) = (
        (delay.min_s / dt).round() as usize,
        (delay.max_s / dt).round() as usize,
    );
    let mut rng = crate::sweep::Rng::for_run(delay.seed, 0);
    let mut link_rng = crate::sweep::Rng::for_run(link.seed, 1);
    let arrives = |rng: &mut crate::sweep::Rng| link.loss == 0.0 || rng.unit() >= link.loss;
    // What each arm's impedance controller and SAC last received; each arm's last command
    // that reached the bridge (the measured ΔPc at the start, as the bridge's start).
    let (mut at_impedance, mut at_sac) = ([m0; 2], [m0; 2]);
    let initial = plant.chamber_pressures_pa();
    let mut command = [0.0; 2 * ARM_CYLINDERS];
    for a in 0..2 {
        command[a * ARM_CYLINDERS..(a + 1) * ARM_CYLINDERS]
            .copy_from_slice(&crate::delta_p_of(&initial, a));
    }
    // Set points waiting for their plant step (absolute step index), oldest first.
    let mut pending: std::collections::VecDeque<(usize, [f64; 28])> = Default::default();
    let mut step_index = 0usize;
    // The task's time: the plant's, less the periods it waited for the bridge.
    let mut waited = 0.0f64;
    let mut periods = (task.duration_s() / h) as usize;
    let mut k = 0usize;
    while k < periods {
        k += 1;
        let now = plant.time_s();
        let follows = !link.wait_for_bridge || stack.bridge.mode() == pneumarm_bridge::Mode::Active;
        if !follows {
            waited += h;
            periods += 1;
        }
        let t = now - waited;
        let s = task.sample(t);
        let refs = [&s.left, &s.right].map(|h| Reference {
            pose: h.pose,
            twist: h.twist,
            accel: h.accel,
            force_ref: Some(h.force_ref),
            load_wrench: h.load_wrench,
        });
        let m = measure(&plant);
        let mut sac_out = Vec::with_capacity(2);
        let mut imp_out = Vec::with_capacity(2);
        for a in 0..2 {
            if arrives(&mut link_rng) {
                at_impedance[a] = m;
            }
            if arrives(&mut link_rng) {
                at_sac[a] = m;
            }
            let arm = &mut stack.arms[a];
            let (mi, ms) = (&at_impedance[a], &at_sac[a]);
            if !follows {
                arm.impedance.start(&mi.theta[a], &refs[a]);
            }
            let o = arm.impedance.step(&refs[a], &mi.wrench[a], &mi.theta[a], h);
            let arr = |v: &JointVector| -> [f64; ARM_JOINTS] { std::array::from_fn(|i| v[i]) };
            let out = if follows {
                arm.sac
                    .step(
                        &ArmInput {
                            theta: arr(&ms.theta[a]),
                            theta_dot: arr(&ms.theta_dot[a]),
                            theta_m: arr(&o.theta_m),
                            theta_m_dot: arr(&o.theta_m_dot),
                            torque_feedforward: arr(&o.joint_torque_feedforward),
                        },
                        h,
                    )
                    .delta_p_pa
            } else {
                let applied = crate::delta_p_of(stack.bridge.setpoints(), a);
                arm.sac.track(&applied).ok_or("SAC refused to track")?
            };
            if now >= link.outage_s && arrives(&mut link_rng) {
                command[a * ARM_CYLINDERS..(a + 1) * ARM_CYLINDERS].copy_from_slice(&out);
            }
            sac_out.push(out);
            imp_out.push(o);
        }
        for out in &sac_out {
            for v in out.iter() {
                max_command = max_command.max(v.abs());
            }
        }
        // SAC clamps to its own range, inside the bridge's; before the first command has
        // crossed the link, the bridge has none and holds.
        if now >= link.outage_s {
            let _ = stack.bridge.command(&command, now);
        }
        let setpoints = stack.bridge.update(now, h, &mut backend);
        let d = d_lo + ((rng.unit() * (d_hi - d_lo + 1) as f64) as usize).min(d_hi - d_lo);
        let due = (step_index + d).max(pending.back().map_or(0, |p| p.0));
        pending.push_back((due, setpoints));
        for _ in 0..steps {
            while pending.front().is_some_and(|p| p.0 <= step_index) {
                let (_, sp) = pending.pop_front().expect("checked");
                plant
                    .set_pressure_setpoints(&sp)
                    .map_err(|e| e.to_string())?;
            }
            plant.step();
            step_index += 1;
        }
        let ball = plant.ball_pose().translation.vector;
        if t >= lift.t0 && t < release.t0 {
            let o = [&imp_out[0], &imp_out[1]];
            grip.0 = grip.0.min(-o[0].force[1]).min(o[1].force[1]);
            grip.1 = grip.1.max(-o[0].force[1]).max(o[1].force[1]);
            let c = plant.ball_contacts();
            lost += usize::from(!(c.left_pad && c.right_pad));
            max_rise = max_rise.max(ball.z - start.z);
            for (a, o) in o.iter().enumerate() {
                for i in 0..3 {
                    let e = (o.y[i] - o.y_m[i]).abs();
                    if e > overall {
                        overall = e;
                        max_t = t;
                    }
                    max_e[a][i] = max_e[a][i].max(e);
                    sq[a][i] += e * e;
                }
            }
            carried += 1;
        }
        if at_release.is_none() && t >= release.t0 {
            at_release = Some(ball);
        }
    }
    let back = at_release.ok_or("the run ended before the release")? - start;
    let end = plant.ball_pose().translation.vector - start;
    Ok(BallRunResult {
        dropped: plant.ball_dropped(),
        periods_without_both_pads: lost,
        grip_n: grip,
        max_error_m: max_e,
        rms_error_m: sq.map(|a| a.map(|v| (v / carried.max(1) as f64).sqrt())),
        max_error_time_s: max_t,
        max_rise_m: max_rise,
        back_at_release_m: back.norm(),
        back_at_end_m: end.norm(),
        on_stand_at_end: plant.ball_contacts().stand,
        max_command_pa: max_command,
        air_normal_litres: plant.supply_air_normal_litres(),
        duration_s: plant.time_s(),
    })
}
