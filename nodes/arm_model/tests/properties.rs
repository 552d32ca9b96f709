//! Properties the arm model must have whatever its parameters: they check the algorithms
//! against mechanics, not against a second implementation.

use nalgebra::{Matrix3, Vector3, Vector6};
use pneumarm_model::{ArmModel, IkOptions, JointVector, MassMatrix, Side, DOF};

/// A small seeded generator (SplitMix64): reproducible states without a dependency.
struct Rng(u64);

impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
    fn config(&mut self, arm: &ArmModel) -> JointVector {
        JointVector::from_fn(|i, _| {
            let l = arm.limits()[i];
            self.uniform(l.lower, l.upper)
        })
    }
    fn vector(&mut self, scale: f64) -> JointVector {
        JointVector::from_fn(|_, _| self.uniform(-scale, scale))
    }
}

fn arms() -> [(Side, ArmModel); 2] {
    Side::BOTH.map(|s| {
        (
            s,
            ArmModel::from_description(s).expect("shipped URDF builds"),
        )
    })
}

/// Rotation vector of R_b·R_aᵀ, for small differences of orientation.
fn rotation_difference(a: &Matrix3<f64>, b: &Matrix3<f64>) -> Vector3<f64> {
    pneumarm_model::rotation_vector(&(b * a.transpose()))
}

/// The Jacobian's columns are the derivatives of the tool pose: central differences of the
/// forward kinematics (step 1e-6 rad) match every column to 1e-8.
#[test]
fn jacobian_matches_finite_differences_of_forward_kinematics() {
    let mut rng = Rng(1);
    for (_, arm) in arms() {
        for _ in 0..50 {
            let q = rng.config(&arm);
            let j = arm.jacobian(&q);
            let h = 1e-6;
            for i in 0..DOF {
                let mut qp = q;
                let mut qm = q;
                qp[i] += h;
                qm[i] -= h;
                let (tp, tm) = (arm.tool_pose(&qp), arm.tool_pose(&qm));
                let v = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
                let w = rotation_difference(tm.rotation.matrix(), tp.rotation.matrix()) / (2.0 * h);
                let fd = Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z);
                let err = (fd - j.column(i)).amax();
                assert!(err < 1e-8, "column {i}: finite difference off by {err:e}");
            }
        }
    }
}

/// M(θ) is symmetric and positive definite at every state within the limits.
#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let mut rng = Rng(2);
    for (_, arm) in arms() {
        for _ in 0..500 {
            let m = arm.mass_matrix(&rng.config(&arm));
            assert!((m - m.transpose()).amax() < 1e-14 * m.amax());
            let eig = m.symmetric_eigenvalues();
            assert!(eig.min() > 0.0, "eigenvalues {eig:?}");
        }
    }
}

/// The mass matrix from CRBA is the one inside RNEA: RNEA(θ, 0, e_i) − g(θ) = column i of M,
/// and h, g are RNEA's velocity and gravity parts.
#[test]
fn crba_gravity_and_h_are_consistent_with_rnea() {
    let mut rng = Rng(3);
    let zero = JointVector::zeros();
    for (_, arm) in arms() {
        for _ in 0..100 {
            let q = rng.config(&arm);
            let qd = rng.vector(2.0);
            let m = arm.mass_matrix(&q);
            let g = arm.gravity(&q);
            assert!(
                (arm.inverse_dynamics(&q, &zero, &zero) - g).amax() < 1e-12 * g.amax().max(1.0)
            );
            for i in 0..DOF {
                let col = arm.inverse_dynamics(&q, &zero, &JointVector::ith(i, 1.0)) - g;
                assert!((col - m.column(i)).amax() < 1e-12);
            }
            let h = arm.coriolis_centrifugal(&q, &qd);
            let full = arm.inverse_dynamics(&q, &qd, &zero);
            assert!((full - g - h).amax() < 1e-12 * full.amax().max(1.0));
            // Forward dynamics inverts inverse dynamics.
            let qdd = rng.vector(5.0);
            let tau = arm.inverse_dynamics(&q, &qd, &qdd);
            let back = arm
                .forward_dynamics(&q, &qd, &tau)
                .expect("M positive definite");
            assert!((back - qdd).amax() < 1e-9);
        }
    }
}

/// The Coriolis matrix from the Christoffel symbols of M (derivatives by central differences)
/// reproduces h = C·θ̇, and Ṁ − 2C is skew-symmetric: the passivity property that adaptive
/// and impedance control rest on.
#[test]
fn mdot_minus_2c_is_skew_symmetric() {
    let mut rng = Rng(4);
    let eps = 1e-6;
    for (_, arm) in arms() {
        for _ in 0..20 {
            let q = rng.config(&arm);
            let qd = rng.vector(2.0);
            // dM[k] = ∂M/∂θ_k
            let dm: Vec<MassMatrix> = (0..DOF)
                .map(|k| {
                    let mut qp = q;
                    let mut qm = q;
                    qp[k] += eps;
                    qm[k] -= eps;
                    (arm.mass_matrix(&qp) - arm.mass_matrix(&qm)) / (2.0 * eps)
                })
                .collect();
            let mdot = (0..DOF).fold(MassMatrix::zeros(), |acc, k| acc + dm[k] * qd[k]);
            let c = MassMatrix::from_fn(|i, j| {
                (0..DOF)
                    .map(|k| 0.5 * (dm[k][(i, j)] + dm[j][(i, k)] - dm[i][(j, k)]) * qd[k])
                    .sum()
            });
            let h = arm.coriolis_centrifugal(&q, &qd);
            assert!((c * qd - h).amax() < 1e-7 * h.amax().max(1.0), "C·θ̇ = h");
            let n = mdot - 2.0 * c;
            assert!(
                (n + n.transpose()).amax() < 1e-7 * mdot.amax().max(1.0),
                "Ṁ − 2C skew"
            );
        }
    }
}

/// A passive, frictionless swing under gravity keeps its total energy: RK4 at 0.1 ms over 2 s
/// from rest at a raised pose, kinetic + potential energy constant to 1e-6 of the swing's
/// kinetic energy scale.
#[test]
fn passive_swing_conserves_energy() {
    for (_, arm) in arms() {
        let mut q = JointVector::from_column_slice(&[1.2, 0.3, 0.2, 0.9, -0.4, 0.5, 0.3]);
        let mut qd = JointVector::zeros();
        let tau = JointVector::zeros();
        let energy =
            |q: &JointVector, qd: &JointVector| arm.kinetic_energy(q, qd) + arm.potential_energy(q);
        let e0 = energy(&q, &qd);
        let dt = 1e-4;
        let f =
            |q: &JointVector, qd: &JointVector| (*qd, arm.forward_dynamics(q, qd, &tau).unwrap());
        let mut max_drift: f64 = 0.0;
        let mut max_kinetic: f64 = 0.0;
        for _ in 0..20_000 {
            let (k1q, k1v) = f(&q, &qd);
            let (k2q, k2v) = f(&(q + k1q * (dt / 2.0)), &(qd + k1v * (dt / 2.0)));
            let (k3q, k3v) = f(&(q + k2q * (dt / 2.0)), &(qd + k2v * (dt / 2.0)));
            let (k4q, k4v) = f(&(q + k3q * dt), &(qd + k3v * dt));
            q += (k1q + k2q * 2.0 + k3q * 2.0 + k4q) * (dt / 6.0);
            qd += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * (dt / 6.0);
            max_drift = max_drift.max((energy(&q, &qd) - e0).abs());
            max_kinetic = max_kinetic.max(arm.kinetic_energy(&q, &qd));
        }
        assert!(max_kinetic > 5.0, "the arm really swung ({max_kinetic} J)");
        assert!(
            max_drift < 1e-6 * max_kinetic,
            "energy drift {max_drift:e} J of {max_kinetic} J"
        );
    }
}

/// The right arm is the mirror of the left in the XZ plane: equal joint angles give mirrored
/// tool poses, and the same M, g and h.
#[test]
fn right_arm_mirrors_left() {
    let (left, right) = (
        ArmModel::from_description(Side::Left).unwrap(),
        ArmModel::from_description(Side::Right).unwrap(),
    );
    let mirror = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
    let mut rng = Rng(5);
    for _ in 0..100 {
        let q = rng.config(&left);
        let qd = rng.vector(2.0);
        let (pl, pr) = (left.tool_pose(&q), right.tool_pose(&q));
        assert!((mirror * pl.translation.vector - pr.translation.vector).amax() < 1e-12);
        assert!((mirror * pl.rotation.matrix() * mirror - pr.rotation.matrix()).amax() < 1e-12);
        assert!((left.mass_matrix(&q) - right.mass_matrix(&q)).amax() < 1e-12);
        assert!((left.gravity(&q) - right.gravity(&q)).amax() < 1e-11);
        assert!(
            (left.coriolis_centrifugal(&q, &qd) - right.coriolis_centrifugal(&q, &qd)).amax()
                < 1e-11
        );
    }
}

/// At zero angles the arm hangs straight down and Table 1's lengths add up: the tool centre is
/// at (0, L11 + L12, L13 − (L14 + L15 + L16 + L17 + L18)) with its z axis pointing down.
#[test]
fn zero_pose_matches_table_1() {
    let arm = ArmModel::from_description(Side::Left).unwrap();
    let p = arm.tool_pose(&JointVector::zeros());
    let expect = Vector3::new(
        0.0,
        0.225 + 0.176,
        0.810 - (0.140 + 0.517 + 0.430 + 0.140 + 0.082),
    );
    assert!(
        (p.translation.vector - expect).amax() < 1e-12,
        "{}",
        p.translation.vector
    );
    assert!((p.rotation.matrix().column(2) - Vector3::new(0.0, 0.0, -1.0)).amax() < 1e-12);
    let sensor = arm.frame_pose(
        &JointVector::zeros(),
        arm.frame_id("left_ft_sensor").unwrap(),
    );
    assert!((sensor.translation.vector.z - (0.810 - 0.140 - 0.517 - 0.430 - 0.140)).abs() < 1e-12);
}

/// The hands reach both sides of a 22 cm ball in front of the torso, pads flat against it
/// (the pad normal pointing at the ball's centre, tool x forward), within the joint limits,
/// across the space the ball-handling task uses: ball centre x 0.6–0.8 m, z 0.3–0.75 m.
#[test]
fn hands_reach_both_sides_of_the_ball_within_limits() {
    let radius = 0.11;
    let opts = IkOptions {
        max_iterations: 400,
        ..IkOptions::default()
    };
    for (side, arm) in arms() {
        let sign = if side == Side::Left { 1.0 } else { -1.0 };
        let z = Vector3::new(0.0, -sign, 0.0);
        let x = Vector3::x();
        let rot =
            nalgebra::Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, z.cross(&x), z]));
        let mut rng = Rng(6);
        for bx in [0.6, 0.7, 0.8] {
            for bz in [0.3, 0.45, 0.6, 0.75] {
                let target = nalgebra::IsometryMatrix3::from_parts(
                    nalgebra::Translation3::new(bx, sign * radius, bz),
                    rot,
                );
                // Damped least squares is local: try seeded starts until one converges.
                let sol = (0..40)
                    .find_map(|_| {
                        arm.inverse_kinematics(&target, &rng.config(&arm), &opts)
                            .ok()
                    })
                    .unwrap_or_else(|| {
                        panic!("{side:?} hand cannot reach the ball at x={bx}, z={bz}")
                    });
                assert!(arm.within_limits(&sol.q));
                let reached = arm.tool_pose(&sol.q);
                assert!((reached.translation.vector - target.translation.vector).norm() < 1e-6);
                assert!((reached.rotation.matrix().column(2) - z).norm() < 1e-6);
            }
        }
    }
}

/// The rotation vector is the inverse of the exponential map, also at tiny angles and near a
/// half turn.
#[test]
fn rotation_vector_inverts_the_exponential_map() {
    let mut rng = Rng(7);
    for k in 0..2000 {
        let axis = Vector3::new(
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
        )
        .normalize();
        let angle = match k % 4 {
            0 => rng.uniform(0.0, 1e-7),
            1 => std::f64::consts::PI - rng.uniform(0.0, 1e-7),
            _ => rng.uniform(0.0, std::f64::consts::PI),
        };
        let r = nalgebra::Rotation3::from_scaled_axis(axis * angle);
        let back = pneumarm_model::rotation_vector(r.matrix());
        let back_r = nalgebra::Rotation3::from_scaled_axis(back);
        assert!(
            (back_r.matrix() - r.matrix()).amax() < 1e-12,
            "angle {angle}"
        );
        if angle < std::f64::consts::PI - 1e-3 {
            assert!(
                (back - axis * angle).norm() < 1e-12 * angle.max(1.0),
                "angle {angle}"
            );
        }
    }
}

/// Asking for a joint that is not in the URDF, or a chain that is not one, is an error naming
/// it, not a panic.
#[test]
fn bad_chains_are_errors() {
    let urdf = pneumarm_description::URDF;
    let mut names = Side::Left.joint_names();
    names[3] = "left_elbow_typo".into();
    let refs: [&str; DOF] = std::array::from_fn(|i| names[i].as_str());
    let err = ArmModel::from_urdf_str(urdf, &refs, "base_link", "left_tool").unwrap_err();
    assert!(err.to_string().contains("left_elbow_typo"), "{err}");
    // Joints of both arms mixed: not a chain.
    let mut names = Side::Left.joint_names();
    names[1] = "right_shoulder_bend".into();
    let refs: [&str; DOF] = std::array::from_fn(|i| names[i].as_str());
    let err = ArmModel::from_urdf_str(urdf, &refs, "base_link", "left_tool").unwrap_err();
    assert!(
        matches!(err, pneumarm_model::ModelError::NotAChain { .. }),
        "{err}"
    );
    assert!(ArmModel::from_urdf_str("<robot", &refs, "base_link", "left_tool").is_err());
}
