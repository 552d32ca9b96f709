//! Parameters of an impedance controller, from `params/impedance.yaml`.

use serde::Deserialize;

/// The parameter file shipped with pneumarm, `params/impedance.yaml`.
pub const DEFAULT_YAML: &str = include_str!("../../../params/impedance.yaml");

/// Errors from reading the parameters.
#[derive(Debug, thiserror::Error)]
pub enum ParamError {
    /// The YAML did not parse into the expected keys and types.
    #[error("impedance parameters: {0}")]
    Yaml(#[from] serde_yaml::Error),
    /// No section for the node.
    #[error("impedance parameters: no section `{0}` (nor `/**`)")]
    NoSection(String),
    /// A value out of range.
    #[error("impedance parameter `{key}` = {value}: {reason}")]
    Invalid {
        /// Key.
        key: &'static str,
        /// Value, printed.
        value: String,
        /// Why.
        reason: &'static str,
    },
}

/// Which arm a controller drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ArmName {
    /// Left.
    Left,
    /// Right.
    Right,
}

/// The parameters of one arm's impedance controller; per-axis arrays in the order
/// [x, y, z, rx, ry, rz]. Units: see `params/impedance.yaml` (SI: kg, N·s/m, N/m; kg·m²,
/// N·m·s/rad, N·m/rad for orientation).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct ImpedanceParams {
    pub arm: ArmName,
    pub mass: [f64; 6],
    pub damping: [f64; 6],
    pub stiffness: [f64; 6],
    pub impedance_axis: [bool; 6],
    pub force_ref: [f64; 6],
    pub acceleration_of_error: bool,
    pub clik_gain_per_s: f64,
    pub joint_weights: [f64; 7],
    pub pinv_singular_threshold: f64,
    pub pinv_max_damping: f64,
    pub joint_limit_margin_rad: f64,
    pub null_space_gain_per_s: f64,
    /// Add g(θ_m) − g(θ_m at start) to the joint torque feedforward: the change of the arm's
    /// own gravity load since the joint loop took over (not in the paper).
    pub gravity_feedforward: bool,
    pub control_period_s: f64,
}

#[derive(Deserialize)]
struct Section {
    #[serde(rename = "ros__parameters")]
    params: ImpedanceParams,
}

fn bad(key: &'static str, value: impl std::fmt::Debug, reason: &'static str) -> ParamError {
    ParamError::Invalid {
        key,
        value: format!("{value:?}"),
        reason,
    }
}

impl ImpedanceParams {
    /// The section of node `fqn` (e.g. `/left_arm/impedance_controller`), or `/**`, of a ROS 2
    /// parameter file.
    pub fn from_yaml(yaml: &str, fqn: &str) -> Result<Self, ParamError> {
        let mut all: std::collections::BTreeMap<String, serde_yaml::Value> =
            serde_yaml::from_str(yaml)?;
        let section = all
            .remove(fqn)
            .or_else(|| all.remove("/**"))
            .ok_or_else(|| ParamError::NoSection(fqn.to_string()))?;
        let s: Section = serde_yaml::from_value(section)?;
        s.params.validated()
    }

    /// The shipped parameters of one arm.
    pub fn shipped(arm: ArmName) -> Self {
        let fqn = match arm {
            ArmName::Left => "/left_arm/impedance_controller",
            ArmName::Right => "/right_arm/impedance_controller",
        };
        Self::from_yaml(DEFAULT_YAML, fqn)
            .expect("params/impedance.yaml is valid (a test checks it)")
    }

    /// Checks ranges.
    pub fn validated(self) -> Result<Self, ParamError> {
        for i in 0..6 {
            if !(self.mass[i].is_finite() && self.mass[i] > 0.0) {
                return Err(bad("mass", self.mass, "each must be positive"));
            }
            if !(self.damping[i].is_finite() && self.damping[i] >= 0.0) {
                return Err(bad("damping", self.damping, "each must be >= 0"));
            }
            if !(self.stiffness[i].is_finite() && self.stiffness[i] >= 0.0) {
                return Err(bad("stiffness", self.stiffness, "each must be >= 0"));
            }
            if !self.force_ref[i].is_finite() {
                return Err(bad("force_ref", self.force_ref, "must be finite"));
            }
        }
        if !(self.clik_gain_per_s.is_finite()
            && self.clik_gain_per_s >= 0.0
            && self.clik_gain_per_s * self.control_period_s < 1.0)
        {
            return Err(bad(
                "clik_gain_per_s",
                self.clik_gain_per_s,
                "must be >= 0 and below 1/control_period_s",
            ));
        }
        if self
            .joint_weights
            .iter()
            .any(|w| !(w.is_finite() && *w > 0.0))
        {
            return Err(bad(
                "joint_weights",
                self.joint_weights,
                "each must be positive",
            ));
        }
        if !(self.pinv_singular_threshold.is_finite() && self.pinv_singular_threshold > 0.0) {
            return Err(bad(
                "pinv_singular_threshold",
                self.pinv_singular_threshold,
                "must be positive",
            ));
        }
        if !(self.pinv_max_damping.is_finite() && self.pinv_max_damping > 0.0) {
            return Err(bad(
                "pinv_max_damping",
                self.pinv_max_damping,
                "must be positive",
            ));
        }
        if !(self.joint_limit_margin_rad.is_finite()
            && (0.0..0.5).contains(&self.joint_limit_margin_rad))
        {
            return Err(bad(
                "joint_limit_margin_rad",
                self.joint_limit_margin_rad,
                "must be in [0, 0.5)",
            ));
        }
        if !(self.null_space_gain_per_s.is_finite() && self.null_space_gain_per_s >= 0.0) {
            return Err(bad(
                "null_space_gain_per_s",
                self.null_space_gain_per_s,
                "must be >= 0",
            ));
        }
        if !(self.control_period_s.is_finite()
            && self.control_period_s > 0.0
            && self.control_period_s <= 0.1)
        {
            return Err(bad(
                "control_period_s",
                self.control_period_s,
                "must be in (0, 0.1]",
            ));
        }
        Ok(self)
    }
}
