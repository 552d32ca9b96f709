//! Shared helpers for the suite-level tests: finding the repository, the Python interpreter
//! that carries the outside references, and outside command-line tools.
//!
//! A missing tool is a test failure with a message that says how to install it, never a skip:
//! `tests/setup.sh` installs everything these tests need.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root (the directory of the top-level `Cargo.toml`).
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A path inside the repository.
pub fn repo_path(rel: &str) -> PathBuf {
    repo_root().join(rel)
}

/// Where the release node binaries are: `$PNEUMARM_BIN_DIR`, else `release` of
/// `$CARGO_TARGET_DIR` (relative to the repository when relative), else of `target/`.
pub fn release_bin_dir() -> PathBuf {
    if let Ok(d) = std::env::var("PNEUMARM_BIN_DIR") {
        return PathBuf::from(d);
    }
    let target = std::env::var("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|_| repo_path("target"));
    let target = if target.is_absolute() {
        target
    } else {
        repo_root().join(target)
    };
    target.join("release")
}

/// The Python interpreter with the outside references installed: `$PNEUMARM_PYTHON`, else the
/// repository's `.venv` made by `tests/setup.sh`, else `python3` on `PATH`.
pub fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("PNEUMARM_PYTHON") {
        return PathBuf::from(p);
    }
    let venv = repo_path(".venv/bin/python");
    if venv.exists() {
        return venv;
    }
    PathBuf::from("python3")
}

/// Panics, with install instructions, unless every module in `modules` imports in [`python`].
pub fn require_python_modules(modules: &[&str]) {
    let py = python();
    let code = modules
        .iter()
        .map(|m| format!("import {m}"))
        .collect::<Vec<_>>()
        .join("; ");
    let out = Command::new(&py).arg("-c").arg(&code).output();
    match out {
        Ok(o) if o.status.success() => {}
        Ok(o) => panic!(
            "outside reference missing: `{}` cannot import {:?}:\n{}\nrun `bash tests/setup.sh` \
             (or set PNEUMARM_PYTHON to an interpreter that has them)",
            py.display(),
            modules,
            String::from_utf8_lossy(&o.stderr)
        ),
        Err(e) => panic!(
            "outside reference missing: cannot run Python `{}`: {e}; run `bash tests/setup.sh`",
            py.display()
        ),
    }
}

/// Runs a Python script of `tests/python/` with `args`, panicking with its output on failure.
pub fn run_python_script(script: &str, args: &[&std::ffi::OsStr]) -> Output {
    let py = python();
    let path = repo_path("tests/python").join(script);
    let out = Command::new(&py)
        .arg(&path)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run `{}`: {e}", py.display()));
    if !out.status.success() {
        panic!(
            "`{} {}` failed ({}):\n--- stdout\n{}\n--- stderr\n{}",
            py.display(),
            path.display(),
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    out
}

/// The path of an outside command-line tool, or a panic saying how to install it.
pub fn require_tool(name: &str, install_hint: &str) -> PathBuf {
    let path = std::env::var_os("PATH").unwrap_or_default();
    for dir in std::env::split_paths(&path) {
        let candidate = dir.join(name);
        if is_executable(&candidate) {
            return candidate;
        }
    }
    panic!(
        "outside tool `{name}` not found on PATH; {install_hint} (or run `bash tests/setup.sh`)"
    );
}

fn is_executable(p: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    p.metadata()
        .map(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
        .unwrap_or(false)
}

/// A fresh scratch directory under the target directory, unique to `tag` and this process.
pub fn scratch_dir(tag: &str) -> PathBuf {
    let dir =
        PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch dir");
    dir
}
