//! Parameters of the SAC subsystems, from `params/sac.yaml`, checked when loaded.
//!
//! **Units.** The SAC works internally in the paper's units: angles in rad, the pressure
//! command (the SAC output u_SAC, the integral, H's output) in kgf/cm² (1 kgf/cm² =
//! 98 066.5 Pa). Only with that reading do the paper's gains make sense: K(0) = −8 on a 0.1 rad
//! error asks for 0.8 kgf/cm² ≈ 78 kPa, about 20 N·m on the shoulder's twin cylinder, a fair
//! share of its 100 N·m; in Pa the same gain would ask for 0.8 Pa (nothing), in kgf/cm² per
//! degree for 46 kgf/cm² (ten times the range). At the boundary the core speaks SI: angles in
//! rad, ΔPc out in Pa. Each key names its unit; the gains' units follow from u = K·z with
//! z = [e (rad), x_r (rad), u_r (rad/s)]:
//!
//! | key | unit |
//! |---|---|
//! | `initial_gain_kgf_per_cm2_per_rad` | kgf/cm² per rad (per rad/s on the u_r columns) |
//! | `gamma_p_kgf_per_cm2_per_rad3` | kgf/cm²/rad³ (·s² on the u_r entries) |
//! | `gamma_i_kgf_per_cm2_per_rad3_s` | kgf/cm²/(rad³·s) (·s² on the u_r entries) |
//! | `integrator_gain_kgf_per_cm2_per_rad_s` | kgf/cm² per rad·s of integrated error |
//! | `sigma_per_s` | 1/s |
//! | compensator `k`, `d_s` | kgf/cm² per kgf/cm², and s |
//!
//! **Channel order.** Every per-channel vector of a 2-DOF subsystem is in the SAC's channel
//! order, the paper's: channel 1 = −θ_r (roll, sign flipped), channel 2 = θ_b (bend); see
//! [`ChannelMap::paper`]. So `gamma_i` is diag over [e_1, e_2, x_r1, x_r2, u_r1, u_r2], and
//! the paper's tables are copied as printed.

use crate::model::{check_conditions, ConditionReport};
use nalgebra::{SMatrix, SVector};
pub use pneumarm_description::Side;
use pneumarm_param::{declare, join, Checked, Param, Range, TextValue};
use serde::Deserialize;

pub use pneumarm_param::CheckError;

/// The parameter file shipped with pneumarm, `params/sac.yaml`.
pub const DEFAULT_YAML: &str = include_str!("../../../params/sac.yaml");

/// The paper's structure as overrides of the `sac_controller` node's parameters
/// (`--ros-args -p NAME:=VALUE`, the value as YAML): every addition of ours to the paper's
/// SAC switched off. `pneumarm_launch --paper-structure` passes exactly these;
/// [`SacConfig::paper_structure`] does the same to loaded parameters (a test checks that
/// the two agree).
///
/// - `joint_torque_feedforward_gain` 0: no joint torque feedforward g·R̃⁻¹τ_ff
///   (DERIVATION.md 9.4; ships at 1).
/// - `friction_compensation.gain.s1`…`s4` 0: no Coulomb friction compensation (9.5; ships
///   at 0, forced here so that an edited file cannot turn it on).
/// - `sigma_leak_target` `zero`: the paper's σ-modification K̇_I = −e zᵀΓ_I − σK_I, not the
///   leak towards K(0) (9.2; ships so).
///
/// What stays: the paper's gains, σ, Γ, K(0), H(s) and the reference model as
/// `params/sac.yaml` has them (the paper's values); the realisation of the law in discrete
/// time (the exact σ step, u_r's first-order hold, H's filtered derivative), the ±ΔPc_max
/// limit with its anti-windup, and the bumpless preset of D(s)'s integral, none of which
/// adds a signal the paper's loop does not have.
pub const PAPER_STRUCTURE_OVERRIDES: &[(&str, &str)] = &[
    ("joint_torque_feedforward_gain", "0.0"),
    ("friction_compensation.gain.s1", "0.0"),
    ("friction_compensation.gain.s2", "0.0"),
    ("friction_compensation.gain.s3", "0.0"),
    ("friction_compensation.gain.s4", "0.0"),
    ("sigma_leak_target", "zero"),
    // H(s)'s lead: ours is matched to the pressure loops' measured lag (params/sac.yaml);
    // the paper's is 1 ms on the shoulder and 10 ms on the 2-DOF actuators.
    ("compensator.s1.d_s", "[0.001]"),
    ("compensator.s2.d_s", "[-0.01, 0.01, 0.01, 0.01]"),
    ("compensator.s3.d_s", "[-0.01, 0.01, 0.01, 0.01]"),
    ("compensator.s4.d_s", "[-0.01, 0.01, 0.01, 0.01]"),
];

/// The paper's D_H of H(s) (eq. 16, Section 5 c): d1 of the shoulder, s.
pub const PAPER_SHOULDER_LEAD_S: f64 = 0.001;
/// The paper's D_H of the 2-DOF actuators, row-major [d1, d2, d3, d4], s.
pub const PAPER_ACTUATOR_LEAD_S: [f64; 4] = [-0.01, 0.01, 0.01, 0.01];

/// Errors from reading or checking the parameters.
#[derive(Debug, thiserror::Error)]
pub enum ParamError {
    /// The YAML did not parse into the expected keys and types (the message names the key
    /// path and the line).
    #[error("sac parameters: {0}")]
    Yaml(#[from] serde_norway::Error),
    /// A key of the file unknown, missing or of the wrong type: the key's dotted path and
    /// serde's message.
    #[error("sac parameters: {0}")]
    Key(#[from] serde_path_to_error::Error<serde_norway::Error>),
    /// A value out of its declared range, of the wrong length, or inconsistent with others:
    /// the parameter's name and the values involved.
    #[error("sac parameter {0}")]
    Invalid(#[from] CheckError),
    /// A compensator H(s) under which the compensated nominal plant breaks a condition of SAC.
    #[error("sac parameter {0}")]
    Condition(Box<ConditionFailure>),
}

impl From<ConditionFailure> for ParamError {
    fn from(c: ConditionFailure) -> Self {
        ParamError::Condition(Box::new(c))
    }
}

impl ParamError {
    /// The dotted name of the parameter refused (without an element's index), if the error
    /// names one.
    pub fn parameter(&self) -> Option<String> {
        match self {
            ParamError::Yaml(_) => None,
            ParamError::Key(e) => Some(e.path().to_string()).filter(|p| p != "."),
            ParamError::Invalid(e) => Some(e.parameter().to_string()),
            ParamError::Condition(c) => Some(c.name.clone()),
        }
    }

    /// Why, without the name (see [`CheckError::element_reason`]).
    pub fn reason(&self) -> String {
        match self {
            ParamError::Yaml(e) => e.to_string(),
            ParamError::Key(e) => e.inner().to_string(),
            ParamError::Invalid(e) => e.element_reason(),
            ParamError::Condition(c) => c.reason(),
        }
    }
}

/// Which condition of SAC a compensated nominal plant breaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Condition {
    /// Condition 1: a transmission zero not in the open left half-plane.
    MinimumPhase,
    /// Condition 2: C·B of the compensated plant singular.
    RelativeDegreeOne,
    /// Condition 3: C·B of the compensated plant not positive definite.
    CbPositive,
    /// Condition 4(i): det [[A, B], [C, 0]] = 0.
    SystemMatrixRegular,
}

impl Condition {
    /// The condition and what to check, in words.
    pub fn text(self) -> &'static str {
        match self {
            Condition::RelativeDegreeOne => {
                "Condition 2 fails: C·B of the compensated plant is singular (check D_H)"
            }
            Condition::CbPositive => {
                "Condition 3 fails: C·B of the compensated plant is not positive definite \
                 (check the signs of D_H)"
            }
            Condition::MinimumPhase => {
                "Condition 1 fails: a zero of the compensated plant, a root of \
                 det(D_H s + K_H), is not in the open left half-plane"
            }
            Condition::SystemMatrixRegular => {
                "Condition 4(i) fails: det [[A, B], [C, 0]] = 0 (K_H singular)"
            }
        }
    }
}

/// A compensator refused by a condition of SAC, with the values involved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{name}: {}", self.reason())]
pub struct ConditionFailure {
    /// The compensator's block, e.g. `compensator.s3`.
    pub name: String,
    /// The condition broken.
    pub condition: Condition,
    /// K_H, row-major.
    pub k: Vec<f64>,
    /// D_H, row-major, s.
    pub d_s: Vec<f64>,
    /// Eigenvalues of the symmetric part of C·B of the compensated plant, ascending.
    pub cb_sym_eigenvalues: Vec<f64>,
    /// Transmission zeros of the compensated plant.
    pub zeros: Vec<nalgebra::Complex<f64>>,
}

impl ConditionFailure {
    /// Why, without the name.
    pub fn reason(&self) -> String {
        format!(
            "k {:?}, d_s {:?} (eigenvalues of sym(CB): {:?}, zeros: {:?}): {}",
            self.k,
            self.d_s,
            self.cb_sym_eigenvalues,
            self.zeros,
            self.condition.text()
        )
    }
}

/// How the reference model's input u_r is held over a control period.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Hold {
    /// Linear between the last and the current sample (triangle hold): exact for a θ_m that is
    /// linear over the period, so y_r = θ_m for ramps; uses no future sample.
    FirstOrder,
    /// Held at the last sample: the textbook step, y_r lags θ_m by about half a period times
    /// θ̇_m.
    ZeroOrder,
}

/// What the σ-modification pulls K_I towards.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LeakTarget {
    /// The paper's K̇_I = −e zᵀΓ_I − σ·K_I: without error the gains decay to zero, leaving only
    /// the integrator D(s) to hold the joint.
    Zero,
    /// K̇_I = −e zᵀΓ_I − σ·(K_I − K(0)): without error the gains return to K(0), so the loop
    /// keeps the stiffness it started with (the usual variant, e.g. Ioannou's σ-modification
    /// towards a prior estimate).
    InitialGain,
}

impl TextValue for Hold {
    fn from_text(text: &str) -> Option<Self> {
        match text {
            "first_order" => Some(Hold::FirstOrder),
            "zero_order" => Some(Hold::ZeroOrder),
            _ => None,
        }
    }
    fn text(&self) -> &'static str {
        match self {
            Hold::FirstOrder => "first_order",
            Hold::ZeroOrder => "zero_order",
        }
    }
}

impl TextValue for LeakTarget {
    fn from_text(text: &str) -> Option<Self> {
        match text {
            "zero" => Some(LeakTarget::Zero),
            "initial_gain" => Some(LeakTarget::InitialGain),
            _ => None,
        }
    }
    fn text(&self) -> &'static str {
        match self {
            LeakTarget::Zero => "zero",
            LeakTarget::InitialGain => "initial_gain",
        }
    }
}

/// The reference model of eq. (18), the same on every channel: ẋ_r = a_r·x_r + b_r·u_r,
/// y_r = x_r, with u_r = (−a_r·θ_m + θ̇_m)/b_r (= 2θ_m + θ̇_m for the paper's a_r = −2, b_r = 1)
/// so that θ_m itself solves the model and y_r = θ_m once the initial difference has decayed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceModel {
    /// a_r, 1/s, < 0.
    pub a_r_per_s: f64,
    /// b_r, dimensionless, > 0.
    pub b_r: f64,
    /// How u_r is held over a period.
    pub hold: Hold,
}

/// The gains that may change online without a jump in the output
/// ([`crate::SacSubsystem::set_adaptation`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Adaptation<const M: usize, const Z: usize> {
    /// σ of the σ-modification K̇_I = −e zᵀΓ_I − σ(K_I − K_leak), 1/s, ≥ 0.
    pub sigma_per_s: f64,
    /// K_leak: zero (the paper) or K(0).
    pub leak_target: LeakTarget,
    /// diag Γ_P, kgf/cm²/rad³, each ≥ 0 (theory: > 0).
    pub gamma_p: SVector<f64, Z>,
    /// diag Γ_I, kgf/cm²/(rad³·s), each ≥ 0 (theory: > 0).
    pub gamma_i: SVector<f64, Z>,
    /// i of D(s) = diag(i_1/s, …), kgf/cm² per rad·s, each ≥ 0.
    pub integrator_gain: SVector<f64, M>,
}

/// The PD compensator H(s) = D·s + K (eq. 16), in the SAC's channel coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Compensator<const M: usize> {
    /// K_H = `[[k1, k2], [k3, k4]]` (or `[k1]`), dimensionless.
    pub k: SMatrix<f64, M, M>,
    /// D_H = `[[d1, d2], [d3, d4]]` (or `[d1]`), s.
    pub d_s: SMatrix<f64, M, M>,
}

/// The nominal plant of a subsystem (eq. 14 without w), in our joint order ([θ_b, θ_r]); used
/// to check the SAC conditions, not by the control law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NominalPlant<const M: usize> {
    /// diag M̃ = m_ll(θ) + 2I_s (+I_s at the shoulder), kg·m², each > 0.
    pub inertia_kg_m2: SVector<f64, M>,
    /// diag V = c1 + c2 + c_b (resp. c_r), N·m·s/rad, each ≥ 0.
    pub viscous_nm_s_per_rad: SVector<f64, M>,
    /// A·r = 2·A1·r: sprocket torque per Pa of ΔPc of one twin cylinder, N·m/Pa, > 0.
    pub twin_cylinder_torque_per_pa_nm_per_pa: f64,
    /// Coulomb friction at each sprocket (the seals of its twin cylinder), N·m, ≥ 0.
    pub sprocket_coulomb_nm: f64,
    /// Coulomb friction at each output joint of a 2-DOF actuator (the differential's
    /// mesh), N·m, ≥ 0; 0 at the shoulder.
    pub output_coulomb_nm: f64,
}

/// Signed permutations between our coordinates and the SAC's channel coordinates:
/// y_p = `output`·θ (also θ_m, θ̇_m) and ΔPc = `input`·u_p, u_p = H(s)·(u_SAC + ∫i·(y_r − y)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelMap<const M: usize> {
    /// T_y: SAC channels from joint angles.
    pub output: SMatrix<f64, M, M>,
    /// T_u: ΔPc per twin cylinder from the compensated SAC command.
    pub input: SMatrix<f64, M, M>,
}

impl<const M: usize> ChannelMap<M> {
    /// No change of coordinates (the shoulder, j = 1).
    pub fn identity() -> Self {
        ChannelMap {
            output: SMatrix::identity(),
            input: SMatrix::identity(),
        }
    }

    /// Whether both maps are signed permutations (orthogonal, entries 0 or ±1).
    pub fn is_signed_permutation(&self) -> bool {
        let ok = |m: &SMatrix<f64, M, M>| {
            m.iter().all(|&v| v == 0.0 || v == 1.0 || v == -1.0)
                && (m.transpose() * m - SMatrix::<f64, M, M>::identity()).amax() == 0.0
        };
        ok(&self.output) && ok(&self.input)
    }
}

impl ChannelMap<2> {
    /// The paper's coordinates for a 2-DOF actuator: eq. (15) orders the state
    /// [θ_r, θ_b, …] and the input [ΔPc2, ΔPc1]; with the roll angle's sign flipped
    /// (y_p = [−θ_r, θ_b]) the paper's B = [[−b1, b1], [b2, b2]] (printed cut as
    /// [[−b1, 0], [b2, b2]]) and inequalities (17) follow from our eq. (14), and the paper's
    /// H(s) gives C·B_c = diag(0.02·A·r/m_r, 0.02·A·r/m_b)·98 066.5 > 0. See `DERIVATION.md`.
    pub fn paper() -> Self {
        ChannelMap {
            output: SMatrix::<f64, 2, 2>::new(0.0, -1.0, 1.0, 0.0),
            input: SMatrix::<f64, 2, 2>::new(0.0, 1.0, 1.0, 0.0),
        }
    }

    /// The other reading that gives the same plant B in the SAC's coordinates: y_p = [θ_r, θ_b]
    /// and u_p = [ΔPc1, ΔPc2] (our input order). It yields the same ΔPc as [`ChannelMap::paper`]
    /// (the differential's symmetry R̃·P = diag(1, −1)·R̃); a test checks it.
    pub fn paper_alternative() -> Self {
        ChannelMap {
            output: SMatrix::<f64, 2, 2>::new(0.0, 1.0, 1.0, 0.0),
            input: SMatrix::identity(),
        }
    }
}

/// Every parameter of one SAC subsystem: M channels, Z = 3M entries of z = [e, x_r, u_r].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SubsystemParams<const M: usize, const Z: usize> {
    /// The nominal control period, s (the paper's 10 ms).
    pub control_period_s: f64,
    /// |ΔPc| limit per twin cylinder, Pa.
    pub delta_p_max_pa: f64,
    /// τ_f of the filtered difference standing in for H's derivative, s, ≥ 0.
    pub derivative_filter_time_constant_s: f64,
    /// The reference model.
    pub reference: ReferenceModel,
    /// σ, Γ_P, Γ_I and the integrator gains.
    pub adaptation: Adaptation<M, Z>,
    /// K(0) = K_I(0), kgf/cm² per rad, in channel coordinates.
    pub initial_gain: SMatrix<f64, M, Z>,
    /// H(s).
    pub compensator: Compensator<M>,
    /// The nominal plant, for the condition check and the torque feedforward (R̃).
    pub nominal: NominalPlant<M>,
    /// Scale of the joint torque feedforward (0 = the paper's structure, 1 = the nominal
    /// R̃⁻¹ in full), dimensionless, in [0, 2].
    pub torque_feedforward_gain: f64,
    /// Scale of the Coulomb friction compensation (0 = none, 1 = the nominal plant's Coulomb
    /// friction in full), dimensionless, in [0, 2].
    pub friction_compensation_gain: f64,
    /// The compensation's sign is tanh(φ̇_m / this) of the target sprocket (and joint) rate,
    /// rad/s, > 0: smooth through zero, so a joint at rest gets none.
    pub friction_compensation_velocity_rad_per_s: f64,
    /// The compensation's direction is that of θ̇_m + λ·(θ_m − θ), the rate the joint must
    /// move at to follow its target and remove its error; λ in 1/s, in [0, 100] (0: the
    /// target rate alone).
    pub friction_compensation_error_rate_per_s: f64,
    /// Our coordinates ↔ the SAC's channels.
    pub map: ChannelMap<M>,
}

/// The declaration named `declared` (its declared name, `*` included) of the SAC's
/// parameters.
fn declaration(declared: &str) -> &'static Param {
    SacParams::tables()
        .into_iter()
        .flat_map(|t| t.iter())
        .find(|p| p.name == declared)
        .unwrap_or_else(|| panic!("{declared} is declared"))
}

/// Where a subsystem's keys live in the file, for error messages: the shared keys, the
/// subsystem's gains, its compensator and its nominal plant.
#[derive(Debug, Clone, Copy, Default)]
pub struct KeyPaths<'a> {
    /// Prefix of the shared keys (control period, limits, reference model).
    pub common: &'a str,
    /// Prefix of σ, Γ, i, K(0), e.g. `left.s2`.
    pub gains: &'a str,
    /// The compensator's block, e.g. `compensator.s2`.
    pub compensator: &'a str,
    /// The nominal plant's block, e.g. `nominal_plant.s2`.
    pub nominal: &'a str,
}

impl<const M: usize, const Z: usize> SubsystemParams<M, Z> {
    /// The same parameters with every addition of ours off, the paper's structure
    /// ([`PAPER_STRUCTURE_OVERRIDES`]): no torque feedforward, no friction compensation, the
    /// σ-leak towards zero, the paper's lead of H(s). Gains, K_H, the reference model and the
    /// limits stay.
    pub fn paper_structure(mut self) -> Self {
        self.torque_feedforward_gain = 0.0;
        self.friction_compensation_gain = 0.0;
        self.adaptation.leak_target = LeakTarget::Zero;
        self.compensator.d_s = Self::paper_lead();
        self
    }

    /// The paper's D_H for this subsystem's size (M = 1: the shoulder).
    pub fn paper_lead() -> SMatrix<f64, M, M> {
        if M == 1 {
            SMatrix::from_element(PAPER_SHOULDER_LEAD_S)
        } else {
            SMatrix::from_row_slice(&PAPER_ACTUATOR_LEAD_S)
        }
    }

    /// Whether every addition of ours is off (see [`SubsystemParams::paper_structure`]).
    pub fn is_paper_structure(&self) -> bool {
        self.torque_feedforward_gain == 0.0
            && self.friction_compensation_gain == 0.0
            && self.adaptation.leak_target == LeakTarget::Zero
            && self.compensator.d_s == Self::paper_lead()
    }

    /// Checks every range, the channel map, and Conditions 1, 2, 3 and 4(i) of SAC on the
    /// compensated nominal plant; error keys are relative (`compensator.k`, `sigma_per_s`, …).
    pub fn validate(&self) -> Result<(), ParamError> {
        self.validate_at(&KeyPaths {
            compensator: "compensator",
            nominal: "nominal_plant",
            ..KeyPaths::default()
        })
    }

    /// [`SubsystemParams::validate`] with the keys named as in a file.
    pub fn validate_at(&self, at: &KeyPaths) -> Result<(), ParamError> {
        let kc = |name: &str| join(at.common, name);
        let kg = |name: &str| join(at.gains, name);
        let kh = |name: &str| join(at.compensator, name);
        let kn = |name: &str| join(at.nominal, name);
        if !((M == 1 || M == 2) && Z == 3 * M) {
            return Err(CheckError::Inconsistent {
                name: kg("(dimensions)"),
                values: vec![M as f64, Z as f64],
                rule: "M must be 1 or 2, and z = [e, x_r, u_r] needs Z = 3 M",
            }
            .into());
        }
        // Each value against its declaration (the declared name, the name to give).
        let one = |declared: &str, name: String, v: f64| declaration(declared).check_f64(&name, v);
        let each = |declared: &str, name: String, v: &[f64]| v.check(&name, declaration(declared));
        let t = self.control_period_s;
        one("control_period_s", kc("control_period_s"), t)?;
        one("delta_p_max_pa", kc("delta_p_max_pa"), self.delta_p_max_pa)?;
        one(
            "joint_torque_feedforward_gain",
            kc("joint_torque_feedforward_gain"),
            self.torque_feedforward_gain,
        )?;
        let subsystem = at.nominal.rsplit('.').next().unwrap_or_default();
        one(
            "friction_compensation.gain.s1",
            kc(&format!("friction_compensation.gain.{subsystem}")),
            self.friction_compensation_gain,
        )?;
        one(
            "friction_compensation.velocity_rad_per_s",
            kc("friction_compensation.velocity_rad_per_s"),
            self.friction_compensation_velocity_rad_per_s,
        )?;
        one(
            "friction_compensation.error_rate_per_s",
            kc("friction_compensation.error_rate_per_s"),
            self.friction_compensation_error_rate_per_s,
        )?;
        one(
            "derivative_filter_time_constant_s",
            kc("derivative_filter_time_constant_s"),
            self.derivative_filter_time_constant_s,
        )?;
        let r = &self.reference;
        one(
            "reference_model.a_r_per_s",
            kc("reference_model.a_r_per_s"),
            r.a_r_per_s,
        )?;
        if r.a_r_per_s * t <= -10.0 {
            return Err(CheckError::Inconsistent {
                name: kc("reference_model.a_r_per_s"),
                values: vec![r.a_r_per_s, t],
                rule: "must be above -10/control_period_s",
            }
            .into());
        }
        one("reference_model.b_r", kc("reference_model.b_r"), r.b_r)?;
        let a = &self.adaptation;
        one("*.*.sigma_per_s", kg("sigma_per_s"), a.sigma_per_s)?;
        for (name, v) in [
            ("gamma_p_kgf_per_cm2_per_rad3", a.gamma_p.as_slice()),
            ("gamma_i_kgf_per_cm2_per_rad3_s", a.gamma_i.as_slice()),
            (
                "integrator_gain_kgf_per_cm2_per_rad_s",
                a.integrator_gain.as_slice(),
            ),
        ] {
            each(&format!("*.*.{name}"), kg(name), v)?;
        }
        // Matrices row-major, as the file has them.
        each(
            "*.*.initial_gain_kgf_per_cm2_per_rad",
            kg("initial_gain_kgf_per_cm2_per_rad"),
            self.initial_gain.transpose().as_slice(),
        )?;
        let h = &self.compensator;
        each("compensator.*.k", kh("k"), h.k.transpose().as_slice())?;
        each("compensator.*.d_s", kh("d_s"), h.d_s.transpose().as_slice())?;
        let n = &self.nominal;
        for (name, v) in [
            ("inertia_kg_m2", n.inertia_kg_m2.as_slice()),
            ("viscous_nm_s_per_rad", n.viscous_nm_s_per_rad.as_slice()),
        ] {
            each(&format!("nominal_plant.*.{name}"), kn(name), v)?;
        }
        for (name, v) in [
            (
                "twin_cylinder_torque_per_pa_nm_per_pa",
                n.twin_cylinder_torque_per_pa_nm_per_pa,
            ),
            ("sprocket_coulomb_nm", n.sprocket_coulomb_nm),
            ("output_coulomb_nm", n.output_coulomb_nm),
        ] {
            one(&format!("nominal_plant.*.{name}"), kn(name), v)?;
        }
        if !self.map.is_signed_permutation() {
            return Err(CheckError::Inconsistent {
                name: kg("(channel map)"),
                values: self
                    .map
                    .output
                    .iter()
                    .chain(self.map.input.iter())
                    .copied()
                    .collect(),
                rule: "must be signed permutations",
            }
            .into());
        }
        let report = self.conditions();
        for (ok, condition) in [
            (report.relative_degree_one, Condition::RelativeDegreeOne),
            (report.cb_positive, Condition::CbPositive),
            (report.minimum_phase, Condition::MinimumPhase),
            (report.system_matrix_regular, Condition::SystemMatrixRegular),
        ] {
            if !ok {
                return Err(ConditionFailure {
                    name: at.compensator.to_string(),
                    condition,
                    k: h.k.transpose().as_slice().to_vec(),
                    d_s: h.d_s.transpose().as_slice().to_vec(),
                    cb_sym_eigenvalues: report.cb_sym_eigenvalues.clone(),
                    zeros: report.zeros.clone(),
                }
                .into());
            }
        }
        Ok(())
    }

    /// The SAC conditions on the compensated nominal plant.
    pub fn conditions(&self) -> ConditionReport {
        check_conditions(self)
    }
}

/// The four subsystems of one arm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmParams {
    /// j = 1, shoulder rotation (one twin cylinder).
    pub s1: SubsystemParams<1, 3>,
    /// j = 2..4, the 2-DOF actuators (shoulder, elbow, wrist).
    pub s2_to_s4: [SubsystemParams<2, 6>; 3],
}

impl ArmParams {
    /// All four subsystems with every addition of ours off
    /// ([`SubsystemParams::paper_structure`]).
    pub fn paper_structure(self) -> Self {
        ArmParams {
            s1: self.s1.paper_structure(),
            s2_to_s4: self.s2_to_s4.map(SubsystemParams::paper_structure),
        }
    }

    /// Whether every subsystem has every addition of ours off.
    pub fn is_paper_structure(&self) -> bool {
        self.s1.is_paper_structure() && self.s2_to_s4.iter().all(|s| s.is_paper_structure())
    }
}

/// Both arms' parameters, as in `params/sac.yaml`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SacConfig {
    /// The left arm.
    pub left: ArmParams,
    /// The right arm.
    pub right: ArmParams,
}

// ---- The parameters, declared once; the file's shape ---------------------------------

declare! {
    /// Coulomb friction compensation's gain per subsystem (0..2; 0.4 on the light wrist,
    /// which swings at 0.8, DERIVATION.md 9.6).
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct FrictionGain in "friction_compensation.gain" {
        /// Subsystem 1's (0: none, 1: the nominal Coulomb friction in full).
        s1: f64 = 0.8, "", Range::closed(0.0, 2.0), online;
        /// Subsystem 2's.
        s2: f64 = 0.8, "", Range::closed(0.0, 2.0), online;
        /// Subsystem 3's.
        s3: f64 = 0.8, "", Range::closed(0.0, 2.0), online;
        /// Subsystem 4's (the light wrist).
        s4: f64 = 0.4, "", Range::closed(0.0, 2.0), online;
    }
}

declare! {
    /// Coulomb friction compensation (not in the paper): each twin cylinder gets
    /// gain·F_s/(A·r)·tanh(φ̇/velocity) of its sprocket's wanted rate φ̇, and each output
    /// joint of a 2-DOF actuator gain·F_o·tanh(θ̇/velocity) through R̃⁻¹, with F_s, F_o the
    /// nominal Coulomb friction (`nominal_plant`, the seals' catalogue friction), added with
    /// the torque feedforward, outside the adaptive law. The wanted rate is
    /// θ̇_m + error_rate·(θ_m − θ): the target's rate plus the rate that removes the joint's
    /// error, so that a joint held by its seals' static friction is pushed towards its target
    /// before the integral has wound up (the stick-slip of DERIVATION.md 9.8). Over 20 noise
    /// seeds each, with the plant's seals at Coulomb/breakaway 0.01/0.02, 0.02/0.03
    /// (shipped) and 0.03/0.045 MPa, none drops the ball (9.8).
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct FrictionCompensation in "friction_compensation" {
        /// The gain per subsystem.
        gain: FrictionGain, section;
        /// The compensation's sign is tanh(φ̇_m / this) of the wanted sprocket (and joint)
        /// rate: smooth through zero, so a joint at rest gets none. With error_rate_per_s 5:
        /// full compensation from an error of 6 mrad.
        velocity_rad_per_s: f64 = 0.03, "rad/s", Range::open_closed(0.0, 10.0), online;
        /// λ of the wanted rate θ̇_m + λ·(θ_m − θ) (0: the target's rate alone).
        error_rate_per_s: f64 = 5.0, "1/s", Range::closed(0.0, 100.0), online;
    }
}

declare! {
    /// The reference model, eq. (18), on every channel: ẋ_r = a_r·x_r + b_r·u_r, y_r = x_r,
    /// u_r = (−a_r·θ_m + θ̇_m)/b_r = 2θ_m + θ̇_m (the paper prints "−2.0θ + θ̇"; only
    /// 2θ_m + θ̇_m tracks θ_m with A_r = −2). Read-only: u_r would step.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct ReferenceModelParams in "reference_model" {
        /// a_r: negative (a stable model), above −10/control_period_s.
        a_r_per_s: f64 = -2.0, "1/s", Range::open(f64::NEG_INFINITY, 0.0), read_only;
        /// b_r.
        b_r: f64 = 1.0, "", Range::positive(), read_only;
        /// first_order: u_r linear over the period (exact for a ramp θ_m, y_r = θ_m);
        /// zero_order: held (y_r lags θ_m by about half a period times its rate).
        hold: (Hold) = "first_order", "", Range::OneOf(&["first_order", "zero_order"]),
            read_only;
    }
}

declare! {
    /// H(s) of eq. (16) of one subsystem: [[d1·s + k1, d2·s + k2], [d3·s + k3, d4·s + k4]]
    /// (s1: [d1·s + k1]), the same for both arms, in the SAC's channel order. K_H is the
    /// paper's. D_H (the lead) is ours: 60 ms, the pressure loops' measured small-signal lag
    /// (54 ms charging, 74-78 ms venting; nodes/plant/examples/pressure_loop.rs), where the
    /// paper has 1 ms on the shoulder and 10 ms elsewhere. With the joints' own damping c that
    /// small (seals only), each channel m·τ·s³ + (m + c·τ)·s² + (c + d·G|K|)·s + G|K| is
    /// stable only if d exceeds about τ − c/(G|K|) (DERIVATION.md 9.3): with the paper's
    /// 10 ms the wrist (s4) starts swinging at the load take-over and 4 of 10 noise seeds drop
    /// the ball on the physical plant; with 60 ms none of them do (DERIVATION.md 9.6).
    /// --paper-structure restores the paper's D_H. The loader rejects an H that fails
    /// Conditions 1, 2, 3 or 4(i).
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct CompensatorParams in "compensator.*" each [
        "compensator.s1", "compensator.s2", "compensator.s3", "compensator.s4"
    ] {
        /// K_H row-major, [k1] or [k1, k2, k3, k4].
        k: [f64] = each([1.0], [-1.0, 1.0, 1.0, 1.0], [-1.0, 1.0, 1.0, 1.0],
            [-1.0, 1.0, 1.0, 1.0]), "", Range::finite(), online;
        /// D_H row-major, [d1] or [d1, d2, d3, d4].
        d_s: [f64] = each([0.06], [-0.06, 0.06, 0.06, 0.06], [-0.06, 0.06, 0.06, 0.06],
            [-0.06, 0.06, 0.06, 0.06]), "s", Range::finite(), online;
    }
}

declare! {
    /// H(s) of each subsystem.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Compensators in "compensator" {
        /// Subsystem 1's.
        s1: CompensatorParams, section 0;
        /// Subsystem 2's.
        s2: CompensatorParams, section 1;
        /// Subsystem 3's.
        s3: CompensatorParams, section 2;
        /// Subsystem 4's.
        s4: CompensatorParams, section 3;
    }
}

declare! {
    /// The nominal plant of one subsystem (eq. 14 without w), our joint order [θ_b, θ_r],
    /// both arms alike (mirror images). Used to check the SAC conditions at load and, through
    /// the torque per Pa, by the torque feedforward; the adaptive law itself does not use it.
    /// Values from the shipped URDF and params/plant.yaml (a test recomputes them).
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct NominalParams in "nominal_plant.*" each [
        "nominal_plant.s1", "nominal_plant.s2", "nominal_plant.s3", "nominal_plant.s4"
    ] {
        /// M̃ = m_ll(θ_0) + 2·I_s (I_s once at the shoulder, one sprocket), m_ll the diagonal
        /// of the arm's M(θ) at the plant's initial pose, I_s = I_t + m_r·r². Off the initial
        /// pose the diagonal varies widely (m_11 from 0.02 to 4.6 kg·m²); Condition 3 holds
        /// for every positive M̃.
        inertia_kg_m2: [f64] = each([2.4468], [2.6067, 0.49964], [0.48969, 0.015258],
            [0.023356, 0.001716]), "kg·m²", Range::positive(), online;
        /// V = c1 + c2 + c_out (c_out = 0 at the shoulder), c = 2·c_seal·r² per sprocket.
        viscous_nm_s_per_rad: [f64] = each([0.32], [0.6915, 0.6915], [0.25, 0.25],
            [0.114, 0.114]), "N·m·s/rad", Range::at_least(0.0), online;
        /// A·r = 2·A1·r: sprocket torque per Pa of ΔPc (A1 = 2·A_cap − A_rod).
        twin_cylinder_torque_per_pa_nm_per_pa: f64 = each(2.8903e-4, 3.7890e-4, 7.4770e-5,
            2.3122e-5), "N·m/Pa", Range::positive(), online;
        /// The Coulomb friction at each sprocket, as identified on the arm (here
        /// params/plant.yaml's), for the compensation.
        // 3.142 N·m (written so that it is not taken for π).
        sprocket_coulomb_nm: f64 = each(3142.0e-3, 3.990, 0.804, 0.2513), "N·m",
            Range::closed(0.0, 1.0e3), online;
        /// The Coulomb friction at each output joint of a 2-DOF actuator (the differential's
        /// mesh; 0 at the shoulder).
        output_coulomb_nm: f64 = each(0.0, 0.5, 0.3, 0.1), "N·m", Range::closed(0.0, 1.0e3),
            online;
    }
}

declare! {
    /// The nominal plant of each subsystem.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct NominalPlants in "nominal_plant" {
        /// Subsystem 1's.
        s1: NominalParams, section 0;
        /// Subsystem 2's.
        s2: NominalParams, section 1;
        /// Subsystem 3's.
        s3: NominalParams, section 2;
        /// Subsystem 4's.
        s4: NominalParams, section 3;
    }
}

declare! {
    /// The paper's Section 5 b, per arm and subsystem (`left.s1` … `right.s4`), in the SAC's
    /// channel order: every two-entry vector of s2..s4 is [roll, bend], copied as printed
    /// (e.g. right arm s2: K(0) = diag(−6, −8) is −6 on roll, −8 on bend). Γ_P = 0.1·I
    /// everywhere. With z = [e (rad), x_r (rad), u_r (rad/s)] and u = K·z. Only the node's
    /// own arm's change online; the other arm's are read-only.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct GainParams in "*.*" each [
        "left.s1", "left.s2", "left.s3", "left.s4",
        "right.s1", "right.s2", "right.s3", "right.s4"
    ] {
        /// σ of the σ-modification dK_I/dt = −e·zᵀ·Γ_I − σ·K_I.
        sigma_per_s: f64 = each(0.01, 0.1, 0.2, 0.2, 0.01, 0.1, 0.2, 0.2), "1/s",
            Range::closed(0.0, 100.0), online;
        /// diag Γ_P over z (× s² on the u_r entries), 3 or 6 values.
        gamma_p_kgf_per_cm2_per_rad3: [f64] = each(
            [0.1, 0.1, 0.1], [0.1, 0.1, 0.1, 0.1, 0.1, 0.1], [0.1, 0.1, 0.1, 0.1, 0.1, 0.1],
            [0.1, 0.1, 0.1, 0.1, 0.1, 0.1],
            [0.1, 0.1, 0.1], [0.1, 0.1, 0.1, 0.1, 0.1, 0.1], [0.1, 0.1, 0.1, 0.1, 0.1, 0.1],
            [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]
        ), "kgf/cm²/rad³", Range::at_least(0.0), online;
        /// diag Γ_I over z (× s² on the u_r entries), 3 or 6 values.
        gamma_i_kgf_per_cm2_per_rad3_s: [f64] = each(
            [1500.0, 0.1, 0.1], [1500.0, 1500.0, 0.1, 0.1, 0.1, 0.1],
            [1500.0, 800.0, 0.1, 0.1, 0.1, 0.1], [1000.0, 800.0, 0.1, 0.1, 0.1, 0.1],
            [1500.0, 0.1, 0.1], [1000.0, 1000.0, 0.1, 0.1, 0.1, 0.1],
            [500.0, 300.0, 0.1, 0.1, 0.1, 0.1], [300.0, 300.0, 0.1, 0.1, 0.1, 0.1]
        ), "kgf/cm²/(rad³·s)", Range::at_least(0.0), online;
        /// i of D(s) = diag(i1/s, i2/s), 1 or 2 values.
        integrator_gain_kgf_per_cm2_per_rad_s: [f64] = each(
            [3.0], [5.0, 5.0], [4.0, 4.0], [2.0, 1.0],
            [3.0], [5.0, 5.0], [2.0, 2.0], [2.0, 2.0]
        ), "kgf/cm² per rad·s", Range::at_least(0.0), online;
        /// K(0) = K_I(0), M × 3M row-major (per rad/s on the u_r columns), 3 or 12 values.
        initial_gain_kgf_per_cm2_per_rad: [f64] = each(
            [-8.0, 0.0, 0.0],
            [-8.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -8.0, 0.0, 0.0, 0.0, 0.0],
            [-5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -7.0, 0.0, 0.0, 0.0, 0.0],
            [-3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -3.0, 0.0, 0.0, 0.0, 0.0],
            [-8.0, 0.0, 0.0],
            [-6.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -8.0, 0.0, 0.0, 0.0, 0.0],
            [-6.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -5.0, 0.0, 0.0, 0.0, 0.0],
            [-5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -5.0, 0.0, 0.0, 0.0, 0.0]
        ), "kgf/cm² per rad", Range::finite(), online;
    }
}

declare! {
    /// The left arm's gains.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct LeftGains in "left" {
        /// Subsystem 1's.
        s1: GainParams, section 0;
        /// Subsystem 2's.
        s2: GainParams, section 1;
        /// Subsystem 3's.
        s3: GainParams, section 2;
        /// Subsystem 4's.
        s4: GainParams, section 3;
    }
}

declare! {
    /// The right arm's gains.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct RightGains in "right" {
        /// Subsystem 1's.
        s1: GainParams, section 4;
        /// Subsystem 2's.
        s2: GainParams, section 5;
        /// Subsystem 3's.
        s3: GainParams, section 6;
        /// Subsystem 4's.
        s4: GainParams, section 7;
    }
}

declare! {
    /// Every parameter of the SAC core, declared once: ranges, descriptions and read-only
    /// flags are those the node's `describe_parameters` gives and docs/PARAMETERS.md lists;
    /// the defaults are those of `params/sac.yaml` (a test checks the two agree). Angles in
    /// rad; the SAC's own signals (u_SAC = K·z, the integral of D(s), H's output) are
    /// pressure commands in kgf/cm² (1 kgf/cm² = 98 066.5 Pa), the paper's unit; the core
    /// outputs ΔPc per twin cylinder in Pa.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct SacParams {
        /// The paper's sampling time.
        control_period_s: f64 = 0.01, "s", Range::open_closed(0.0, 0.1), read_only;
        /// |ΔPc| per twin cylinder: P0 − atmosphere = 3.92e5 Pa (params/plant.yaml), so that
        /// P1 = P0 − ΔPc never goes below the atmosphere (the supply leaves the same margin
        /// above).
        delta_p_max_pa: f64 = 392000.0, "Pa", Range::open_closed(0.0, 1.0e6), online;
        /// H's derivative as a filtered backward difference s/(τ·s + 1). Half a period: the
        /// filter's pole (200 rad/s) sits above H's lead zero (1/0.01 s = 100 rad/s), so the
        /// lead acts up to the loop's crossover, while a one-sample jump of the command is
        /// spread over about two samples.
        derivative_filter_time_constant_s: f64 = 0.005, "s", Range::closed(0.0, 1.0), online;
        /// Joint torque feedforward (not in the paper): the impedance controller sends
        /// τ_ff = Jᵀ·(F* + load) with each impedance_state, the torque the arm must add to
        /// push with F* (the grip) and carry an expected load (the ball's weight, from the
        /// task); SAC adds gain·R̃⁻¹·τ_ff (the nominal plant) to its ΔPc, outside the
        /// adaptive law. Without it the grip and the ball's weight are carried by D(s)'s
        /// integral alone, which on this plant takes seconds to build and to unwind: at the
        /// release the arms, still holding the squeeze, drift 4-5 cm and drag the ball off
        /// its stand (DERIVATION.md 9.4). 0 = the paper's structure, 1 = the nominal R̃⁻¹ in
        /// full.
        joint_torque_feedforward_gain: f64 = 1.0, "", Range::closed(0.0, 2.0), online;
        /// Coulomb friction compensation.
        friction_compensation: FrictionCompensation, section;
        /// The reference model.
        reference_model: ReferenceModelParams, section;
        /// What the σ-modification pulls K_I towards. zero: the paper's
        /// dK_I/dt = −e·zᵀ·Γ_I − σ·K_I; initial_gain: … − σ·(K_I − K(0)).
        sigma_leak_target: (LeakTarget) = "zero", "", Range::OneOf(&["zero", "initial_gain"]),
            online;
        /// H(s).
        compensator: Compensators, section;
        /// The nominal plant.
        nominal_plant: NominalPlants, section;
        /// The left arm's gains.
        left: LeftGains, section;
        /// The right arm's gains.
        right: RightGains, section;
    }
}

declare! {
    /// The `sac_controller` node's own parameters (the node's, not the core's), declared as
    /// the core's are. A missing one takes its declared default; `arm` has none and is given
    /// per process (e.g. `-p arm:=left`).
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields, default)]
    pub struct NodeParams {
        /// left or right (required): which joints, cylinders and gains.
        arm: String = "", "", Range::OneOf(&["left", "right"]), read_only;
        /// The subsystems this process runs, each of 1..4 once; it commands only their
        /// cylinders.
        subsystems: [i64] = [1, 2, 3, 4], "", Range::integers(1, 4), read_only;
        /// Real time: a joint state stamped older than this is stale and no step is made; an
        /// impedance state older than this is held (the joints kept at its θ_m, at rest).
        input_timeout_s: f64 = 0.05, "s", Range::open_closed(0.0, 10.0), online;
        /// Warn once when an input has not come this long (wall time) after the start.
        input_wait_warn_s: f64 = 3.0, "s", Range::positive(), online;
        /// Step only while the pressure bridge's newest state (`/pressure_bridge/state`) says
        /// ACTIVE; otherwise track its set points (command them; nothing integrated or
        /// adapted) and take over bumplessly when it follows again. Not with `--no-clock`,
        /// whose plant waits for every set point. false: step whatever the bridge does (a
        /// valve driver without that state).
        wait_for_bridge: bool = true, "", Range::Any, read_only;
        /// With `wait_for_bridge`: a bridge state stamped longer ago than this (on the node's
        /// clock) is too old to say the bridge follows.
        bridge_state_timeout_s: f64 = 0.25, "s", Range::open_closed(0.0, 10.0), online;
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

    /// The arm and the hosted subsystems (ascending, each of 1..=4 once), checked.
    pub fn checked(&self) -> Result<(Side, Vec<usize>), CheckError> {
        let arm = Side::from_name(&self.arm);
        self.check_ranges()?;
        let arm = arm.expect("a declared arm");
        let mut subsystems: Vec<usize> = Vec::new();
        for &j in &self.subsystems {
            if subsystems.contains(&(j as usize)) {
                return Err(CheckError::Inconsistent {
                    name: "subsystems".to_string(),
                    values: self.subsystems.iter().map(|&j| j as f64).collect(),
                    rule: "each subsystem once",
                });
            }
            subsystems.push(j as usize);
        }
        if subsystems.is_empty() {
            return Err(CheckError::WrongCount {
                name: "subsystems".to_string(),
                count: 0,
                min: 1,
                max: 4,
            });
        }
        subsystems.sort_unstable();
        Ok((arm, subsystems))
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    #[serde(rename = "/**")]
    all: RawNode,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNode {
    #[serde(rename = "ros__parameters")]
    params: serde_norway::Mapping,
}

fn vector<const N: usize>(name: String, v: &[f64]) -> Result<SVector<f64, N>, CheckError> {
    if v.len() != N {
        return Err(CheckError::WrongCount {
            name,
            count: v.len(),
            min: N,
            max: N,
        });
    }
    Ok(SVector::from_column_slice(v))
}

fn matrix_row_major<const R: usize, const C: usize>(
    name: String,
    v: &[f64],
) -> Result<SMatrix<f64, R, C>, CheckError> {
    if v.len() != R * C {
        return Err(CheckError::WrongCount {
            name,
            count: v.len(),
            min: R * C,
            max: R * C,
        });
    }
    Ok(SMatrix::from_row_slice(v))
}

/// Subsystem `j` (1..=4) of `arm` from the declared parameters.
fn subsystem<const M: usize, const Z: usize>(
    p: &SacParams,
    arm: Side,
    j: usize,
    map: ChannelMap<M>,
) -> Result<SubsystemParams<M, Z>, ParamError> {
    fn pick<T: Copy>(j: usize, all: [T; 4]) -> T {
        all[j - 1]
    }
    let c: &CompensatorParams = pick(
        j,
        [
            &p.compensator.s1,
            &p.compensator.s2,
            &p.compensator.s3,
            &p.compensator.s4,
        ],
    );
    let n: &NominalParams = pick(
        j,
        [
            &p.nominal_plant.s1,
            &p.nominal_plant.s2,
            &p.nominal_plant.s3,
            &p.nominal_plant.s4,
        ],
    );
    let g: &GainParams = match arm {
        Side::Left => pick(j, [&p.left.s1, &p.left.s2, &p.left.s3, &p.left.s4]),
        Side::Right => pick(j, [&p.right.s1, &p.right.s2, &p.right.s3, &p.right.s4]),
    };
    let fg = &p.friction_compensation.gain;
    let (cp, np, gp) = (
        format!("compensator.s{j}"),
        format!("nominal_plant.s{j}"),
        format!("{}.s{j}", arm.name()),
    );
    let r = &p.reference_model;
    let s = SubsystemParams {
        control_period_s: p.control_period_s,
        delta_p_max_pa: p.delta_p_max_pa,
        derivative_filter_time_constant_s: p.derivative_filter_time_constant_s,
        torque_feedforward_gain: p.joint_torque_feedforward_gain,
        friction_compensation_gain: pick(j, [fg.s1, fg.s2, fg.s3, fg.s4]),
        friction_compensation_velocity_rad_per_s: p.friction_compensation.velocity_rad_per_s,
        friction_compensation_error_rate_per_s: p.friction_compensation.error_rate_per_s,
        reference: ReferenceModel {
            a_r_per_s: r.a_r_per_s,
            b_r: r.b_r,
            hold: r.hold,
        },
        adaptation: Adaptation {
            sigma_per_s: g.sigma_per_s,
            leak_target: p.sigma_leak_target,
            gamma_p: vector(
                join(&gp, "gamma_p_kgf_per_cm2_per_rad3"),
                &g.gamma_p_kgf_per_cm2_per_rad3,
            )?,
            gamma_i: vector(
                join(&gp, "gamma_i_kgf_per_cm2_per_rad3_s"),
                &g.gamma_i_kgf_per_cm2_per_rad3_s,
            )?,
            integrator_gain: vector(
                join(&gp, "integrator_gain_kgf_per_cm2_per_rad_s"),
                &g.integrator_gain_kgf_per_cm2_per_rad_s,
            )?,
        },
        initial_gain: matrix_row_major(
            join(&gp, "initial_gain_kgf_per_cm2_per_rad"),
            &g.initial_gain_kgf_per_cm2_per_rad,
        )?,
        compensator: Compensator {
            k: matrix_row_major(join(&cp, "k"), &c.k)?,
            d_s: matrix_row_major(join(&cp, "d_s"), &c.d_s)?,
        },
        nominal: NominalPlant {
            inertia_kg_m2: vector(join(&np, "inertia_kg_m2"), &n.inertia_kg_m2)?,
            viscous_nm_s_per_rad: vector(
                join(&np, "viscous_nm_s_per_rad"),
                &n.viscous_nm_s_per_rad,
            )?,
            twin_cylinder_torque_per_pa_nm_per_pa: n.twin_cylinder_torque_per_pa_nm_per_pa,
            sprocket_coulomb_nm: n.sprocket_coulomb_nm,
            output_coulomb_nm: n.output_coulomb_nm,
        },
        map,
    };
    s.validate_at(&KeyPaths {
        common: "",
        gains: &gp,
        compensator: &cp,
        nominal: &np,
    })?;
    Ok(s)
}

impl SacParams {
    /// The core's parameters of a whole ROS 2 parameter file (`/**: ros__parameters: …`);
    /// the node's own keys ([`NodeParams`]) are skipped. Unknown keys, missing keys and wrong
    /// types are errors that name the key; nothing is checked beyond that (see
    /// [`SacConfig::from_params`]).
    pub fn from_yaml(yaml: &str) -> Result<Self, ParamError> {
        let file: RawFile = serde_norway::from_str(yaml)?;
        let own = NodeParams::keys();
        let mut m = file.all.params;
        m.retain(|k, _| k.as_str().is_none_or(|k| !own.contains(&k)));
        Ok(serde_path_to_error::deserialize(
            serde_norway::Value::Mapping(m),
        )?)
    }
}

impl SacConfig {
    /// The parameters of a whole ROS 2 parameter file (`/**: ros__parameters: …`): unknown
    /// keys, missing keys and wrong types ([`SacParams::from_yaml`]), then
    /// [`SacConfig::from_params`]'s checks; every refusal names the key.
    pub fn from_yaml(yaml: &str) -> Result<Self, ParamError> {
        Self::from_params(&SacParams::from_yaml(yaml)?)
    }

    /// Both arms' parameters from the declared ones: every value against its declared
    /// range, then per subsystem the lengths of its vectors and matrices, the rules across
    /// values and Conditions 1, 2, 3 and 4(i) of SAC on the compensated nominal plant.
    pub fn from_params(p: &SacParams) -> Result<Self, ParamError> {
        p.check_ranges()?;
        let arm = |arm: Side| -> Result<ArmParams, ParamError> {
            Ok(ArmParams {
                s1: subsystem::<1, 3>(p, arm, 1, ChannelMap::identity())?,
                s2_to_s4: [
                    subsystem::<2, 6>(p, arm, 2, ChannelMap::paper())?,
                    subsystem::<2, 6>(p, arm, 3, ChannelMap::paper())?,
                    subsystem::<2, 6>(p, arm, 4, ChannelMap::paper())?,
                ],
            })
        };
        Ok(SacConfig {
            left: arm(Side::Left)?,
            right: arm(Side::Right)?,
        })
    }

    /// The shipped `params/sac.yaml`.
    pub fn shipped() -> Self {
        Self::from_yaml(DEFAULT_YAML).expect("params/sac.yaml is valid (a test checks it)")
    }

    /// One arm's parameters.
    pub fn arm(&self, arm: Side) -> &ArmParams {
        match arm {
            Side::Left => &self.left,
            Side::Right => &self.right,
        }
    }

    /// The same with the paper's lead of H(s) (D_H: 1 ms on the shoulder, 10 ms on the 2-DOF
    /// actuators) in place of ours; nothing else changes.
    pub fn with_paper_lead(mut self) -> Self {
        for arm in [&mut self.left, &mut self.right] {
            arm.s1.compensator.d_s = SubsystemParams::<1, 3>::paper_lead();
            for s in arm.s2_to_s4.iter_mut() {
                s.compensator.d_s = SubsystemParams::<2, 6>::paper_lead();
            }
        }
        self
    }

    /// The same with the Coulomb friction compensation off on every subsystem.
    pub fn without_friction_compensation(mut self) -> Self {
        for arm in [&mut self.left, &mut self.right] {
            arm.s1.friction_compensation_gain = 0.0;
            for s in arm.s2_to_s4.iter_mut() {
                s.friction_compensation_gain = 0.0;
            }
        }
        self
    }

    /// Both arms with every addition of ours off: the paper's structure, what
    /// [`PAPER_STRUCTURE_OVERRIDES`] gives the node. E.g. `SacConfig::shipped().paper_structure()`.
    pub fn paper_structure(self) -> Self {
        SacConfig {
            left: self.left.paper_structure(),
            right: self.right.paper_structure(),
        }
    }

    /// Whether both arms have every addition of ours off.
    pub fn is_paper_structure(&self) -> bool {
        self.left.is_paper_structure() && self.right.is_paper_structure()
    }
}

#[cfg(test)]
mod paper_structure_tests {
    use super::*;
    use pneumarm_node::{NodeIdentity, Parameters, RosArgs};
    use serde_norway::{Mapping, Value};

    /// The shipped file with `overrides` applied as the node applies `-p NAME:=VALUE`
    /// (built-in defaults, then each override), read back as the node reads it.
    fn shipped_with(overrides: &[(&str, &str)]) -> SacConfig {
        let mut args = vec!["--ros-args".to_string()];
        for (name, value) in overrides {
            args.push("-p".into());
            args.push(format!("{name}:={value}"));
        }
        let args = RosArgs::parse(args).unwrap();
        let node = NodeIdentity::new("sac_controller", "/left_arm").unwrap();
        let p = Parameters::load_with_defaults(&node, &args, "built-in", DEFAULT_YAML).unwrap();
        let mut section = Mapping::new();
        section.insert("ros__parameters".into(), Value::Mapping(p.values().clone()));
        let mut file = Mapping::new();
        file.insert("/**".into(), Value::Mapping(section));
        SacConfig::from_yaml(&serde_norway::to_string(&file).unwrap()).unwrap()
    }

    #[test]
    fn paper_structure_turns_every_addition_off_and_matches_the_launchers_overrides() {
        let shipped = SacConfig::shipped();
        let paper = shipped.paper_structure();
        for arm in [&paper.left, &paper.right] {
            let subsystems = [
                (
                    arm.s1.torque_feedforward_gain,
                    arm.s1.friction_compensation_gain,
                    arm.s1.adaptation.leak_target,
                ),
                (
                    arm.s2_to_s4[0].torque_feedforward_gain,
                    arm.s2_to_s4[0].friction_compensation_gain,
                    arm.s2_to_s4[0].adaptation.leak_target,
                ),
                (
                    arm.s2_to_s4[1].torque_feedforward_gain,
                    arm.s2_to_s4[1].friction_compensation_gain,
                    arm.s2_to_s4[1].adaptation.leak_target,
                ),
                (
                    arm.s2_to_s4[2].torque_feedforward_gain,
                    arm.s2_to_s4[2].friction_compensation_gain,
                    arm.s2_to_s4[2].adaptation.leak_target,
                ),
            ];
            for (j, s) in subsystems.iter().enumerate() {
                assert_eq!(*s, (0.0, 0.0, LeakTarget::Zero), "s{}", j + 1);
            }
            // H(s)'s lead is the paper's (Section 5 c).
            assert_eq!(arm.s1.compensator.d_s[0], PAPER_SHOULDER_LEAD_S);
            for s in &arm.s2_to_s4 {
                assert_eq!(
                    s.compensator.d_s,
                    SMatrix::<f64, 2, 2>::from_row_slice(&PAPER_ACTUATOR_LEAD_S)
                );
            }
        }
        assert!(paper.is_paper_structure());
        // The shipped file has the torque feedforward on: ours, not the paper's.
        assert!(!shipped.is_paper_structure());
        // Everything else is untouched: the paper's gains and K_H stay.
        let restore = |mut p: SubsystemParams<2, 6>, from: &SubsystemParams<2, 6>| {
            p.torque_feedforward_gain = from.torque_feedforward_gain;
            p.friction_compensation_gain = from.friction_compensation_gain;
            p.adaptation.leak_target = from.adaptation.leak_target;
            p.compensator.d_s = from.compensator.d_s;
            p
        };
        for (a, b) in paper.left.s2_to_s4.iter().zip(&shipped.left.s2_to_s4) {
            assert_eq!(restore(*a, b), *b);
        }
        // The node given the launcher's overrides runs the same parameters.
        assert_eq!(shipped_with(PAPER_STRUCTURE_OVERRIDES), paper);
        // And the overrides still bite on a file that had every addition on.
        let all_on = [
            ("joint_torque_feedforward_gain", "1.0"),
            ("friction_compensation.gain.s1", "0.8"),
            ("friction_compensation.gain.s2", "0.8"),
            ("friction_compensation.gain.s3", "0.8"),
            ("friction_compensation.gain.s4", "0.8"),
            ("sigma_leak_target", "initial_gain"),
        ];
        let on = shipped_with(&all_on);
        assert!(!on.left.s1.is_paper_structure() && on.left.s1.friction_compensation_gain > 0.0);
        assert_eq!(on.paper_structure(), paper);
        let both: Vec<(&str, &str)> = all_on
            .iter()
            .chain(PAPER_STRUCTURE_OVERRIDES)
            .copied()
            .collect();
        assert_eq!(shipped_with(&both), paper);
    }
}
