//! Exact discretisations used by the SAC core: the first-order reference model with a zero- or
//! first-order hold of its input, the σ-leak of the integral gain, and the filtered difference
//! that stands in for the derivative of the PD compensator H(s).

/// φ₁(x) = (eˣ − 1)/x, with φ₁(0) = 1 (series near 0, no cancellation).
pub(crate) fn phi1(x: f64) -> f64 {
    if x.abs() < 1e-4 {
        1.0 + x * (0.5 + x * (1.0 / 6.0 + x / 24.0))
    } else {
        x.exp_m1() / x
    }
}

/// φ₂(x) = (eˣ − 1 − x)/x², with φ₂(0) = 1/2.
pub(crate) fn phi2(x: f64) -> f64 {
    if x.abs() < 1e-3 {
        0.5 + x * (1.0 / 6.0 + x * (1.0 / 24.0 + x / 120.0))
    } else {
        (x.exp_m1() - x) / (x * x)
    }
}

/// Coefficients of the exact step of ẋ = a·x + b·u over h:
///
/// ```text
/// x(t+h) = Φ·x(t) + b·(g0·u(t) + g1·(u(t+h) − u(t)))
/// Φ = e^{a h},  g0 = ∫₀ʰ e^{a s} ds = h·φ₁(a h),  g1 = ∫₀ʰ e^{a(h−τ)}·τ/h dτ = h·φ₂(a h)
/// ```
///
/// With g1 used, the step is exact for an input linear over the period (first-order hold);
/// with g1 = 0 it is the zero-order-hold step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct HoldStep {
    pub phi: f64,
    pub g0: f64,
    pub g1: f64,
}

impl HoldStep {
    pub(crate) fn new(a: f64, h: f64) -> Self {
        let x = a * h;
        HoldStep {
            phi: x.exp(),
            g0: h * phi1(x),
            g1: h * phi2(x),
        }
    }
}

/// The exact step of K̇ = F − σ·K over h with F held: K(t+h) = λ·K(t) + μ·F,
/// λ = e^{−σh}, μ = h·φ₁(−σh) (= h when σ = 0).
pub(crate) fn leak_step(sigma: f64, h: f64) -> (f64, f64) {
    let x = -sigma * h;
    (x.exp(), h * phi1(x))
}

/// The derivative of H(s) = D·s + K as the filtered difference s/(τ_f·s + 1), discretised by
/// backward Euler: ṡ_k = (τ_f·ṡ_{k−1} + s_k − s_{k−1}) / (τ_f + h). Its pole τ_f/(τ_f + h)
/// lies in [0, 1) for every τ_f ≥ 0 (τ_f = 0 is the plain backward difference), so it never
/// rings; the price is a delay of about τ_f + h/2.
/// Returns (weight of the old derivative, weight of the new difference).
pub(crate) fn derivative_filter(tau: f64, h: f64) -> (f64, f64) {
    (tau / (tau + h), 1.0 / (tau + h))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hold coefficients against the closed forms, away from and near a·h = 0.
    #[test]
    fn hold_coefficients_match_the_closed_forms() {
        for &(a, h) in &[(-2.0, 0.01), (-2.0, 1e-7), (-50.0, 0.02), (-0.001, 0.01)] {
            let s = HoldStep::new(a, h);
            // References by expm1 (accurate to a few ulps for g0; g1 still cancels for tiny
            // a·h, hence the looser tolerance there).
            let g0 = (a * h).exp_m1() / a;
            let g1 = ((a * h).exp_m1() - a * h) / (a * a * h);
            assert!((s.phi - (a * h).exp()).abs() < 1e-15);
            assert!((s.g0 - g0).abs() <= 1e-12 * g0.abs().max(1e-12), "{a} {h}");
            let tol = if (a * h).abs() < 1e-3 { 1e-6 } else { 1e-10 };
            assert!(
                (s.g1 - g1).abs() <= tol * g1.abs(),
                "{a} {h}: {} {g1}",
                s.g1
            );
        }
        let s = HoldStep::new(0.0, 0.01);
        assert_eq!((s.phi, s.g0, s.g1), (1.0, 0.01, 0.005));
    }

    /// A first-order hold step is exact for a ramp input: compare with the analytic solution of
    /// ẋ = a x + u, u = 2 + 3t.
    #[test]
    fn first_order_hold_is_exact_for_a_ramp() {
        let (a, h) = (-2.0, 0.01);
        let s = HoldStep::new(a, h);
        let u = |t: f64| 2.0 + 3.0 * t;
        // x(t) = c e^{at} + p + q t with a p + q = -2... particular solution of ẋ = a x + 2 + 3t:
        // q = -3/a, p = (q - 2)/a.
        let q = -3.0 / a;
        let p = (q - 2.0) / a;
        let x0 = 0.7;
        let c = x0 - p;
        let exact = |t: f64| c * (a * t).exp() + p + q * t;
        let mut x = x0;
        for k in 0..500 {
            let t = k as f64 * h;
            x = s.phi * x + s.g0 * u(t) + s.g1 * (u(t + h) - u(t));
        }
        assert!((x - exact(5.0)).abs() < 1e-12, "{x} vs {}", exact(5.0));
    }
}
