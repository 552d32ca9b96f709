//! The nominal linear model of a joint subsystem and the four conditions of SAC on it.
//!
//! From eqs. (8)–(14) without the disturbance w(t), in our ordering (see `DERIVATION.md`):
//!
//! ```text
//! x = [θ, θ̇]  (j = 1)   or  [θ_b, θ_r, θ̇_b, θ̇_r]  (j ≥ 2),   u = ΔPc or [ΔPc1, ΔPc2],  y = θ
//! ẋ = A x + B u,  y = C x
//! A = [[0, I], [0, −M̃⁻¹V]],  B = [[0], [M̃⁻¹R̃]],  C = [I, 0]
//! R̃ = A·r          (j = 1)
//! R̃ = A·r·[[1, 1], [−1, 1]]   (j ≥ 2: τ_b = τ_s1 + τ_s2, τ_r = τ_s2 − τ_s1)
//! ```
//!
//! CB = 0: the relative degree is 2 (Conditions 2 and 3 fail). The PD compensator
//! H(s) = D_H·s + K_H in series (u = H(s)·v) gives G(s)H(s) = C(sI − A)⁻¹(B K_H + A B D_H)
//! because CB = 0, so the compensated plant is (A, B K_H + A B D_H, C) on the same state,
//! with high-frequency gain C·B_c = M̃⁻¹R̃·D_H.
//!
//! Everything here is for analysis (parameter checks and tests), not for the control step; it
//! uses dynamic matrices. Inputs are in the SAC's unit, kgf/cm², outputs in rad.

use crate::params::{ChannelMap, NominalPlant, SubsystemParams};
use crate::KGF_PER_CM2_PA;
use nalgebra::{Complex, DMatrix, SMatrix};

/// A continuous-time linear model ẋ = A x + B u, y = C x (n states, m inputs and outputs).
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    /// A, n×n.
    pub a: DMatrix<f64>,
    /// B, n×m.
    pub b: DMatrix<f64>,
    /// C, m×n.
    pub c: DMatrix<f64>,
}

/// R̃ of eq. (14) in our ordering, N·m per Pa: A·r (j = 1) or A·r·[[1, 1], [−1, 1]] (j ≥ 2).
pub fn r_tilde<const M: usize>(torque_per_pa: f64) -> SMatrix<f64, M, M> {
    SMatrix::from_fn(|i, j| {
        if i == 1 && j == 0 {
            -torque_per_pa
        } else {
            torque_per_pa
        }
    })
}

fn to_dmatrix<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_fn(R, C, |i, j| m[(i, j)])
}

impl LinearModel {
    /// The nominal plant in our coordinates, input ΔPc in kgf/cm².
    pub fn plant<const M: usize>(nominal: &NominalPlant<M>) -> Self {
        let n = 2 * M;
        let r = r_tilde::<M>(nominal.twin_cylinder_torque_per_pa_nm_per_pa) * KGF_PER_CM2_PA;
        let mut a = DMatrix::zeros(n, n);
        let mut b = DMatrix::zeros(n, M);
        let mut c = DMatrix::zeros(M, n);
        for i in 0..M {
            let m = nominal.inertia_kg_m2[i];
            a[(i, M + i)] = 1.0;
            a[(M + i, M + i)] = -nominal.viscous_nm_s_per_rad[i] / m;
            for j in 0..M {
                b[(M + i, j)] = r[(i, j)] / m;
            }
            c[(i, i)] = 1.0;
        }
        LinearModel { a, b, c }
    }

    /// The plant as the SAC sees it: y_p = T_y·y, u = T_u·u_p, i.e. (A, B·T_u, T_y·C).
    pub fn mapped<const M: usize>(&self, map: &ChannelMap<M>) -> Self {
        LinearModel {
            a: self.a.clone(),
            b: &self.b * to_dmatrix(&map.input),
            c: to_dmatrix(&map.output) * &self.c,
        }
    }

    /// The plant with H(s) = D·s + K in series at its input: (A, B·K + A·B·D, C). Valid when
    /// C·B = 0 (checked by the caller through [`LinearModel::cb`] of the uncompensated plant).
    pub fn compensated<const M: usize>(
        &self,
        k: &SMatrix<f64, M, M>,
        d: &SMatrix<f64, M, M>,
    ) -> Self {
        LinearModel {
            a: self.a.clone(),
            b: &self.b * to_dmatrix(k) + &self.a * &self.b * to_dmatrix(d),
            c: self.c.clone(),
        }
    }

    /// Number of states.
    pub fn states(&self) -> usize {
        self.a.nrows()
    }

    /// Number of inputs (= outputs).
    pub fn inputs(&self) -> usize {
        self.b.ncols()
    }

    /// The first Markov parameter C·B (the high-frequency gain of a relative-degree-1 plant).
    pub fn cb(&self) -> DMatrix<f64> {
        &self.c * &self.b
    }

    /// C·A·B (the high-frequency gain of a relative-degree-2 plant).
    pub fn cab(&self) -> DMatrix<f64> {
        &self.c * &self.a * &self.b
    }

    /// The system matrix [[A, B], [C, 0]] of Condition 4.
    pub fn system_matrix(&self) -> DMatrix<f64> {
        let (n, m) = (self.states(), self.inputs());
        let mut s = DMatrix::zeros(n + m, n + m);
        s.view_mut((0, 0), (n, n)).copy_from(&self.a);
        s.view_mut((0, n), (n, m)).copy_from(&self.b);
        s.view_mut((n, 0), (m, n)).copy_from(&self.c);
        s
    }

    /// det [[sI − A, −B], [C, 0]] at a complex s: zero exactly at the transmission zeros.
    pub fn rosenbrock_det(&self, s: Complex<f64>) -> Complex<f64> {
        let (n, m) = (self.states(), self.inputs());
        let mut r = DMatrix::<Complex<f64>>::zeros(n + m, n + m);
        for i in 0..n {
            for j in 0..n {
                let eye = if i == j { s } else { Complex::new(0.0, 0.0) };
                r[(i, j)] = eye - Complex::new(self.a[(i, j)], 0.0);
            }
            for j in 0..m {
                r[(i, n + j)] = Complex::new(-self.b[(i, j)], 0.0);
            }
        }
        for i in 0..m {
            for j in 0..n {
                r[(n + i, j)] = Complex::new(self.c[(i, j)], 0.0);
            }
        }
        r.determinant()
    }

    /// The transmission zeros of a plant with C·B invertible (relative degree 1 in every
    /// channel): the eigenvalues of the zero dynamics (I − B(CB)⁻¹C)·A restricted to ker C.
    /// `None` if C·B is singular. Here C = T_y·[I, 0], so ker C is spanned by the rate
    /// coordinates and the restriction is the lower-right block.
    pub fn transmission_zeros(&self) -> Option<Vec<Complex<f64>>> {
        let (n, m) = (self.states(), self.inputs());
        let cb_inv = self.cb().try_inverse()?;
        let p = DMatrix::identity(n, n) - &self.b * cb_inv * &self.c;
        let pa = p * &self.a;
        let az = pa.view((m, m), (n - m, n - m)).into_owned();
        Some(az.complex_eigenvalues().iter().copied().collect())
    }

    /// The poles: eigenvalues of A.
    pub fn poles(&self) -> Vec<Complex<f64>> {
        self.a.complex_eigenvalues().iter().copied().collect()
    }
}

/// The four conditions of SAC (Section 4 of the paper) evaluated on the compensated nominal
/// plant of one subsystem, in the SAC's channel coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct ConditionReport {
    /// C·B of the uncompensated plant (0: relative degree 2).
    pub cb_plant: DMatrix<f64>,
    /// C·A·B of the uncompensated plant (M̃⁻¹R̃ mapped).
    pub cab_plant: DMatrix<f64>,
    /// C·B_c of the compensated plant, rad/s per kgf/cm²: T_y·M̃⁻¹R̃·T_u·D_H.
    pub cb: DMatrix<f64>,
    /// Eigenvalues of the symmetric part of C·B_c, ascending.
    pub cb_sym_eigenvalues: Vec<f64>,
    /// Transmission zeros of the compensated plant (empty if C·B_c is singular).
    pub zeros: Vec<Complex<f64>>,
    /// Poles (eigenvalues of A).
    pub poles: Vec<Complex<f64>>,
    /// det [[A, B_c], [C, 0]] and the same divided by the product of its column norms
    /// (Hadamard's bound, so the ratio is scale-free in (0, 1]).
    pub system_det: (f64, f64),
    /// Eigenvalues of Q₁₁, the upper-left n×n block of [[A, B_c], [C, 0]]⁻¹ (Condition 4(iii)).
    pub q11_eigenvalues: Vec<Complex<f64>>,
    /// Condition 1: every transmission zero in the open left half-plane.
    pub minimum_phase: bool,
    /// Condition 2: relative degree 1 in every channel (C·B_c invertible), so det G(s)H(s) has
    /// relative degree m.
    pub relative_degree_one: bool,
    /// Condition 3: C·B_c > 0 (symmetric part positive definite).
    pub cb_positive: bool,
    /// Condition 4(i): det [[A, B_c], [C, 0]] ≠ 0.
    pub system_matrix_regular: bool,
    /// Condition 4(iii): no eigenvalue of Q₁₁ equals 1/λ for an eigenvalue λ of A_r.
    pub q11_clear_of_reference: bool,
}

impl ConditionReport {
    /// Conditions 1, 2, 3, 4(i) and 4(iii) all hold.
    pub fn all_hold(&self) -> bool {
        self.minimum_phase
            && self.relative_degree_one
            && self.cb_positive
            && self.system_matrix_regular
            && self.q11_clear_of_reference
    }
}

/// Evaluates the SAC conditions for one subsystem's parameters: its nominal plant, the channel
/// map, the compensator H and the reference model's A_r.
pub fn check_conditions<const M: usize, const Z: usize>(
    p: &SubsystemParams<M, Z>,
) -> ConditionReport {
    let plant = LinearModel::plant(&p.nominal).mapped(&p.map);
    let comp = plant.compensated(&p.compensator.k, &p.compensator.d_s);
    let cb = comp.cb();
    let scale = cb.amax().max(f64::MIN_POSITIVE);
    let sym = (&cb + cb.transpose()) * 0.5;
    let mut cb_sym_eigenvalues: Vec<f64> = sym.symmetric_eigenvalues().iter().copied().collect();
    cb_sym_eigenvalues.sort_by(f64::total_cmp);
    let det_cb = cb.determinant();
    let relative_degree_one = det_cb.is_finite() && det_cb.abs() > 1e-9 * scale.powi(M as i32);
    let cb_positive = cb_sym_eigenvalues
        .first()
        .is_some_and(|&l| l > 1e-9 * scale);
    let zeros = if relative_degree_one {
        comp.transmission_zeros().unwrap_or_default()
    } else {
        Vec::new()
    };
    // A zero within rounding of the imaginary axis counts as on it.
    let minimum_phase =
        relative_degree_one && zeros.iter().all(|z| z.re < -1e-9 * (1.0 + z.norm()));
    let s = comp.system_matrix();
    let det = s.determinant();
    let hadamard: f64 = s.column_iter().map(|c| c.norm()).product();
    let ratio = if hadamard > 0.0 { det / hadamard } else { 0.0 };
    let system_matrix_regular = ratio.is_finite() && ratio.abs() > 1e-12;
    let n = comp.states();
    let q11_eigenvalues: Vec<Complex<f64>> = match s.try_inverse() {
        Some(q) if system_matrix_regular => q
            .view((0, 0), (n, n))
            .into_owned()
            .complex_eigenvalues()
            .iter()
            .copied()
            .collect(),
        _ => Vec::new(),
    };
    let a_r = p.reference.a_r_per_s;
    let q11_clear_of_reference = system_matrix_regular
        && q11_eigenvalues
            .iter()
            .all(|mu| (mu - Complex::new(1.0 / a_r, 0.0)).norm() > 1e-9 * (1.0 / a_r).abs());
    ConditionReport {
        cb_plant: plant.cb(),
        cab_plant: plant.cab(),
        cb,
        cb_sym_eigenvalues,
        zeros,
        poles: comp.poles(),
        system_det: (det, ratio),
        q11_eigenvalues,
        minimum_phase,
        relative_degree_one,
        cb_positive,
        system_matrix_regular,
        q11_clear_of_reference,
    }
}

/// The inequalities (17) of the paper for a 2×2 compensator H(s) = [[d1 s + k1, d2 s + k2],
/// [d3 s + k3, d4 s + k4]]: (name, value, holds). (17) prints k1k4 − k3k2 < 0 twice; it is
/// listed once.
pub fn paper_inequalities(
    k: &SMatrix<f64, 2, 2>,
    d: &SMatrix<f64, 2, 2>,
) -> [(&'static str, f64, bool); 5] {
    let (k1, k2, k3, k4) = (k[(0, 0)], k[(0, 1)], k[(1, 0)], k[(1, 1)]);
    let (d1, d2, d3, d4) = (d[(0, 0)], d[(0, 1)], d[(1, 0)], d[(1, 1)]);
    let a = k1 * k4 - k3 * k2;
    let b = k1 * d4 + d1 * k4 - (k2 * d3 + d2 * k3);
    let c = d1 * d4 - d3 * d2;
    let e = d3 - d1;
    let f = d3 * d2 - d1 * d4;
    [
        ("k1 k4 - k3 k2 < 0", a, a < 0.0),
        ("k1 d4 + d1 k4 - (k2 d3 + d2 k3) < 0", b, b < 0.0),
        ("d1 d4 - d3 d2 < 0", c, c < 0.0),
        ("d3 - d1 > 0", e, e > 0.0),
        ("d3 d2 - d1 d4 > 0", f, f > 0.0),
    ]
}
