//! The simulated pneumarm robot: a pure core, no I/O and no clock, stepped by its caller.
//!
//! State: the 14 joint angles and rates, the 28 chamber pressures (the shoulder's twin cylinder
//! has two chambers, each 2-DOF actuator four), the ball's pose and twist, and the contacts'
//! tangential springs. Input: chamber pressure set points. [`Plant::step`] advances one step
//! of `dt_s` (1 ms) in `substeps` sub-steps:
//!
//! 1. **Pressures** (once per step): each chamber follows its set point through a first-order
//!    lag (the valve and its PID pressure loop), rate-limited, between atmosphere and supply.
//! 2. **Actuators**: each twin cylinder turns its sprocket with τ_s = A1·r·(P2 − P1)
//!    (eqs. 5–6); a 2-DOF actuator's two sprockets drive the differential gear, θ_s1 = θ_b − θ_r,
//!    θ_s2 = θ_b + θ_r (eq. 10), so τ_b = τ_s1 + τ_s2 and τ_r = τ_s2 − τ_s1 (eq. 11). The
//!    sprockets' inertia I_s adds to M (2·I_s on each of θ_b, θ_r), and friction acts at each
//!    sprocket (Stribeck/Coulomb/viscous, eq. 8) and at the gear's output (eq. 9).
//! 3. **Arms**: eq. (1) with the hand's contact wrench through Jᵀ:
//!    (M + M_s)·θ̈ = τ_act − h − g − τ_friction + Jᵀ·F_contact + τ_stop, integrated by
//!    semi-implicit Euler with friction slopes, viscous terms and stroke-stop springs taken
//!    implicitly, so the stiff parts stay stable at any sub-step.
//! 4. **Ball**: a free sphere under gravity and its contacts (two pads, three stand pins, the
//!    floor), see [`contact`].
//! 5. **Sensors** (once per step): the wrist wrench (mean over the sub-steps), with bias,
//!    seeded noise and a first-order low-pass.
//!
//! Deterministic: the same parameters and inputs give bit-identical states.

#![warn(missing_docs)]

pub mod contact;
pub mod params;
pub mod pneumatics;
pub mod pressure_loop;
pub mod tf_tree;

use contact::{
    contact_force, rolling_resistance_torque, touch_floor, touch_pad, touch_sphere, Ball,
    ContactState,
};
use nalgebra::{IsometryMatrix3, SMatrix, Translation3, UnitQuaternion, Vector3};
pub use params::{CheckError, ParamError, PlantParams, PressureModel};
pub use pneumarm_description::Side;
use pneumarm_model::{ArmModel, JointVector, MassMatrix, DOF};
use pneumatics::Line;

use pneumarm_description::{chamber_pressures_of, CYLINDER_SUBSYSTEM, JOINT_SUBSYSTEM};
pub use pneumarm_description::{ARM_CHAMBERS, ARM_CYLINDERS, CHAMBERS, JOINTS};

/// Errors from building the plant.
#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    /// The arm model could not be built from the URDF.
    #[error("arm model: {0}")]
    Model(#[from] pneumarm_model::ModelError),
    /// A frame the plant needs is missing.
    #[error("{0}")]
    Setup(String),
}

/// A rejected set-point vector.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SetpointError {
    /// Not one value per chamber.
    #[error("expected {CHAMBERS} chamber set points, got {0}")]
    WrongLength(usize),
    /// A value is NaN or infinite.
    #[error("set point {index} ({name}) is not finite: {value}")]
    NotFinite {
        /// Chamber index.
        index: usize,
        /// Chamber name.
        name: String,
        /// The value.
        value: f64,
    },
}

/// Counts of bad input, for reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counters {
    /// Set-point vectors rejected whole (wrong length, NaN, infinite).
    pub rejected_setpoints: u64,
    /// Single set points clamped into [atmosphere, supply].
    pub clamped_setpoints: u64,
}

/// What the ball is touching.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BallContacts {
    /// Touching the left pad.
    pub left_pad: bool,
    /// Touching the right pad.
    pub right_pad: bool,
    /// Resting on at least one stand pin.
    pub stand: bool,
    /// On the floor.
    pub floor: bool,
}

/// A wrench: force (N) and torque (N·m).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Wrench {
    /// Force, N.
    pub force: Vector3<f64>,
    /// Torque, N·m.
    pub torque: Vector3<f64>,
}

/// The friction law of one sprocket or gear output, and its slope for the implicit step.
#[derive(Debug, Clone, Copy)]
struct FrictionLaw {
    coulomb: f64,
    stat: f64,
    viscous: f64,
    stribeck: f64,
    smooth: f64,
}

impl FrictionLaw {
    /// (torque opposing motion at speed v, d torque / d v used implicitly).
    #[inline]
    fn eval(&self, v: f64) -> (f64, f64) {
        let x = v / self.smooth;
        let th = x.tanh();
        let level = if self.stat > self.coulomb {
            let r = v / self.stribeck;
            self.coulomb + (self.stat - self.coulomb) * (-r * r).exp()
        } else {
            self.coulomb
        };
        let f = level * th + self.viscous * v;
        // The tanh's slope (sech²); the Stribeck dip's negative slope is left out, which only
        // adds damping to the linearisation.
        let slope = level * (1.0 - th * th) / self.smooth + self.viscous;
        (f, slope)
    }
}

/// The twin cylinders of one arm, in order: s1; s2 line 1, s2 line 2; s3 …; s4 ….
/// Cylinder c drives sprocket angle θ_s = Σ_j G[c][j]·θ_j and owns chambers 2c (P1), 2c+1 (P2).
const SPROCKETS: [[f64; DOF]; ARM_CYLINDERS] = [
    [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, -1.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, -1.0],
    [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0],
];

/// Sprocket rates from joint rates, G·θ̇ (the rows of [`SPROCKETS`], written out).
#[inline]
fn gear(v: &JointVector) -> nalgebra::SVector<f64, ARM_CYLINDERS> {
    nalgebra::SVector::<f64, ARM_CYLINDERS>::from([
        v[0],
        v[1] - v[2],
        v[1] + v[2],
        v[3] - v[4],
        v[3] + v[4],
        v[5] - v[6],
        v[5] + v[6],
    ])
}

/// Joint torques from sprocket torques, Gᵀ·τ_s: τ_b = τ_s1 + τ_s2, τ_r = τ_s2 − τ_s1.
#[inline]
fn gear_transpose(t: &nalgebra::SVector<f64, ARM_CYLINDERS>) -> JointVector {
    JointVector::from([
        t[0],
        t[1] + t[2],
        t[2] - t[1],
        t[3] + t[4],
        t[4] - t[3],
        t[5] + t[6],
        t[6] - t[5],
    ])
}

/// Gᵀ·diag(d)·G: a sprocket-space diagonal (friction slopes, inertias) in joint space.
#[inline]
fn gear_congruence(d: &[f64; ARM_CYLINDERS]) -> MassMatrix {
    let mut m = MassMatrix::zeros();
    m[(0, 0)] = d[0];
    for k in 0..3 {
        let (b, r) = (1 + 2 * k, 2 + 2 * k);
        let (d1, d2) = (d[1 + 2 * k], d[2 + 2 * k]);
        m[(b, b)] = d1 + d2;
        m[(r, r)] = d1 + d2;
        m[(b, r)] = d2 - d1;
        m[(r, b)] = d2 - d1;
    }
    m
}

/// One arm's state and fixed data.
#[derive(Debug, Clone)]
struct Arm {
    model: ArmModel,
    /// The wrist sensor frame in the tool frame: both are fixed to the hand, so the sensor's
    /// pose follows from the tool pose the sub-step already has, without a second FK pass.
    sensor_in_tool: IsometryMatrix3<f64>,
    q: JointVector,
    qd: JointVector,
    /// Constant part of the inertia: Gᵀ·diag(I_s)·G.
    m_sprockets: MassMatrix,
    torque_per_pa: [f64; ARM_CYLINDERS],
    sprocket_friction: [FrictionLaw; ARM_CYLINDERS],
    output_friction: [FrictionLaw; DOF],
    lower: [f64; DOF],
    upper: [f64; DOF],
    /// Actuator torque on each joint at the last sub-step (pressures only), N·m.
    effort: JointVector,
    pad_contact: ContactState,
}

/// The simulated robot.
#[derive(Debug, Clone)]
pub struct Plant {
    params: PlantParams,
    time_s: f64,
    step_count: u64,
    arms: [Arm; 2],
    /// True chamber pressures, absolute Pa (the lines' in the physical model).
    pressure: [f64; CHAMBERS],
    setpoint: [f64; CHAMBERS],
    /// The first-order-lag model's per-step factor.
    pressure_alpha: f64,
    /// The physical model: every pressure line with its valve and board channel.
    lines: [Line; CHAMBERS],
    /// What the chambers' pressure sensors read (the boards' last A/D samples), Pa.
    measured: [f64; CHAMBERS],
    /// Plant steps per board period.
    board_every: u64,
    /// The valve actuator's per-sub-step factor.
    valve_alpha: f64,
    /// Air drawn from the supply since the start, kg.
    supply_air_kg: f64,
    /// Every valve held shut, the boards' loops off (a board switched off, tests).
    valves_shut: bool,
    pressure_noise_state: u64,
    chamber_names: Vec<String>,
    pad_half_side: f64,
    pad_thickness: f64,
    ball: Ball,
    pin_centres: [Vector3<f64>; 3],
    pin_contacts: [ContactState; 3],
    floor_contact: ContactState,
    contacts: BallContacts,
    no_contact_s: f64,
    dropped: bool,
    /// Wrist wrench of each arm in its sensor frame, as the sensor reports it.
    sensed: [Wrench; 2],
    /// The sensor's low-pass state.
    filtered: [Wrench; 2],
    noise_state: u64,
    counters: Counters,
}

impl Plant {
    /// A plant with the shipped URDF.
    pub fn new(params: PlantParams) -> Result<Self, PlantError> {
        Self::with_urdf(params, pneumarm_description::URDF)
    }

    /// A plant with the arms of the given pneumarm URDF.
    pub fn with_urdf(params: PlantParams, urdf: &str) -> Result<Self, PlantError> {
        let arms = [Side::Left, Side::Right].map(|side| Self::build_arm(&params, urdf, side));
        let [left, right] = arms;
        let arms = [left?, right?];
        let (pad_half_side, pad_thickness) = pad_geometry(urdf, Side::Left)?;
        if pad_geometry(urdf, Side::Right)? != (pad_half_side, pad_thickness) {
            return Err(PlantError::Setup("the two pads differ".into()));
        }
        let pn = &params.pneumatics;
        let pressure_alpha = 1.0 - (-params.dt_s / pn.first_order_lag.time_constant_s).exp();
        let h = params.dt_s / params.substeps as f64;
        let valve_alpha = pn.valve.step_factor(h);
        let board_every = pn.board.plant_steps(params.dt_s);
        let acts = params.actuators.all();
        let lines: [Line; CHAMBERS] = std::array::from_fn(|i| {
            let a = acts[CYLINDER_SUBSYSTEM[(i % ARM_CHAMBERS) / 2]];
            Line::of_actuator(a, if i % 2 == 1 { 1.0 } else { -1.0 }, pn.p0_pa)
        });
        let chamber_names = pneumarm_description::chamber_names().to_vec();
        let b = &params.ball;
        let st = &b.stand_pins;
        let centre = Vector3::from(st.circle_centre_m);
        let pin_centres = [0.0f64, 2.0, 4.0].map(|k| {
            let a = k * std::f64::consts::PI / 3.0;
            centre + Vector3::new(a.cos(), a.sin(), 0.0) * st.circle_radius_m
        });
        let reach = b.radius_m + st.pin_radius_m;
        let rest_height = (reach * reach - st.circle_radius_m * st.circle_radius_m).sqrt();
        let ball = Ball {
            position: centre + Vector3::new(0.0, 0.0, rest_height),
            orientation: UnitQuaternion::identity(),
            velocity: Vector3::zeros(),
            angular_velocity: Vector3::zeros(),
            mass: b.mass_kg,
            radius: b.radius_m,
            inertia: b.inertia_factor * b.mass_kg * b.radius_m * b.radius_m,
        };
        let mut plant = Plant {
            time_s: 0.0,
            step_count: 0,
            arms,
            pressure: [pn.p0_pa; CHAMBERS],
            setpoint: [pn.p0_pa; CHAMBERS],
            pressure_alpha,
            lines,
            measured: [pn.p0_pa; CHAMBERS],
            board_every,
            valve_alpha,
            supply_air_kg: 0.0,
            valves_shut: false,
            pressure_noise_state: params.sensor.noise_seed ^ 0x5EED_0FA1_5EED,
            chamber_names,
            pad_half_side,
            pad_thickness,
            ball,
            pin_centres,
            pin_contacts: [ContactState::default(); 3],
            floor_contact: ContactState::default(),
            contacts: BallContacts::default(),
            no_contact_s: 0.0,
            dropped: false,
            sensed: [Wrench::default(); 2],
            filtered: [Wrench::default(); 2],
            noise_state: params.sensor.noise_seed,
            counters: Counters::default(),
            params,
        };
        if plant.params.pneumatics.initial == params::InitialPressures::HoldPose {
            let p = plant.holding_pressures();
            plant.set_chamber_pressures(&p);
            plant.setpoint = p;
        }
        Ok(plant)
    }

    fn build_arm(params: &PlantParams, urdf: &str, side: Side) -> Result<Arm, PlantError> {
        let mut model = ArmModel::from_urdf_for_side(urdf, side)?;
        model.set_gravity_vector(Vector3::new(0.0, 0.0, -params.gravity_m_per_s2));
        let sensor = model.frame_id(&side.sensor_frame())?;
        let body_of = |name: &str| model.frames().find(|(n, _)| *n == name).map(|(_, b)| b);
        let tool_name = model.frame_name(model.tool_frame()).to_string();
        if body_of(&side.sensor_frame()) != body_of(&tool_name) {
            return Err(PlantError::Setup(format!(
                "{} and {tool_name} must be fixed to the same body",
                side.sensor_frame()
            )));
        }
        let q_any = JointVector::zeros();
        let sensor_in_tool = model.tool_pose(&q_any).inverse() * model.frame_pose(&q_any, sensor);
        let acts = params.actuators.all();
        let g = SMatrix::<f64, ARM_CYLINDERS, DOF>::from_fn(|c, j| SPROCKETS[c][j]);
        let i_s = SMatrix::<f64, ARM_CYLINDERS, ARM_CYLINDERS>::from_diagonal(
            &nalgebra::SVector::from_fn(|c, _| acts[CYLINDER_SUBSYSTEM[c]].sprocket_inertia()),
        );
        let m_sprockets = g.transpose() * i_s * g;
        let fr = &params.friction;
        let law = |coulomb: f64, stat: f64, viscous: f64| FrictionLaw {
            coulomb,
            stat,
            viscous,
            stribeck: fr.stribeck_velocity_rad_per_s,
            smooth: fr.smoothing_velocity_rad_per_s,
        };
        let sprocket_friction = std::array::from_fn(|c| {
            let (stat, coulomb, viscous) = acts[CYLINDER_SUBSYSTEM[c]].sprocket_friction();
            law(coulomb, stat, viscous)
        });
        let output_friction = std::array::from_fn(|j| {
            let a = acts[JOINT_SUBSYSTEM[j]];
            law(
                a.output_coulomb_nm,
                a.output_coulomb_nm,
                a.output_viscous_nm_s_per_rad,
            )
        });
        let limits = *model.limits();
        let q0 = JointVector::from_column_slice(&params.initial_joint_positions_rad);
        Ok(Arm {
            sensor_in_tool,
            q: model.clamp_to_limits(&q0),
            qd: JointVector::zeros(),
            m_sprockets,
            torque_per_pa: std::array::from_fn(|c| acts[CYLINDER_SUBSYSTEM[c]].torque_per_pa()),
            sprocket_friction,
            output_friction,
            lower: limits.map(|l| l.lower),
            upper: limits.map(|l| l.upper),
            effort: JointVector::zeros(),
            pad_contact: ContactState::default(),
            model,
        })
    }

    /// Chamber pressures whose twin-cylinder torques balance gravity at the current pose
    /// (P1 = P0 − Δ/2, P2 = P0 + Δ/2 per cylinder, clamped to the supply range).
    pub fn holding_pressures(&self) -> [f64; CHAMBERS] {
        let pn = &self.params.pneumatics;
        let mut out = [pn.p0_pa; CHAMBERS];
        for (a, arm) in self.arms.iter().enumerate() {
            let g = arm.model.gravity(&arm.q);
            // Sprocket torques t with Gᵀ·t = g: per 2-DOF actuator t1 = (g_b − g_r)/2,
            // t2 = (g_b + g_r)/2; the shoulder's single cylinder takes g_1.
            let mut t = [0.0; ARM_CYLINDERS];
            t[0] = g[0];
            for k in 0..3 {
                let (b, r) = (g[1 + 2 * k], g[2 + 2 * k]);
                t[1 + 2 * k] = (b - r) / 2.0;
                t[2 + 2 * k] = (b + r) / 2.0;
            }
            for c in 0..ARM_CYLINDERS {
                let d = t[c] / arm.torque_per_pa[c];
                let base = a * ARM_CHAMBERS + 2 * c;
                // Eq. (13) with ΔPc = Δ/2.
                let (p1, p2) = chamber_pressures_of(pn.p0_pa, d / 2.0);
                out[base] = p1.clamp(pn.atmosphere_pa, pn.supply_pa);
                out[base + 1] = p2.clamp(pn.atmosphere_pa, pn.supply_pa);
            }
        }
        out
    }

    /// The parameters the plant was built with.
    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// The step [`Plant::step`] advances, s.
    pub fn dt_s(&self) -> f64 {
        self.params.dt_s
    }

    /// Steps taken since the start.
    pub fn step_count(&self) -> u64 {
        self.step_count
    }

    /// Joint names, the left arm's seven then the right arm's.
    pub fn joint_names(&self) -> [&str; JOINTS] {
        std::array::from_fn(|i| self.arms[i / DOF].model.joint_names()[i % DOF].as_str())
    }

    /// Joint angles, rad (left then right).
    pub fn joint_positions(&self) -> [f64; JOINTS] {
        std::array::from_fn(|i| self.arms[i / DOF].q[i % DOF])
    }

    /// Joint rates, rad/s.
    pub fn joint_velocities(&self) -> [f64; JOINTS] {
        std::array::from_fn(|i| self.arms[i / DOF].qd[i % DOF])
    }

    /// The actuators' torque on each joint from the chamber pressures, N·m.
    pub fn joint_efforts(&self) -> [f64; JOINTS] {
        std::array::from_fn(|i| self.arms[i / DOF].effort[i % DOF])
    }

    /// One arm's joint angles and rates.
    pub fn arm_state(&self, side: Side) -> (JointVector, JointVector) {
        let a = &self.arms[side as usize];
        (a.q, a.qd)
    }

    /// Puts one arm at the given joint angles and rates (clamped into the limits).
    pub fn set_arm_state(&mut self, side: Side, q: &JointVector, qd: &JointVector) {
        let a = &mut self.arms[side as usize];
        a.q = a.model.clamp_to_limits(q);
        a.qd = *qd;
    }

    /// The model of one arm.
    pub fn arm_model(&self, side: Side) -> &ArmModel {
        &self.arms[side as usize].model
    }

    /// Chamber names: `{left,right}_s{j}_p{k}`, j the subsystem, k = 1, 2 (j = 1) or 1..4.
    pub fn chamber_names(&self) -> &[String] {
        &self.chamber_names
    }

    /// Measured chamber pressures, absolute, Pa: in the physical model what the boards'
    /// pressure sensors read (noise, A/D steps, sampled at the board's period), as the robot
    /// reports them; in the first-order-lag model the pressures themselves.
    pub fn chamber_pressures_pa(&self) -> [f64; CHAMBERS] {
        match self.params.pneumatics.model {
            PressureModel::Physical => self.measured,
            PressureModel::FirstOrderLag => self.pressure,
        }
    }

    /// The true chamber pressures, absolute, Pa (what acts on the pistons).
    pub fn true_chamber_pressures_pa(&self) -> [f64; CHAMBERS] {
        self.pressure
    }

    /// Each line's valve opening, −1 (full to the atmosphere) … 1 (full from the supply);
    /// zeros in the first-order-lag model.
    pub fn valve_openings(&self) -> [f64; CHAMBERS] {
        match self.params.pneumatics.model {
            PressureModel::Physical => self.lines.map(|l| l.opening),
            PressureModel::FirstOrderLag => [0.0; CHAMBERS],
        }
    }

    /// Each line's volume at the present pose, m³.
    pub fn line_volumes_m3(&self) -> [f64; CHAMBERS] {
        let ws = [0, 1].map(|k| gear(&self.arms[k].q));
        std::array::from_fn(|i| {
            let (k, c) = (i / ARM_CHAMBERS, (i % ARM_CHAMBERS) / 2);
            self.lines[i].geometry.volume(ws[k][c])
        })
    }

    /// Shuts every valve and stops the boards' loops (`true`), or lets the loops run again
    /// from their present state (`false`). With the valves shut each line's air is sealed:
    /// its pressure changes only with its volume (the air spring). Physical model only.
    pub fn set_valves_shut(&mut self, shut: bool) {
        self.valves_shut = shut;
        if shut {
            for line in self.lines.iter_mut() {
                line.command = 0.0;
                line.opening = 0.0;
                line.integral = 0.0;
            }
        }
    }

    /// Air drawn from the supply since the start, kg (0 in the first-order-lag model, which
    /// has no air).
    pub fn supply_air_kg(&self) -> f64 {
        self.supply_air_kg
    }

    /// Air drawn from the supply since the start in normal litres (DIN 1343: 0 °C,
    /// 101.325 kPa).
    pub fn supply_air_normal_litres(&self) -> f64 {
        self.supply_air_kg / pneumatics::NORMAL_DENSITY_KG_PER_M3 * 1000.0
    }

    /// The set points in force, absolute, Pa.
    pub fn pressure_setpoints_pa(&self) -> [f64; CHAMBERS] {
        self.setpoint
    }

    /// Sets every chamber's pressure directly (tests and initial conditions).
    pub fn set_chamber_pressures(&mut self, p: &[f64; CHAMBERS]) {
        let pn = &self.params.pneumatics;
        self.pressure = p.map(|v| v.clamp(pn.atmosphere_pa, pn.supply_pa));
        self.measured = self.pressure;
        for (line, &v) in self.lines.iter_mut().zip(&self.pressure) {
            *line = Line::new(line.geometry, line.conductance, v);
        }
    }

    /// New set points, absolute Pa, one per chamber in [`Plant::chamber_names`] order. A
    /// vector of the wrong length or with a NaN or infinite value is rejected whole (the last
    /// valid set points stay); values outside [atmosphere, supply] are clamped. Both counted.
    pub fn set_pressure_setpoints(&mut self, sp: &[f64]) -> Result<(), SetpointError> {
        if sp.len() != CHAMBERS {
            self.counters.rejected_setpoints += 1;
            return Err(SetpointError::WrongLength(sp.len()));
        }
        if let Some(i) = sp.iter().position(|v| !v.is_finite()) {
            self.counters.rejected_setpoints += 1;
            return Err(SetpointError::NotFinite {
                index: i,
                name: self.chamber_names[i].clone(),
                value: sp[i],
            });
        }
        let pn = &self.params.pneumatics;
        for (dst, &v) in self.setpoint.iter_mut().zip(sp) {
            let c = v.clamp(pn.atmosphere_pa, pn.supply_pa);
            if c != v {
                self.counters.clamped_setpoints += 1;
            }
            *dst = c;
        }
        Ok(())
    }

    /// Bad-input counts.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// The wrist sensor's frame name.
    pub fn sensor_frame(&self, side: Side) -> String {
        side.sensor_frame()
    }

    /// The wrench the hand exerts on what it touches, in the wrist sensor's frame, about the
    /// sensor's origin, as the sensor reports it (bias, noise, low-pass).
    pub fn wrist_wrench(&self, side: Side) -> Wrench {
        self.sensed[side as usize]
    }

    /// The ball's pose in base_link.
    pub fn ball_pose(&self) -> nalgebra::Isometry3<f64> {
        nalgebra::Isometry3::from_parts(
            Translation3::from(self.ball.position),
            self.ball.orientation,
        )
    }

    /// The ball's velocity and angular velocity, base frame.
    pub fn ball_twist(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.ball.velocity, self.ball.angular_velocity)
    }

    /// The ball's full state.
    pub fn ball(&self) -> &Ball {
        &self.ball
    }

    /// Replaces the ball's state.
    pub fn set_ball(&mut self, ball: Ball) {
        self.ball = ball;
    }

    /// What the ball touched in the last sub-step.
    pub fn ball_contacts(&self) -> BallContacts {
        self.contacts
    }

    /// Whether the ball has been out of both hands and off its stand for longer than
    /// `drop.no_contact_time_s` (latched).
    pub fn ball_dropped(&self) -> bool {
        self.dropped
    }

    /// Base-frame poses of every link frame of both arms (for TF).
    pub fn link_poses(&self) -> impl Iterator<Item = (&str, IsometryMatrix3<f64>)> + '_ {
        self.arms.iter().flat_map(|a| a.model.frame_poses(&a.q))
    }

    /// Advances the plant by `dt_s`.
    pub fn step(&mut self) {
        let dt = self.params.dt_s;
        match self.params.pneumatics.model {
            PressureModel::FirstOrderLag => self.step_pressures(dt),
            PressureModel::Physical => {
                if !self.valves_shut && self.step_count.is_multiple_of(self.board_every) {
                    self.step_boards();
                }
            }
        }
        let n = self.params.substeps;
        let h = dt / n as f64;
        let mut wrench_sum = [Wrench::default(); 2];
        for _ in 0..n {
            let w = self.substep(h);
            for k in 0..2 {
                wrench_sum[k].force += w[k].force;
                wrench_sum[k].torque += w[k].torque;
            }
        }
        for k in 0..2 {
            let mean = Wrench {
                force: wrench_sum[k].force / n as f64,
                torque: wrench_sum[k].torque / n as f64,
            };
            self.sense(k, mean, dt);
        }
        let touching = self.contacts.left_pad || self.contacts.right_pad || self.contacts.stand;
        self.no_contact_s = if touching {
            0.0
        } else {
            self.no_contact_s + dt
        };
        if self.no_contact_s > self.params.drop.no_contact_time_s {
            self.dropped = true;
        }
        self.step_count += 1;
        self.time_s = self.step_count as f64 * dt;
    }

    /// One period of every valve board: sample each line's pressure sensor, run its PID.
    fn step_boards(&mut self) {
        let pn = &self.params.pneumatics;
        let board = pn.board.clone();
        let atm = pn.atmosphere_pa;
        for i in 0..CHAMBERS {
            let noise = board.sensor_noise_pa * self.pressure_gaussian();
            let reading = pneumatics::adc_reading(&board, atm, self.pressure[i], noise);
            self.measured[i] = reading;
            self.lines[i].board_step(&board, self.setpoint[i], reading);
        }
    }

    /// The air of one arm's lines over a sub-step `h`, at the arm's present pose and rates.
    fn step_lines(&mut self, k: usize, h: f64) {
        let pn = &self.params.pneumatics;
        let theta_s = gear(&self.arms[k].q);
        let omega_s = gear(&self.arms[k].qd);
        for i in 0..ARM_CHAMBERS {
            let c = i / 2;
            let line = &mut self.lines[k * ARM_CHAMBERS + i];
            self.supply_air_kg += line.step(
                h,
                theta_s[c],
                omega_s[c],
                &pn.gas,
                &pn.valve,
                self.valve_alpha,
                pn.supply_pa,
                pn.atmosphere_pa,
            );
            self.pressure[k * ARM_CHAMBERS + i] = line.pressure_pa;
        }
    }

    fn step_pressures(&mut self, dt: f64) {
        let pn = &self.params.pneumatics;
        let lag = &pn.first_order_lag;
        let max_change = lag.rate_limit_pa_per_s * dt;
        for (p, sp) in self.pressure.iter_mut().zip(&self.setpoint) {
            let change = ((sp - *p) * self.pressure_alpha).clamp(-max_change, max_change);
            *p = (*p + change).clamp(pn.atmosphere_pa, pn.supply_pa);
        }
    }

    /// One sub-step of arms and ball; returns each hand's wrench on the ball in its sensor
    /// frame about the sensor origin.
    fn substep(&mut self, h: f64) -> [Wrench; 2] {
        if self.params.pneumatics.model == PressureModel::Physical {
            self.step_lines(0, h);
            self.step_lines(1, h);
        }
        let cp = self.params.contact.clone();
        let (half_side, thickness) = (self.pad_half_side, self.pad_thickness);
        let mut ball_force = Vector3::new(0.0, 0.0, -self.params.gravity_m_per_s2 * self.ball.mass);
        let mut ball_torque = Vector3::zeros();
        let mut sensed = [Wrench::default(); 2];
        let mut hand_wrench = [(Vector3::zeros(), Vector3::zeros()); 2];
        let mut tool_jac = [pneumarm_model::Jacobian::zeros(); 2];
        let mut pad_touch = [false; 2];
        for (k, arm) in self.arms.iter_mut().enumerate() {
            let (pose, jac) = arm.model.tool_pose_and_jacobian(&arm.q);
            tool_jac[k] = jac;
            let rot = *pose.rotation.matrix();
            let origin = pose.translation.vector;
            let touch = touch_pad(
                &self.ball.position,
                self.ball.radius,
                &rot,
                &origin,
                half_side,
                thickness,
            );
            let twist = jac * arm.qd;
            let (v_tool, w_tool) = (
                twist.fixed_rows::<3>(0).into_owned(),
                twist.fixed_rows::<3>(3).into_owned(),
            );
            let v_obs = touch.map_or(Vector3::zeros(), |t| {
                v_tool + w_tool.cross(&(t.point - origin))
            });
            let f = contact_force(&cp, &mut arm.pad_contact, &self.ball, touch, &v_obs, h);
            if let Some(t) = touch {
                pad_touch[k] = true;
                // The pad's rubber touches over a patch, not a point: spin about the normal
                // meets torsional friction up to μ·N·a (a the patch's effective radius),
                // regularised over the slip speed.
                let normal_force = t.normal.dot(&f).max(0.0);
                let spin = t.normal.dot(&(self.ball.angular_velocity - w_tool));
                let spin_torque = t.normal
                    * (-cp.friction_coefficient
                        * normal_force
                        * cp.pad_spin_friction_radius_m
                        * (spin / cp.spin_slip_velocity_rad_per_s).tanh());
                ball_force += f;
                ball_torque += (t.point - self.ball.position).cross(&f) + spin_torque;
                // On the hand: −f at the contact point and −spin_torque; a wrench about the
                // tool point.
                hand_wrench[k] = (-f, (t.point - origin).cross(&-f) - spin_torque);
                let sp = pose * arm.sensor_in_tool;
                let r_s = sp.rotation.matrix();
                let torque_about_sensor = (t.point - sp.translation.vector).cross(&f) + spin_torque;
                sensed[k] = Wrench {
                    force: r_s.tr_mul(&f),
                    torque: r_s.tr_mul(&torque_about_sensor),
                };
            }
        }
        let mut on_stand = false;
        for (pin, state) in self.pin_centres.iter().zip(self.pin_contacts.iter_mut()) {
            let touch = touch_sphere(
                &self.ball.position,
                self.ball.radius,
                pin,
                self.params.ball.stand_pins.pin_radius_m,
            );
            let f = contact_force(&cp, state, &self.ball, touch, &Vector3::zeros(), h);
            if let Some(t) = touch {
                on_stand = true;
                ball_force += f;
                ball_torque += (t.point - self.ball.position).cross(&f);
            }
        }
        let floor = touch_floor(
            &self.ball.position,
            self.ball.radius,
            self.params.ball.floor_height_m,
        );
        let f = contact_force(
            &cp,
            &mut self.floor_contact,
            &self.ball,
            floor,
            &Vector3::zeros(),
            h,
        );
        if let Some(t) = floor {
            ball_force += f;
            ball_torque += (t.point - self.ball.position).cross(&f);
            // Rolling resistance and spin friction: without them a dropped ball rolls away.
            let normal_force = t.normal.dot(&f);
            ball_torque +=
                rolling_resistance_torque(&cp, &self.ball, &t, normal_force, &Vector3::zeros());
        }
        self.contacts = BallContacts {
            left_pad: pad_touch[0],
            right_pad: pad_touch[1],
            stand: on_stand,
            floor: floor.is_some(),
        };
        for k in 0..2 {
            let (force, torque) = hand_wrench[k];
            let w = nalgebra::Vector6::new(force.x, force.y, force.z, torque.x, torque.y, torque.z);
            let tau_ext = tool_jac[k].transpose() * w;
            self.step_arm(k, &tau_ext, h);
        }
        self.ball.integrate(&ball_force, &ball_torque, h);
        sensed
    }

    fn step_arm(&mut self, k: usize, tau_ext: &JointVector, h: f64) {
        let pressure = &self.pressure;
        let stop = &self.params.stroke_stop;
        let arm = &mut self.arms[k];
        let (q, qd) = (arm.q, arm.qd);
        // Sprocket torques from the chambers, and their joint torques Gᵀ·τ_s.
        let mut tau_s = nalgebra::SVector::<f64, ARM_CYLINDERS>::zeros();
        for c in 0..ARM_CYLINDERS {
            let base = k * ARM_CHAMBERS + 2 * c;
            tau_s[c] = arm.torque_per_pa[c] * (pressure[base + 1] - pressure[base]);
        }
        let tau_act = gear_transpose(&tau_s);
        arm.effort = tau_act;
        // Friction at the sprockets (in sprocket rates G·θ̇) and at the outputs.
        let ws = gear(&qd);
        let mut f_s = nalgebra::SVector::<f64, ARM_CYLINDERS>::zeros();
        let mut slope_s = [0.0; ARM_CYLINDERS];
        for c in 0..ARM_CYLINDERS {
            let (f, d) = arm.sprocket_friction[c].eval(ws[c]);
            f_s[c] = f;
            slope_s[c] = d;
        }
        let mut friction = gear_transpose(&f_s);
        let mut damping = gear_congruence(&slope_s);
        let mut stiffness = JointVector::zeros();
        let mut tau_stop = JointVector::zeros();
        for j in 0..DOF {
            let (f, d) = arm.output_friction[j].eval(qd[j]);
            friction[j] += f;
            damping[(j, j)] += d;
            // Stroke stops: a stiff cushion beyond each limit, pushing only outward.
            let over = if q[j] < arm.lower[j] {
                q[j] - arm.lower[j]
            } else if q[j] > arm.upper[j] {
                q[j] - arm.upper[j]
            } else {
                0.0
            };
            if over != 0.0 {
                let t = -stop.stiffness_nm_per_rad * over - stop.damping_nm_s_per_rad * qd[j];
                // No pulling back into the stop once moving away.
                tau_stop[j] = if t * over < 0.0 { t } else { 0.0 };
                if tau_stop[j] != 0.0 {
                    stiffness[j] = stop.stiffness_nm_per_rad;
                    damping[(j, j)] += stop.damping_nm_s_per_rad;
                }
            }
        }
        let (m, nle) = arm.model.mass_matrix_and_nonlinear_effects(&q, &qd);
        let rhs = tau_act - nle - friction + tau_ext + tau_stop - stiffness.component_mul(&qd) * h;
        let mut a = m + arm.m_sprockets + damping * h;
        for j in 0..DOF {
            a[(j, j)] += stiffness[j] * h * h;
        }
        let dv = match a.cholesky() {
            Some(ch) => ch.solve(&(rhs * h)),
            None => JointVector::zeros(), // cannot happen for a physical arm; never NaN on
        };
        arm.qd += dv;
        arm.q += arm.qd * h;
    }

    fn sense(&mut self, k: usize, raw: Wrench, dt: f64) {
        let s = self.params.sensor.clone();
        let mut noisy = raw;
        noisy.force += Vector3::from(s.force_bias_n);
        noisy.torque += Vector3::from(s.torque_bias_nm);
        for i in 0..3 {
            noisy.force[i] += s.force_noise_n * self.gaussian();
        }
        for i in 0..3 {
            noisy.torque[i] += s.torque_noise_nm * self.gaussian();
        }
        if s.lowpass_cutoff_hz > 0.0 {
            let rc = 1.0 / (2.0 * std::f64::consts::PI * s.lowpass_cutoff_hz);
            let alpha = dt / (dt + rc);
            let f = &mut self.filtered[k];
            f.force += (noisy.force - f.force) * alpha;
            f.torque += (noisy.torque - f.torque) * alpha;
            self.sensed[k] = *f;
        } else {
            self.sensed[k] = noisy;
        }
    }

    /// A standard normal sample from the plant's seeded generator (SplitMix64, Box–Muller).
    fn gaussian(&mut self) -> f64 {
        standard_normal(&mut self.noise_state)
    }

    /// The same for the pressure sensors (their own stream of the same seed).
    fn pressure_gaussian(&mut self) -> f64 {
        standard_normal(&mut self.pressure_noise_state)
    }
}

/// A standard normal sample from a SplitMix64 state (Box–Muller), advancing the state.
pub fn standard_normal(state: &mut u64) -> f64 {
    let mut next = || {
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let u1 = next().max(f64::MIN_POSITIVE);
    let u2 = next();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// The square contact pad of a hand from the URDF: the collision box of link `{side}_pad`,
/// (half its side, its thickness), m.
fn pad_geometry(urdf: &str, side: Side) -> Result<(f64, f64), PlantError> {
    let robot =
        urdf_rs::read_from_string(urdf).map_err(|e| PlantError::Setup(format!("URDF: {e}")))?;
    let name = side.pad_link();
    let link = robot
        .links
        .iter()
        .find(|l| l.name == name)
        .ok_or_else(|| PlantError::Setup(format!("URDF has no pad link `{name}`")))?;
    match link.collision.first().map(|c| &c.geometry) {
        Some(urdf_rs::Geometry::Box { size })
            if size[0] == size[1] && size[0] > 0.0 && size[2] > 0.0 =>
        {
            Ok((size[0] / 2.0, size[2]))
        }
        _ => Err(PlantError::Setup(format!(
            "pad link `{name}` needs a square collision box"
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The written-out gear maps are the products with the matrix G of [`SPROCKETS`].
    #[test]
    fn gear_maps_match_the_sprocket_matrix() {
        let g = SMatrix::<f64, ARM_CYLINDERS, DOF>::from_fn(|c, j| SPROCKETS[c][j]);
        let v = JointVector::from_fn(|i, _| 0.3 * i as f64 - 1.1);
        let t = nalgebra::SVector::<f64, ARM_CYLINDERS>::from_fn(|i, _| 1.7 - 0.4 * i as f64);
        let d = [0.5, 1.5, 2.5, 3.5, 4.5, 5.5, 6.5];
        assert_eq!(gear(&v), g * v);
        assert_eq!(gear_transpose(&t), g.transpose() * t);
        let dm = SMatrix::<f64, ARM_CYLINDERS, ARM_CYLINDERS>::from_diagonal(
            &nalgebra::SVector::from(d),
        );
        assert_eq!(gear_congruence(&d), g.transpose() * dm * g);
    }
}
