//! The SAC conditions (Section 4 of the paper) on the compensated nominal plant of every
//! subsystem of both arms, with the shipped parameters, checked numerically; and why the
//! channel map is needed.

use nalgebra::{Complex, Matrix2, SMatrix};
use pneumarm_sac::model::{check_conditions, paper_inequalities, r_tilde, LinearModel};
use pneumarm_sac::{ChannelMap, SacConfig, Side, SubsystemParams, KGF_PER_CM2_PA};

fn all_subsystems() -> Vec<(
    String,
    Option<SubsystemParams<1, 3>>,
    Option<SubsystemParams<2, 6>>,
)> {
    let cfg = SacConfig::shipped()
        .with_paper_lead()
        .without_friction_compensation();
    let mut v = Vec::new();
    for arm in Side::BOTH {
        let a = cfg.arm(arm);
        v.push((format!("{}.s1", arm.name()), Some(a.s1), None));
        for (k, p) in a.s2_to_s4.iter().enumerate() {
            v.push((format!("{}.s{}", arm.name(), k + 2), None, Some(*p)));
        }
    }
    v
}

fn fmt_c(z: &[Complex<f64>]) -> String {
    z.iter()
        .map(|c| format!("{:.3}{:+.3}i", c.re, c.im))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The uncompensated plant has C·B = 0 (relative degree 2 in every channel, C·A·B = M̃⁻¹R̃
/// invertible): Conditions 2 and 3 fail, as the paper says.
#[test]
fn uncompensated_plant_has_relative_degree_two() {
    for (name, s1, s2) in all_subsystems() {
        let (cb, cab) = match (s1, s2) {
            (Some(p), _) => {
                let r = check_conditions(&p);
                (r.cb_plant, r.cab_plant)
            }
            (_, Some(p)) => {
                let r = check_conditions(&p);
                (r.cb_plant, r.cab_plant)
            }
            _ => unreachable!(),
        };
        assert_eq!(cb.amax(), 0.0, "{name}: CB = {cb}");
        let det = cab.determinant();
        assert!(det.abs() > 1e-6, "{name}: CAB singular: {cab}");
    }
}

/// Conditions 1 (minimum phase), 2 (relative degree 1 per channel), 3 (CB > 0), 4(i)
/// (det [[A, B], [C, 0]] ≠ 0) and 4(iii) (Q₁₁ clear of 1/λ(A_r)) of the compensated nominal
/// plant, every subsystem of both arms, with the zeros cross-checked: they are the roots of
/// det(D_H s + K_H) (−100 twice for j ≥ 2, −1000 for j = 1), and the Rosenbrock matrix is
/// singular there and regular elsewhere.
#[test]
fn compensated_plant_meets_sac_conditions_for_both_arms() {
    for (name, s1, s2) in all_subsystems() {
        let (r, comp) = match (s1, s2) {
            (Some(p), _) => (
                check_conditions(&p),
                LinearModel::plant(&p.nominal)
                    .mapped(&p.map)
                    .compensated(&p.compensator.k, &p.compensator.d_s),
            ),
            (_, Some(p)) => (
                check_conditions(&p),
                LinearModel::plant(&p.nominal)
                    .mapped(&p.map)
                    .compensated(&p.compensator.k, &p.compensator.d_s),
            ),
            _ => unreachable!(),
        };
        println!(
            "{name}: CB = {:?}, eig sym(CB) = {:?}, zeros = [{}], poles = [{}], \
             det[[A,B],[C,0]] = {:.4e} (Hadamard ratio {:.3e}), eig Q11 = [{}]",
            r.cb.as_slice(),
            r.cb_sym_eigenvalues,
            fmt_c(&r.zeros),
            fmt_c(&r.poles),
            r.system_det.0,
            r.system_det.1,
            fmt_c(&r.q11_eigenvalues),
        );
        assert!(r.relative_degree_one, "{name}: Condition 2");
        assert!(
            r.cb_positive,
            "{name}: Condition 3: {:?}",
            r.cb_sym_eigenvalues
        );
        assert!(r.minimum_phase, "{name}: Condition 1: {:?}", r.zeros);
        assert!(r.system_matrix_regular, "{name}: Condition 4(i)");
        assert!(r.q11_clear_of_reference, "{name}: Condition 4(iii)");
        assert!(r.all_hold());
        // The zeros are those of det(D_H s + K_H).
        let expect: &[f64] = if comp.inputs() == 1 {
            &[-1000.0]
        } else {
            &[-100.0, -100.0]
        };
        assert_eq!(r.zeros.len(), expect.len(), "{name}");
        for z in &r.zeros {
            // A double zero: eigenvalues of a defective matrix split by ~sqrt(eps).
            assert!(
                (z - Complex::new(expect[0], 0.0)).norm() < 1e-4 * 100.0,
                "{name}: {z}"
            );
            let at_zero = comp.rosenbrock_det(*z).norm();
            let elsewhere = comp.rosenbrock_det(Complex::new(-3.0, 1.0)).norm();
            assert!(
                at_zero < 1e-6 * elsewhere,
                "{name}: {at_zero} vs {elsewhere}"
            );
        }
        // With the paper's H, CB is diagonal: the compensated channels are decoupled at high
        // frequency.
        let off: f64 = (0..r.cb.nrows())
            .flat_map(|i| (0..r.cb.ncols()).map(move |j| (i, j)))
            .filter(|(i, j)| i != j)
            .map(|(i, j)| r.cb[(i, j)].abs())
            .fold(0.0, f64::max);
        assert!(
            off <= 1e-12 * r.cb.amax(),
            "{name}: CB not diagonal: {}",
            r.cb
        );
    }
}

/// In our own coordinates (y = [θ_b, θ_r], u = [ΔPc1, ΔPc2]) the paper's H makes C·B_c
/// indefinite (eigenvalues of the symmetric part of both signs): Condition 3 fails, so the
/// controller must work in the paper's coordinates. Every signed-permutation pair (T_y, T_u)
/// that passes is one of eight, all related by the symmetries of the differential; the two
/// that keep the paper's output order are [`ChannelMap::paper`] and
/// [`ChannelMap::paper_alternative`].
#[test]
fn paper_compensator_needs_the_paper_coordinates() {
    let p = SacConfig::shipped()
        .with_paper_lead()
        .without_friction_compensation()
        .left
        .s2_to_s4[0];
    let mut ours = p;
    ours.map = ChannelMap::identity();
    let r = check_conditions(&ours);
    println!(
        "our coordinates: CB = {}, eig sym = {:?}",
        r.cb, r.cb_sym_eigenvalues
    );
    assert!(!r.cb_positive);
    assert!(r.cb_sym_eigenvalues[0] < 0.0 && r.cb_sym_eigenvalues[1] > 0.0);
    assert!(ours.validate().is_err());

    let signed_perms: Vec<Matrix2<f64>> = {
        let mut v = Vec::new();
        for swap in [false, true] {
            for s0 in [1.0, -1.0] {
                for s1 in [1.0, -1.0] {
                    let p = if swap {
                        Matrix2::new(0.0, 1.0, 1.0, 0.0)
                    } else {
                        Matrix2::identity()
                    };
                    v.push(Matrix2::from_diagonal(&nalgebra::Vector2::new(s0, s1)) * p);
                }
            }
        }
        v
    };
    let mut passing = Vec::new();
    for ty in &signed_perms {
        for tu in &signed_perms {
            let mut q = p;
            q.map = ChannelMap {
                output: *ty,
                input: *tu,
            };
            // Robust to the inertias: try very different ones.
            let robust = [[1.0, 1.0], [10.0, 0.1], [0.01, 3.0]].iter().all(|m| {
                q.nominal.inertia_kg_m2 = nalgebra::Vector2::new(m[0], m[1]);
                check_conditions(&q).cb_positive
            });
            if robust {
                passing.push((*ty, *tu));
            }
        }
    }
    assert_eq!(passing.len(), 8);
    for m in [ChannelMap::paper(), ChannelMap::paper_alternative()] {
        assert!(passing.contains(&(m.output, m.input)));
    }
}

/// The printed B of eq. (15), [[−b1, b1], [b2, b2]] on (θ_r', θ_b) rows (cut to
/// [[−b1, 0], [b2, b2]] in the text), and inequalities (17) are what our eq. (14) gives in
/// the paper's coordinates; the paper's H satisfies every inequality of (17).
#[test]
fn paper_model_and_inequalities_follow_from_our_model_in_paper_coordinates() {
    let map = ChannelMap::paper();
    let ar = 2.5e-4;
    let (mr, mb) = (0.5, 2.8);
    let m_inv_r = |m: SMatrix<f64, 2, 2>| {
        // T_y M̃⁻¹ R̃ T_u with M̃ = diag(m_b, m_r) in our order.
        map.output * Matrix2::new(1.0 / mb, 0.0, 0.0, 1.0 / mr) * m * map.input
    };
    let b = m_inv_r(r_tilde::<2>(ar));
    let (b1, b2) = (ar / mr * 1.0, ar / mb * 1.0);
    let printed = Matrix2::new(-b1, b1, b2, b2);
    assert!((b - printed).amax() < 1e-15, "{b} vs {printed}");

    let p = SacConfig::shipped()
        .with_paper_lead()
        .without_friction_compensation()
        .right
        .s2_to_s4[1];
    let ineq = paper_inequalities(&p.compensator.k, &p.compensator.d_s);
    for (name, value, holds) in ineq {
        println!(
            "(17) {name}: {value:.3e} {}",
            if holds { "holds" } else { "FAILS" }
        );
        assert!(holds, "{name} = {value}");
    }
    // d3 − d1 > 0 and d2 d3 − d1 d4 > 0 are the (1,1) entry and the determinant of B·D_H > 0
    // with this B: the paper checked Condition 3 in exactly these coordinates.
    let bd = printed * p.compensator.d_s;
    assert!(bd[(0, 0)] > 0.0 && bd.determinant() > 0.0);
    let _ = KGF_PER_CM2_PA;
}

/// The loader refuses a compensator that breaks a condition, naming the key: D_H with the
/// wrong sign (C·B negative definite, Condition 3), and a K_H making
/// det(D_H s + K_H) = −0.0072 s² + 2 (zeros ±16.7, Condition 1), on the shipped lead.
#[test]
fn loader_rejects_a_compensator_that_breaks_the_conditions() {
    let yaml = pneumarm_sac::params::DEFAULT_YAML.replace(
        "s3: {k: [-1.0, 1.0, 1.0, 1.0], d_s: [-0.06, 0.06, 0.06, 0.06]}",
        "s3: {k: [-1.0, 1.0, 1.0, 1.0], d_s: [0.06, -0.06, -0.06, -0.06]}",
    );
    let err = SacConfig::from_yaml(&yaml).unwrap_err().to_string();
    println!("{err}");
    assert!(
        err.contains("compensator.s3") && err.contains("Condition 3"),
        "{err}"
    );

    let yaml = pneumarm_sac::params::DEFAULT_YAML.replace(
        "s2: {k: [-1.0, 1.0, 1.0, 1.0], d_s: [-0.06, 0.06, 0.06, 0.06]}",
        "s2: {k: [1.0, 1.0, -1.0, 1.0], d_s: [-0.06, 0.06, 0.06, 0.06]}",
    );
    let err = SacConfig::from_yaml(&yaml).unwrap_err().to_string();
    println!("{err}");
    assert!(
        err.contains("compensator.s2") && err.contains("Condition 1"),
        "{err}"
    );
}
