//! Inverse kinematics of the tool centre by damped least squares, kept within joint limits.
//!
//! Used to find joint angles for a hand pose (start poses, reachability checks); the
//! impedance controller integrates its own joint targets and does not call this.

use crate::kinematics::{rotation_vector, Pose};
use crate::{ArmModel, JointVector};
use nalgebra::{Matrix6, Vector6};

/// Settings of [`ArmModel::inverse_kinematics`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkOptions {
    /// Iterations before giving up.
    pub max_iterations: usize,
    /// Position tolerance, m.
    pub tolerance_m: f64,
    /// Orientation tolerance, rad.
    pub tolerance_rad: f64,
    /// Damping λ of the least-squares step (J·Jᵀ + λ²·I)⁻¹, in the units of the task error.
    pub damping: f64,
    /// Largest joint step per iteration, rad.
    pub max_step_rad: f64,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            max_iterations: 300,
            tolerance_m: 1e-6,
            tolerance_rad: 1e-6,
            damping: 1e-3,
            max_step_rad: 0.2,
        }
    }
}

/// The outcome of [`ArmModel::inverse_kinematics`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolution {
    /// Joint angles found (always within the limits).
    pub q: JointVector,
    /// Iterations used.
    pub iterations: usize,
    /// Remaining position error, m.
    pub position_error_m: f64,
    /// Remaining orientation error, rad.
    pub orientation_error_rad: f64,
}

impl ArmModel {
    /// Joint angles within the limits that put the tool centre at `target`, starting from
    /// `q0`. `Ok` when both tolerances are met, else `Err` with the best found.
    pub fn inverse_kinematics(
        &self,
        target: &Pose,
        q0: &JointVector,
        opts: &IkOptions,
    ) -> Result<IkSolution, IkSolution> {
        let mut q = self.clamp_to_limits(q0);
        let lambda2 = opts.damping * opts.damping;
        let mut best: Option<IkSolution> = None;
        for it in 0..=opts.max_iterations {
            let (pose, j) = self.tool_pose_and_jacobian(&q);
            let dp = target.translation.vector - pose.translation.vector;
            let dr =
                rotation_vector(&(target.rotation.matrix() * pose.rotation.matrix().transpose()));
            let sol = IkSolution {
                q,
                iterations: it,
                position_error_m: dp.norm(),
                orientation_error_rad: dr.norm(),
            };
            if best.is_none_or(|b| {
                sol.position_error_m + sol.orientation_error_rad
                    < b.position_error_m + b.orientation_error_rad
            }) {
                best = Some(sol);
            }
            if sol.position_error_m <= opts.tolerance_m
                && sol.orientation_error_rad <= opts.tolerance_rad
            {
                return Ok(sol);
            }
            if it == opts.max_iterations {
                break;
            }
            let e = Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z);
            let a = j * j.transpose() + Matrix6::identity() * lambda2;
            let Some(ch) = a.cholesky() else { break };
            let mut dq = j.transpose() * ch.solve(&e);
            let largest = dq.amax();
            if largest > opts.max_step_rad {
                dq *= opts.max_step_rad / largest;
            }
            q = self.clamp_to_limits(&(q + dq));
        }
        Err(best.expect("at least one iteration ran"))
    }
}
