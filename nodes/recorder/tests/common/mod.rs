//! Helpers shared by the recorder's tests: scratch directories and samples. (The repository
//! and the Python interpreter with the outside references are pneumarm_testkit's.)
#![allow(dead_code)]

use std::path::PathBuf;

use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::Header;

/// A fresh scratch directory under the target directory, unique to `tag` and this process.
pub fn scratch_dir(tag: &str) -> PathBuf {
    pneumarm_testkit::scratch_dir!(tag)
}

/// The 14 joint names in plant order.
pub fn joint_names() -> Vec<String> {
    let joints = [
        "shoulder_rot",
        "shoulder_bend",
        "shoulder_roll",
        "elbow_bend",
        "elbow_roll",
        "wrist_bend",
        "wrist_roll",
    ];
    ["left", "right"]
        .iter()
        .flat_map(|s| joints.iter().map(move |j| format!("{s}_{j}")))
        .collect()
}

/// Simulated time of control step `k` (10 ms steps), as a `Time`.
pub fn step_time(k: u64) -> Time {
    let ns = (k + 1) * 10_000_000;
    Time {
        sec: (ns / 1_000_000_000) as i32,
        nanosec: (ns % 1_000_000_000) as u32,
    }
}

/// A joint state for step `k` whose values encode `k`.
pub fn joint_state(k: u64) -> JointState {
    let names = joint_names();
    JointState {
        header: Header {
            stamp: step_time(k),
            frame_id: String::new(),
        },
        position: (0..names.len())
            .map(|j| k as f64 * 1e-3 + j as f64)
            .collect(),
        velocity: (0..names.len()).map(|j| -(k as f64) - j as f64).collect(),
        effort: (0..names.len())
            .map(|j| (k * 7 + j as u64) as f64)
            .collect(),
        name: names,
    }
}

/// The step index a [`joint_state`] encodes.
pub fn joint_state_index(m: &JointState) -> u64 {
    m.effort[0] as u64 / 7
}
