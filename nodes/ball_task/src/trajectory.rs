//! Minimum-jerk pieces: the quintic time scaling and the pose and grip segments built on it.
//!
//! Every segment starts and ends at rest (zero first and second derivative), so that a chain
//! of segments, each starting where the last one ended, is continuous in value, rate and
//! acceleration (C2).

use nalgebra::{Rotation3, Vector3};

/// The minimum-jerk time scaling s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ on τ ∈ [0, 1] and its first two
/// derivatives with respect to τ; τ outside [0, 1] is clamped (at rest at either end).
pub fn min_jerk(tau: f64) -> (f64, f64, f64) {
    if tau <= 0.0 {
        return (0.0, 0.0, 0.0);
    }
    if tau >= 1.0 {
        return (1.0, 0.0, 0.0);
    }
    let t2 = tau * tau;
    let t3 = t2 * tau;
    let s = t3 * (10.0 + tau * (-15.0 + 6.0 * tau));
    let ds = 30.0 * t2 * (1.0 - tau) * (1.0 - tau);
    let dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau);
    (s, ds, dds)
}

/// The scaling of a segment over [t0, t0 + duration] at time t: s, ṡ, s̈ (per second).
pub fn scaling(t: f64, t0: f64, duration: f64) -> (f64, f64, f64) {
    if duration <= 0.0 {
        return if t >= t0 {
            (1.0, 0.0, 0.0)
        } else {
            (0.0, 0.0, 0.0)
        };
    }
    let (s, ds, dds) = min_jerk((t - t0) / duration);
    (s, ds / duration, dds / (duration * duration))
}

/// A hand pose target of a segment: position and orientation, base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseTarget {
    /// Tool-centre position, m.
    pub position: Vector3<f64>,
    /// Tool orientation.
    pub rotation: Rotation3<f64>,
}

/// A pose and its first two derivatives at one instant, base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseState {
    /// Position, m.
    pub position: Vector3<f64>,
    /// Orientation.
    pub rotation: Rotation3<f64>,
    /// Linear velocity, m/s.
    pub velocity: Vector3<f64>,
    /// Angular velocity, rad/s.
    pub angular_velocity: Vector3<f64>,
    /// Linear acceleration, m/s².
    pub acceleration: Vector3<f64>,
    /// Angular acceleration, rad/s².
    pub angular_acceleration: Vector3<f64>,
}

/// A min-jerk move from one pose to another over [t0, t1]: straight line in position,
/// slerp (about the fixed axis of R0ᵀ·R1) in orientation, both with the same scaling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseSegment {
    /// Start time, s.
    pub t0: f64,
    /// End time, s.
    pub t1: f64,
    /// The pose at t0.
    pub from: PoseTarget,
    /// The pose at t1.
    pub to: PoseTarget,
    /// Rotation vector of R0ᵀ·R1 (in the start frame).
    rotvec: Vector3<f64>,
}

impl PoseSegment {
    /// A move from `from` at t0 to `to` at t1 (a hold when they are equal).
    pub fn new(t0: f64, t1: f64, from: PoseTarget, to: PoseTarget) -> PoseSegment {
        let rel = from.rotation.inverse() * to.rotation;
        PoseSegment {
            t0,
            t1,
            from,
            to,
            rotvec: rel.scaled_axis(),
        }
    }

    /// The pose, twist and acceleration at t (clamped to the segment).
    ///
    /// R(t) = R0·Exp(s(t)·φ): its angular velocity in the base frame is ṡ·R0·φ (the axis is
    /// fixed), its angular acceleration s̈·R0·φ.
    pub fn at(&self, t: f64) -> PoseState {
        let (s, ds, dds) = scaling(t, self.t0, self.t1 - self.t0);
        let dp = self.to.position - self.from.position;
        let axis_base = self.from.rotation * self.rotvec;
        PoseState {
            position: self.from.position + dp * s,
            rotation: self.from.rotation * Rotation3::new(self.rotvec * s),
            velocity: dp * ds,
            angular_velocity: axis_base * ds,
            acceleration: dp * dds,
            angular_acceleration: axis_base * dds,
        }
    }
}

/// A min-jerk ramp of a scalar (the grip force) from `from` at t0 to `to` at t1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RampSegment {
    /// Start time, s.
    pub t0: f64,
    /// End time, s.
    pub t1: f64,
    /// Value at t0.
    pub from: f64,
    /// Value at t1.
    pub to: f64,
}

impl RampSegment {
    /// Value, rate and second derivative at t (clamped to the segment).
    pub fn at(&self, t: f64) -> (f64, f64, f64) {
        let (s, ds, dds) = scaling(t, self.t0, self.t1 - self.t0);
        let d = self.to - self.from;
        (self.from + d * s, d * ds, d * dds)
    }
}

/// The segment of `segments` (sorted by t0, contiguous) that holds t: the last one starting
/// at or before t, or the first.
pub fn find<T>(segments: &[T], t: f64, t0: impl Fn(&T) -> f64) -> Option<&T> {
    let i = segments.partition_point(|s| t0(s) <= t);
    segments.get(i.saturating_sub(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_jerk_ends_at_rest_and_derivatives_match() {
        assert_eq!(min_jerk(0.0), (0.0, 0.0, 0.0));
        assert_eq!(min_jerk(1.0), (1.0, 0.0, 0.0));
        assert_eq!(min_jerk(-1.0), (0.0, 0.0, 0.0));
        assert_eq!(min_jerk(2.0), (1.0, 0.0, 0.0));
        let (s, ds, _) = min_jerk(0.5);
        assert!((s - 0.5).abs() < 1e-15);
        assert!((ds - 1.875).abs() < 1e-12);
        let h = 1e-6;
        for k in 1..100 {
            let tau = k as f64 / 100.0;
            let (_, ds, dds) = min_jerk(tau);
            let fd1 = (min_jerk(tau + h).0 - min_jerk(tau - h).0) / (2.0 * h);
            let fd2 = (min_jerk(tau + h).1 - min_jerk(tau - h).1) / (2.0 * h);
            assert!((fd1 - ds).abs() < 1e-8, "tau {tau}: {fd1} vs {ds}");
            assert!((fd2 - dds).abs() < 1e-7, "tau {tau}: {fd2} vs {dds}");
        }
    }

    #[test]
    fn slerp_segment_angular_velocity_is_the_derivative_of_the_rotation() {
        let from = PoseTarget {
            position: Vector3::new(0.1, 0.2, 0.3),
            rotation: Rotation3::from_euler_angles(0.3, -0.5, 1.1),
        };
        let to = PoseTarget {
            position: Vector3::new(0.4, -0.1, 0.5),
            rotation: Rotation3::from_euler_angles(-1.2, 0.4, 0.2),
        };
        let seg = PoseSegment::new(1.0, 5.0, from, to);
        assert!((seg.at(1.0).rotation.matrix() - from.rotation.matrix()).amax() < 1e-12);
        assert!((seg.at(5.0).rotation.matrix() - to.rotation.matrix()).amax() < 1e-12);
        let h = 1e-5;
        for k in 1..40 {
            let t = 1.0 + 0.1 * k as f64;
            let a = seg.at(t - h);
            let b = seg.at(t + h);
            // ω from R(t+h)·R(t−h)ᵀ = Exp(2h·ω), whose skew part is sin(2h|ω|)·[ω/|ω|]×
            // (acos-based logs lose precision at such small angles).
            let m = (b.rotation * a.rotation.inverse()).into_inner();
            let w = Vector3::new(
                m[(2, 1)] - m[(1, 2)],
                m[(0, 2)] - m[(2, 0)],
                m[(1, 0)] - m[(0, 1)],
            ) / (4.0 * h);
            let st = seg.at(t);
            assert!((w - st.angular_velocity).amax() < 1e-7, "t {t}");
            let dw = (b.angular_velocity - a.angular_velocity) / (2.0 * h);
            assert!((dw - st.angular_acceleration).amax() < 1e-6, "t {t}");
            let v = (b.position - a.position) / (2.0 * h);
            assert!((v - st.velocity).amax() < 1e-8, "t {t}");
        }
    }
}
