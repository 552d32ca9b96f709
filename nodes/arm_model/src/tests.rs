use super::*;

#[test]
fn builds_both_arms() {
    for side in Side::BOTH {
        let arm = ArmModel::from_description(side).unwrap();
        assert_eq!(
            arm.joint_names()[0],
            format!("{}shoulder_rot", side.prefix())
        );
    }
}

/// The signed-permutation fast path does exactly what the matrix would.
#[test]
fn fixed_rotation_fast_path_matches_matrix_products() {
    use crate::kinematics::FixedRot;
    use nalgebra::{Matrix3, Rotation3, Vector3};
    let perm = Matrix3::new(0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 0.0, -1.0, 0.0);
    let general = *Rotation3::from_euler_angles(0.3, -0.2, 1.1).matrix();
    let v = Vector3::new(0.7, -1.3, 2.9);
    let a = *Rotation3::from_euler_angles(-1.0, 0.4, 0.25).matrix();
    let x = a * Matrix3::from_diagonal(&Vector3::new(1.0, 2.0, 3.5)) * a.transpose();
    for (m, is_perm) in [(perm, true), (general, false), (Matrix3::identity(), true)] {
        let f = FixedRot::from_matrix(&m);
        assert_eq!(matches!(f, FixedRot::Perm { .. }), is_perm);
        assert_eq!(f.matrix(), m);
        assert!((f.mul_vec(&v) - m * v).amax() < 1e-15);
        assert!((f.tr_mul_vec(&v) - m.transpose() * v).amax() < 1e-15);
        assert!((f.right_mul(&a) - a * m).amax() < 1e-15);
        assert!((f.congruence(&x) - m * x * m.transpose()).amax() < 1e-14);
    }
}
