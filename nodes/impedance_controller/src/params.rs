//! Parameters of an impedance controller, from `params/impedance.yaml`.

use pneumarm_description::Side;
use serde::Deserialize;

/// The parameter file shipped with pneumarm, `params/impedance.yaml`.
pub const DEFAULT_YAML: &str = include_str!("../../../params/impedance.yaml");

/// The paper's structure as overrides of the `impedance_controller` node's parameters
/// (`--ros-args -p NAME:=VALUE`, the value as YAML), the same for both arms: every addition
/// of ours to eq. (2) and the paper's J⁺ switched off. `pneumarm_launch --paper-structure`
/// passes exactly these; [`ImpedanceParams::paper_structure`] does the same to loaded
/// parameters (a test checks that the two agree).
///
/// - `gravity_feedforward` false: no g(θ_m) − g(θ_m(0)) in the joint torque feedforward
///   (DERIVATION.md 9.4). The controller still sends τ_ff = Jᵀ(F*_a + load) with each
///   `ImpedanceState`; SAC's `joint_torque_feedforward_gain` 0 leaves it unused, and the
///   task's load is zero.
/// - `acceleration_of_error` false: eq. (2) as printed, M·ÿ_m + D·ė + K·e = F* − F, not our
///   M·ë (which lets the model follow y_d exactly when F = F*).
/// - `null_space_gain_per_s` 0: θ̇_m = J⁺ẏ_m alone, the paper's J⁺ = Q⁻¹Jᵀ(JQ⁻¹Jᵀ)⁻¹, without
///   our push away from the joint limits through the null space (I − J⁺J).
///
/// What stays: the paper's M, D, K, F* and Q; the exact discretisation of eq. (2); the
/// closed-loop correction `clik_gain_per_s`, which only keeps θ_m = IK(y_m) from drifting
/// when θ̇_m = J⁺ẏ_m is integrated in steps (it is zero when the integration is exact);
/// J⁺'s damping near singularities (zero away from them) and θ_m's clamp inside the joint
/// limits, which act only where the paper's J⁺ would blow up or leave the joint's range.
pub const PAPER_STRUCTURE_OVERRIDES: &[(&str, &str)] = &[
    ("gravity_feedforward", "false"),
    ("acceleration_of_error", "false"),
    ("null_space_gain_per_s", "0.0"),
];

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

/// The parameters of one arm's impedance controller; per-axis arrays in the order
/// [x, y, z, rx, ry, rz]. Units: see `params/impedance.yaml` (SI: kg, N·s/m, N/m; kg·m²,
/// N·m·s/rad, N·m/rad for orientation).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct ImpedanceParams {
    /// Which arm the controller drives (`left`, `right`).
    pub arm: Side,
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
    pub fn shipped(arm: Side) -> Self {
        let fqn = format!("/{}/impedance_controller", arm.namespace());
        Self::from_yaml(DEFAULT_YAML, &fqn)
            .expect("params/impedance.yaml is valid (a test checks it)")
    }

    /// The same parameters with every addition of ours off, the paper's structure
    /// ([`PAPER_STRUCTURE_OVERRIDES`]): no gravity feedforward, eq. (2) as printed, no
    /// null-space motion. E.g. `ImpedanceParams::shipped(Side::Left).paper_structure()`.
    pub fn paper_structure(mut self) -> Self {
        self.gravity_feedforward = false;
        self.acceleration_of_error = false;
        self.null_space_gain_per_s = 0.0;
        self
    }

    /// Whether every addition of ours is off (see [`ImpedanceParams::paper_structure`]).
    pub fn is_paper_structure(&self) -> bool {
        !self.gravity_feedforward
            && !self.acceleration_of_error
            && self.null_space_gain_per_s == 0.0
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

#[cfg(test)]
mod paper_structure_tests {
    use super::*;
    use pneumarm_node::{NodeIdentity, Parameters, RosArgs};
    use serde_yaml::{Mapping, Value};

    /// The shipped file with `overrides` applied as the node in `ns` applies
    /// `-p NAME:=VALUE`, read back as the node reads it.
    fn shipped_with(ns: &str, overrides: &[(&str, &str)]) -> ImpedanceParams {
        let mut args = vec!["--ros-args".to_string()];
        for (name, value) in overrides {
            args.push("-p".into());
            args.push(format!("{name}:={value}"));
        }
        let args = RosArgs::parse(args).unwrap();
        let node = NodeIdentity::new("impedance_controller", ns).unwrap();
        let p = Parameters::load_with_defaults(&node, &args, "built-in", DEFAULT_YAML).unwrap();
        let mut section = Mapping::new();
        section.insert("ros__parameters".into(), Value::Mapping(p.values().clone()));
        let mut file = Mapping::new();
        file.insert("/**".into(), Value::Mapping(section));
        ImpedanceParams::from_yaml(&serde_yaml::to_string(&file).unwrap(), "/**").unwrap()
    }

    #[test]
    fn paper_structure_turns_every_addition_off_and_matches_the_launchers_overrides() {
        for (arm, ns) in [(Side::Left, "/left_arm"), (Side::Right, "/right_arm")] {
            let shipped = ImpedanceParams::shipped(arm);
            assert!(shipped.gravity_feedforward && shipped.acceleration_of_error);
            assert!(!shipped.is_paper_structure());
            let paper = shipped.clone().paper_structure();
            assert!(!paper.gravity_feedforward, "{arm:?}: gravity feedforward");
            assert!(!paper.acceleration_of_error, "{arm:?}: eq. (2) as printed");
            assert_eq!(paper.null_space_gain_per_s, 0.0, "{arm:?}: null space");
            assert!(paper.is_paper_structure());
            // The paper's impedance, F* and Q are untouched.
            let ImpedanceParams {
                mass,
                damping,
                stiffness,
                impedance_axis,
                force_ref,
                joint_weights,
                ..
            } = &paper;
            assert_eq!(
                (
                    mass,
                    damping,
                    stiffness,
                    impedance_axis,
                    force_ref,
                    joint_weights
                ),
                (
                    &shipped.mass,
                    &shipped.damping,
                    &shipped.stiffness,
                    &shipped.impedance_axis,
                    &shipped.force_ref,
                    &shipped.joint_weights
                )
            );
            // The node given the launcher's overrides runs the same parameters.
            assert_eq!(
                shipped_with(ns, PAPER_STRUCTURE_OVERRIDES),
                paper,
                "{arm:?}"
            );
        }
    }
}
