//! The arm model against Pinocchio, the outside reference for rigid-body kinematics and
//! dynamics: on the shipped URDF, at seeded random states of each arm, the tool pose, the tool
//! Jacobian (base axes), M(θ), g(θ), h(θ, θ̇) and the RNEA torque must agree within 1e-9
//! relative. Pinocchio (PyPI `pin`) is required: without it this test fails, it never skips.

mod support;

use nalgebra::{Matrix3, SMatrix, Vector3};
use pneumarm_model::{ArmModel, JointVector, Side, DOF};
use serde::Deserialize;

/// States per arm (the issue asks for at least 200).
const STATES: usize = 250;
const TOLERANCE: f64 = 1e-9;

#[derive(Deserialize)]
struct Reference {
    joint_names: Vec<String>,
    tool_frame: String,
    gravity: [f64; 3],
    pinocchio_version: String,
    states: Vec<State>,
}

#[derive(Deserialize)]
struct State {
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    tool_translation: [f64; 3],
    tool_rotation: [[f64; 3]; 3],
    jacobian: Vec<Vec<f64>>,
    mass_matrix: Vec<Vec<f64>>,
    gravity_torque: Vec<f64>,
    coriolis_centrifugal: Vec<f64>,
    rnea: Vec<f64>,
}

/// max |ours − theirs| / max(max |theirs|, tiny): a norm-wise relative error.
fn relative_error<const R: usize, const C: usize>(ours: &SMatrix<f64, R, C>, theirs: &SMatrix<f64, R, C>) -> f64 {
    let scale = theirs.amax().max(1e-300);
    (ours - theirs).amax() / scale
}

fn matrix<const R: usize, const C: usize>(rows: &[Vec<f64>]) -> SMatrix<f64, R, C> {
    assert_eq!(rows.len(), R);
    SMatrix::from_fn(|i, j| {
        assert_eq!(rows[i].len(), C);
        rows[i][j]
    })
}

fn vector(v: &[f64]) -> JointVector {
    assert_eq!(v.len(), DOF);
    JointVector::from_column_slice(v)
}

#[test]
fn arm_model_agrees_with_pinocchio_at_random_states() {
    support::require_python_modules(&["pinocchio", "numpy"]);
    let urdf = support::repo_path("urdf/pneumarm.urdf");
    let urdf_text = std::fs::read_to_string(&urdf).expect("read urdf/pneumarm.urdf");
    let scratch = support::scratch_dir("pinocchio");
    let mut report = Vec::new();
    for (side, arm_name, seed) in [(Side::Left, "left", 20261213u64), (Side::Right, "right", 20261214u64)] {
        let out = scratch.join(format!("{arm_name}.json"));
        let states = STATES.to_string();
        let seed = seed.to_string();
        support::run_python_script(
            "pin_reference.py",
            &[
                "--urdf".as_ref(),
                urdf.as_os_str(),
                "--arm".as_ref(),
                arm_name.as_ref(),
                "--states".as_ref(),
                states.as_ref(),
                "--seed".as_ref(),
                seed.as_ref(),
                "--out".as_ref(),
                out.as_os_str(),
            ],
        );
        let reference: Reference =
            serde_json::from_str(&std::fs::read_to_string(&out).expect("reference JSON")).expect("parse reference JSON");
        assert_eq!(reference.states.len(), STATES, "Pinocchio returned every state asked for");

        let mut arm = ArmModel::from_urdf_for_side(&urdf_text, side).expect("model from URDF");
        arm.set_gravity_vector(Vector3::from(reference.gravity));
        assert_eq!(arm.joint_names().as_slice(), reference.joint_names.as_slice(), "same joints, same order");
        assert_eq!(arm.frame_name(arm.tool_frame()), reference.tool_frame);

        let mut worst = [0.0f64; 6];
        for (k, s) in reference.states.iter().enumerate() {
            let (q, v, a) = (vector(&s.q), vector(&s.v), vector(&s.a));
            let (pose, jac) = arm.tool_pose_and_jacobian(&q);
            let their_r: Matrix3<f64> = matrix(&s.tool_rotation.map(|r| r.to_vec()));
            let their_p = Vector3::from(s.tool_translation);
            // Pose: translation relative to its size, rotation entries (already O(1)).
            let pose_err = relative_error(&pose.translation.vector, &their_p)
                .max((pose.rotation.matrix() - their_r).amax());
            let errors = [
                pose_err,
                relative_error(&jac, &matrix::<6, DOF>(&s.jacobian)),
                relative_error(&arm.mass_matrix(&q), &matrix::<DOF, DOF>(&s.mass_matrix)),
                relative_error(&arm.gravity(&q), &vector(&s.gravity_torque)),
                relative_error(&arm.coriolis_centrifugal(&q, &v), &vector(&s.coriolis_centrifugal)),
                relative_error(&arm.inverse_dynamics(&q, &v, &a), &vector(&s.rnea)),
            ];
            for (w, e) in worst.iter_mut().zip(errors) {
                *w = w.max(e);
            }
            let names = ["pose", "Jacobian", "M", "g", "h", "RNEA"];
            for (name, e) in names.iter().zip(errors) {
                assert!(
                    e <= TOLERANCE,
                    "{arm_name} arm, state {k} (q = {:?}): {name} differs from Pinocchio by {e:e} relative",
                    s.q
                );
            }
        }
        report.push(format!(
            "{arm_name}: {} states vs Pinocchio {}: worst relative error pose {:.1e}, J {:.1e}, M {:.1e}, g {:.1e}, h {:.1e}, RNEA {:.1e}",
            reference.states.len(),
            reference.pinocchio_version,
            worst[0],
            worst[1],
            worst[2],
            worst[3],
            worst[4],
            worst[5]
        ));
    }
    for line in report {
        println!("{line}");
    }
}
