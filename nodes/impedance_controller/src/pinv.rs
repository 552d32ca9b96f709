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

/// The same J⁺ as [`weighted_damped`], applied to vectors without forming it, for the
/// control loop: one Cholesky factor of J·W·Jᵀ (+ λ²·I) and, for σ_min, inverse iteration
/// on that factor warm-started from the previous period's eigenvector (the smallest
/// eigenvalue moves little between 10 ms periods). Near a singularity that eigenvalue is far
/// below the others and the iteration converges in one or two solves; it stops when the
/// Rayleigh quotient changes by less than 1e-12 relative, or after 24 solves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PinvSolver {
    eigvec: nalgebra::Vector6<f64>,
}

impl Default for PinvSolver {
    fn default() -> Self {
        PinvSolver {
            eigvec: nalgebra::Vector6::repeat(1.0 / 6f64.sqrt()),
        }
    }
}

/// A factored J⁺ for one Jacobian.
#[derive(Debug, Clone, Copy)]
pub struct FactoredPinv {
    jw: SMatrix<f64, 6, DOF>,
    chol: Option<nalgebra::Cholesky<f64, nalgebra::Const<6>>>,
    /// λ² added (0 away from singularities).
    pub damping: f64,
    /// Smallest singular value of J·W^½.
    pub sigma_min: f64,
}

impl FactoredPinv {
    /// J⁺·v.
    pub fn apply(&self, v: &nalgebra::Vector6<f64>) -> JointVector {
        match &self.chol {
            Some(c) => self.jw.transpose() * c.solve(v),
            None => JointVector::zeros(),
        }
    }
}

impl PinvSolver {
    /// Factors J⁺ for `j` with the weights and damping schedule of [`weighted_damped`].
    pub fn factor(
        &mut self,
        j: &Jacobian,
        w: &JointVector,
        threshold: f64,
        max_damping: f64,
    ) -> FactoredPinv {
        let jw = SMatrix::<f64, 6, DOF>::from_fn(|r, c| j[(r, c)] * w[c]);
        let a = jw * j.transpose();
        let sigma_min = self.smallest_eigenvalue(&a).max(0.0).sqrt();
        let damping = if sigma_min < threshold {
            let r = sigma_min / threshold;
            (1.0 - r * r) * max_damping
        } else {
            0.0
        };
        let chol = if damping > 0.0 {
            (a + Matrix6::identity() * damping).cholesky()
        } else {
            a.cholesky()
        };
        FactoredPinv {
            jw,
            chol,
            damping,
            sigma_min,
        }
    }

    fn smallest_eigenvalue(&mut self, a: &Matrix6<f64>) -> f64 {
        // A is positive semi-definite; a tiny shift keeps the factor defined at an exact
        // singularity without moving the estimate measurably.
        let shift = 1e-14 * a.trace().max(f64::MIN_POSITIVE);
        let Some(c) = (a + Matrix6::identity() * shift).cholesky() else {
            return 0.0;
        };
        let mut v = self.eigvec;
        if v.iter().any(|x| !x.is_finite()) || v.norm() <= 0.5 {
            v = PinvSolver::default().eigvec;
        }
        let mut rq = v.dot(&(a * v));
        for _ in 0..24 {
            let x = c.solve(&v);
            let n = x.norm();
            if !(n.is_finite() && n > 0.0) {
                break;
            }
            v = x / n;
            let next = v.dot(&(a * v));
            let done = (next - rq).abs() <= 1e-12 * next.abs().max(f64::MIN_POSITIVE);
            rq = next;
            if done {
                break;
            }
        }
        self.eigvec = v;
        rq - shift
    }
}
