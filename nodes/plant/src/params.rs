//! The plant's parameters, read from `params/plant.yaml` and checked when loaded.
//!
//! Every parameter is declared once below (`pneumarm_param::declare!`): its unit, its default
//! (the shipped file's value, a test checks the two agree), its range, and its description
//! with the value's physical source. Its range check, the node's `describe_parameters`
//! answer and docs/PARAMETERS.md follow from that declaration; the rules across parameters
//! are [`PlantParams::validated`]'s.
//!
//! The paper gives only the link lengths, the initial pressure P0 = 3.92e5 Pa, the ball
//! (3.7 kg, 22 cm) and its pressure loop's measured response (section 6). Every other value
//! has its source in its description: a catalogue figure for that size of part, a standard, a
//! textbook, or the paper's figure it reproduces. No value is chosen to make a controller
//! work. Pressures are absolute: the paper's P0 = 3.92e5 Pa is 4 kgf/cm², read as gauge.

use pneumarm_param::{check_above, check_below, declare, Range, TextValue};
use serde::Deserialize;

pub use pneumarm_param::CheckError;

/// The parameter file shipped with pneumarm, `params/plant.yaml`.
pub const DEFAULT_YAML: &str = include_str!("../../../params/plant.yaml");

/// Errors from reading the parameters.
#[derive(Debug, thiserror::Error)]
pub enum ParamError {
    /// The YAML did not parse into the expected keys and types.
    #[error("plant parameters: {0}")]
    Yaml(#[from] serde_norway::Error),
    /// A value out of its declared range, or inconsistent with others: the parameter's name
    /// and the values involved.
    #[error("plant parameter {0}")]
    Invalid(#[from] CheckError),
}

/// How the chambers start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitialPressures {
    /// Each twin cylinder's pressure difference holds the initial pose against gravity.
    HoldPose,
    /// Every chamber at P0: no actuator torque.
    Balanced,
}

/// The texts of [`InitialPressures`], as the parameter file spells them.
pub const INITIAL_PRESSURES: &[&str] = &["hold_pose", "balanced"];

impl TextValue for InitialPressures {
    fn from_text(text: &str) -> Option<Self> {
        match text {
            "hold_pose" => Some(InitialPressures::HoldPose),
            "balanced" => Some(InitialPressures::Balanced),
            _ => None,
        }
    }
    fn text(&self) -> &'static str {
        match self {
            InitialPressures::HoldPose => "hold_pose",
            InitialPressures::Balanced => "balanced",
        }
    }
}

/// Which model of the chamber pressures the plant runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PressureModel {
    /// Air in the chambers: volumes from the pistons, mass and energy balance, ISO 6358
    /// valves and the boards' sampled PID loops ([`crate::pneumatics`]).
    Physical,
    /// The former model, for comparison: each chamber follows its set point through a
    /// first-order lag with a rate limit, no air (an ideal torque source behind a lag).
    FirstOrderLag,
}

/// The texts of [`PressureModel`], as the parameter file spells them.
pub const PRESSURE_MODELS: &[&str] = &["physical", "first_order_lag"];

impl TextValue for PressureModel {
    fn from_text(text: &str) -> Option<Self> {
        match text {
            "physical" => Some(PressureModel::Physical),
            "first_order_lag" => Some(PressureModel::FirstOrderLag),
            _ => None,
        }
    }
    fn text(&self) -> &'static str {
        match self {
            PressureModel::Physical => "physical",
            PressureModel::FirstOrderLag => "first_order_lag",
        }
    }
}

declare! {
    /// The air: gas constant, temperature and the polytropic exponent of the chambers.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Gas in "pneumatics.gas" {
        /// The gas constant of dry air.
        gas_constant_j_per_kg_k: f64 = 287.05, "J/(kg·K)", Range::positive(), read_only;
        /// 20 °C, the ISO 8778 reference; the air's own temperature swings are folded into
        /// the polytropic exponent.
        temperature_k: f64 = 293.15, "K", Range::positive(), read_only;
        /// n, between isothermal (1.0) and adiabatic (1.4); measured chamber behaviour lies
        /// near 1.2-1.3 (Richer and Hurmuzlu, ASME J. Dyn. Sys. Meas. Control 122, 2000, who
        /// use 1.2 for the volume work term; range 1-1.4: Carneiro and Almeida, Proc. IMechE
        /// I 220, 2006).
        polytropic_exponent: f64 = 1.2, "", Range::closed(1.0, 1.4), read_only;
    }
}

declare! {
    /// What every line's valve shares (its size is per actuator): ISO 6358 flow of a
    /// proportional spool valve.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Valve in "pneumatics.valve" {
        /// b of ISO 6358: 0.23, the value Festo's data sheet gives for its MPYE-5-1/4-420-B
        /// proportional valve.
        critical_pressure_ratio: f64 = 0.23, "", Range::open(0.0, 0.6), read_only;
        /// ISO 6358-3 (2014): the flow becomes laminar (linear in the pressure drop) near
        /// equal pressures; 0.999 is the standard's default ratio. Above
        /// `critical_pressure_ratio`.
        laminar_pressure_ratio: f64 = 0.999, "", Range::open(0.0, 1.0), read_only;
        /// The spool's drive: Festo's MPYE catalogue gives a limit (-3 dB) frequency of 95 Hz
        /// at full spool stroke for the 1/8 size (115 Hz M5, 80 Hz 1/4): τ = 1/(2π·95 Hz)
        /// (0: no lag).
        time_constant_s: f64 = 0.0017, "s", Range::at_least(0.0), read_only;
        /// Full stroke at 95 Hz, ±1 of opening: a spool speed of 2π·95 = 600 per second.
        max_rate_per_s: f64 = 600.0, "1/s", Range::positive(), read_only;
    }
}

impl Valve {
    /// The spool's first-order step over `h` s, 1 − e^(−h/τ) (1 for a spool without lag).
    pub fn step_factor(&self, h: f64) -> f64 {
        if self.time_constant_s > 0.0 {
            1.0 - (-h / self.time_constant_s).exp()
        } else {
            1.0
        }
    }
}

declare! {
    /// The valve boards' pressure loops and their sensors: the Z80 board's PID per line (the
    /// paper, section 3). The paper gives the loop's response, not its gains (section 6):
    /// about first order, 50-70 ms for the experiment's pressure changes of about
    /// 1 kgf/cm²/s, 200-300 ms for a step of 1 → 5 kgf/cm². The step's figure is the valves'
    /// size (the actuators'); the ramp's is the proportional gain: for a chamber that
    /// integrates its flow the lag behind a ramp is 1/(G·kp), G the flow gain at P0
    /// (nodes/plant/examples/pressure_loop.rs measures both).
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Board in "pneumatics.board" {
        /// A sampled loop of a few ms: an 8-bit board serving 14 lines. A whole number of
        /// plant steps (`dt_s`).
        period_s: f64 = 0.002, "s", Range::positive(), read_only;
        /// Valve opening per kPa of error (full open at 50 kPa): sets the lag behind a ramp
        /// (50-70 ms, the paper's section 6).
        kp_per_kpa: f64 = 0.020, "1/kPa", Range::positive(), read_only;
        /// With no leak, P alone leaves no steady error; an integral would drive the ramp
        /// lag to zero, which the paper did not see, so 0.
        ki_per_kpa_s: f64 = 0.0, "1/(kPa·s)", Range::at_least(0.0), read_only;
        /// 0: the valve's 1.7 ms lag and the 2 ms sample leave the loop well damped without
        /// it.
        kd_s_per_kpa: f64 = 0.0, "s/kPa", Range::at_least(0.0), read_only;
        /// The derivative's filter time constant.
        derivative_filter_s: f64 = 0.004, "s", Range::at_least(0.0), read_only;
        /// A 10-bit A/D (LSB 0.98 kPa; 8-bit converters such as the ADC0809 of Z80-era boards
        /// give 3.9 kPa, 12-bit 0.24 kPa).
        adc_bits: u32 = 10, "", Range::integers(6, 16), read_only;
        /// A 0-1 MPa gauge pressure sensor (a common catalogue range). Must cover the
        /// supply's gauge pressure.
        sensor_full_scale_pa: f64 = 1.0e6, "Pa", Range::finite(), read_only;
        /// White noise of 0.05 % of full scale (piezoresistive sensors' repeatability is
        /// catalogued at 0.2 % FS, Festo SPAB).
        sensor_noise_pa: f64 = 500.0, "Pa", Range::at_least(0.0), read_only;
    }
}

impl Board {
    /// Plant steps of `dt_s` per board period (the loader checks it is a whole number).
    pub fn plant_steps(&self, dt_s: f64) -> u64 {
        (self.period_s / dt_s).round().max(1.0) as u64
    }
}

declare! {
    /// The former pressure model's two constants (`model: first_order_lag`): 60 ms lag,
    /// 2 MPa/s rate limit.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct FirstOrderLag in "pneumatics.first_order_lag" {
        /// Each chamber's lag behind its set point.
        time_constant_s: f64 = 0.06, "s", Range::positive(), read_only;
        /// Each chamber's rate limit.
        rate_limit_pa_per_s: f64 = 2.0e6, "Pa/s", Range::positive(), read_only;
    }
}

declare! {
    /// The pressure supply and the chamber pressure loops. With the 0.7 MPa (gauge) supply,
    /// P1 = P0 − ΔPc reaches the atmosphere at ΔPc = 3.92e5 Pa and P2 = P0 + ΔPc the supply
    /// at ΔPc = 3.08e5 Pa (the bridge clamps the set points).
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Pneumatics in "pneumatics" {
        /// physical: the air in the cylinders, the valves and the boards' PID loops
        /// (nodes/plant/src/pneumatics.rs); first_order_lag: the former model, each chamber
        /// an ideal pressure source behind a lag (`pneumatics.first_order_lag`), kept for
        /// comparison.
        model: (PressureModel) = "physical", "", Range::OneOf(PRESSURE_MODELS), read_only;
        /// Standard atmosphere (ISO 2533).
        atmosphere_pa: f64 = 101325.0, "Pa", Range::positive(), read_only;
        /// Shop air, 0.7 MPa gauge + atmosphere: above the paper's largest measured step (to
        /// 5 kgf/cm² gauge, section 6) and the 6 bar at which the cylinder catalogue (Festo
        /// DSNU) states forces, inside the valves' rating (Festo MPYE: 0-1 MPa) and the
        /// tubes' (SMC TU polyurethane: 0.8 MPa at 20 °C). Above `atmosphere_pa`.
        supply_pa: f64 = 801325.0, "Pa", Range::positive(), read_only;
        /// The paper's P0 = 3.92e5 Pa, read as gauge, + atmosphere. Between `atmosphere_pa`
        /// and `supply_pa`.
        p0_pa: f64 = 493325.0, "Pa", Range::positive(), read_only;
        /// Initial chamber pressures: hold_pose sets each twin cylinder's pressure
        /// difference to hold the initial pose against gravity (the paper's ΔP20 offset),
        /// balanced puts every chamber at P0 (no torque: the arm sags until a controller
        /// acts).
        initial: (InitialPressures) = "hold_pose", "", Range::OneOf(INITIAL_PRESSURES),
            read_only;
        /// The air.
        gas: Gas, section;
        /// The valves.
        valve: Valve, section;
        /// The boards' pressure loops.
        board: Board, section;
        /// The former model.
        first_order_lag: FirstOrderLag, section;
    }
}

/// The names of the four actuators' sections, in order.
pub const ACTUATORS: &[&str] = &[
    "actuators.s1",
    "actuators.s2",
    "actuators.s3",
    "actuators.s4",
];

declare! {
    /// The actuator of one subsystem j (the same on both arms): s1 the shoulder twin
    /// cylinder (θ_11), s2 the 2-DOF actuator 1 (shoulder bend and roll), s3 the 2-DOF
    /// actuator 2 (elbow), s4 the 2-DOF actuator 3 (wrist). A twin cylinder is two cylinders
    /// of one bore on a chain over the sprocket (Fig. 4); each pressure line joins a
    /// cap-side and a rod-side chamber, so its area is A1 = 2·A_cap − A_rod, and the torque
    /// on the sprocket is τ = A1·r·(P2 − P1) (eqs. 5-6). Bores and rods are ISO 15552 /
    /// ISO 6432 sizes, strokes from the ISO 4393 series; each stroke covers the sprocket's
    /// travel over the joint ranges (stroke / 2r ≥ 3.75 rad, params/arm_description.yaml).
    /// The cylinders are round ISO 6432-type cylinders (Festo DSNU catalogue 2020/06). A test
    /// checks that at every pose of the ball-handling task each actuator can hold its arm,
    /// half the ball and the 90 N grip with a margin of at least 1.5
    /// (nodes/plant/tests/physics.rs).
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Actuator in "actuators.*" each [
        "actuators.s1", "actuators.s2", "actuators.s3", "actuators.s4"
    ] {
        /// The cylinders' bore (s2: the task's poses need 63 mm there, the sizing test).
        bore_m: f64 = each(0.050, 0.063, 0.032, 0.020), "m", Range::open(0.0, 0.2),
            read_only;
        /// The rod (ISO 15552: 20 mm on a 50 mm bore; DSNU: 20 mm on a 63 mm bore, 12 on 32;
        /// ISO 6432: 8 mm on a 20 mm bore). Below the bore.
        rod_m: f64 = each(0.020, 0.020, 0.012, 0.008), "m", Range::positive(), read_only;
        /// The stroke (ISO 4393 series).
        stroke_m: f64 = each(0.320, 0.250, 0.200, 0.160), "m", Range::positive(), read_only;
        /// The sprocket's radius r.
        sprocket_radius_m: f64 = each(0.040, 0.032, 0.025, 0.020), "m", Range::positive(),
            read_only;
        /// Dead volume per chamber: the end cap's recess and port, an equivalent length of
        /// 8 mm of the bore (an estimate: catalogues do not list it; the tubes' volume is
        /// larger): s1 19.6 cm² × 8 mm, s2 31.2 cm² × 8 mm, s3 8.0 cm² × 8 mm, s4 3.1 cm² ×
        /// 8 mm.
        chamber_dead_volume_m3: f64 = each(1.57e-5, 2.49e-5, 6.4e-6, 2.5e-6), "m³",
            Range::positive(), read_only;
        /// Polyurethane tube from the valves on the torso along the arm to the line's two
        /// chambers, catalogue sizes OD/ID 8/5 (s1, s2), 6/4 (s3), 4/2.5 mm (s4) (SMC TU,
        /// CKD).
        tube_bore_m: f64 = each(0.005, 0.005, 0.004, 0.0025), "m", Range::positive(),
            read_only;
        /// The tube's length (valves on the torso, the shoulder close by).
        tube_length_m: f64 = each(1.0, 1.2, 1.6, 2.0), "m", Range::at_least(0.0), read_only;
        /// Valve size (sonic conductance at full opening): sized per line to its volume so
        /// that the paper's measured step (1 → 5 kgf/cm²: 200-300 ms) comes out; s1 and s2
        /// lie between Festo's MPYE M5 and 1/8-LF (100 and 350 l/min nominal flow, about
        /// 0.45 and 1.6 dm³/(s·bar) scaled from the 1/4 size's catalogued 6.25), s3 and s4
        /// are smaller valves (about 40 and 15 l/min).
        valve_sonic_conductance_dm3_per_s_bar: f64 = each(0.69, 0.88, 0.19, 0.065),
            "dm³/(s·bar)", Range::positive(), read_only;
        /// I_t: the steel sprocket and shaft. I_s = I_t + m_r·r².
        wheel_inertia_kg_m2: f64 = each(0.0004, 0.0003, 0.0002, 0.0001), "kg·m²",
            Range::at_least(0.0), read_only;
        /// m_r (eq. 8): the moving mass of the two cylinders (DSNU catalogue: piston and rod,
        /// 459 g + 25 g per 10 mm of stroke at 63 mm bore, 413 + 25 at 50, 121 + 9 at 32,
        /// 44 + 4 at 20) and the chain: s1 2 × (413 + 32 × 25) g + chain 0.2 kg, s2 2 × (459
        /// + 25 × 25) g + chain 0.15 kg, s3 2 × (121 + 20 × 9) g + chain 0.1 kg, s4 2 × (44 +
        /// 16 × 4) g + chain 0.05 kg.
        rod_chain_mass_kg: f64 = each(2.6, 2.32, 0.7, 0.27), "kg", Range::at_least(0.0),
            read_only;
        /// Seals: the catalogues' minimum operating pressure bounds the breakaway from
        /// above: 0.04-0.06 MPa for ISO 15552 cylinders (Festo DSBC), 0.05 MPa (SMC CQ2),
        /// 0.1 MPa for standard DSNU, 0.02-0.045 MPa with low-friction seals (DSNU-S11): a
        /// breakaway of 0.03 MPa on the piston area. At least `seal_coulomb_pa`.
        seal_breakaway_pa: f64 = 30000.0, "Pa", Range::at_least(0.0), read_only;
        /// Coulomb friction of 0.02 MPa on the piston area (see `seal_breakaway_pa`).
        seal_coulomb_pa: f64 = 20000.0, "Pa", Range::at_least(0.0), read_only;
        /// Viscous friction of the order identified for cylinders of these bores (tens to a
        /// hundred N·s/m; friction grows about linearly with speed at higher speeds, Tran
        /// and Yanada, Intelligent Control and Automation 4, 2013).
        seal_viscous_n_s_per_m: f64 = each(100.0, 120.0, 60.0, 40.0), "N·s/m",
            Range::at_least(0.0), read_only;
        /// Coulomb friction at the output joint: the bevel gear mesh of the differential (0
        /// at the shoulder: no differential gear).
        output_coulomb_nm: f64 = each(0.0, 0.5, 0.3, 0.1), "N·m", Range::at_least(0.0),
            read_only;
        /// Viscous friction at the output joint (0 at the shoulder).
        output_viscous_nm_s_per_rad: f64 = each(0.0, 0.2, 0.1, 0.05), "N·m·s/rad",
            Range::at_least(0.0), read_only;
    }
}

impl Actuator {
    /// A piston's full (cap-side) area, m².
    pub fn cap_area_m2(&self) -> f64 {
        std::f64::consts::PI * self.bore_m * self.bore_m / 4.0
    }
    /// A1: the piston area of one pressure line, a cap-side and a rod-side chamber
    /// (2·A_cap − A_rod), m².
    pub fn line_area_m2(&self) -> f64 {
        2.0 * self.cap_area_m2() - std::f64::consts::PI * self.rod_m * self.rod_m / 4.0
    }
    /// Torque per pascal of P2 − P1 on one twin cylinder's sprocket, A1·r, N·m/Pa.
    pub fn torque_per_pa(&self) -> f64 {
        self.line_area_m2() * self.sprocket_radius_m
    }
    /// I_s = I_t + m_r·r², kg·m².
    pub fn sprocket_inertia(&self) -> f64 {
        self.wheel_inertia_kg_m2
            + self.rod_chain_mass_kg * self.sprocket_radius_m * self.sprocket_radius_m
    }
    /// Dead volume of one line: two chambers' end-cap volumes and its tube, m³.
    pub fn line_dead_volume_m3(&self) -> f64 {
        2.0 * self.chamber_dead_volume_m3
            + std::f64::consts::PI * self.tube_bore_m * self.tube_bore_m / 4.0 * self.tube_length_m
    }
    /// A line's volume with the pistons mid-stroke, m³.
    pub fn line_mid_volume_m3(&self) -> f64 {
        self.line_dead_volume_m3() + self.line_area_m2() * self.stroke_m / 2.0
    }
    /// The sprocket's friction from the two cylinders' seals: (breakaway, Coulomb) torque,
    /// N·m, and viscous torque per sprocket rate, N·m·s/rad. A seal's force is its pressure
    /// on the cap-side area; both cylinders of the twin move with the sprocket.
    pub fn sprocket_friction(&self) -> (f64, f64, f64) {
        let r = self.sprocket_radius_m;
        let a = self.cap_area_m2();
        (
            2.0 * self.seal_breakaway_pa * a * r,
            2.0 * self.seal_coulomb_pa * a * r,
            2.0 * self.seal_viscous_n_s_per_m * r * r,
        )
    }
    /// Half the sprocket's travel over the stroke, rad.
    pub fn sprocket_half_range_rad(&self) -> f64 {
        self.stroke_m / (2.0 * self.sprocket_radius_m)
    }
}

declare! {
    /// The four actuators of an arm.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Actuators in "actuators" {
        /// The shoulder twin cylinder (θ_11).
        s1: Actuator, section 0;
        /// 2-DOF actuator 1 (shoulder bend and roll).
        s2: Actuator, section 1;
        /// 2-DOF actuator 2 (elbow).
        s3: Actuator, section 2;
        /// 2-DOF actuator 3 (wrist).
        s4: Actuator, section 3;
    }
}

impl Actuators {
    /// Subsystems 1..4 in order.
    pub fn all(&self) -> [&Actuator; 4] {
        [&self.s1, &self.s2, &self.s3, &self.s4]
    }
}

declare! {
    /// Friction curve shape.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Friction in "friction" {
        /// The static peak decays to Coulomb friction over this speed.
        stribeck_velocity_rad_per_s: f64 = 0.02, "rad/s", Range::positive(), read_only;
        /// tanh regularisation, handled implicitly (stable).
        smoothing_velocity_rad_per_s: f64 = 0.001, "rad/s", Range::positive(), read_only;
    }
}

declare! {
    /// The joint stops at the ends of the cylinders' strokes.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct StrokeStop in "stroke_stop" {
        /// The piston against the cylinder's end cap: very stiff.
        stiffness_nm_per_rad: f64 = 100000.0, "N·m/rad", Range::positive(), read_only;
        /// The end cushion absorbs the impact.
        damping_nm_s_per_rad: f64 = 1000.0, "N·m·s/rad", Range::at_least(0.0), read_only;
    }
}

declare! {
    /// The ball's stand: three pins on a horizontal circle; the ball starts at rest on them,
    /// its centre 0.104 m above the circle (about 0.40 m above the floor, in front of the
    /// torso).
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Stand in "ball.stand_pins" {
        /// The circle's centre in base_link. Above the floor.
        circle_centre_m: [f64; 3] = [0.70, 0.0, 0.296], "m", Range::finite(), read_only;
        /// The circle's radius. Below the ball's radius.
        circle_radius_m: f64 = 0.06, "m", Range::positive(), read_only;
        /// Each pin's radius.
        pin_radius_m: f64 = 0.01, "m", Range::positive(), read_only;
    }
}

declare! {
    /// The ball.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Ball in "ball" {
        /// The paper's ball.
        mass_kg: f64 = 3.7, "kg", Range::positive(), read_only;
        /// 22 cm diameter (the paper's).
        radius_m: f64 = 0.11, "m", Range::positive(), read_only;
        /// f of I = f·m·r²: 0.4 a solid ball (a medicine ball is close), 2/3 a hollow one.
        inertia_factor: f64 = 0.4, "", Range::open_closed(0.0, 2.0 / 3.0), read_only;
        /// The stand.
        stand_pins: Stand, section;
        /// A dropped ball lands on the floor, at this height in base_link.
        floor_height_m: f64 = 0.0, "m", Range::finite(), read_only;
    }
}

declare! {
    /// Compliant contact between the ball and the pads, pins and floor.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Contact in "contact" {
        /// Rubber pad on a ball: an 80 N squeeze is about 1.6 mm.
        stiffness_n_per_m: f64 = 50000.0, "N/m", Range::positive(), read_only;
        /// About 0.5 of critical for the ball on one pad.
        damping_n_s_per_m: f64 = 300.0, "N·s/m", Range::at_least(0.0), read_only;
        /// Rubber on a rubber ball.
        friction_coefficient: f64 = 0.7, "", Range::closed(0.0, 3.0), read_only;
        /// Elastic stick before slip (no creep).
        tangential_stiffness_n_per_m: f64 = 30000.0, "N/m", Range::positive(), read_only;
        /// Damping of the tangential stick.
        tangential_damping_n_s_per_m: f64 = 150.0, "N·s/m", Range::at_least(0.0),
            read_only;
        /// Spin of the ball about a pad's normal: the rubber pad touches the rubber ball over
        /// a patch of about 2 cm across at the grip force, so spin meets torsional friction
        /// up to μ·N·a (a = 1 cm: 0.6 N·m at 90 N). Without it the two pad contacts are a
        /// frictionless axle, and the ball swings about the grip axis under its own weight
        /// as soon as the grip line passes a few mm off its centre (0: point contact).
        pad_spin_friction_radius_m: f64 = 0.01, "m", Range::closed(0.0, 0.05), read_only;
        /// The spin friction (pads and floor) and the rolling resistance are regularised
        /// over this spin slip velocity.
        spin_slip_velocity_rad_per_s: f64 = 0.05, "rad/s", Range::positive(), read_only;
        /// Rolling resistance c_rr of the ball on the floor: torque c_rr·N·R opposing the
        /// rolling (and spin friction of the floor's contact patch). A rubber-covered
        /// medicine ball on a hard floor: rubber on hard surfaces rolls with c_rr ~
        /// 0.01-0.05 (car tyres on concrete 0.01-0.015, softer rubber balls higher); 0.03
        /// for the ball's softer, more hysteretic rubber shell, mid-range.
        floor_rolling_resistance: f64 = 0.03, "", Range::closed(0.0, 0.5), read_only;
    }
}

declare! {
    /// When the ball counts as dropped.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Drop in "drop" {
        /// Out of both hands and off the stand this long: dropped.
        no_contact_time_s: f64 = 0.2, "s", Range::positive(), read_only;
    }
}

declare! {
    /// The wrist force/torque sensors: a 6-axis F/T sensor at each wrist flange.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Sensor in "sensor" {
        /// Standard deviation of the force noise, white, per axis.
        force_noise_n: f64 = 0.2, "N", Range::at_least(0.0), read_only;
        /// Standard deviation of the torque noise, white, per axis.
        torque_noise_nm: f64 = 0.01, "N·m", Range::at_least(0.0), read_only;
        /// Force bias, per axis.
        force_bias_n: [f64; 3] = [0.0, 0.0, 0.0], "N", Range::finite(), read_only;
        /// Torque bias, per axis.
        torque_bias_nm: [f64; 3] = [0.0, 0.0, 0.0], "N·m", Range::finite(), read_only;
        /// The sensor's own low-pass filter (0 turns it off).
        lowpass_cutoff_hz: f64 = 100.0, "Hz", Range::at_least(0.0), read_only;
        /// The noise is seeded: runs repeat exactly.
        noise_seed: u64 = 1, "", Range::Any, read_only;
    }
}

declare! {
    /// Every parameter of the plant, declared once: both arms' pneumatic actuators, the
    /// chamber pressure loops, the ball and its contacts, the wrist force sensors (the arms'
    /// geometry and masses come from the URDF, params/arm_description.yaml). All read-only:
    /// the node applies nothing online. The defaults are those of `params/plant.yaml` (a
    /// test checks the two agree).
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct PlantParams {
        /// The plant step; the controllers run at 10 ms, the paper's period.
        dt_s: f64 = 0.001, "s", Range::open_closed(0.0, 0.01), read_only;
        /// Sub-steps per plant step: 0.5 ms sub-steps keep the stiff pad contacts well
        /// resolved.
        substeps: u32 = 2, "", Range::integers(1, 100), read_only;
        /// Standard gravity, along −z of base_link.
        gravity_m_per_s2: f64 = 9.80665, "m/s²", Range::at_least(0.0), read_only;
        /// The pressure supply and the chamber pressure loops.
        pneumatics: Pneumatics, section;
        /// The actuators.
        actuators: Actuators, section;
        /// The joints' friction curve.
        friction: Friction, section;
        /// The stroke stops.
        stroke_stop: StrokeStop, section;
        /// Joint angles at t = 0, chain order, both arms alike (mirror): pads facing the
        /// ball's sides 10 cm off them, every joint at least 15 % of its range from a limit.
        initial_joint_positions_rad: [f64; 7] = [1.308, 0.534, -1.048, -1.495, -0.652,
            -0.788, 1.042], "rad", Range::finite(), read_only;
        /// The ball.
        ball: Ball, section;
        /// The contacts.
        contact: Contact, section;
        /// The drop.
        drop: Drop, section;
        /// The wrist sensors.
        sensor: Sensor, section;
    }
}

declare! {
    /// The `plant` node's own parameters (the node's, not the core's), declared as the
    /// core's are; all read-only. A missing one takes its declared default.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields, default)]
    pub struct NodeParams {
        /// The state publishing period: a whole multiple of `dt_s`.
        publish_period_s: f64 = 0.01, "s", Range::positive(), read_only;
        /// Publish /clock, i.e. own the simulated time.
        publish_clock: bool = true, "", Range::Any, read_only;
        /// Set points stamped further than this from the simulated time are stale and
        /// rejected.
        setpoint_timeout_s: f64 = 0.1, "s", Range::positive(), read_only;
    }
}

impl Default for NodeParams {
    fn default() -> Self {
        Self::declared_defaults()
    }
}

impl NodeParams {
    /// The top-level keys of the node's own parameters.
    pub fn keys() -> Vec<&'static str> {
        Self::PARAMS.iter().map(|p| p.name).collect()
    }

    /// Checks the declared ranges, then that `publish_period_s` is a whole multiple of the
    /// plant's `dt_s`: the plant steps per publish period.
    pub fn steps_per_publish(&self, dt_s: f64) -> Result<u64, CheckError> {
        self.check_ranges()?;
        let period = self.publish_period_s;
        let ratio = period / dt_s;
        let steps = ratio.round();
        if !(steps >= 1.0 && (ratio - steps).abs() < 1e-6) {
            return Err(CheckError::Inconsistent {
                name: "publish_period_s".to_string(),
                values: vec![period, dt_s],
                rule: "must be a positive whole multiple of dt_s",
            });
        }
        Ok(steps as u64)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    #[serde(rename = "/**")]
    all: Node,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Node {
    #[serde(rename = "ros__parameters")]
    params: PlantParams,
}

impl PlantParams {
    /// The parameters of a whole ROS 2 parameter file (`/**: ros__parameters: ...`).
    pub fn from_yaml(yaml: &str) -> Result<Self, ParamError> {
        let file: File = serde_norway::from_str(yaml)?;
        Ok(file.all.params.validated()?)
    }

    /// The shipped `params/plant.yaml`.
    pub fn shipped() -> Self {
        Self::from_yaml(DEFAULT_YAML).expect("params/plant.yaml is valid (a test checks it)")
    }

    /// Checks every value against its declared range, then the rules across values: the
    /// pressures in order (atmosphere < P0 < supply), the sensor's full scale covering the
    /// supply's gauge pressure, the laminar ratio above the critical one, the board's period
    /// a whole number of plant steps, each rod thinner than its bore and each seal's
    /// breakaway at least its Coulomb friction, the stand's pins inside the ball and above
    /// the floor.
    pub fn validated(self) -> Result<Self, CheckError> {
        self.check_ranges()?;
        let pn = &self.pneumatics;
        check_above(
            "pneumatics.supply_pa",
            pn.supply_pa,
            "pneumatics.atmosphere_pa",
            pn.atmosphere_pa,
        )?;
        check_above(
            "pneumatics.p0_pa",
            pn.p0_pa,
            "pneumatics.atmosphere_pa",
            pn.atmosphere_pa,
        )?;
        check_below(
            "pneumatics.p0_pa",
            pn.p0_pa,
            "pneumatics.supply_pa",
            pn.supply_pa,
        )?;
        let v = &pn.valve;
        check_above(
            "pneumatics.valve.laminar_pressure_ratio",
            v.laminar_pressure_ratio,
            "pneumatics.valve.critical_pressure_ratio",
            v.critical_pressure_ratio,
        )?;
        let b = &pn.board;
        let ratio = b.period_s / self.dt_s;
        if !(ratio >= 1.0 - 1e-9 && (ratio - ratio.round()).abs() < 1e-6) {
            return Err(CheckError::Inconsistent {
                name: "pneumatics.board.period_s".to_string(),
                values: vec![b.period_s, self.dt_s],
                rule: "must be a whole number of plant steps (dt_s)",
            });
        }
        if b.sensor_full_scale_pa < pn.supply_pa - pn.atmosphere_pa {
            return Err(CheckError::Inconsistent {
                name: "pneumatics.board.sensor_full_scale_pa".to_string(),
                values: vec![b.sensor_full_scale_pa, pn.supply_pa, pn.atmosphere_pa],
                rule: "must cover the supply's gauge pressure (supply_pa - atmosphere_pa)",
            });
        }
        for (a, name) in self.actuators.all().into_iter().zip(ACTUATORS) {
            check_below(
                &format!("{name}.rod_m"),
                a.rod_m,
                &format!("{name}.bore_m"),
                a.bore_m,
            )?;
            if a.seal_breakaway_pa < a.seal_coulomb_pa {
                return Err(CheckError::Inconsistent {
                    name: format!("{name}.seal_breakaway_pa"),
                    values: vec![a.seal_breakaway_pa, a.seal_coulomb_pa],
                    rule: "must be at least seal_coulomb_pa",
                });
            }
        }
        let ball = &self.ball;
        let s = &ball.stand_pins;
        check_below(
            "ball.stand_pins.circle_radius_m",
            s.circle_radius_m,
            "ball.radius_m",
            ball.radius_m,
        )?;
        check_above(
            "ball.stand_pins.circle_centre_m[2]",
            s.circle_centre_m[2],
            "ball.floor_height_m",
            ball.floor_height_m,
        )?;
        Ok(self)
    }
}
