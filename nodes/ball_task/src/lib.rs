//! The ball-handling task of the paper (section 5) as a pure core: no DDS, no clock.
//!
//! Started with the measured hand poses, it gives for any time t (seconds since the start)
//! each hand's reference pose y_d, twist ẏ_d, acceleration ÿ_d and reference force F* in
//! base_link, and the phase with its start time and progress:
//!
//! | phase | what the hands do |
//! |---|---|
//! | APPROACH | hold, then from the start poses to the pre-grasp poses, pads facing the ball a few cm off its surface; orientation slerped from the measured one to the task's |
//! | GRASP | close in to the ball's surface, ramp F*_y from 0 to ±`grip_force_n`, hold |
//! | LIFT | carry the ball up and down through `lift.heights_m` above the stand |
//! | LOWER | back down onto the stand, hold |
//! | RELEASE | ramp F*_y to 0, then open to the pre-grasp poses |
//! | RETRACT | back to the start poses |
//! | DONE | at rest |
//!
//! Every piece is a minimum-jerk segment between poses at rest (and the force ramps the
//! same), so the references are C2 in time, with analytic rates. After APPROACH the hand
//! orientation is constant. The right hand's F* is +y (towards the ball from −y), the left
//! hand's −y, as the paper's F*_r = [0, 90, 0], F*_l = [*, −90, 0]; which axes are impedance
//! axes is the controller's business.
#![warn(missing_docs)]

pub mod params;
pub mod trajectory;

use nalgebra::{Matrix3, Rotation3, Vector3, Vector6};
pub use params::TaskParams;
pub use pneumarm_description::Side;
use pneumarm_model::Pose;
use trajectory::{find, PoseSegment, PoseTarget, RampSegment};

/// The phases of the task, with the codes of `pneumarm_msgs/TaskPhase`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Phase {
    /// Not started (t < 0).
    Idle = 0,
    /// To the pre-grasp poses.
    Approach = 1,
    /// Close in and grip.
    Grasp = 2,
    /// Carry the ball up and down.
    Lift = 3,
    /// Put it back on its stand.
    Lower = 4,
    /// Let go and open.
    Release = 5,
    /// Back to the start.
    Retract = 6,
    /// Finished.
    Done = 7,
}

impl Phase {
    /// The `TaskPhase.phase` code.
    pub fn code(self) -> u8 {
        self as u8
    }

    /// The `TaskPhase.label`, e.g. `"approach"`.
    pub fn label(self) -> &'static str {
        match self {
            Phase::Idle => "idle",
            Phase::Approach => "approach",
            Phase::Grasp => "grasp",
            Phase::Lift => "lift",
            Phase::Lower => "lower",
            Phase::Release => "release",
            Phase::Retract => "retract",
            Phase::Done => "done",
        }
    }
}

/// The ball at rest on its stand, base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ball {
    /// Centre, m.
    pub centre: Vector3<f64>,
    /// Radius, m.
    pub radius_m: f64,
    /// Weight, N (mass times gravity).
    pub weight_n: f64,
}

/// The ball and its stand as the plant's parameter file gives them (`params/plant.yaml`,
/// `ball` and `gravity_m_per_s2`): what the task needs to know of the world it works in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BallOnStand {
    /// The ball's mass, kg.
    pub mass_kg: f64,
    /// The ball's radius, m.
    pub radius_m: f64,
    /// Centre of the stand's pin circle, base frame, m.
    pub circle_centre_m: [f64; 3],
    /// Radius of the pin circle, m.
    pub circle_radius_m: f64,
    /// Radius of each pin, m.
    pub pin_radius_m: f64,
    /// Gravity along −z of base_link, m/s².
    pub gravity_m_per_s2: f64,
}

/// The plant's parameter file as far as the task reads it: every other key is the plant's.
mod plant_file {
    use serde::Deserialize;

    #[derive(Deserialize)]
    pub struct File {
        #[serde(rename = "/**")]
        pub all: Node,
    }

    #[derive(Deserialize)]
    pub struct Node {
        #[serde(rename = "ros__parameters")]
        pub params: Params,
    }

    #[derive(Deserialize)]
    pub struct Params {
        pub gravity_m_per_s2: f64,
        pub ball: Ball,
    }

    #[derive(Deserialize)]
    pub struct Ball {
        pub mass_kg: f64,
        pub radius_m: f64,
        pub stand_pins: StandPins,
    }

    #[derive(Deserialize)]
    pub struct StandPins {
        pub circle_centre_m: [f64; 3],
        pub circle_radius_m: f64,
        pub pin_radius_m: f64,
    }
}

/// Why the ball could not be read from a plant parameter file.
#[derive(Debug, thiserror::Error)]
pub enum BallFileError {
    /// Not a plant parameter file with the ball's keys and types.
    #[error("plant parameters: {0}")]
    Yaml(#[from] serde_norway::Error),
    /// A value out of range.
    #[error("plant parameter `{key}` = {value}: {reason}")]
    Invalid {
        /// The key path, e.g. `ball.radius_m`.
        key: &'static str,
        /// The value, printed.
        value: String,
        /// Why.
        reason: &'static str,
    },
}

impl BallOnStand {
    /// The ball and its stand of the shipped `params/plant.yaml`.
    pub fn shipped() -> BallOnStand {
        BallOnStand::from_plant_yaml(PLANT_YAML).expect("params/plant.yaml is valid")
    }

    /// The ball and its stand of a whole plant parameter file (a file like
    /// `params/plant.yaml`); the other keys are the plant's to check.
    pub fn from_plant_yaml(yaml: &str) -> Result<BallOnStand, BallFileError> {
        let file: plant_file::File = serde_norway::from_str(yaml)?;
        let p = file.all.params;
        let (b, s) = (&p.ball, &p.ball.stand_pins);
        let bad = |key, value: f64, reason| BallFileError::Invalid {
            key,
            value: format!("{value:?}"),
            reason,
        };
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !(p.gravity_m_per_s2.is_finite() && p.gravity_m_per_s2 >= 0.0) {
            return Err(bad("gravity_m_per_s2", p.gravity_m_per_s2, "must be >= 0"));
        }
        if !positive(b.mass_kg) {
            return Err(bad("ball.mass_kg", b.mass_kg, "must be > 0"));
        }
        if !positive(b.radius_m) {
            return Err(bad("ball.radius_m", b.radius_m, "must be > 0"));
        }
        if let Some(&c) = s.circle_centre_m.iter().find(|c| !c.is_finite()) {
            return Err(bad("ball.stand_pins.circle_centre_m", c, "must be finite"));
        }
        if !positive(s.pin_radius_m) {
            return Err(bad(
                "ball.stand_pins.pin_radius_m",
                s.pin_radius_m,
                "must be > 0",
            ));
        }
        if !(positive(s.circle_radius_m) && s.circle_radius_m < b.radius_m) {
            return Err(bad(
                "ball.stand_pins.circle_radius_m",
                s.circle_radius_m,
                "must be > 0 and below the ball's radius",
            ));
        }
        Ok(BallOnStand {
            mass_kg: b.mass_kg,
            radius_m: b.radius_m,
            circle_centre_m: s.circle_centre_m,
            circle_radius_m: s.circle_radius_m,
            pin_radius_m: s.pin_radius_m,
            gravity_m_per_s2: p.gravity_m_per_s2,
        })
    }
}

/// The shipped plant parameter file, `params/plant.yaml`, where the ball and its stand are
/// written down.
pub const PLANT_YAML: &str = include_str!("../../../params/plant.yaml");

impl Ball {
    /// Where the ball rests: on the three pins of its stand, its centre above the pin
    /// circle's centre by √((r + r_pin)² − R²).
    pub fn resting(s: &BallOnStand) -> Ball {
        let reach = s.radius_m + s.pin_radius_m;
        let height = (reach * reach - s.circle_radius_m * s.circle_radius_m).sqrt();
        Ball {
            centre: Vector3::from(s.circle_centre_m) + Vector3::new(0.0, 0.0, height),
            radius_m: s.radius_m,
            weight_n: s.mass_kg * s.gravity_m_per_s2,
        }
    }

    /// The ball at rest on its stand as the shipped `params/plant.yaml` puts it.
    pub fn shipped() -> Ball {
        Ball::resting(&BallOnStand::shipped())
    }
}

/// Errors from building the task.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TaskError {
    /// A start pose is not finite or not a rotation.
    #[error("the {0:?} hand's start pose is not a finite rigid transform")]
    BadStartPose(Side),
    /// The ball is not finite or has no size.
    #[error("the ball's centre or radius is not valid")]
    BadBall,
}

/// One hand's reference at one instant, base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandReference {
    /// y_d: the tool-centre pose.
    pub pose: Pose,
    /// ẏ_d: linear (m/s) then angular (rad/s) velocity.
    pub twist: Vector6<f64>,
    /// ÿ_d: linear (m/s²) then angular (rad/s²) acceleration.
    pub accel: Vector6<f64>,
    /// F*: force (N) then torque (N·m) the hand should exert on the ball.
    pub force_ref: Vector6<f64>,
    /// The ball's weight share this hand is expected to carry, as a wrench the hand exerts
    /// (+z, N): fed forward to the joints, not part of the impedance law. Zero while the ball
    /// sits on its stand.
    pub load_wrench: Vector6<f64>,
}

/// Both hands' references and the phase at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskSample {
    /// The time asked for, s since the start.
    pub t_s: f64,
    /// The phase at t.
    pub phase: Phase,
    /// When this phase started, s since the start.
    pub phase_start_s: f64,
    /// Progress through the phase, 0..1.
    pub progress: f64,
    /// The left hand's reference.
    pub left: HandReference,
    /// The right hand's reference.
    pub right: HandReference,
}

impl TaskSample {
    /// The reference of one hand.
    pub fn hand(&self, side: Side) -> &HandReference {
        match side {
            Side::Left => &self.left,
            Side::Right => &self.right,
        }
    }
}

/// A phase and its time span, s since the start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseSpan {
    /// The phase.
    pub phase: Phase,
    /// Start, s.
    pub t0: f64,
    /// End, s.
    pub t1: f64,
}

/// A pose the hand rests at on the way, with when it gets there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoint {
    /// The phase whose move ends here.
    pub phase: Phase,
    /// Arrival time, s since the start.
    pub t_s: f64,
    /// The tool-centre pose.
    pub pose: Pose,
}

/// One hand's track: contiguous pose segments and grip-force segments.
#[derive(Debug, Clone)]
struct HandTrack {
    poses: Vec<PoseSegment>,
    grip: Vec<RampSegment>,
    /// The unit direction of this hand's F*: towards the ball along y.
    force_dir: Vector3<f64>,
}

/// The ball-handling task: both hands' references over the whole experiment.
#[derive(Debug, Clone)]
pub struct BallTask {
    params: TaskParams,
    ball: Ball,
    hands: [HandTrack; 2],
    phases: Vec<PhaseSpan>,
    /// The carried share of the load feedforward, 0..1, shared by both hands.
    load: Vec<RampSegment>,
    duration_s: f64,
}

/// The load feedforward's timeline, 0..1: taken on over `ramp_s` ending at the start of the
/// first LIFT (the ball still on its pins, so the hands hold their place while the joints'
/// torque for the weight is built; the lift then starts with it, not against the joints'
/// static friction), within GRASP's hold after its force ramp; given off over `ramp_s`
/// from `given_off_t0` (the ball back on its pins: the start of LOWER's hold). Minimum-jerk
/// ramps, like F*. Empty without a lift.
fn load_schedule(
    phases: &[PhaseSpan],
    p: &params::LoadFeedforward,
    given_off_t0: f64,
) -> Vec<RampSegment> {
    let Some(lift) = phases.iter().find(|s| s.phase == Phase::Lift) else {
        return Vec::new();
    };
    // TaskParams checks that GRASP's hold (after its force ramp) is at least ramp_s long.
    let done = lift.t0 - p.settle_s;
    let on = done - p.ramp_s;
    let off = given_off_t0.max(lift.t0);
    // Each ramp holds its end values outside its span (RampSegment::at clamps), and `find`
    // picks the first segment before it starts.
    vec![
        RampSegment {
            t0: on,
            t1: done,
            from: 0.0,
            to: 1.0,
        },
        RampSegment {
            t0: off,
            t1: off + p.ramp_s,
            from: 1.0,
            to: 0.0,
        },
    ]
}

/// The mirror in the XZ plane.
fn mirror() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0))
}

fn index(side: Side) -> usize {
    match side {
        Side::Left => 0,
        Side::Right => 1,
    }
}

/// +1 for the left hand (on +y of the ball), −1 for the right.
fn side_sign(side: Side) -> f64 {
    match side {
        Side::Left => 1.0,
        Side::Right => -1.0,
    }
}

/// Builds both tracks step by step; each step is shared by both hands.
struct Builder {
    t: f64,
    at: [PoseTarget; 2],
    grip: f64,
    hands: [HandTrack; 2],
    phases: Vec<PhaseSpan>,
}

impl Builder {
    fn mark(&mut self, phase: Phase, t0: f64, t1: f64) {
        match self.phases.last_mut() {
            Some(last) if last.phase == phase => last.t1 = t1,
            _ => self.phases.push(PhaseSpan { phase, t0, t1 }),
        }
    }

    /// Both hands to `to` over `duration`, the grip unchanged.
    fn moving(&mut self, phase: Phase, duration: f64, to: [PoseTarget; 2]) {
        let (t0, t1) = (self.t, self.t + duration);
        for k in 0..2 {
            self.hands[k]
                .poses
                .push(PoseSegment::new(t0, t1, self.at[k], to[k]));
            self.hands[k].grip.push(RampSegment {
                t0,
                t1,
                from: self.grip,
                to: self.grip,
            });
        }
        self.at = to;
        self.t = t1;
        self.mark(phase, t0, t1);
    }

    /// Both hands still, the grip ramped to `grip` over `duration` (a hold if unchanged).
    fn ramp(&mut self, phase: Phase, duration: f64, grip: f64) {
        if duration <= 0.0 {
            return;
        }
        let (t0, t1) = (self.t, self.t + duration);
        for k in 0..2 {
            self.hands[k]
                .poses
                .push(PoseSegment::new(t0, t1, self.at[k], self.at[k]));
            self.hands[k].grip.push(RampSegment {
                t0,
                t1,
                from: self.grip,
                to: grip,
            });
        }
        self.grip = grip;
        self.t = t1;
        self.mark(phase, t0, t1);
    }

    fn hold(&mut self, phase: Phase, duration: f64) {
        let g = self.grip;
        self.ramp(phase, duration, g);
    }
}

fn valid_pose(p: &Pose) -> bool {
    let r = p.rotation.matrix();
    p.translation.vector.iter().all(|v| v.is_finite())
        && r.iter().all(|v| v.is_finite())
        && (r.transpose() * r - Matrix3::identity()).amax() < 1e-6
        && (r.determinant() - 1.0).abs() < 1e-6
}

impl BallTask {
    /// The task for `ball`, with the hands starting at `start_left` and `start_right` (the
    /// measured tool-centre poses at t = 0).
    pub fn new(
        params: TaskParams,
        ball: Ball,
        start_left: &Pose,
        start_right: &Pose,
    ) -> Result<BallTask, TaskError> {
        if !valid_pose(start_left) {
            return Err(TaskError::BadStartPose(Side::Left));
        }
        if !valid_pose(start_right) {
            return Err(TaskError::BadStartPose(Side::Right));
        }
        if !(ball.centre.iter().all(|v| v.is_finite())
            && ball.radius_m.is_finite()
            && ball.radius_m > 0.0
            && ball.weight_n.is_finite()
            && ball.weight_n >= 0.0)
        {
            return Err(TaskError::BadBall);
        }
        let start = [start_left, start_right].map(|p| PoseTarget {
            position: p.translation.vector,
            // Re-orthonormalised: the measured pose may carry rounding.
            rotation: Rotation3::from_matrix(p.rotation.matrix()),
        });
        let orientation = Side::BOTH.map(|s| task_orientation(&params, s));
        let at_offset = |off: f64, height: f64| {
            Side::BOTH.map(|s| PoseTarget {
                position: ball.centre
                    + Vector3::new(0.0, side_sign(s) * (ball.radius_m + off), height),
                rotation: orientation[index(s)],
            })
        };
        let pre_grasp = at_offset(params.pre_grasp_clearance_m, 0.0);
        let grasp = at_offset(-params.grasp_squeeze_m, 0.0);
        let force_dir = |s: Side| Vector3::new(0.0, -side_sign(s), 0.0);
        let mut b = Builder {
            t: 0.0,
            at: start,
            grip: 0.0,
            hands: Side::BOTH.map(|s| HandTrack {
                poses: Vec::new(),
                grip: Vec::new(),
                force_dir: force_dir(s),
            }),
            phases: Vec::new(),
        };
        let p = &params;
        b.hold(Phase::Approach, p.approach.hold_s);
        b.moving(Phase::Approach, p.approach.move_s, pre_grasp);
        b.moving(Phase::Grasp, p.grasp.close_s, grasp);
        b.ramp(Phase::Grasp, p.grasp.force_ramp_s, p.grip_force_n);
        b.hold(Phase::Grasp, p.grasp.hold_s);
        for ((h, m), hold) in p
            .lift
            .heights_m
            .iter()
            .zip(&p.lift.move_s)
            .zip(&p.lift.hold_s)
        {
            b.moving(Phase::Lift, *m, at_offset(-p.grasp_squeeze_m, *h));
            b.hold(Phase::Lift, *hold);
        }
        // Down to the grasp height less the set-down depth: the pins take the ball's weight
        // from the hands before the grip is released.
        b.moving(
            Phase::Lower,
            p.lower.move_s,
            at_offset(-p.grasp_squeeze_m, -p.lower.set_down_m),
        );
        let lower_hold_t0 = b.t;
        b.hold(Phase::Lower, p.lower.hold_s);
        b.ramp(Phase::Release, p.release.force_ramp_s, 0.0);
        b.moving(Phase::Release, p.release.open_s, pre_grasp);
        let end = if p.retract.to_start { start } else { pre_grasp };
        b.moving(Phase::Retract, p.retract.move_s, end);
        let duration_s = b.t;
        let load = load_schedule(&b.phases, &p.load_feedforward, lower_hold_t0);
        Ok(BallTask {
            params,
            ball,
            hands: b.hands,
            phases: b.phases,
            load,
            duration_s,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &TaskParams {
        &self.params
    }

    /// The ball.
    pub fn ball(&self) -> &Ball {
        &self.ball
    }

    /// From the start to DONE, s.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// The phases APPROACH to RETRACT with their spans, in order (DONE follows the last).
    pub fn phases(&self) -> &[PhaseSpan] {
        &self.phases
    }

    /// The span of `phase`, if it is one of [`BallTask::phases`].
    pub fn phase_span(&self, phase: Phase) -> Option<PhaseSpan> {
        self.phases.iter().copied().find(|s| s.phase == phase)
    }

    /// The task orientation of a hand (constant from the end of APPROACH to the start of
    /// RETRACT).
    pub fn task_orientation(&self, side: Side) -> Rotation3<f64> {
        task_orientation(&self.params, side)
    }

    /// Every pose a hand comes to rest at, in order: the start, then the end of each move.
    pub fn waypoints(&self, side: Side) -> Vec<Waypoint> {
        let track = &self.hands[index(side)];
        let mut out = Vec::new();
        if let Some(first) = track.poses.first() {
            out.push(Waypoint {
                phase: Phase::Approach,
                t_s: first.t0,
                pose: pose_of(&first.from),
            });
        }
        for seg in &track.poses {
            if seg.from != seg.to {
                out.push(Waypoint {
                    phase: self.phase_at(seg.t1 - 1e-9).0,
                    t_s: seg.t1,
                    pose: pose_of(&seg.to),
                });
            }
        }
        out
    }

    /// The times where one segment ends and the next starts (for continuity checks).
    pub fn segment_boundaries(&self) -> Vec<f64> {
        let mut t: Vec<f64> = self.hands[0].poses.iter().map(|s| s.t0).skip(1).collect();
        t.push(self.duration_s);
        t
    }

    /// (phase, its start, progress) at t.
    fn phase_at(&self, t: f64) -> (Phase, f64, f64) {
        if t < 0.0 {
            return (Phase::Idle, 0.0, 0.0);
        }
        if t >= self.duration_s {
            return (Phase::Done, self.duration_s, 1.0);
        }
        let span = find(&self.phases, t, |s| s.t0).expect("at least one phase");
        let len = span.t1 - span.t0;
        let progress = if len > 0.0 {
            ((t - span.t0) / len).clamp(0.0, 1.0)
        } else {
            1.0
        };
        (span.phase, span.t0, progress)
    }

    /// Both hands' references and the phase at t, s since the start. Before 0 the hands are
    /// held at their start poses (IDLE), after the end at their final poses (DONE).
    pub fn sample(&self, t: f64) -> TaskSample {
        let (phase, phase_start_s, progress) = self.phase_at(t);
        let hand = |k: usize| {
            let track = &self.hands[k];
            let seg = find(&track.poses, t, |s| s.t0).expect("at least one segment");
            let st = seg.at(t);
            let grip = find(&track.grip, t, |s| s.t0).expect("at least one segment");
            let (g, _, _) = grip.at(t);
            let f = track.force_dir * g;
            let share = find(&self.load, t, |s| s.t0).map_or(0.0, |s| s.at(t).0);
            let lift = share * self.params.load_feedforward.share * self.ball.weight_n;
            let v = st.velocity;
            let w = st.angular_velocity;
            let a = st.acceleration;
            let al = st.angular_acceleration;
            HandReference {
                pose: Pose::from_parts(st.position.into(), st.rotation),
                twist: Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z),
                accel: Vector6::new(a.x, a.y, a.z, al.x, al.y, al.z),
                force_ref: Vector6::new(f.x, f.y, f.z, 0.0, 0.0, 0.0),
                load_wrench: Vector6::new(0.0, 0.0, lift, 0.0, 0.0, 0.0),
            }
        };
        TaskSample {
            t_s: t,
            phase,
            phase_start_s,
            progress,
            left: hand(0),
            right: hand(1),
        }
    }

    /// The grip force |F*| and its first two time derivatives at t (for checks and plots).
    pub fn grip_force(&self, t: f64) -> (f64, f64, f64) {
        let g = find(&self.hands[0].grip, t, |s| s.t0).expect("at least one segment");
        g.at(t)
    }
}

fn pose_of(p: &PoseTarget) -> Pose {
    Pose::from_parts(p.position.into(), p.rotation)
}

/// The left hand: z = −y (pad towards the ball), x = the part of `left_tool_x_axis` normal
/// to y, y = z × x. The right hand: its mirror S·R·S, S = diag(1, −1, 1), which has z = +y.
fn task_orientation(p: &TaskParams, side: Side) -> Rotation3<f64> {
    let z = Vector3::new(0.0, -1.0, 0.0);
    let x = Vector3::from(p.left_tool_x_axis);
    let x = (x - z * z.dot(&x)).normalize();
    let y = z.cross(&x);
    let left = Matrix3::from_columns(&[x, y, z]);
    let m = match side {
        Side::Left => left,
        Side::Right => mirror() * left * mirror(),
    };
    Rotation3::from_matrix_unchecked(m)
}
