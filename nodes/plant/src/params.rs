//! The plant's parameters, read from `params/plant.yaml` and checked when loaded.

use serde::Deserialize;

/// The parameter file shipped with pneumarm, `params/plant.yaml`.
pub const DEFAULT_YAML: &str = include_str!("../../../params/plant.yaml");

/// Errors from reading the parameters.
#[derive(Debug, thiserror::Error)]
pub enum ParamError {
    /// The YAML did not parse into the expected keys and types.
    #[error("plant parameters: {0}")]
    Yaml(#[from] serde_norway::Error),
    /// A value is out of range.
    #[error("plant parameter `{key}` = {value}: {reason}")]
    Invalid {
        /// The key path.
        key: String,
        /// The value, printed.
        value: String,
        /// Why it is refused.
        reason: &'static str,
    },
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

/// The air: gas constant, temperature and the polytropic exponent of the chambers.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct Gas {
    pub gas_constant_j_per_kg_k: f64,
    pub temperature_k: f64,
    pub polytropic_exponent: f64,
}

/// What every line's valve shares (its size is per actuator).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct Valve {
    pub critical_pressure_ratio: f64,
    pub laminar_pressure_ratio: f64,
    pub time_constant_s: f64,
    pub max_rate_per_s: f64,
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

/// The valve boards' pressure loops and their sensors.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct Board {
    pub period_s: f64,
    pub kp_per_kpa: f64,
    pub ki_per_kpa_s: f64,
    pub kd_s_per_kpa: f64,
    pub derivative_filter_s: f64,
    pub adc_bits: u32,
    pub sensor_full_scale_pa: f64,
    pub sensor_noise_pa: f64,
}

impl Board {
    /// Plant steps of `dt_s` per board period (the loader checks it is a whole number).
    pub fn plant_steps(&self, dt_s: f64) -> u64 {
        (self.period_s / dt_s).round().max(1.0) as u64
    }
}

/// The former pressure model's two constants.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct FirstOrderLag {
    pub time_constant_s: f64,
    pub rate_limit_pa_per_s: f64,
}

/// The pressure supply and the chamber pressure loops.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct Pneumatics {
    pub model: PressureModel,
    pub atmosphere_pa: f64,
    pub supply_pa: f64,
    pub p0_pa: f64,
    pub initial: InitialPressures,
    pub gas: Gas,
    pub valve: Valve,
    pub board: Board,
    pub first_order_lag: FirstOrderLag,
}

/// The actuator of one subsystem j: its twin cylinder(s), tubes, valves, sprockets and
/// friction.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct Actuator {
    pub bore_m: f64,
    pub rod_m: f64,
    pub stroke_m: f64,
    pub sprocket_radius_m: f64,
    pub chamber_dead_volume_m3: f64,
    pub tube_bore_m: f64,
    pub tube_length_m: f64,
    pub valve_sonic_conductance_dm3_per_s_bar: f64,
    pub wheel_inertia_kg_m2: f64,
    pub rod_chain_mass_kg: f64,
    pub seal_breakaway_pa: f64,
    pub seal_coulomb_pa: f64,
    pub seal_viscous_n_s_per_m: f64,
    pub output_coulomb_nm: f64,
    pub output_viscous_nm_s_per_rad: f64,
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

/// The four actuators of an arm.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct Actuators {
    pub s1: Actuator,
    pub s2: Actuator,
    pub s3: Actuator,
    pub s4: Actuator,
}

impl Actuators {
    /// Subsystems 1..4 in order.
    pub fn all(&self) -> [&Actuator; 4] {
        [&self.s1, &self.s2, &self.s3, &self.s4]
    }
}

/// Friction curve shape.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct Friction {
    pub stribeck_velocity_rad_per_s: f64,
    pub smoothing_velocity_rad_per_s: f64,
}

/// The joint stops at the ends of the cylinders' strokes.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct StrokeStop {
    pub stiffness_nm_per_rad: f64,
    pub damping_nm_s_per_rad: f64,
}

/// The ball's stand.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct Stand {
    pub circle_centre_m: [f64; 3],
    pub circle_radius_m: f64,
    pub pin_radius_m: f64,
}

/// The ball.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct Ball {
    pub mass_kg: f64,
    pub radius_m: f64,
    pub inertia_factor: f64,
    pub stand_pins: Stand,
    pub floor_height_m: f64,
}

/// Compliant contact between the ball and the pads, pins and floor.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct Contact {
    pub stiffness_n_per_m: f64,
    pub damping_n_s_per_m: f64,
    pub friction_coefficient: f64,
    pub tangential_stiffness_n_per_m: f64,
    pub tangential_damping_n_s_per_m: f64,
    pub pad_spin_friction_radius_m: f64,
    pub spin_slip_velocity_rad_per_s: f64,
    /// Rolling-resistance coefficient c_rr of the ball on the floor (torque c_rr·N·R).
    pub floor_rolling_resistance: f64,
}

/// When the ball counts as dropped.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct Drop {
    pub no_contact_time_s: f64,
}

/// The wrist force/torque sensors.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct Sensor {
    pub force_noise_n: f64,
    pub torque_noise_nm: f64,
    pub force_bias_n: [f64; 3],
    pub torque_bias_nm: [f64; 3],
    pub lowpass_cutoff_hz: f64,
    pub noise_seed: u64,
}

/// Every parameter of the plant.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct PlantParams {
    pub dt_s: f64,
    pub substeps: u32,
    pub gravity_m_per_s2: f64,
    pub pneumatics: Pneumatics,
    pub actuators: Actuators,
    pub friction: Friction,
    pub stroke_stop: StrokeStop,
    pub initial_joint_positions_rad: [f64; 7],
    pub ball: Ball,
    pub contact: Contact,
    pub drop: Drop,
    pub sensor: Sensor,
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

fn check(
    ok: bool,
    key: &str,
    value: impl std::fmt::Debug,
    reason: &'static str,
) -> Result<(), ParamError> {
    if ok {
        Ok(())
    } else {
        Err(ParamError::Invalid {
            key: key.to_string(),
            value: format!("{value:?}"),
            reason,
        })
    }
}

fn positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

fn non_negative(v: f64) -> bool {
    v.is_finite() && v >= 0.0
}

impl PlantParams {
    /// The parameters of a whole ROS 2 parameter file (`/**: ros__parameters: ...`).
    pub fn from_yaml(yaml: &str) -> Result<Self, ParamError> {
        let file: File = serde_norway::from_str(yaml)?;
        file.all.params.validated()
    }

    /// The shipped `params/plant.yaml`.
    pub fn shipped() -> Self {
        Self::from_yaml(DEFAULT_YAML).expect("params/plant.yaml is valid (a test checks it)")
    }

    /// Checks every value's range.
    pub fn validated(self) -> Result<Self, ParamError> {
        let p = &self;
        check(
            positive(p.dt_s) && p.dt_s <= 0.01,
            "dt_s",
            p.dt_s,
            "must be in (0, 0.01] s",
        )?;
        check(
            (1..=100).contains(&p.substeps),
            "substeps",
            p.substeps,
            "must be 1..100",
        )?;
        check(
            non_negative(p.gravity_m_per_s2),
            "gravity_m_per_s2",
            p.gravity_m_per_s2,
            "must be >= 0",
        )?;
        let pn = &p.pneumatics;
        check(
            positive(pn.atmosphere_pa),
            "pneumatics.atmosphere_pa",
            pn.atmosphere_pa,
            "must be positive",
        )?;
        check(
            pn.supply_pa.is_finite() && pn.supply_pa > pn.atmosphere_pa,
            "pneumatics.supply_pa",
            pn.supply_pa,
            "must exceed the atmosphere",
        )?;
        check(
            pn.p0_pa > pn.atmosphere_pa && pn.p0_pa < pn.supply_pa,
            "pneumatics.p0_pa",
            pn.p0_pa,
            "must lie between atmosphere and supply",
        )?;
        let g = &pn.gas;
        check(
            positive(g.gas_constant_j_per_kg_k),
            "pneumatics.gas.gas_constant_j_per_kg_k",
            g.gas_constant_j_per_kg_k,
            "must be positive",
        )?;
        check(
            positive(g.temperature_k),
            "pneumatics.gas.temperature_k",
            g.temperature_k,
            "must be positive",
        )?;
        check(
            (1.0..=1.4).contains(&g.polytropic_exponent),
            "pneumatics.gas.polytropic_exponent",
            g.polytropic_exponent,
            "must be in [1, 1.4] (isothermal .. adiabatic)",
        )?;
        let v = &pn.valve;
        check(
            v.critical_pressure_ratio > 0.0 && v.critical_pressure_ratio < 0.6,
            "pneumatics.valve.critical_pressure_ratio",
            v.critical_pressure_ratio,
            "must be in (0, 0.6)",
        )?;
        check(
            v.laminar_pressure_ratio > v.critical_pressure_ratio && v.laminar_pressure_ratio < 1.0,
            "pneumatics.valve.laminar_pressure_ratio",
            v.laminar_pressure_ratio,
            "must be in (critical_pressure_ratio, 1)",
        )?;
        check(
            non_negative(v.time_constant_s),
            "pneumatics.valve.time_constant_s",
            v.time_constant_s,
            "must be >= 0",
        )?;
        check(
            positive(v.max_rate_per_s),
            "pneumatics.valve.max_rate_per_s",
            v.max_rate_per_s,
            "must be positive",
        )?;
        let b = &pn.board;
        let ratio = b.period_s / p.dt_s;
        check(
            positive(b.period_s) && ratio >= 1.0 - 1e-9 && (ratio - ratio.round()).abs() < 1e-6,
            "pneumatics.board.period_s",
            b.period_s,
            "must be a whole number of plant steps (dt_s)",
        )?;
        for (key, value) in [
            ("kp_per_kpa", b.kp_per_kpa),
            ("ki_per_kpa_s", b.ki_per_kpa_s),
            ("kd_s_per_kpa", b.kd_s_per_kpa),
            ("derivative_filter_s", b.derivative_filter_s),
            ("sensor_noise_pa", b.sensor_noise_pa),
        ] {
            check(
                non_negative(value),
                &format!("pneumatics.board.{key}"),
                value,
                "must be >= 0",
            )?;
        }
        check(
            positive(b.kp_per_kpa),
            "pneumatics.board.kp_per_kpa",
            b.kp_per_kpa,
            "must be positive",
        )?;
        check(
            (6..=16).contains(&b.adc_bits),
            "pneumatics.board.adc_bits",
            b.adc_bits,
            "must be 6..16",
        )?;
        check(
            b.sensor_full_scale_pa.is_finite()
                && b.sensor_full_scale_pa >= pn.supply_pa - pn.atmosphere_pa,
            "pneumatics.board.sensor_full_scale_pa",
            b.sensor_full_scale_pa,
            "must cover the supply's gauge pressure",
        )?;
        let lag = &pn.first_order_lag;
        check(
            positive(lag.time_constant_s),
            "pneumatics.first_order_lag.time_constant_s",
            lag.time_constant_s,
            "must be positive",
        )?;
        check(
            positive(lag.rate_limit_pa_per_s),
            "pneumatics.first_order_lag.rate_limit_pa_per_s",
            lag.rate_limit_pa_per_s,
            "must be positive",
        )?;
        for (j, a) in p.actuators.all().iter().enumerate() {
            let k = |f: &str| format!("actuators.s{}.{f}", j + 1);
            check(
                positive(a.bore_m) && a.bore_m < 0.2,
                &k("bore_m"),
                a.bore_m,
                "must be in (0, 0.2) m",
            )?;
            check(
                positive(a.rod_m) && a.rod_m < a.bore_m,
                &k("rod_m"),
                a.rod_m,
                "must be positive and below the bore",
            )?;
            check(
                positive(a.stroke_m),
                &k("stroke_m"),
                a.stroke_m,
                "must be positive",
            )?;
            for (key, value) in [
                ("sprocket_radius_m", a.sprocket_radius_m),
                ("chamber_dead_volume_m3", a.chamber_dead_volume_m3),
                ("tube_bore_m", a.tube_bore_m),
                (
                    "valve_sonic_conductance_dm3_per_s_bar",
                    a.valve_sonic_conductance_dm3_per_s_bar,
                ),
            ] {
                check(positive(value), &k(key), value, "must be positive")?;
            }
            for (key, value) in [
                ("tube_length_m", a.tube_length_m),
                ("wheel_inertia_kg_m2", a.wheel_inertia_kg_m2),
                ("rod_chain_mass_kg", a.rod_chain_mass_kg),
                ("seal_coulomb_pa", a.seal_coulomb_pa),
                ("seal_viscous_n_s_per_m", a.seal_viscous_n_s_per_m),
                ("output_coulomb_nm", a.output_coulomb_nm),
                ("output_viscous_nm_s_per_rad", a.output_viscous_nm_s_per_rad),
            ] {
                check(non_negative(value), &k(key), value, "must be >= 0")?;
            }
            check(
                a.seal_breakaway_pa.is_finite() && a.seal_breakaway_pa >= a.seal_coulomb_pa,
                &k("seal_breakaway_pa"),
                a.seal_breakaway_pa,
                "must be >= seal_coulomb_pa",
            )?;
        }
        let f = &p.friction;
        check(
            positive(f.stribeck_velocity_rad_per_s),
            "friction.stribeck_velocity_rad_per_s",
            f.stribeck_velocity_rad_per_s,
            "must be positive",
        )?;
        check(
            positive(f.smoothing_velocity_rad_per_s),
            "friction.smoothing_velocity_rad_per_s",
            f.smoothing_velocity_rad_per_s,
            "must be positive",
        )?;
        check(
            positive(p.stroke_stop.stiffness_nm_per_rad),
            "stroke_stop.stiffness_nm_per_rad",
            p.stroke_stop.stiffness_nm_per_rad,
            "must be positive",
        )?;
        check(
            non_negative(p.stroke_stop.damping_nm_s_per_rad),
            "stroke_stop.damping_nm_s_per_rad",
            p.stroke_stop.damping_nm_s_per_rad,
            "must be >= 0",
        )?;
        check(
            p.initial_joint_positions_rad.iter().all(|v| v.is_finite()),
            "initial_joint_positions_rad",
            p.initial_joint_positions_rad,
            "must be finite",
        )?;
        let b = &p.ball;
        check(
            positive(b.mass_kg),
            "ball.mass_kg",
            b.mass_kg,
            "must be positive",
        )?;
        check(
            positive(b.radius_m),
            "ball.radius_m",
            b.radius_m,
            "must be positive",
        )?;
        check(
            b.inertia_factor > 0.0 && b.inertia_factor <= 2.0 / 3.0,
            "ball.inertia_factor",
            b.inertia_factor,
            "must be in (0, 2/3] (2/5 solid, 2/3 hollow)",
        )?;
        let s = &b.stand_pins;
        check(
            positive(s.circle_radius_m) && s.circle_radius_m < b.radius_m,
            "ball.stand_pins.circle_radius_m",
            s.circle_radius_m,
            "must be positive and below the ball radius",
        )?;
        check(
            positive(s.pin_radius_m),
            "ball.stand_pins.pin_radius_m",
            s.pin_radius_m,
            "must be positive",
        )?;
        check(
            s.circle_centre_m.iter().all(|v| v.is_finite())
                && s.circle_centre_m[2] > b.floor_height_m,
            "ball.stand_pins.circle_centre_m",
            s.circle_centre_m,
            "must be finite and above the floor",
        )?;
        let c = &p.contact;
        check(
            positive(c.stiffness_n_per_m),
            "contact.stiffness_n_per_m",
            c.stiffness_n_per_m,
            "must be positive",
        )?;
        check(
            non_negative(c.damping_n_s_per_m),
            "contact.damping_n_s_per_m",
            c.damping_n_s_per_m,
            "must be >= 0",
        )?;
        check(
            non_negative(c.friction_coefficient) && c.friction_coefficient <= 3.0,
            "contact.friction_coefficient",
            c.friction_coefficient,
            "must be in [0, 3]",
        )?;
        check(
            positive(c.tangential_stiffness_n_per_m),
            "contact.tangential_stiffness_n_per_m",
            c.tangential_stiffness_n_per_m,
            "must be positive",
        )?;
        check(
            non_negative(c.tangential_damping_n_s_per_m),
            "contact.tangential_damping_n_s_per_m",
            c.tangential_damping_n_s_per_m,
            "must be >= 0",
        )?;
        check(
            non_negative(c.pad_spin_friction_radius_m) && c.pad_spin_friction_radius_m <= 0.05,
            "contact.pad_spin_friction_radius_m",
            c.pad_spin_friction_radius_m,
            "must be in [0, 0.05] m (0: point contact)",
        )?;
        check(
            positive(c.spin_slip_velocity_rad_per_s),
            "contact.spin_slip_velocity_rad_per_s",
            c.spin_slip_velocity_rad_per_s,
            "must be positive",
        )?;
        check(
            non_negative(c.floor_rolling_resistance) && c.floor_rolling_resistance <= 0.5,
            "contact.floor_rolling_resistance",
            c.floor_rolling_resistance,
            "must be in [0, 0.5]",
        )?;
        check(
            positive(p.drop.no_contact_time_s),
            "drop.no_contact_time_s",
            p.drop.no_contact_time_s,
            "must be positive",
        )?;
        let se = &p.sensor;
        check(
            non_negative(se.force_noise_n),
            "sensor.force_noise_n",
            se.force_noise_n,
            "must be >= 0",
        )?;
        check(
            non_negative(se.torque_noise_nm),
            "sensor.torque_noise_nm",
            se.torque_noise_nm,
            "must be >= 0",
        )?;
        check(
            se.force_bias_n
                .iter()
                .chain(&se.torque_bias_nm)
                .all(|v| v.is_finite()),
            "sensor bias",
            (se.force_bias_n, se.torque_bias_nm),
            "must be finite",
        )?;
        check(
            non_negative(se.lowpass_cutoff_hz),
            "sensor.lowpass_cutoff_hz",
            se.lowpass_cutoff_hz,
            "must be >= 0",
        )?;
        Ok(self)
    }
}
