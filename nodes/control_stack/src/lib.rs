//! The pneumarm control stack of Fig. 7 in one process, for closed-loop tests and benches:
//! per arm the impedance controller (eq. 2 and θ_m through J⁺) and the SAC of its four joint
//! subsystems, then the pressure bridge for both arms. The same cores run in the separate
//! node processes; this crate only wires them, with no I/O.
//!
//! One [`ControlStack::step`] is one control period: measured joint states, wrist wrenches
//! and both hands' references in, chamber set points out (through a
//! [`pneumarm_bridge::ValveBackend`]).

use pneumarm_bridge::{BridgeParams, PressureBridge, ValveBackend, CHAMBERS};
use pneumarm_impedance::{
    ImpedanceController, ImpedanceError, ImpedanceOutput, ImpedanceParams, Reference, SensorWrench,
};
use pneumarm_model::{ArmModel, JointVector, ModelError, Side};
use pneumarm_sac::{Arm, ArmInput, ArmOutput, ArmSac, SacConfig};

/// Joints per arm.
pub const ARM_JOINTS: usize = 7;
/// Twin cylinders per arm.
pub const ARM_CYLINDERS: usize = 7;
/// The arms in stack order.
pub const SIDES: [Side; 2] = [Side::Left, Side::Right];

/// Why a stack could not be built.
#[derive(Debug, thiserror::Error)]
pub enum StackError {
    /// Impedance parameters or model.
    #[error("impedance controller ({0}): {1}")]
    Impedance(&'static str, ImpedanceError),
    /// SAC parameters.
    #[error("SAC ({0}): {1}")]
    Sac(&'static str, pneumarm_sac::ParamError),
    /// The arm model.
    #[error("arm model: {0}")]
    Model(#[from] ModelError),
}

/// The parameters of every part.
#[derive(Debug, Clone)]
pub struct StackParams {
    /// Impedance controller per arm, [left, right].
    pub impedance: [ImpedanceParams; 2],
    /// SAC of both arms.
    pub sac: SacConfig,
    /// The pressure bridge.
    pub bridge: BridgeParams,
}

impl StackParams {
    /// The shipped `params/*.yaml`.
    pub fn shipped() -> StackParams {
        use pneumarm_impedance::params::ArmName;
        StackParams {
            impedance: [
                ImpedanceParams::shipped(ArmName::Left),
                ImpedanceParams::shipped(ArmName::Right),
            ],
            sac: SacConfig::shipped(),
            bridge: BridgeParams::shipped(),
        }
    }
}

/// One period's measurements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// θ per arm, rad, chain order.
    pub theta: [JointVector; 2],
    /// θ̇ per arm, rad/s.
    pub theta_dot: [JointVector; 2],
    /// The wrist sensors' wrenches, sensor frames.
    pub wrench: [SensorWrench; 2],
}

/// What one period computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// The impedance controllers' outputs (None when the joint targets were given directly).
    pub impedance: [Option<ImpedanceOutput>; 2],
    /// The SAC outputs per arm.
    pub sac: [ArmOutput; 2],
    /// The chamber set points sent, absolute Pa, plant order.
    pub setpoints: [f64; CHAMBERS],
}

/// One arm's controllers.
#[derive(Debug, Clone)]
pub struct ArmStack {
    /// The impedance controller.
    pub impedance: ImpedanceController,
    /// The four SAC subsystems.
    pub sac: ArmSac,
}

/// Both arms and the bridge.
#[derive(Debug, Clone)]
pub struct ControlStack {
    /// [left, right].
    pub arms: [ArmStack; 2],
    /// The pressure bridge.
    pub bridge: PressureBridge,
    period_s: f64,
}

/// ΔPc per twin cylinder of one arm from chamber pressures (eq. 13: P1 = P0 − ΔPc,
/// P2 = P0 + ΔPc, so ΔPc = (P2 − P1)/2), `arm` 0 = left.
pub fn delta_p_of(pressures: &[f64; CHAMBERS], arm: usize) -> [f64; ARM_CYLINDERS] {
    std::array::from_fn(|c| {
        let base = arm * 2 * ARM_CYLINDERS + 2 * c;
        (pressures[base + 1] - pressures[base]) / 2.0
    })
}

impl ControlStack {
    /// A stack taking over an arm whose chambers are at `pressures` (absolute Pa, plant
    /// order): the bridge starts from them and each SAC's integral is preset to their ΔPc, so
    /// the first set points equal the measured pressures (bumpless).
    pub fn new(params: &StackParams, pressures: &[f64; CHAMBERS]) -> Result<Self, StackError> {
        let arms = [0, 1].map(|a| -> Result<ArmStack, StackError> {
            let side = SIDES[a];
            let key = side.prefix();
            let model = ArmModel::from_description(side)?;
            let impedance =
                ImpedanceController::new(params.impedance[a].clone(), model, &side.sensor_frame())
                    .map_err(|e| StackError::Impedance(key, e))?;
            let arm = if a == 0 { Arm::Left } else { Arm::Right };
            let mut sac = ArmSac::new(params.sac.arm(arm)).map_err(|e| StackError::Sac(key, e))?;
            sac.preset_output(&delta_p_of(pressures, a));
            Ok(ArmStack { impedance, sac })
        });
        let [left, right] = arms;
        Ok(ControlStack {
            arms: [left?, right?],
            bridge: PressureBridge::new(params.bridge.clone(), pressures),
            period_s: params.sac.arm(Arm::Left).s1.control_period_s,
        })
    }

    /// The control period, s.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// One period at time `time_s`: impedance (references and wrenches to θ_m), SAC (θ_m to
    /// ΔPc), bridge (ΔPc to set points, sent to `backend`).
    pub fn step(
        &mut self,
        time_s: f64,
        m: &Measurement,
        references: &[Reference; 2],
        backend: &mut dyn ValveBackend,
    ) -> StepReport {
        let h = self.period_s;
        let imp = [0, 1].map(|a| {
            self.arms[a]
                .impedance
                .step(&references[a], &m.wrench[a], &m.theta[a], h)
        });
        let targets = imp.map(|o| (o.theta_m, o.theta_m_dot));
        let feedforward = imp.map(|o| o.joint_torque_feedforward);
        let mut r = self.step_sac_and_bridge(time_s, m, &targets, &feedforward, backend);
        r.impedance = imp.map(Some);
        r
    }

    /// One period with the joint targets (θ_m, θ̇_m) of each arm given directly (SAC and
    /// bridge only, no torque feedforward).
    pub fn step_joint_targets(
        &mut self,
        time_s: f64,
        m: &Measurement,
        targets: &[(JointVector, JointVector); 2],
        backend: &mut dyn ValveBackend,
    ) -> StepReport {
        let none = [JointVector::zeros(); 2];
        self.step_sac_and_bridge(time_s, m, targets, &none, backend)
    }

    fn step_sac_and_bridge(
        &mut self,
        time_s: f64,
        m: &Measurement,
        targets: &[(JointVector, JointVector); 2],
        torque_feedforward: &[JointVector; 2],
        backend: &mut dyn ValveBackend,
    ) -> StepReport {
        let h = self.period_s;
        let sac = [0, 1].map(|a| {
            let arr = |v: &JointVector| -> [f64; ARM_JOINTS] { std::array::from_fn(|i| v[i]) };
            self.arms[a].sac.step(
                &ArmInput {
                    theta: arr(&m.theta[a]),
                    theta_dot: arr(&m.theta_dot[a]),
                    theta_m: arr(&targets[a].0),
                    theta_m_dot: arr(&targets[a].1),
                    torque_feedforward: arr(&torque_feedforward[a]),
                },
                h,
            )
        });
        let mut command = [0.0; 2 * ARM_CYLINDERS];
        command[..ARM_CYLINDERS].copy_from_slice(&sac[0].delta_p_pa);
        command[ARM_CYLINDERS..].copy_from_slice(&sac[1].delta_p_pa);
        // SAC clamps to its own range, which lies inside the bridge's; a refusal here would
        // be a parameter mismatch, and the bridge then holds its last set points.
        let _ = self.bridge.command(&command, time_s);
        let setpoints = self.bridge.update(time_s, h, backend);
        StepReport {
            impedance: [None, None],
            sac,
            setpoints,
        }
    }
}
