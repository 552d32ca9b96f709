//! The weighted, damped pseudo-inverse of the hand Jacobian.

use nalgebra::{Matrix6, SMatrix};
use pneumarm_model::{Jacobian, JointVector, DOF};

/// J⁺ and the damping used to form it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PseudoInverse {
    /// J⁺, 7×6.
    pub matrix: SMatrix<f64, DOF, 6>,
    /// λ² added to J·W·Jᵀ (0 away from singularities).
    pub damping: f64,
    /// Smallest singular value of J·W^½.
    pub sigma_min: f64,
}

/// J⁺ = W·Jᵀ·(J·W·Jᵀ + λ²·I)⁻¹ with W = Q⁻¹ = diag(`w`): the joint rates of least Q-weighted
/// norm θ̇ᵀQθ̇ that give the task rate, exactly (λ = 0) while the smallest singular value σ of
/// J·W^½ stays above `threshold`; below it λ² = (1 − (σ/threshold)²)·`max_damping`, which keeps
/// the output bounded through a singularity (Nakamura's damping schedule).
pub fn weighted_damped(
    j: &Jacobian,
    w: &JointVector,
    threshold: f64,
    max_damping: f64,
) -> PseudoInverse {
    let jw = SMatrix::<f64, 6, DOF>::from_fn(|r, c| j[(r, c)] * w[c]);
    let a = jw * j.transpose();
    let eig = a.symmetric_eigenvalues();
    let sigma_min = eig.min().max(0.0).sqrt();
    let damping = if sigma_min < threshold {
        let r = sigma_min / threshold;
        (1.0 - r * r) * max_damping
    } else {
        0.0
    };
    let a = a + Matrix6::identity() * damping;
    let inv = a
        .cholesky()
        .map(|c| c.inverse())
        .unwrap_or_else(Matrix6::zeros);
    PseudoInverse {
        matrix: jw.transpose() * inv,
        damping,
        sigma_min,
    }
}
