//! Simple adaptive control (SAC) of the pneumarm joint subsystems, a pure core: no DDS, no
//! clock, no I/O. One [`SacSubsystem`] per subsystem j of an arm (j = 1: the shoulder rotation,
//! one twin cylinder, SISO; j = 2..4: a 2-DOF actuator, two twin cylinders, 2×2), or all four
//! together in an [`ArmSac`]. Each control period it takes the measured angles θ and the
//! targets θ_m, θ̇_m from the impedance loop and returns the pressure command ΔPc of each twin
//! cylinder (Pa; the pressure bridge sets P1 = P0 − ΔPc, P2 = P0 + ΔPc, eq. 13).
//!
//! The law, per control period h (the paper's eqs. 16, 18, 19 and D(s); `DERIVATION.md` has the
//! derivation and the reasons):
//!
//! ```text
//! channels    y = T_y θ, y_m = T_y θ_m          (T_y: ChannelMap, the paper's coordinates)
//! model (18)  ẋ_r = a_r x_r + b_r u_r,  y_r = x_r,  u_r = (−a_r y_m + ẏ_m)/b_r  (= 2θ_m + θ̇_m)
//!             exact step over h, u_r held first-order (default) or zero-order
//! error       e = y − y_r,   z = [e, x_r, u_r]
//! gains (19)  K_P = −e zᵀ Γ_P
//!             K̇_I = −e zᵀ Γ_I − σ (K_I − K_leak)   (K_leak = 0, the paper's, or K(0))
//!             stepped exactly in σ with e zᵀ held over the period:
//!             K_I ← K_leak + e^{−σh} (K_I − K_leak) − h φ₁(−σh) e zᵀ Γ_I   (φ₁(x) = (eˣ − 1)/x)
//!             u_SAC = (K_P + K_I) z                         (kgf/cm²)
//! D(s)        w ← w + h · i ∘ (y_r − y)                     (anti-windup below)
//! H(s) (16)   s = u_SAC + w,  u_p = K_H s + D_H ṡ,  ṡ: filtered difference, time constant τ_f
//! output      ΔPc = 98 066.5 · T_u u_p   (Pa), clamped to ±ΔPc_max per twin cylinder
//! ```
//!
//! Anti-windup: the integration step is dropped when the output is saturated and the step
//! would deepen the saturation (conditional integration), and the integral is scaled back so
//! that alone it never asks for more than ΔPc_max on any cylinder (‖98 066.5·T_u K_H w‖∞ ≤
//! ΔPc_max). Gains, integral and filter states are updated only from finite values: a NaN or
//! infinite input, or a bad dt, holds the last output and is counted ([`Counters`]).
//!
//! ```
//! use pneumarm_sac::{SacConfig, SacInput, SacSubsystem, Side};
//! use nalgebra::Vector2;
//! let cfg = SacConfig::shipped();
//! let mut elbow = SacSubsystem::new(cfg.arm(Side::Left).s2_to_s4[1]).unwrap();
//! let input = SacInput {
//!     theta: Vector2::new(0.10, 0.0),
//!     theta_dot: Vector2::zeros(),
//!     theta_m: Vector2::new(0.10, 0.0),
//!     theta_m_dot: Vector2::zeros(),
//!     torque_feedforward: Vector2::zeros(),
//! };
//! let out = elbow.step(&input, 0.01);
//! assert!(out.delta_p_pa.iter().all(|p| p.abs() <= 392_000.0));
//! ```
#![warn(missing_docs)]

mod discrete;
pub mod model;
pub mod params;

use discrete::{derivative_filter, leak_step, HoldStep};
use nalgebra::{SMatrix, SVector};
pub use params::{
    Adaptation, ArmParams, ChannelMap, CheckError, Compensator, Hold, LeakTarget, NominalPlant,
    ParamError, ReferenceModel, SacConfig, SacParams, Side, SubsystemParams,
};

/// 1 kgf/cm² in Pa (standard gravity, 9.80665 N per kgf).
pub const KGF_PER_CM2_PA: f64 = 98_066.5;

/// A gap (time since the last accepted step) longer than this many control periods restarts
/// the reference model from the measured output instead of integrating across the gap.
pub const MAX_GAP_PERIODS: f64 = 10.0;

/// What one subsystem's SAC reads each period, in our joint coordinates (θ, or [θ_b, θ_r]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SacInput<const M: usize> {
    /// Measured angles, rad.
    pub theta: SVector<f64, M>,
    /// Measured rates, rad/s. Checked (a non-finite rate holds the output) but not used by
    /// the law: eq. (19)'s z holds no plant rate, and H(s) differentiates its own input.
    pub theta_dot: SVector<f64, M>,
    /// Targets θ_m from the impedance loop, rad.
    pub theta_m: SVector<f64, M>,
    /// Target rates θ̇_m, rad/s.
    pub theta_m_dot: SVector<f64, M>,
    /// Joint torques the arm is expected to need beyond holding itself, N·m (τ, or
    /// [τ_b, τ_r]): Jᵀ of the wrench the hand is to exert, from the impedance controller. Fed
    /// forward through the nominal R̃⁻¹ (scaled by `torque_feedforward_gain`), outside the
    /// adaptive law; zero for the paper's structure.
    pub torque_feedforward: SVector<f64, M>,
}

impl<const M: usize> SacInput<M> {
    fn is_finite(&self) -> bool {
        self.theta
            .iter()
            .chain(self.theta_dot.iter())
            .chain(self.theta_m.iter())
            .chain(self.theta_m_dot.iter())
            .chain(self.torque_feedforward.iter())
            .all(|v| v.is_finite())
    }
}

/// What one subsystem's SAC returns each period. `delta_p_pa` is in our input order
/// (ΔPc, or [ΔPc1, ΔPc2]); every other vector is in the SAC's channel coordinates
/// ([`ChannelMap`]: [−θ_r, θ_b] for a 2-DOF actuator), the coordinates of the gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SacOutput<const M: usize, const Z: usize> {
    /// Pressure command per twin cylinder, Pa, within ±ΔPc_max.
    pub delta_p_pa: SVector<f64, M>,
    /// Reference-model output y_r, rad.
    pub y_r: SVector<f64, M>,
    /// e = y − y_r, rad.
    pub e: SVector<f64, M>,
    /// Reference-model state x_r, rad.
    pub x_r: SVector<f64, M>,
    /// Reference-model input u_r, rad/s.
    pub u_r: SVector<f64, M>,
    /// u_SAC = K z, kgf/cm².
    pub u_sac: SVector<f64, M>,
    /// The integral w of D(s), kgf/cm².
    pub u_integral: SVector<f64, M>,
    /// The torque feedforward's part of `delta_p_pa` (before the ±ΔPc_max clamp), Pa, our
    /// input order.
    pub feedforward_pa: SVector<f64, M>,
    /// K_P = −e zᵀ Γ_P, kgf/cm² per rad.
    pub gain_p: SMatrix<f64, M, Z>,
    /// K_I, kgf/cm² per rad.
    pub gain_i: SMatrix<f64, M, Z>,
    /// The output is the last one, held (bad input or dt this period).
    pub held: bool,
    /// At least one cylinder's command was clamped to ±ΔPc_max.
    pub saturated: bool,
}

impl<const M: usize, const Z: usize> SacOutput<M, Z> {
    fn zero() -> Self {
        SacOutput {
            delta_p_pa: SVector::zeros(),
            y_r: SVector::zeros(),
            e: SVector::zeros(),
            x_r: SVector::zeros(),
            u_r: SVector::zeros(),
            u_sac: SVector::zeros(),
            u_integral: SVector::zeros(),
            feedforward_pa: SVector::zeros(),
            gain_p: SMatrix::zeros(),
            gain_i: SMatrix::zeros(),
            held: false,
            saturated: false,
        }
    }

    /// K = K_P + K_I.
    pub fn gain(&self) -> SMatrix<f64, M, Z> {
        self.gain_p + self.gain_i
    }
}

/// Counts of what the core refused or limited, since construction (kept by `reset`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counters {
    /// Steps with a NaN or infinite input: output held.
    pub non_finite_inputs: u64,
    /// Steps with a dt that is not finite and positive: output held.
    pub bad_dt: u64,
    /// Steps whose computed values were not finite (cannot happen with finite inputs and
    /// validated parameters; counted if it does): output held, state kept.
    pub non_finite_internal: u64,
    /// Restarts of the reference model after a gap longer than [`MAX_GAP_PERIODS`].
    pub restarts: u64,
    /// Steps with at least one command clamped to ±ΔPc_max.
    pub saturated_steps: u64,
    /// Steps whose integration was dropped by the anti-windup.
    pub integrator_frozen_steps: u64,
    /// Steps at which the integral was scaled back to the pressure range.
    pub integrator_clamped_steps: u64,
    /// Periods spent tracking the applied pressures ([`SacSubsystem::track`]): the valves
    /// did not follow this controller, nothing was integrated or adapted.
    pub tracking_periods: u64,
    /// Take-overs after tracking: the reference model restarted from the measurement, the
    /// output from the applied pressures.
    pub take_overs: u64,
}

/// Per-step coefficients for one step length h.
#[derive(Debug, Clone, Copy, PartialEq)]
struct StepCoeffs {
    h: f64,
    model: HoldStep,
    /// (λ, μ) of K_I ← λ K_I + μ F.
    leak: (f64, f64),
    /// (old-derivative weight, difference weight).
    deriv: (f64, f64),
}

impl StepCoeffs {
    fn new<const M: usize, const Z: usize>(p: &SubsystemParams<M, Z>, h: f64) -> Self {
        StepCoeffs {
            h,
            model: HoldStep::new(p.reference.a_r_per_s, h),
            leak: leak_step(p.adaptation.sigma_per_s, h),
            deriv: derivative_filter(p.derivative_filter_time_constant_s, h),
        }
    }
}

/// The SAC of one joint subsystem with M channels (M = 1 or 2) and Z = 3M entries in
/// z = [e, x_r, u_r]. See the crate documentation for the law.
#[derive(Debug, Clone, PartialEq)]
pub struct SacSubsystem<const M: usize, const Z: usize> {
    p: SubsystemParams<M, Z>,
    nominal_coeffs: StepCoeffs,
    /// 98 066.5 · T_u K_H: Pa per kgf/cm² of integral.
    integral_to_pa: SMatrix<f64, M, M>,
    /// g·R̃⁻¹ of the nominal plant: ΔPc (Pa) per N·m of joint torque feedforward.
    torque_to_pa: SMatrix<f64, M, M>,
    started: bool,
    /// A preset is waiting for the next start, which subtracts that step's feedforward from
    /// it so that the first output is still the preset value.
    preset_pending: bool,
    /// Tracking since the last step ([`SacSubsystem::track`]); the next step is a take-over.
    tracking: bool,
    x_r: SVector<f64, M>,
    u_r_prev: SVector<f64, M>,
    k_i: SMatrix<f64, M, Z>,
    w: SVector<f64, M>,
    s_prev: SVector<f64, M>,
    ds: SVector<f64, M>,
    last_e: SVector<f64, M>,
    last_z: SVector<f64, Z>,
    gap_s: f64,
    last: SacOutput<M, Z>,
    counters: Counters,
}

/// The shoulder subsystem (j = 1).
pub type SacSiso = SacSubsystem<1, 3>;
/// A 2-DOF actuator subsystem (j = 2..4).
pub type SacMimo = SacSubsystem<2, 6>;

/// g·R̃⁻¹: R̃ (eq. 14, our order) maps ΔPc to joint torque, τ = A·r·ΔPc (j = 1) or
/// [τ_b, τ_r] = A·r·[[1, 1], [−1, 1]]·[ΔPc1, ΔPc2], so its inverse turns a wanted torque into
/// pressure commands: ΔPc1 = (τ_b − τ_r)/(2 A·r), ΔPc2 = (τ_b + τ_r)/(2 A·r).
fn torque_to_pa<const M: usize, const Z: usize>(p: &SubsystemParams<M, Z>) -> SMatrix<f64, M, M> {
    let r = model::r_tilde::<M>(p.nominal.twin_cylinder_torque_per_pa_nm_per_pa);
    // Validated: A·r > 0, so R̃ is regular.
    r.try_inverse().unwrap_or_else(SMatrix::zeros) * p.torque_feedforward_gain
}

/// The Coulomb friction compensation, ΔPc per twin cylinder, Pa, for target joint rates θ̇_m
/// (our order): each sprocket gets g·F_s/(A·r)·tanh(φ̇_m/v) with φ̇_m = R̃ᵀθ̇_m/(A·r) its
/// target rate (θ̇ at the shoulder; θ̇_b ∓ θ̇_r for the two sprockets of a differential), and
/// each output joint of a 2-DOF actuator g·F_o·tanh(θ̇_m/v) through R̃⁻¹. Zero at rest.
fn friction_compensation_pa<const M: usize, const Z: usize>(
    p: &SubsystemParams<M, Z>,
    theta_m_dot: &SVector<f64, M>,
) -> SVector<f64, M> {
    let g = p.friction_compensation_gain;
    if g == 0.0 {
        return SVector::zeros();
    }
    let n = &p.nominal;
    let ar = n.twin_cylinder_torque_per_pa_nm_per_pa;
    let v = p.friction_compensation_velocity_rad_per_s;
    let r = model::r_tilde::<M>(ar);
    let sprocket_rate = r.transpose() * theta_m_dot / ar;
    let at_sprockets = sprocket_rate.map(|w| g * n.sprocket_coulomb_nm / ar * (w / v).tanh());
    let output_torque = theta_m_dot.map(|w| g * n.output_coulomb_nm * (w / v).tanh());
    let at_outputs = r.try_inverse().unwrap_or_else(SMatrix::zeros) * output_torque;
    at_sprockets + at_outputs
}

fn excess<const M: usize>(u: &SVector<f64, M>, max: f64) -> f64 {
    u.iter().map(|v| (v.abs() - max).max(0.0)).sum()
}

impl<const M: usize, const Z: usize> SacSubsystem<M, Z> {
    /// A controller at rest (K_I = K(0), no integral). The parameters are validated, including
    /// Conditions 1–3 and 4(i) of SAC on the compensated nominal plant.
    pub fn new(params: SubsystemParams<M, Z>) -> Result<Self, ParamError> {
        params.validate()?;
        let mut s = SacSubsystem {
            nominal_coeffs: StepCoeffs::new(&params, params.control_period_s),
            integral_to_pa: params.map.input * params.compensator.k * KGF_PER_CM2_PA,
            torque_to_pa: torque_to_pa(&params),
            p: params,
            started: false,
            preset_pending: false,
            tracking: false,
            x_r: SVector::zeros(),
            u_r_prev: SVector::zeros(),
            k_i: params.initial_gain,
            w: SVector::zeros(),
            s_prev: SVector::zeros(),
            ds: SVector::zeros(),
            last_e: SVector::zeros(),
            last_z: SVector::zeros(),
            gap_s: 0.0,
            last: SacOutput::zero(),
            counters: Counters::default(),
        };
        s.reset();
        Ok(s)
    }

    /// Back to the state of [`SacSubsystem::new`]: K_I = K(0), integral and filters cleared,
    /// the reference model restarted from the next measurement, output zero. Counters stay.
    pub fn reset(&mut self) {
        self.started = false;
        self.preset_pending = false;
        self.tracking = false;
        self.x_r = SVector::zeros();
        self.u_r_prev = SVector::zeros();
        self.k_i = self.p.initial_gain;
        self.w = SVector::zeros();
        self.s_prev = SVector::zeros();
        self.ds = SVector::zeros();
        self.last_e = SVector::zeros();
        self.last_z = SVector::zeros();
        self.gap_s = 0.0;
        self.last = SacOutput::zero();
    }

    /// Presets the integral so that the next start's first output is `delta_p_pa` (ΔPc per
    /// twin cylinder, Pa, our input order), e.g. the pressure differences measured when the
    /// controller takes over an arm that is holding itself: a bumpless transfer. At a start
    /// e = 0, and what u_SAC = K z gives (nothing with K(0), which has no x_r, u_r entries)
    /// is taken out of the integral with the feedforward. Limited
    /// to ±`delta_p_max_pa` like the integral itself; false (nothing changes) if the value is
    /// not finite or H's K_H is singular. The first step's torque feedforward is taken out of
    /// the integral at that step, so the first output is still `delta_p_pa`.
    pub fn preset_output(&mut self, delta_p_pa: &SVector<f64, M>) -> bool {
        if !delta_p_pa.iter().all(|v| v.is_finite()) {
            return false;
        }
        let Some(inv) = self.integral_to_pa.try_inverse() else {
            return false;
        };
        let max = self.p.delta_p_max_pa;
        let mut w = inv * delta_p_pa.map(|v| v.clamp(-max, max));
        let level = (self.integral_to_pa * w).amax();
        if level > max {
            w *= max / level;
        }
        if !w.iter().all(|v| v.is_finite()) {
            return false;
        }
        self.w = w;
        self.preset_pending = true;
        true
    }

    /// A period in which the valves do not follow this controller (the pressure bridge holds
    /// its set points before its first command, holds them for a lost link, vents or is
    /// stopped), `applied_pa` being the ΔPc they apply (per twin cylinder, Pa, our input
    /// order). Nothing is stepped: the adaptive gains K_I keep what they have learned; the
    /// integral is preset so that the output equals `applied_pa`, and the next
    /// [`step`](Self::step) restarts the reference model from the measurement (as at the
    /// first start). So the controller neither winds up while its commands go nowhere (its
    /// integral and K_I would otherwise grow on an error it cannot act on, and the arm
    /// would take a violent step when the valves follow again) nor jumps when they do: its
    /// first output after tracking is `applied_pa`. Returns that output (what to command
    /// meanwhile, so that the bridge takes over from its own set points), or None (nothing
    /// changes) if the value is not finite or K_H is singular.
    pub fn track(&mut self, applied_pa: &SVector<f64, M>) -> Option<SVector<f64, M>> {
        if !self.preset_output(applied_pa) {
            return None;
        }
        let max = self.p.delta_p_max_pa;
        let out = applied_pa.map(|v| v.clamp(-max, max));
        self.counters.tracking_periods += 1;
        self.tracking = true;
        self.started = false;
        self.gap_s = 0.0;
        self.last.delta_p_pa = out;
        Some(out)
    }

    /// The parameters in force.
    pub fn params(&self) -> &SubsystemParams<M, Z> {
        &self.p
    }

    /// What was refused or limited so far.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// The last output (held or not).
    pub fn last_output(&self) -> &SacOutput<M, Z> {
        &self.last
    }

    /// K = K_P + K_I at the last (e, z), with the Γ_P in force: the gain the last output was
    /// computed with (and, after [`SacSubsystem::set_adaptation`], still equal to it).
    pub fn gain(&self) -> SMatrix<f64, M, Z> {
        let ez = self.last_e * self.last_z.transpose();
        let g = self.p.adaptation.gamma_p;
        self.k_i - SMatrix::<f64, M, Z>::from_fn(|r, c| ez[(r, c)] * g[c])
    }

    /// Changes σ, Γ_P, Γ_I and the integrator gains online without a jump in the output:
    /// K_I absorbs the change of K_P = −e zᵀΓ_P at the last (e, z), so K (hence u_SAC at the
    /// last z) is unchanged; the integral w stores ∫ i·(y_r − y) dt, so a new i acts only on
    /// future error; σ and Γ_I only change rates. Rejected (nothing changes) if out of range.
    pub fn set_adaptation(&mut self, new: Adaptation<M, Z>) -> Result<(), ParamError> {
        let mut p = self.p;
        p.adaptation = new;
        p.validate()?;
        let ez = self.last_e * self.last_z.transpose();
        let old = self.p.adaptation.gamma_p;
        self.k_i += SMatrix::<f64, M, Z>::from_fn(|r, c| ez[(r, c)] * (new.gamma_p[c] - old[c]));
        self.p = p;
        self.nominal_coeffs = StepCoeffs::new(&self.p, self.p.control_period_s);
        Ok(())
    }

    /// Replaces every parameter online without a jump in the output (bumpless), validated as
    /// at start (Conditions 1–4(i) included); rejected (nothing changes) if invalid.
    ///
    /// - Γ_P: K_I absorbs the change of K_P at the last (e, z), as [`Self::set_adaptation`].
    /// - Γ_I, σ, the leak target, i of D(s), K(0), ΔPc_max, τ_f: they change rates, the limit
    ///   or the filter from the next period on; no state moves (a lower ΔPc_max clamps at
    ///   once, as a limit must).
    /// - H(s) (K_H, D_H): the integral w is re-preset so that the compensated output at the
    ///   last state is unchanged, K_H'(u_SAC + w') + D_H' ṡ = K_H s + D_H ṡ, and the filter's
    ///   last input moves with it, so the next difference sees no step; the same re-preset
    ///   that [`Self::preset_output`] does for a take-over.
    /// - Before the first step: K_I is K(0)' and the preset output (if any) is kept.
    ///
    /// The control period and the reference model (a_r, b_r, hold) are not meant to change
    /// while running (u_r = (−a_r y_m + ẏ_m)/b_r would step): the node keeps them read-only.
    pub fn set_params(&mut self, new: SubsystemParams<M, Z>) -> Result<(), ParamError> {
        new.validate()?;
        let old_to_pa = self.integral_to_pa;
        let new_to_pa = new.map.input * new.compensator.k * KGF_PER_CM2_PA;
        let Some(new_inv_k) = new.compensator.k.try_inverse() else {
            // validate() checks Condition 4(i), which needs K_H regular.
            return Err(ParamError::Invalid(CheckError::Inconsistent {
                name: "compensator.k".to_string(),
                values: new.compensator.k.transpose().as_slice().to_vec(),
                rule: "K_H must be regular",
            }));
        };
        if !self.started {
            // At rest: keep a preset output (w in Pa terms), take the new K(0).
            if let Some(inv) = new_to_pa.try_inverse() {
                self.w = inv * (old_to_pa * self.w);
            }
            self.k_i = new.initial_gain;
        } else {
            let ez = self.last_e * self.last_z.transpose();
            let (old_g, new_g) = (self.p.adaptation.gamma_p, new.adaptation.gamma_p);
            self.k_i += SMatrix::<f64, M, Z>::from_fn(|r, c| ez[(r, c)] * (new_g[c] - old_g[c]));
            let (k, d) = (self.p.compensator.k, self.p.compensator.d_s);
            let (k2, d2) = (new.compensator.k, new.compensator.d_s);
            if k != k2 || d != d2 {
                let u_sac = self.last.u_sac;
                let w = new_inv_k * (k * self.s_prev + (d - d2) * self.ds) - u_sac;
                if w.iter().all(|v| v.is_finite()) {
                    self.w = w;
                    self.s_prev = u_sac + w;
                }
            }
        }
        self.p = new;
        self.integral_to_pa = new_to_pa;
        self.torque_to_pa = torque_to_pa(&self.p);
        self.nominal_coeffs = StepCoeffs::new(&self.p, self.p.control_period_s);
        Ok(())
    }

    fn held(&self) -> SacOutput<M, Z> {
        let mut o = self.last;
        o.held = true;
        o
    }

    /// One control period: the measurement and targets `input` (our coordinates), `dt` the
    /// time since the previous call (s, nominally `control_period_s`; the discretisation is
    /// recomputed for another dt). A non-finite input or dt holds the last output.
    pub fn step(&mut self, input: &SacInput<M>, dt: f64) -> SacOutput<M, Z> {
        if !(dt.is_finite() && dt > 0.0) {
            self.counters.bad_dt += 1;
            return self.held();
        }
        if !input.is_finite() {
            self.counters.non_finite_inputs += 1;
            self.gap_s += dt;
            return self.held();
        }
        let p = &self.p;
        let t = p.control_period_s;
        let elapsed = self.gap_s + dt;
        let mut h = elapsed;
        let restart = !self.started || h > MAX_GAP_PERIODS * t;
        if restart {
            h = t;
        }
        let c = if (h - self.nominal_coeffs.h).abs() <= 1e-9 * t {
            self.nominal_coeffs
        } else {
            StepCoeffs::new(p, h)
        };
        let (t_y, t_u) = (p.map.output, p.map.input);
        let y = t_y * input.theta;
        let y_m = t_y * input.theta_m;
        let y_m_dot = t_y * input.theta_m_dot;
        let (a_r, b_r) = (p.reference.a_r_per_s, p.reference.b_r);
        // u_r = (−a_r y_m + ẏ_m)/b_r: θ_m solves the model, so y_r → θ_m (DESIGN: 2θ_m + θ̇_m).
        let u_r = (y_m * -a_r + y_m_dot) / b_r;
        let x_r = if restart {
            // Bumpless start: the model starts at the measured output and glides to θ_m.
            y
        } else {
            let m = c.model;
            match p.reference.hold {
                Hold::FirstOrder => {
                    self.x_r * m.phi + (self.u_r_prev * m.g0 + (u_r - self.u_r_prev) * m.g1) * b_r
                }
                Hold::ZeroOrder => self.x_r * m.phi + self.u_r_prev * (m.g0 * b_r),
            }
        };
        let e = y - x_r;
        let z = SVector::<f64, Z>::from_fn(|i, _| match i / M {
            0 => e[i],
            1 => x_r[i - M],
            _ => u_r[i - 2 * M],
        });
        let ez = e * z.transpose();
        let a = &p.adaptation;
        let (lambda, mu) = c.leak;
        let k_leak = match a.leak_target {
            LeakTarget::Zero => SMatrix::zeros(),
            LeakTarget::InitialGain => p.initial_gain,
        };
        // Exact in σ: K_I − K_leak decays by λ, the forcing enters through μ.
        let k_i = SMatrix::<f64, M, Z>::from_fn(|r, col| {
            k_leak[(r, col)] + lambda * (self.k_i[(r, col)] - k_leak[(r, col)])
                - mu * ez[(r, col)] * a.gamma_i[col]
        });
        let k_p = SMatrix::<f64, M, Z>::from_fn(|r, col| -ez[(r, col)] * a.gamma_p[col]);
        let u_sac = (k_p + k_i) * z;
        // D(s) on y_r − y = −e: the same as θ_m − θ once the model's start has decayed, but
        // smoothed by the model, so a step in θ_m or a start away from it does not wind it up.
        let feedforward_pa = self.torque_to_pa * input.torque_feedforward
            + friction_compensation_pa(
                p,
                &(input.theta_m_dot
                    + (input.theta_m - input.theta) * p.friction_compensation_error_rate_per_s),
            );
        let mut w_prev = self.w;
        if restart && self.preset_pending {
            // The preset is the whole first output: the feedforward and u_SAC (zero at the
            // first start, e = 0 and K(0) without x_r, u_r entries; not after tracking, with
            // K_I as learned) come out of the integral.
            if let Some(inv) = self.integral_to_pa.try_inverse() {
                w_prev -= inv * feedforward_pa + u_sac;
            }
        }
        let w_try = w_prev + (-e).component_mul(&a.integrator_gain) * c.h;
        let (s_prev, ds_prev) = if restart {
            (None, SVector::zeros())
        } else {
            (Some(self.s_prev), self.ds)
        };
        let (k_h, d_h) = (p.compensator.k, p.compensator.d_s);
        let (c_old, c_new) = c.deriv;
        let compose = |w: &SVector<f64, M>| {
            let s = u_sac + w;
            let ds = match s_prev {
                Some(sp) => ds_prev * c_old + (s - sp) * c_new,
                None => SVector::zeros(),
            };
            let u_pa = t_u * (k_h * s + d_h * ds) * KGF_PER_CM2_PA + feedforward_pa;
            (s, ds, u_pa)
        };
        let max = p.delta_p_max_pa;
        let mut w = w_try;
        let mut frozen = false;
        let over_try = excess(&compose(&w_try).2, max);
        if over_try > 0.0 && over_try > excess(&compose(&w_prev).2, max) {
            w = w_prev;
            frozen = true;
        }
        let level = (self.integral_to_pa * w).amax();
        let clamped = level > max;
        if clamped {
            w *= max / level;
        }
        let (s, ds, u_raw) = compose(&w);
        let delta_p_pa = u_raw.map(|v| v.clamp(-max, max));
        let saturated = delta_p_pa != u_raw;
        let finite = delta_p_pa.iter().all(|v| v.is_finite())
            && k_i.iter().all(|v| v.is_finite())
            && s.iter().chain(ds.iter()).all(|v| v.is_finite())
            && x_r.iter().all(|v| v.is_finite());
        if !finite {
            self.counters.non_finite_internal += 1;
            self.gap_s = elapsed;
            return self.held();
        }
        if restart && self.started {
            self.counters.restarts += 1;
        }
        if std::mem::take(&mut self.tracking) {
            self.counters.take_overs += 1;
        }
        self.counters.saturated_steps += u64::from(saturated);
        self.counters.integrator_frozen_steps += u64::from(frozen);
        self.counters.integrator_clamped_steps += u64::from(clamped);
        self.started = true;
        self.preset_pending = false;
        self.x_r = x_r;
        self.u_r_prev = u_r;
        self.k_i = k_i;
        self.w = w;
        self.s_prev = s;
        self.ds = ds;
        self.last_e = e;
        self.last_z = z;
        self.gap_s = 0.0;
        self.last = SacOutput {
            delta_p_pa,
            y_r: x_r,
            e,
            x_r,
            u_r,
            u_sac,
            u_integral: w,
            feedforward_pa,
            gain_p: k_p,
            gain_i: k_i,
            held: false,
            saturated,
        };
        self.last
    }
}

/// The four subsystems of one arm, over the arm's seven joints (chain order: shoulder_rot,
/// then bend and roll of each 2-DOF actuator) and seven twin cylinders (plant order: the
/// shoulder's, then c1 and c2 of each 2-DOF actuator, θ_s1 = θ_b − θ_r, θ_s2 = θ_b + θ_r).
#[derive(Debug, Clone, PartialEq)]
pub struct ArmSac {
    /// j = 1.
    pub s1: SacSiso,
    /// j = 2, 3, 4.
    pub actuators: [SacMimo; 3],
}

/// An arm's measurement and targets, seven joints in chain order.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ArmInput {
    /// θ, rad.
    pub theta: [f64; 7],
    /// θ̇, rad/s.
    pub theta_dot: [f64; 7],
    /// θ_m, rad.
    pub theta_m: [f64; 7],
    /// θ̇_m, rad/s.
    pub theta_m_dot: [f64; 7],
    /// Joint torque feedforward, N·m (see [`SacInput::torque_feedforward`]); zeros for none.
    pub torque_feedforward: [f64; 7],
}

impl ArmInput {
    /// The input of the subsystem whose joints are `joints` (chain indices, in the
    /// subsystem's order).
    pub fn pick<const M: usize>(&self, joints: [usize; M]) -> SacInput<M> {
        let pick = |v: &[f64; 7]| SVector::<f64, M>::from_fn(|i, _| v[joints[i]]);
        SacInput {
            theta: pick(&self.theta),
            theta_dot: pick(&self.theta_dot),
            theta_m: pick(&self.theta_m),
            theta_m_dot: pick(&self.theta_m_dot),
            torque_feedforward: pick(&self.torque_feedforward),
        }
    }
}

/// An arm's commands and each subsystem's report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmOutput {
    /// ΔPc per twin cylinder, Pa, plant order.
    pub delta_p_pa: [f64; 7],
    /// j = 1.
    pub s1: SacOutput<1, 3>,
    /// j = 2, 3, 4.
    pub actuators: [SacOutput<2, 6>; 3],
}

impl ArmSac {
    /// The four controllers of one arm.
    pub fn new(params: &ArmParams) -> Result<Self, ParamError> {
        let [a, b, c] = params.s2_to_s4;
        Ok(ArmSac {
            s1: SacSubsystem::new(params.s1)?,
            actuators: [
                SacSubsystem::new(a)?,
                SacSubsystem::new(b)?,
                SacSubsystem::new(c)?,
            ],
        })
    }

    /// Resets all four.
    pub fn reset(&mut self) {
        self.s1.reset();
        for a in &mut self.actuators {
            a.reset();
        }
    }

    /// One control period of all four subsystems.
    pub fn step(&mut self, input: &ArmInput, dt: f64) -> ArmOutput {
        let s1 = self.s1.step(&input.pick([0]), dt);
        let mut delta_p_pa = [0.0; 7];
        delta_p_pa[0] = s1.delta_p_pa[0];
        let actuators = std::array::from_fn(|k| {
            // Joints (θ_b, θ_r) and cylinders (c1, c2) of actuator k share indices 1+2k, 2+2k.
            let (first, second) = (1 + 2 * k, 2 + 2 * k);
            let o = self.actuators[k].step(&input.pick([first, second]), dt);
            delta_p_pa[first] = o.delta_p_pa[0];
            delta_p_pa[second] = o.delta_p_pa[1];
            o
        });
        ArmOutput {
            delta_p_pa,
            s1,
            actuators,
        }
    }

    /// Presets every subsystem's integral for a bumpless take-over (see
    /// [`SacSubsystem::preset_output`]): ΔPc per twin cylinder, Pa, plant order.
    pub fn preset_output(&mut self, delta_p_pa: &[f64; 7]) -> bool {
        let mut ok = self
            .s1
            .preset_output(&SVector::<f64, 1>::new(delta_p_pa[0]));
        for (k, a) in self.actuators.iter_mut().enumerate() {
            ok &= a.preset_output(&SVector::<f64, 2>::new(
                delta_p_pa[1 + 2 * k],
                delta_p_pa[2 + 2 * k],
            ));
        }
        ok
    }

    /// A period of tracking for all four subsystems (see [`SacSubsystem::track`]): ΔPc
    /// applied per twin cylinder, Pa, plant order. Returns what to command meanwhile (the
    /// applied values, limited to each subsystem's range), or None (nothing changes) if any
    /// subsystem refused.
    pub fn track(&mut self, applied_pa: &[f64; 7]) -> Option<[f64; 7]> {
        let s1 = SVector::<f64, 1>::new(applied_pa[0]);
        let pairs: [SVector<f64, 2>; 3] = std::array::from_fn(|k| {
            SVector::<f64, 2>::new(applied_pa[1 + 2 * k], applied_pa[2 + 2 * k])
        });
        // Checked first, so that all or none track.
        if !applied_pa.iter().all(|v| v.is_finite()) {
            return None;
        }
        let mut out = [0.0; 7];
        out[0] = self.s1.track(&s1)?[0];
        for (k, a) in self.actuators.iter_mut().enumerate() {
            let o = a.track(&pairs[k])?;
            out[1 + 2 * k] = o[0];
            out[2 + 2 * k] = o[1];
        }
        Some(out)
    }

    /// Replaces all four subsystems' parameters online, bumplessly (see
    /// [`SacSubsystem::set_params`]); all are checked before any changes.
    pub fn set_params(&mut self, params: &ArmParams) -> Result<(), ParamError> {
        params.s1.validate()?;
        for p in &params.s2_to_s4 {
            p.validate()?;
        }
        self.s1.set_params(params.s1)?;
        for (a, p) in self.actuators.iter_mut().zip(params.s2_to_s4) {
            a.set_params(p)?;
        }
        Ok(())
    }

    /// The four subsystems' counters, j = 1..4.
    pub fn counters(&self) -> [Counters; 4] {
        [
            self.s1.counters(),
            self.actuators[0].counters(),
            self.actuators[1].counters(),
            self.actuators[2].counters(),
        ]
    }
}
