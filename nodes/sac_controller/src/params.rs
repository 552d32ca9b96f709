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
use serde::Deserialize;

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
    /// A value is out of range or of the wrong length.
    #[error("sac parameter `{key}` = {value}: {reason}")]
    Invalid {
        /// The key path, e.g. `left.s2.gamma_i_kgf_per_cm2_per_rad3_s`.
        key: String,
        /// The value, printed.
        value: String,
        /// Why it is refused.
        reason: String,
    },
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

fn invalid(key: &str, value: impl std::fmt::Debug, reason: impl Into<String>) -> ParamError {
    ParamError::Invalid {
        key: key.to_string(),
        value: format!("{value:?}"),
        reason: reason.into(),
    }
}

fn check(ok: bool, key: &str, value: impl std::fmt::Debug, reason: &str) -> Result<(), ParamError> {
    if ok {
        Ok(())
    } else {
        Err(invalid(key, value, reason))
    }
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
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
        check(
            (M == 1 || M == 2) && Z == 3 * M,
            &kg("(dimensions)"),
            (M, Z),
            "M must be 1 or 2, and z = [e, x_r, u_r] needs Z = 3 M",
        )?;
        let t = self.control_period_s;
        check(
            t.is_finite() && t > 0.0 && t <= 0.1,
            &kc("control_period_s"),
            t,
            "must be in (0, 0.1] s",
        )?;
        check(
            self.delta_p_max_pa.is_finite()
                && self.delta_p_max_pa > 0.0
                && self.delta_p_max_pa <= 1.0e6,
            &kc("delta_p_max_pa"),
            self.delta_p_max_pa,
            "must be in (0, 1e6] Pa",
        )?;
        let g = self.torque_feedforward_gain;
        check(
            g.is_finite() && (0.0..=2.0).contains(&g),
            &kc("joint_torque_feedforward_gain"),
            g,
            "must be in [0, 2] (0: none, 1: the nominal plant's R̃⁻¹)",
        )?;
        let g = self.friction_compensation_gain;
        check(
            g.is_finite() && (0.0..=2.0).contains(&g),
            &kc(&format!(
                "friction_compensation.gain.{}",
                at.nominal.rsplit('.').next().unwrap_or_default()
            )),
            g,
            "must be in [0, 2] (0: none, 1: the nominal Coulomb friction in full)",
        )?;
        let v = self.friction_compensation_velocity_rad_per_s;
        check(
            v.is_finite() && v > 0.0 && v <= 10.0,
            &kc("friction_compensation.velocity_rad_per_s"),
            v,
            "must be in (0, 10] rad/s",
        )?;
        let l = self.friction_compensation_error_rate_per_s;
        check(
            l.is_finite() && (0.0..=100.0).contains(&l),
            &kc("friction_compensation.error_rate_per_s"),
            l,
            "must be in [0, 100] 1/s",
        )?;
        let tf = self.derivative_filter_time_constant_s;
        check(
            tf.is_finite() && (0.0..=1.0).contains(&tf),
            &kc("derivative_filter_time_constant_s"),
            tf,
            "must be in [0, 1] s",
        )?;
        let r = &self.reference;
        check(
            r.a_r_per_s.is_finite() && r.a_r_per_s < 0.0 && r.a_r_per_s * t > -10.0,
            &kc("reference_model.a_r_per_s"),
            r.a_r_per_s,
            "must be negative (a stable model) and above -10/control_period_s",
        )?;
        check(
            r.b_r.is_finite() && r.b_r > 0.0,
            &kc("reference_model.b_r"),
            r.b_r,
            "must be positive",
        )?;
        let a = &self.adaptation;
        check(
            a.sigma_per_s.is_finite() && (0.0..=100.0).contains(&a.sigma_per_s),
            &kg("sigma_per_s"),
            a.sigma_per_s,
            "must be in [0, 100] 1/s",
        )?;
        let nonneg = |v: &[f64]| v.iter().all(|x| x.is_finite() && *x >= 0.0);
        check(
            nonneg(a.gamma_p.as_slice()),
            &kg("gamma_p_kgf_per_cm2_per_rad3"),
            a.gamma_p.as_slice(),
            "each must be finite and >= 0",
        )?;
        check(
            nonneg(a.gamma_i.as_slice()),
            &kg("gamma_i_kgf_per_cm2_per_rad3_s"),
            a.gamma_i.as_slice(),
            "each must be finite and >= 0",
        )?;
        check(
            nonneg(a.integrator_gain.as_slice()),
            &kg("integrator_gain_kgf_per_cm2_per_rad_s"),
            a.integrator_gain.as_slice(),
            "each must be finite and >= 0",
        )?;
        check(
            self.initial_gain.iter().all(|x| x.is_finite()),
            &kg("initial_gain_kgf_per_cm2_per_rad"),
            self.initial_gain.transpose().as_slice(),
            "must be finite",
        )?;
        let h = &self.compensator;
        check(
            h.k.iter().all(|x| x.is_finite()),
            &kh("k"),
            h.k.transpose().as_slice(),
            "must be finite",
        )?;
        check(
            h.d_s.iter().all(|x| x.is_finite()),
            &kh("d_s"),
            h.d_s.transpose().as_slice(),
            "must be finite",
        )?;
        let n = &self.nominal;
        check(
            n.inertia_kg_m2.iter().all(|x| x.is_finite() && *x > 0.0),
            &kn("inertia_kg_m2"),
            n.inertia_kg_m2.as_slice(),
            "each must be positive",
        )?;
        check(
            nonneg(n.viscous_nm_s_per_rad.as_slice()),
            &kn("viscous_nm_s_per_rad"),
            n.viscous_nm_s_per_rad.as_slice(),
            "each must be finite and >= 0",
        )?;
        check(
            n.twin_cylinder_torque_per_pa_nm_per_pa.is_finite()
                && n.twin_cylinder_torque_per_pa_nm_per_pa > 0.0,
            &kn("twin_cylinder_torque_per_pa_nm_per_pa"),
            n.twin_cylinder_torque_per_pa_nm_per_pa,
            "must be positive",
        )?;
        for (key, v) in [
            ("sprocket_coulomb_nm", n.sprocket_coulomb_nm),
            ("output_coulomb_nm", n.output_coulomb_nm),
        ] {
            check(
                v.is_finite() && (0.0..=1.0e3).contains(&v),
                &kn(key),
                v,
                "must be in [0, 1000] N·m",
            )?;
        }
        check(
            self.map.is_signed_permutation(),
            &kg("(channel map)"),
            (self.map.output.as_slice(), self.map.input.as_slice()),
            "must be signed permutations",
        )?;
        let report = self.conditions();
        let conds = [
            (
                report.relative_degree_one,
                "Condition 2 fails: C·B of the compensated plant is singular (check D_H)",
            ),
            (
                report.cb_positive,
                "Condition 3 fails: C·B of the compensated plant is not positive definite \
                 (check the signs of D_H)",
            ),
            (
                report.minimum_phase,
                "Condition 1 fails: a zero of the compensated plant, a root of \
                 det(D_H s + K_H), is not in the open left half-plane",
            ),
            (
                report.system_matrix_regular,
                "Condition 4(i) fails: det [[A, B], [C, 0]] = 0 (K_H singular)",
            ),
        ];
        for (ok, reason) in conds {
            if !ok {
                return Err(invalid(
                    at.compensator,
                    format!(
                        "k {:?}, d_s {:?} (eigenvalues of sym(CB): {:?}, zeros: {:?})",
                        h.k.transpose().as_slice(),
                        h.d_s.transpose().as_slice(),
                        report.cb_sym_eigenvalues,
                        report.zeros
                    ),
                    reason,
                ));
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

// ---- The file's shape -------------------------------------------------------------------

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
    params: RawParams,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawParams {
    // The node's own keys (nodes/sac_controller/src/bin): read there, allowed here so that
    // params/sac.yaml lists every parameter of the node.
    #[serde(default)]
    #[allow(dead_code)]
    subsystems: Option<Vec<i64>>,
    #[serde(default)]
    #[allow(dead_code)]
    input_timeout_s: Option<f64>,
    #[serde(default)]
    #[allow(dead_code)]
    input_wait_warn_s: Option<f64>,
    control_period_s: f64,
    delta_p_max_pa: f64,
    derivative_filter_time_constant_s: f64,
    joint_torque_feedforward_gain: f64,
    friction_compensation: RawFriction,
    reference_model: RawReference,
    sigma_leak_target: LeakTarget,
    compensator: PerSubsystem<RawCompensator>,
    nominal_plant: PerSubsystem<RawNominal>,
    left: PerSubsystem<RawGains>,
    right: PerSubsystem<RawGains>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawReference {
    a_r_per_s: f64,
    b_r: f64,
    hold: Hold,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PerSubsystem<T> {
    s1: T,
    s2: T,
    s3: T,
    s4: T,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCompensator {
    k: Vec<f64>,
    d_s: Vec<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNominal {
    inertia_kg_m2: Vec<f64>,
    viscous_nm_s_per_rad: Vec<f64>,
    twin_cylinder_torque_per_pa_nm_per_pa: f64,
    sprocket_coulomb_nm: f64,
    output_coulomb_nm: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFriction {
    gain: PerSubsystem<f64>,
    velocity_rad_per_s: f64,
    #[serde(default)]
    error_rate_per_s: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGains {
    sigma_per_s: f64,
    gamma_p_kgf_per_cm2_per_rad3: Vec<f64>,
    gamma_i_kgf_per_cm2_per_rad3_s: Vec<f64>,
    integrator_gain_kgf_per_cm2_per_rad_s: Vec<f64>,
    initial_gain_kgf_per_cm2_per_rad: Vec<f64>,
}

fn vector<const N: usize>(key: &str, v: &[f64]) -> Result<SVector<f64, N>, ParamError> {
    if v.len() != N {
        return Err(invalid(
            key,
            v,
            format!("expected {N} values, got {}", v.len()),
        ));
    }
    Ok(SVector::from_column_slice(v))
}

fn matrix_row_major<const R: usize, const C: usize>(
    key: &str,
    v: &[f64],
) -> Result<SMatrix<f64, R, C>, ParamError> {
    if v.len() != R * C {
        return Err(invalid(
            key,
            v,
            format!(
                "expected {} values ({R}x{C}, row-major), got {}",
                R * C,
                v.len()
            ),
        ));
    }
    Ok(SMatrix::from_row_slice(v))
}

struct Common {
    leak_target: LeakTarget,
    control_period_s: f64,
    delta_p_max_pa: f64,
    derivative_filter_time_constant_s: f64,
    torque_feedforward_gain: f64,
    friction_velocity_rad_per_s: f64,
    friction_error_rate_per_s: f64,
    reference: ReferenceModel,
}

fn subsystem<const M: usize, const Z: usize>(
    common: &Common,
    friction_gain: f64,
    comp: (&str, &RawCompensator),
    nominal: (&str, &RawNominal),
    gains: (&str, &RawGains),
    map: ChannelMap<M>,
) -> Result<SubsystemParams<M, Z>, ParamError> {
    let (cp, c) = comp;
    let (np, n) = nominal;
    let (gp, g) = gains;
    let p = SubsystemParams {
        control_period_s: common.control_period_s,
        delta_p_max_pa: common.delta_p_max_pa,
        derivative_filter_time_constant_s: common.derivative_filter_time_constant_s,
        torque_feedforward_gain: common.torque_feedforward_gain,
        friction_compensation_gain: friction_gain,
        friction_compensation_velocity_rad_per_s: common.friction_velocity_rad_per_s,
        friction_compensation_error_rate_per_s: common.friction_error_rate_per_s,
        reference: common.reference,
        adaptation: Adaptation {
            sigma_per_s: g.sigma_per_s,
            leak_target: common.leak_target,
            gamma_p: vector(
                &join(gp, "gamma_p_kgf_per_cm2_per_rad3"),
                &g.gamma_p_kgf_per_cm2_per_rad3,
            )?,
            gamma_i: vector(
                &join(gp, "gamma_i_kgf_per_cm2_per_rad3_s"),
                &g.gamma_i_kgf_per_cm2_per_rad3_s,
            )?,
            integrator_gain: vector(
                &join(gp, "integrator_gain_kgf_per_cm2_per_rad_s"),
                &g.integrator_gain_kgf_per_cm2_per_rad_s,
            )?,
        },
        initial_gain: matrix_row_major(
            &join(gp, "initial_gain_kgf_per_cm2_per_rad"),
            &g.initial_gain_kgf_per_cm2_per_rad,
        )?,
        compensator: Compensator {
            k: matrix_row_major(&join(cp, "k"), &c.k)?,
            d_s: matrix_row_major(&join(cp, "d_s"), &c.d_s)?,
        },
        nominal: NominalPlant {
            inertia_kg_m2: vector(&join(np, "inertia_kg_m2"), &n.inertia_kg_m2)?,
            viscous_nm_s_per_rad: vector(
                &join(np, "viscous_nm_s_per_rad"),
                &n.viscous_nm_s_per_rad,
            )?,
            twin_cylinder_torque_per_pa_nm_per_pa: n.twin_cylinder_torque_per_pa_nm_per_pa,
            sprocket_coulomb_nm: n.sprocket_coulomb_nm,
            output_coulomb_nm: n.output_coulomb_nm,
        },
        map,
    };
    p.validate_at(&KeyPaths {
        common: "",
        gains: gp,
        compensator: cp,
        nominal: np,
    })?;
    Ok(p)
}

impl SacConfig {
    /// The parameters of a whole ROS 2 parameter file (`/**: ros__parameters: …`). Unknown
    /// keys, missing keys, wrong types, wrong lengths and out-of-range values are errors that
    /// name the key.
    pub fn from_yaml(yaml: &str) -> Result<Self, ParamError> {
        let file: RawFile = serde_norway::from_str(yaml)?;
        let p = file.all.params;
        let common = Common {
            leak_target: p.sigma_leak_target,
            control_period_s: p.control_period_s,
            delta_p_max_pa: p.delta_p_max_pa,
            derivative_filter_time_constant_s: p.derivative_filter_time_constant_s,
            torque_feedforward_gain: p.joint_torque_feedforward_gain,
            friction_velocity_rad_per_s: p.friction_compensation.velocity_rad_per_s,
            friction_error_rate_per_s: p.friction_compensation.error_rate_per_s,
            reference: ReferenceModel {
                a_r_per_s: p.reference_model.a_r_per_s,
                b_r: p.reference_model.b_r,
                hold: p.reference_model.hold,
            },
        };
        let arm = |arm: Side, g: &PerSubsystem<RawGains>| -> Result<ArmParams, ParamError> {
            let a = arm.name();
            let fg = &p.friction_compensation.gain;
            let s1 = subsystem::<1, 3>(
                &common,
                fg.s1,
                ("compensator.s1", &p.compensator.s1),
                ("nominal_plant.s1", &p.nominal_plant.s1),
                (&format!("{a}.s1"), &g.s1),
                ChannelMap::identity(),
            )?;
            let pick = |j: usize| -> Result<SubsystemParams<2, 6>, ParamError> {
                let (c, n, gg, f) = match j {
                    2 => (&p.compensator.s2, &p.nominal_plant.s2, &g.s2, fg.s2),
                    3 => (&p.compensator.s3, &p.nominal_plant.s3, &g.s3, fg.s3),
                    _ => (&p.compensator.s4, &p.nominal_plant.s4, &g.s4, fg.s4),
                };
                subsystem::<2, 6>(
                    &common,
                    f,
                    (&format!("compensator.s{j}"), c),
                    (&format!("nominal_plant.s{j}"), n),
                    (&format!("{a}.s{j}"), gg),
                    ChannelMap::paper(),
                )
            };
            Ok(ArmParams {
                s1,
                s2_to_s4: [pick(2)?, pick(3)?, pick(4)?],
            })
        };
        Ok(SacConfig {
            left: arm(Side::Left, &p.left)?,
            right: arm(Side::Right, &p.right)?,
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
