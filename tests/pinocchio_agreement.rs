//! The arm model against Pinocchio, the outside reference for rigid-body kinematics and
//! dynamics: on the shipped URDF, at seeded random states of each arm, the tool pose, the tool
//! Jacobian (base axes), M(θ), g(θ), h(θ, θ̇) and the RNEA torque must agree within 1e-9
//! relative. Pinocchio (PyPI `pin`) is required: without it this test fails, it never skips.

use nalgebra::{Matrix3, SMatrix, Vector3};
use pneumarm_model::{ArmModel, JointVector, Side, DOF};
use pneumarm_testkit::{repo, scratch_dir};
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
fn relative_error<const R: usize, const C: usize>(
    ours: &SMatrix<f64, R, C>,
    theirs: &SMatrix<f64, R, C>,
) -> f64 {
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

/// Runs the Pinocchio reference on `urdf` for one arm and checks every state; returns a line
/// with the worst errors.
fn compare_with_pinocchio(
    urdf: &std::path::Path,
    side: Side,
    seed: u64,
    scratch: &std::path::Path,
) -> String {
    let arm_name = if side == Side::Left { "left" } else { "right" };
    let urdf_text = std::fs::read_to_string(urdf).expect("read URDF");
    let out = scratch.join(format!("{arm_name}-{seed}.json"));
    let states = STATES.to_string();
    let seed = seed.to_string();
    repo::run_python_script(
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
        serde_json::from_str(&std::fs::read_to_string(&out).expect("reference JSON"))
            .expect("parse reference JSON");
    assert_eq!(
        reference.states.len(),
        STATES,
        "Pinocchio returned every state asked for"
    );

    let mut arm = ArmModel::from_urdf_for_side(&urdf_text, side).expect("model from URDF");
    arm.set_gravity_vector(Vector3::from(reference.gravity));
    assert_eq!(
        arm.joint_names().as_slice(),
        reference.joint_names.as_slice(),
        "same joints, same order"
    );
    assert_eq!(arm.frame_name(arm.tool_frame()), reference.tool_frame);

    let names = ["pose", "Jacobian", "M", "g", "h", "RNEA"];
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
            relative_error(
                &arm.coriolis_centrifugal(&q, &v),
                &vector(&s.coriolis_centrifugal),
            ),
            relative_error(&arm.inverse_dynamics(&q, &v, &a), &vector(&s.rnea)),
        ];
        for ((w, e), name) in worst.iter_mut().zip(errors).zip(names) {
            *w = w.max(e);
            assert!(
                e <= TOLERANCE,
                "{} {arm_name} arm, state {k} (q = {:?}): {name} differs from Pinocchio by {e:e} relative",
                urdf.display(),
                s.q
            );
        }
    }
    format!(
        "{arm_name}: {} states vs Pinocchio {}: worst relative error pose {:.1e}, J {:.1e}, M {:.1e}, g {:.1e}, h {:.1e}, RNEA {:.1e}",
        reference.states.len(),
        reference.pinocchio_version,
        worst[0],
        worst[1],
        worst[2],
        worst[3],
        worst[4],
        worst[5]
    )
}

/// The shipped URDF, both arms.
#[test]
fn arm_model_agrees_with_pinocchio_at_random_states() {
    repo::require_python_modules(&["pinocchio", "numpy"]);
    let urdf = repo::repo_path("urdf/pneumarm.urdf");
    let scratch = scratch_dir!("pinocchio");
    for (side, seed) in [(Side::Left, 20261213u64), (Side::Right, 20261214u64)] {
        println!("{}", compare_with_pinocchio(&urdf, side, seed, &scratch));
    }
}

/// A chain with nothing axis-aligned: random joint origins and rotations, random axes, full
/// inertia tensors with rotated principal axes, fixed links with mass inside the chain and
/// rotated fixed frames after the hand. The shipped URDF only exercises the axis-aligned fast
/// path of the model; this exercises the general one.
#[test]
fn arm_model_agrees_with_pinocchio_on_a_general_chain() {
    repo::require_python_modules(&["pinocchio", "numpy"]);
    let scratch = scratch_dir!("pinocchio-general");
    let path = scratch.join("general.urdf");
    std::fs::write(&path, general_chain_urdf(99)).expect("write fixture URDF");
    println!("{}", compare_with_pinocchio(&path, Side::Left, 7, &scratch));
}

/// A URDF with the pneumarm left-arm joint names on a randomly shaped chain.
fn general_chain_urdf(seed: u64) -> String {
    let mut s = seed;
    let mut rnd = move |lo: f64, hi: f64| {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((s >> 11) as f64 / (1u64 << 53) as f64)
    };
    let pi = std::f64::consts::PI;
    let mut xml = String::from(
        "<?xml version=\"1.0\"?>\n<robot name=\"general\">\n  <link name=\"base_link\"/>\n",
    );
    let inertial = |xml: &mut String, rnd: &mut dyn FnMut(f64, f64) -> f64| {
        // Principal moments that meet the triangle inequality, on rotated axes.
        let (a, b) = (rnd(0.01, 0.1), rnd(0.01, 0.1));
        let c = rnd((a - b).abs() + 0.001, a + b);
        xml.push_str(&format!(
            "    <inertial>\n      <origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>\n      <mass value=\"{}\"/>\n      \
             <inertia ixx=\"{a}\" ixy=\"0\" ixz=\"0\" iyy=\"{b}\" iyz=\"0\" izz=\"{c}\"/>\n    </inertial>\n",
            rnd(-0.1, 0.1),
            rnd(-0.1, 0.1),
            rnd(-0.2, 0.1),
            rnd(-pi, pi),
            rnd(-pi / 2.0, pi / 2.0),
            rnd(-pi, pi),
            rnd(0.3, 3.0)
        ));
    };
    let mut parent = "base_link".to_string();
    for (i, name) in Side::Left.joint_names().iter().enumerate() {
        let child = format!("left_body{i}");
        xml.push_str(&format!("  <link name=\"{child}\">\n"));
        inertial(&mut xml, &mut rnd);
        xml.push_str("  </link>\n");
        let axis = Vector3::new(rnd(-1.0, 1.0), rnd(-1.0, 1.0), rnd(-1.0, 1.0)).normalize();
        xml.push_str(&format!(
            "  <joint name=\"{name}\" type=\"revolute\">\n    <parent link=\"{parent}\"/>\n    <child link=\"{child}\"/>\n    \
             <origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>\n    <axis xyz=\"{} {} {}\"/>\n    \
             <limit lower=\"-2\" upper=\"2\" effort=\"100\" velocity=\"2\"/>\n  </joint>\n",
            rnd(-0.2, 0.2),
            rnd(-0.2, 0.2),
            rnd(-0.3, 0.1),
            rnd(-pi, pi),
            rnd(-pi / 2.0, pi / 2.0),
            rnd(-pi, pi),
            axis.x,
            axis.y,
            axis.z
        ));
        parent = child;
        // A fixed bracket with mass between some joints.
        if i % 3 == 1 {
            let bracket = format!("left_bracket{i}");
            xml.push_str(&format!("  <link name=\"{bracket}\">\n"));
            inertial(&mut xml, &mut rnd);
            xml.push_str("  </link>\n");
            xml.push_str(&format!(
                "  <joint name=\"left_bracket{i}_joint\" type=\"fixed\">\n    <parent link=\"{parent}\"/>\n    \
                 <child link=\"{bracket}\"/>\n    <origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>\n  </joint>\n",
                rnd(-0.1, 0.1),
                rnd(-0.1, 0.1),
                rnd(-0.1, 0.1),
                rnd(-pi, pi),
                rnd(-1.0, 1.0),
                rnd(-pi, pi)
            ));
            parent = bracket;
        }
    }
    for frame in ["left_ft_sensor", "left_tool"] {
        xml.push_str(&format!(
            "  <link name=\"{frame}\"/>\n  <joint name=\"{frame}_joint\" type=\"fixed\">\n    <parent link=\"{parent}\"/>\n    \
             <child link=\"{frame}\"/>\n    <origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>\n  </joint>\n",
            rnd(-0.1, 0.1),
            rnd(-0.1, 0.1),
            rnd(-0.2, 0.0),
            rnd(-pi, pi),
            rnd(-1.0, 1.0),
            rnd(-pi, pi)
        ));
        parent = frame.to_string();
    }
    xml.push_str("</robot>\n");
    xml
}
