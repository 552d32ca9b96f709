//! Parameters of an impedance controller, from `params/impedance.yaml`.

use pneumarm_description::Side;
use pneumarm_param::{declare, Range};
use serde::Deserialize;

pub use pneumarm_param::CheckError;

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
    Yaml(#[from] serde_norway::Error),
    /// No section for the node.
    #[error("impedance parameters: no section `{0}` (nor `/**`)")]
    NoSection(String),
    /// A value out of its declared range, or inconsistent with others: the parameter's name
    /// and the values involved.
    #[error("impedance parameter {0}")]
    Invalid(#[from] CheckError),
}

declare! {
    /// The parameters of one arm's impedance controller, declared once: ranges,
    /// descriptions and read-only flags are those the node's `describe_parameters` gives and
    /// docs/PARAMETERS.md lists; the defaults are each arm's section of
    /// `params/impedance.yaml` (a test checks the two agree). Per-axis arrays in the order
    /// [x, y, z, rx, ry, rz] of the base frame; units SI (kg, N·s/m, N/m; kg·m², N·m·s/rad,
    /// N·m/rad for orientation).
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct ImpedanceParams {
        /// The arm the controller drives (its section of the parameter file).
        arm: (Side) = per_arm("left", "right"), "", Range::OneOf(&["left", "right"]),
            read_only;
        /// M_m of eq. (2), per axis (the paper's numbers times 1000: N/(mm/s²) read as
        /// 1000 kg).
        mass: [f64; 6] = [100.0, 750.0, 5000.0, 10.0, 10.0, 10.0], "kg, kg·m²",
            Range::positive(), online;
        /// D_m of eq. (2), per axis.
        damping: [f64; 6] = per_arm(
            [1500.0, 2130.0, 14200.0, 20.0, 20.0, 20.0],
            [900.0, 2130.0, 14200.0, 20.0, 20.0, 20.0]
        ), "N·s/m, N·m·s/rad", Range::at_least(0.0), online;
        /// K_m of eq. (2), per axis.
        stiffness: [f64; 6] = per_arm(
            [1000.0, 1500.0, 10000.0, 10.0, 10.0, 10.0],
            [200.0, 1500.0, 10000.0, 10.0, 10.0, 10.0]
        ), "N/m, N·m/rad", Range::at_least(0.0), online;
        /// Per axis: true an impedance axis, false the paper's '*' (pure position control,
        /// y_m = y_d).
        impedance_axis: [bool; 6] = per_arm(
            [false, true, true, false, false, false],
            [true, true, true, false, false, false]
        ), "", Range::Any, online;
        /// F*, the reference force per axis (unused on '*' axes).
        force_ref: [f64; 6] = per_arm(
            [0.0, -90.0, 0.0, 0.0, 0.0, 0.0],
            [0.0, 90.0, 0.0, 0.0, 0.0, 0.0]
        ), "N, N·m", Range::finite(), online;
        /// M_m·ë (e = y_m − y_d), so that with F = F* the model follows y_d exactly; false:
        /// eq. (2) as printed, M_m·ÿ_m.
        acceleration_of_error: bool = true, "", Range::Any, online;
        /// θ̇_m = J⁺(θ_m)·(ẏ_m + clik_gain·(y_m − fk(θ_m))): the correction that keeps θ_m on
        /// y_m. Below 1/control_period_s.
        clik_gain_per_s: f64 = 20.0, "1/s", Range::at_least(0.0), online;
        /// Q of J⁺ = Q⁻¹Jᵀ(J Q⁻¹Jᵀ + λ²I)⁻¹, per joint (the paper's).
        joint_weights: [f64; 7] = [2.0, 1.0, 1.0, 0.5, 0.5, 0.5, 0.5], "",
            Range::positive(), online;
        /// λ² rises from 0 as the smallest singular value of J·Q^-1/2 falls below this.
        pinv_singular_threshold: f64 = 0.05, "", Range::positive(), online;
        /// λ²'s largest value, at a singular value of 0.
        pinv_max_damping: f64 = 0.01, "", Range::positive(), online;
        /// θ_m is kept this far inside each joint limit.
        joint_limit_margin_rad: f64 = 0.05, "rad", Range::closed_open(0.0, 0.5), online;
        /// The push off the joint limits through the null space (I − J⁺J) (not in the
        /// paper; 0: none).
        null_space_gain_per_s: f64 = 1.0, "1/s", Range::at_least(0.0), online;
        /// Add g(θ_m) − g(θ_m at start) to the joint torque feedforward: the change of the
        /// arm's own gravity load since the joint loop took over (not in the paper).
        gravity_feedforward: bool = true, "", Range::Any, online;
        /// The model's discretisation step (the paper's 10 ms).
        control_period_s: f64 = 0.01, "s", Range::open_closed(0.0, 0.1), read_only;
    }
}

declare! {
    /// The `impedance_controller` node's own parameters (the node's, not the core's),
    /// declared as the core's are; their names are [`SHELL_KEYS`]. A missing one takes its
    /// declared default.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields, default)]
    pub struct NodeParams {
        /// Real time: an input stamped longer ago than this (on the node's clock) is stale,
        /// and the controller does not step.
        input_timeout_s: f64 = 0.1, "s", Range::open_closed(0.0, 60.0), read_only;
        /// While the pressure bridge's newest state (`/pressure_bridge/state`) does not say
        /// ACTIVE, start again from the measured arm each step (θ_m = θ, the model at the
        /// measured pose), so that θ_m does not run away from an arm whose valves do not
        /// follow. Not with `--no-clock`, whose plant waits for every set point. false: step
        /// whatever the bridge does.
        wait_for_bridge: bool = true, "", Range::Any, read_only;
        /// With `wait_for_bridge`: a bridge state stamped longer ago than this (on the node's
        /// clock) is too old to say the bridge follows.
        bridge_state_timeout_s: f64 = 0.25, "s", Range::open_closed(0.0, 10.0), read_only;
    }
}

impl Default for NodeParams {
    fn default() -> Self {
        Self::declared_defaults()
    }
}

/// The top-level keys of the node's own parameters ([`NodeParams`]), not the core's.
pub const SHELL_KEYS: &[&str] = &[
    "input_timeout_s",
    "wait_for_bridge",
    "bridge_state_timeout_s",
];

#[derive(Deserialize)]
struct Section {
    #[serde(rename = "ros__parameters")]
    params: ImpedanceParams,
}

impl ImpedanceParams {
    /// The section of node `fqn` (e.g. `/left_arm/impedance_controller`), or `/**`, of a ROS 2
    /// parameter file.
    pub fn from_yaml(yaml: &str, fqn: &str) -> Result<Self, ParamError> {
        let mut all: std::collections::BTreeMap<String, serde_norway::Value> =
            serde_norway::from_str(yaml)?;
        let section = all
            .remove(fqn)
            .or_else(|| all.remove("/**"))
            .ok_or_else(|| ParamError::NoSection(fqn.to_string()))?;
        let s: Section = serde_norway::from_value(section)?;
        Ok(s.params.validated()?)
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

    /// Checks every value against its declared range, then the rule across values: the
    /// closed-loop correction stable at the control period (clik_gain_per_s ·
    /// control_period_s below 1).
    pub fn validated(self) -> Result<Self, CheckError> {
        self.check_ranges()?;
        if self.clik_gain_per_s * self.control_period_s >= 1.0 {
            return Err(CheckError::Inconsistent {
                name: "clik_gain_per_s".to_string(),
                values: vec![self.clik_gain_per_s, self.control_period_s],
                rule: "clik_gain_per_s must be below 1/control_period_s",
            });
        }
        Ok(self)
    }
}

#[cfg(test)]
mod paper_structure_tests {
    use super::*;
    use pneumarm_node::{NodeIdentity, Parameters, RosArgs};
    use serde_norway::{Mapping, Value};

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
        ImpedanceParams::from_yaml(&serde_norway::to_string(&file).unwrap(), "/**").unwrap()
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
