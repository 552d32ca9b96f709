//! The pneumarm control stack of Fig. 7 in one process, for closed-loop tests and benches:
//! per arm the impedance controller (eq. 2 and θ_m through J⁺) and the SAC of its four joint
//! subsystems, then the pressure bridge for both arms. The same cores run in the separate
//! node processes; this crate only wires them, with no I/O.
//!
//! One [`ControlStack::step`] is one control period: measured joint states, wrist wrenches
//! and both hands' references in, chamber set points out (through a
//! [`pneumarm_bridge::ValveBackend`]).

pub mod ball_run;
pub mod sweep;

use pneumarm_bridge::{BridgeParams, PressureBridge, ValveBackend, CHAMBERS};
use pneumarm_impedance::{
    ImpedanceController, ImpedanceError, ImpedanceOutput, ImpedanceParams, Reference, SensorWrench,
};
use pneumarm_model::{ArmModel, JointVector, ModelError, Side};
use pneumarm_sac::{ArmInput, ArmOutput, ArmSac, SacConfig};

/// Joints and twin cylinders per arm, chambers per arm.
pub use pneumarm_description::{ARM_CHAMBERS, ARM_CYLINDERS, ARM_JOINTS};
/// The arms in stack order.
pub const SIDES: [Side; 2] = Side::BOTH;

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
        StackParams {
            impedance: Side::BOTH.map(ImpedanceParams::shipped),
            sac: SacConfig::shipped(),
            bridge: BridgeParams::shipped(),
        }
    }

    /// The same parameters with every addition of ours off: the paper's controller exactly,
    /// the in-process twin of `pneumarm_launch --paper-structure`. SAC gets
    /// [`SacConfig::paper_structure`] (no joint torque feedforward, no friction compensation,
    /// the σ-leak towards zero), each impedance controller
    /// [`ImpedanceParams::paper_structure`] (no gravity feedforward, eq. (2) as printed, no
    /// null-space motion); the bridge has nothing to switch. The launcher passes the same
    /// changes to the node processes as `pneumarm_sac::params::PAPER_STRUCTURE_OVERRIDES` and
    /// `pneumarm_impedance::params::PAPER_STRUCTURE_OVERRIDES` (tests in those crates check
    /// that the lists and these methods agree). The task's own addition, the load
    /// feedforward, is `pneumarm_task::TaskParams::paper_structure`.
    ///
    /// `StackParams::shipped().paper_structure()` is the paper's structure with the shipped
    /// (the paper's) gains.
    pub fn paper_structure(self) -> StackParams {
        StackParams {
            impedance: self.impedance.map(ImpedanceParams::paper_structure),
            sac: self.sac.paper_structure(),
            bridge: self.bridge,
        }
    }

    /// Whether every addition of ours is off in every part.
    pub fn is_paper_structure(&self) -> bool {
        self.sac.is_paper_structure() && self.impedance.iter().all(|p| p.is_paper_structure())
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

/// The task's ball at rest on its stand, from the plant's parameters (the in-process twin of
/// the `ball_task` node reading them from the plant's file).
pub fn task_ball(p: &pneumarm_plant::PlantParams) -> pneumarm_task::Ball {
    let (b, s) = (&p.ball, &p.ball.stand_pins);
    pneumarm_task::Ball::resting(&pneumarm_task::BallOnStand {
        mass_kg: b.mass_kg,
        radius_m: b.radius_m,
        circle_centre_m: s.circle_centre_m,
        circle_radius_m: s.circle_radius_m,
        pin_radius_m: s.pin_radius_m,
        gravity_m_per_s2: p.gravity_m_per_s2,
    })
}

/// ΔPc per twin cylinder of one arm from chamber pressures (eq. 13: P1 = P0 − ΔPc,
/// P2 = P0 + ΔPc, so ΔPc = (P2 − P1)/2), `arm` 0 = left.
pub fn delta_p_of(pressures: &[f64; CHAMBERS], arm: usize) -> [f64; ARM_CYLINDERS] {
    let base = arm * ARM_CHAMBERS;
    let chambers: &[f64; ARM_CHAMBERS] = pressures[base..base + ARM_CHAMBERS]
        .try_into()
        .expect("an arm's chambers");
    pneumarm_description::arm_delta_p(chambers)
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
            let mut sac = ArmSac::new(params.sac.arm(side)).map_err(|e| StackError::Sac(key, e))?;
            sac.preset_output(&delta_p_of(pressures, a));
            Ok(ArmStack { impedance, sac })
        });
        let [left, right] = arms;
        Ok(ControlStack {
            arms: [left?, right?],
            bridge: PressureBridge::new(params.bridge.clone(), pressures),
            period_s: params.sac.arm(Side::Left).s1.control_period_s,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ball_run::NullBackend;
    use nalgebra::Vector6;
    use pneumarm_model::Pose;

    /// The paper's structure has every addition off, in the parameters and in what the
    /// stack computes: with a grip force, a carried load and moving targets, no joint torque
    /// feedforward and no friction compensation reach the pressure commands (SAC's
    /// `feedforward_pa`), while the shipped structure does feed them forward.
    #[test]
    fn paper_structure_turns_every_addition_off() {
        let shipped = StackParams::shipped();
        assert!(!shipped.is_paper_structure());
        let paper = shipped.clone().paper_structure();
        assert!(paper.is_paper_structure());
        for p in &paper.impedance {
            assert!(!p.gravity_feedforward && !p.acceleration_of_error);
            assert_eq!(p.null_space_gain_per_s, 0.0);
        }
        for arm in [&paper.sac.left, &paper.sac.right] {
            assert_eq!(arm.s1.torque_feedforward_gain, 0.0);
            assert_eq!(arm.s1.friction_compensation_gain, 0.0);
            assert_eq!(
                arm.s1.adaptation.leak_target,
                pneumarm_sac::LeakTarget::Zero
            );
            for s in &arm.s2_to_s4 {
                assert_eq!(s.torque_feedforward_gain, 0.0);
                assert_eq!(s.friction_compensation_gain, 0.0);
                assert_eq!(s.adaptation.leak_target, pneumarm_sac::LeakTarget::Zero);
            }
        }
        assert_eq!(paper.bridge, shipped.bridge);

        // In the loop: the hands pushed along y with F* and carrying a load, the targets
        // moving, for a second (the arm held where it starts).
        let p0 = paper.bridge.p0_pa;
        let pressures = [p0; CHAMBERS];
        let feedforward = |params: &StackParams| -> f64 {
            let mut stack = ControlStack::new(params, &pressures).unwrap();
            let theta = JointVector::from([0.0, 0.6, 0.0, 0.8, 0.0, 0.3, 0.0]);
            let m = Measurement {
                theta: [theta; 2],
                theta_dot: [JointVector::zeros(); 2],
                wrench: [SensorWrench::default(); 2],
            };
            let poses: [Pose; 2] =
                [0, 1].map(|a| stack.arms[a].impedance.model().tool_pose(&theta));
            let mut largest = 0.0f64;
            for k in 0..100 {
                let t = k as f64 * stack.period_s();
                let refs = [0, 1].map(|a| {
                    let mut pose = poses[a];
                    pose.translation.vector.z += 0.02 * t;
                    Reference {
                        pose,
                        twist: Vector6::new(0.0, 0.0, 0.02, 0.0, 0.0, 0.0),
                        accel: Vector6::zeros(),
                        force_ref: Some(Vector6::new(0.0, [-90.0, 90.0][a], 0.0, 0.0, 0.0, 0.0)),
                        load_wrench: Vector6::new(0.0, 0.0, 18.0, 0.0, 0.0, 0.0),
                    }
                });
                let r = stack.step(t, &m, &refs, &mut NullBackend);
                for arm in &r.sac {
                    for v in arm
                        .s1
                        .feedforward_pa
                        .iter()
                        .chain(arm.actuators.iter().flat_map(|o| o.feedforward_pa.iter()))
                    {
                        largest = largest.max(v.abs());
                    }
                }
            }
            largest
        };
        assert!(feedforward(&shipped) > 1000.0, "ours feeds forward");
        assert_eq!(feedforward(&paper), 0.0, "the paper's does not");
    }
}
