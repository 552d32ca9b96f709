//! Prints the model quantities of one pneumarm arm as JSON, so that people and outside checks
//! can inspect the model.
//!
//! ```text
//! arm_model --arm left --q 0.1,0.2,0,0.5,0,0.3,0 [--qd ...] [--qdd ...] [--urdf FILE]
//! ```
//! Joint vectors are seven comma-separated numbers in chain order (rad, rad/s, rad/s²); θ̇ and
//! θ̈ default to zero. Output: joint names, the tool-centre pose (translation, rotation matrix
//! and quaternion x y z w), the Jacobian (rows v_x v_y v_z ω_x ω_y ω_z, base axes), M, g, h,
//! the RNEA torque for (θ, θ̇, θ̈), and the kinetic and potential energies.

use pneumarm_model::{ArmModel, JointVector, Side, DOF};
use serde_json::json;
use std::process::ExitCode;

const USAGE: &str =
    "usage: arm_model --arm left|right --q Q1,..,Q7 [--qd ..] [--qdd ..] [--urdf FILE]";

fn parse_vector(flag: &str, text: &str) -> Result<JointVector, String> {
    let values: Result<Vec<f64>, _> = text.split(',').map(|s| s.trim().parse::<f64>()).collect();
    let values = values.map_err(|e| format!("{flag}: {e} in `{text}`"))?;
    if values.len() != DOF {
        return Err(format!(
            "{flag}: expected {DOF} numbers, got {}",
            values.len()
        ));
    }
    if values.iter().any(|v| !v.is_finite()) {
        return Err(format!("{flag}: values must be finite"));
    }
    Ok(JointVector::from_column_slice(&values))
}

fn run(args: &[String]) -> Result<serde_json::Value, String> {
    let mut side = None;
    let mut q = None;
    let mut qd = JointVector::zeros();
    let mut qdd = JointVector::zeros();
    let mut urdf_path = None;
    let mut it = args.iter();
    while let Some(flag) = it.next() {
        let mut value = || {
            it.next()
                .ok_or_else(|| format!("{flag} needs a value\n{USAGE}"))
        };
        match flag.as_str() {
            "--arm" => {
                let v = value()?;
                side = Some(
                    Side::from_name(v)
                        .ok_or_else(|| format!("--arm: `{v}` is neither left nor right"))?,
                )
            }
            "--q" => q = Some(parse_vector(flag, value()?)?),
            "--qd" => qd = parse_vector(flag, value()?)?,
            "--qdd" => qdd = parse_vector(flag, value()?)?,
            "--urdf" => urdf_path = Some(value()?.clone()),
            "-h" | "--help" => return Err(USAGE.to_string()),
            other => return Err(format!("unknown argument `{other}`\n{USAGE}")),
        }
    }
    let side = side.ok_or_else(|| format!("--arm is required\n{USAGE}"))?;
    let q = q.ok_or_else(|| format!("--q is required\n{USAGE}"))?;
    let arm = match urdf_path {
        Some(path) => {
            let text =
                std::fs::read_to_string(&path).map_err(|e| format!("cannot read {path}: {e}"))?;
            ArmModel::from_urdf_for_side(&text, side)
        }
        None => ArmModel::from_description(side),
    }
    .map_err(|e| e.to_string())?;

    let (pose, jac) = arm.tool_pose_and_jacobian(&q);
    let rows = |m: &dyn Fn(usize, usize) -> f64, r: usize, c: usize| -> Vec<Vec<f64>> {
        (0..r).map(|i| (0..c).map(|j| m(i, j)).collect()).collect()
    };
    let rot = pose.rotation.matrix();
    let quat = nalgebra::UnitQuaternion::from_rotation_matrix(&pose.rotation);
    let mm = arm.mass_matrix(&q);
    let vec = |v: &JointVector| v.iter().copied().collect::<Vec<f64>>();
    Ok(json!({
        "arm": side.name(),
        "joint_names": arm.joint_names(),
        "tool_frame": arm.frame_name(arm.tool_frame()),
        "q": vec(&q),
        "qd": vec(&qd),
        "qdd": vec(&qdd),
        "within_limits": arm.within_limits(&q),
        "tool_pose": {
            "translation": pose.translation.vector.iter().copied().collect::<Vec<f64>>(),
            "rotation": rows(&|i, j| rot[(i, j)], 3, 3),
            "quaternion_xyzw": [quat.i, quat.j, quat.k, quat.w],
        },
        "jacobian": rows(&|i, j| jac[(i, j)], 6, DOF),
        "mass_matrix": rows(&|i, j| mm[(i, j)], DOF, DOF),
        "gravity_torque": vec(&arm.gravity(&q)),
        "coriolis_centrifugal": vec(&arm.coriolis_centrifugal(&q, &qd)),
        "rnea": vec(&arm.inverse_dynamics(&q, &qd, &qdd)),
        "kinetic_energy": arm.kinetic_energy(&q, &qd),
        "potential_energy": arm.potential_energy(&q),
    }))
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(v) => {
            println!(
                "{}",
                serde_json::to_string_pretty(&v).expect("JSON of finite numbers")
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("arm_model: {e}");
            ExitCode::from(2)
        }
    }
}
