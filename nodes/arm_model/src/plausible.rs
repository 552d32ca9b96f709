//! Plausibility limits for what the nodes receive, from the arm's description: a value outside
//! them cannot be a reading of this robot, or a sensible command for it, and is rejected as
//! `implausible` before it reaches a controller (a finite 1e6 rad would wind SAC's integral
//! to its limit as surely as a NaN would).
//!
//! The bounds are wide on purpose: they catch nonsense, not unusual motion, so that no reading
//! of a real run (the arm against its end stops, a fast slip, a hard contact) is ever refused.
//!
//! | quantity | bound | why |
//! | --- | --- | --- |
//! | joint angle | the URDF limits ± 0.2 rad | the cylinders' end stops are the limits; 0.2 rad covers the stops' compliance, the sensors' noise and offset |
//! | joint rate | 100 × the URDF velocity limit (200 rad/s) | the plant's wildest reading, the wrist flung when the ball fell in a paper-structure run, was 23.5 rad/s (10 × the limit refused it and stalled that run) |
//! | joint torque feedforward | 100 × the URDF effort | likewise generous |
//! | hand position (references) | within reach + 0.5 m of the arm's shoulder | the hand cannot be further |
//! | orientation | unit quaternion within 1e-3 | not a rotation otherwise |
//! | hand speed, rate, acceleration | 5 m/s, 20 rad/s, 50 m/s² or rad/s² | ten times the task's |
//! | force, torque (sensor, references) | 1000 N, 100 N·m | ten times the grip of the paper's Fig. 11 |

use nalgebra::Vector3;

use crate::{ArmModel, DOF};

/// Beyond a joint's limits by more than this: not a reading of this arm, rad.
pub const JOINT_MARGIN_RAD: f64 = 0.2;
/// Joint rates and torques: this many times the URDF's velocity and effort limits.
pub const RATE_FACTOR: f64 = 100.0;
/// A reference further than this beyond the arm's reach from its shoulder, m.
pub const REACH_MARGIN_M: f64 = 0.5;
/// | |q| − 1 | above this: not a rotation.
pub const QUATERNION_TOLERANCE: f64 = 1e-3;
/// Hand linear speed, m/s.
pub const MAX_SPEED_M_PER_S: f64 = 5.0;
/// Hand angular rate, rad/s.
pub const MAX_RATE_RAD_PER_S: f64 = 20.0;
/// Hand acceleration, m/s² (and rad/s² for the angular part).
pub const MAX_ACCELERATION: f64 = 50.0;
/// Force, N.
pub const MAX_FORCE_N: f64 = 1000.0;
/// Torque, N·m.
pub const MAX_TORQUE_NM: f64 = 100.0;

/// The limits of one arm.
#[derive(Debug, Clone, PartialEq)]
pub struct Plausibility {
    lower: [f64; DOF],
    upper: [f64; DOF],
    rate: [f64; DOF],
    effort: [f64; DOF],
    shoulder: Vector3<f64>,
    reach_m: f64,
}

fn check<const N: usize>(
    what: &str,
    v: &[f64; N],
    ok: impl Fn(usize, f64) -> Option<(f64, f64)>,
) -> Result<(), String> {
    for (i, x) in v.iter().enumerate() {
        if let Some((lo, hi)) = ok(i, *x) {
            return Err(format!(
                "{what} of joint {} is {x}, outside [{lo:.3}, {hi:.3}]",
                i + 1
            ));
        }
    }
    Ok(())
}

impl Plausibility {
    /// The limits of `model`'s arm: its joint limits, and its reach from the first joint.
    pub fn of(model: &ArmModel) -> Plausibility {
        let l = model.limits();
        let q0 = crate::JointVector::zeros();
        let shoulder = model.joint_origin(&q0, 0);
        // Reach: the distance of the tool centre from the shoulder over the joints' origins,
        // summed link by link (an upper bound whatever the angles).
        let mut reach = 0.0;
        let mut prev = shoulder;
        for j in 1..DOF {
            let p = model.joint_origin(&q0, j);
            reach += (p - prev).norm();
            prev = p;
        }
        reach += (model.tool_pose(&q0).translation.vector - prev).norm();
        Plausibility {
            lower: l.map(|j| j.lower),
            upper: l.map(|j| j.upper),
            rate: l.map(|j| j.velocity * RATE_FACTOR),
            effort: l.map(|j| j.effort * RATE_FACTOR),
            shoulder,
            reach_m: reach,
        }
    }

    /// The arm's reach from its shoulder, m.
    pub fn reach_m(&self) -> f64 {
        self.reach_m
    }

    /// Joint angles within the limits ± [`JOINT_MARGIN_RAD`].
    pub fn joint_angles(&self, q: &[f64; DOF]) -> Result<(), String> {
        check("angle", q, |i, x| {
            let (lo, hi) = (
                self.lower[i] - JOINT_MARGIN_RAD,
                self.upper[i] + JOINT_MARGIN_RAD,
            );
            (!(lo..=hi).contains(&x)).then_some((lo, hi))
        })
    }

    /// Joint rates within [`RATE_FACTOR`] × the velocity limits.
    pub fn joint_rates(&self, qd: &[f64; DOF]) -> Result<(), String> {
        check("rate", qd, |i, x| {
            (x.abs() > self.rate[i]).then_some((-self.rate[i], self.rate[i]))
        })
    }

    /// Joint torques within [`RATE_FACTOR`] × the effort limits.
    pub fn joint_torques(&self, tau: &[f64; DOF]) -> Result<(), String> {
        check("torque", tau, |i, x| {
            (x.abs() > self.effort[i]).then_some((-self.effort[i], self.effort[i]))
        })
    }

    /// A hand position the arm could reach (base frame).
    pub fn hand_position(&self, p: &Vector3<f64>) -> Result<(), String> {
        let d = (p - self.shoulder).norm();
        if d.is_finite() && d <= self.reach_m + REACH_MARGIN_M {
            Ok(())
        } else {
            Err(format!(
                "hand position [{:.3}, {:.3}, {:.3}] m is {d:.3} m from the shoulder, beyond \
                 the reach {:.3} m + {REACH_MARGIN_M} m",
                p.x, p.y, p.z, self.reach_m
            ))
        }
    }
}

/// A quaternion (x, y, z, w) that is a rotation: unit within [`QUATERNION_TOLERANCE`].
pub fn unit_quaternion(q: [f64; 4]) -> Result<(), String> {
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if (n - 1.0).abs() <= QUATERNION_TOLERANCE {
        Ok(())
    } else {
        Err(format!("quaternion of norm {n}, not a rotation"))
    }
}

/// |v| at most `max` (`what` and `unit` name it in the error).
pub fn bounded(what: &str, v: &Vector3<f64>, max: f64, unit: &str) -> Result<(), String> {
    let n = v.norm();
    if n.is_finite() && n <= max {
        Ok(())
    } else {
        Err(format!("{what} of {n} {unit}, above {max} {unit}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pneumarm_description::Side;

    #[test]
    fn the_arms_own_readings_pass_and_nonsense_does_not() {
        let model = ArmModel::from_description(Side::Left).unwrap();
        let p = Plausibility::of(&model);
        // Reach: the link lengths of Table 1 add up to less than 1.5 m.
        assert!(p.reach_m() > 0.5 && p.reach_m() < 1.5, "{}", p.reach_m());
        let limits = model.limits();
        let at_stops: [f64; DOF] = std::array::from_fn(|i| limits[i].upper);
        assert!(p.joint_angles(&at_stops).is_ok());
        let mut q = [0.0; DOF];
        q[2] = 1e6;
        let e = p.joint_angles(&q).unwrap_err();
        assert!(e.contains("joint 3"), "{e}");
        assert!(p.joint_rates(&[1.0; DOF]).is_ok());
        assert!(p.joint_rates(&[1e3; DOF]).is_err());
        let hand = model
            .tool_pose(&crate::JointVector::zeros())
            .translation
            .vector;
        assert!(p.hand_position(&hand).is_ok());
        assert!(p.hand_position(&Vector3::new(1e6, 0.0, 0.0)).is_err());
        assert!(unit_quaternion([0.0, 0.0, 0.0, 1.0]).is_ok());
        assert!(unit_quaternion([0.0, 0.0, 0.0, 2.0]).is_err());
        assert!(bounded("force", &Vector3::new(1e12, 0.0, 0.0), MAX_FORCE_N, "N").is_err());
    }
}
