//! Helpers shared by the recorder's tests: the repository, the Python interpreter with the
//! outside references (as in the suite's tests/support), scratch directories and samples.
//!
//! A missing reference is a test failure that says how to install it, never a skip.
#![allow(dead_code)]

use std::ffi::OsStr;
use std::path::PathBuf;
use std::process::{Command, Output};

use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::Header;

/// The repository root (two levels above this crate).
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("repository root")
}

/// `$PNEUMARM_PYTHON`, else the repository's `.venv` (made by `tests/setup.sh`), else
/// `python3`.
pub fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("PNEUMARM_PYTHON") {
        return PathBuf::from(p);
    }
    let venv = repo_root().join(".venv/bin/python");
    if venv.exists() {
        return venv;
    }
    PathBuf::from("python3")
}

/// Panics, with install instructions, unless every module imports in [`python`].
pub fn require_python_modules(modules: &[&str]) {
    let py = python();
    let code = modules
        .iter()
        .map(|m| format!("import {m}"))
        .collect::<Vec<_>>()
        .join("; ");
    match Command::new(&py).arg("-c").arg(&code).output() {
        Ok(o) if o.status.success() => {}
        Ok(o) => panic!(
            "outside reference missing: `{}` cannot import {modules:?}:\n{}\nrun `bash \
             tests/setup.sh` (it installs tests/python/requirements.txt into .venv), or set \
             PNEUMARM_PYTHON to an interpreter that has them",
            py.display(),
            String::from_utf8_lossy(&o.stderr)
        ),
        Err(e) => panic!(
            "outside reference missing: cannot run Python `{}`: {e}; run `bash tests/setup.sh`",
            py.display()
        ),
    }
}

/// Runs `tests/python/<script>` with `args`; panics with its output unless it succeeds.
pub fn run_python_script(script: &str, args: &[&OsStr]) -> Output {
    let out = run_python_script_status(script, args);
    if !out.status.success() {
        panic!(
            "`{script}` failed ({}):\n--- stdout\n{}\n--- stderr\n{}",
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    out
}

/// Runs `tests/python/<script>` with `args` and returns its output whatever its status.
pub fn run_python_script_status(script: &str, args: &[&OsStr]) -> Output {
    let py = python();
    let path = repo_root().join("tests/python").join(script);
    Command::new(&py)
        .arg(&path)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run `{}`: {e}", py.display()))
}

/// A fresh scratch directory under the target directory, unique to `tag` and this process.
pub fn scratch_dir(tag: &str) -> PathBuf {
    let dir =
        PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch dir");
    dir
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
