//! The repository, the release node binaries, the Python interpreter that carries the outside
//! references (tests/setup.sh installs them), and outside command-line tools.
//!
//! A missing one is a test failure with a message that says how to get it, never a skip.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root (this crate is `nodes/testkit` in it).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .and_then(Path::parent)
        .expect("the repository above nodes/testkit")
        .to_path_buf()
}

/// A path inside the repository.
pub fn repo_path(rel: impl AsRef<Path>) -> PathBuf {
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

/// The release binary `name` of [`release_bin_dir`]; panics, saying how to build it, if it
/// is missing.
pub fn release_bin(name: &str) -> PathBuf {
    let exe = release_bin_dir().join(name);
    assert!(
        exe.is_file(),
        "{} is missing: build the nodes first (tests/run.sh does: cargo build --release --locked \
         --bins -p pneumarm_ros … as listed there)",
        exe.display()
    );
    exe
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

/// Runs the Python script `tests/python/<script>` with `args`; panics with its output unless
/// it succeeds.
pub fn run_python_script(script: &str, args: &[&OsStr]) -> Output {
    let out = run_python_script_status(script, args);
    if !out.status.success() {
        panic!(
            "`{} tests/python/{script}` failed ({}):\n--- stdout\n{}\n--- stderr\n{}",
            python().display(),
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    out
}

/// Runs `tests/python/<script>` with `args`: its output, whatever its status.
pub fn run_python_script_status(script: &str, args: &[&OsStr]) -> Output {
    let py = python();
    Command::new(&py)
        .arg(repo_path("tests/python").join(script))
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run `{}`: {e}", py.display()))
}

/// The path of an outside command-line tool, or a panic saying how to install it.
pub fn require_tool(name: &str, install_hint: &str) -> PathBuf {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .map(|dir| dir.join(name))
        .find(|p| is_executable(p))
        .unwrap_or_else(|| {
            panic!(
                "outside tool `{name}` not found on PATH; {install_hint} (or run `bash \
                 tests/setup.sh`)"
            )
        })
}

fn is_executable(p: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    p.metadata()
        .map(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
        .unwrap_or(false)
}

/// `dir`, created empty (removed first if it exists): what [`scratch_dir!`](crate::scratch_dir)
/// gives.
pub fn fresh_dir(dir: &Path) -> PathBuf {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap_or_else(|e| panic!("cannot create {}: {e}", dir.display()));
    dir.to_path_buf()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_repository_and_its_tools() {
        assert!(repo_path("Cargo.toml").is_file());
        assert!(repo_path("tests/setup.sh").is_file());
        assert!(require_tool("sh", "").is_file());
        let r = std::panic::catch_unwind(|| require_tool("no-such-tool-here", "install it"));
        let msg = *r.unwrap_err().downcast::<String>().unwrap();
        assert!(
            msg.contains("no-such-tool-here") && msg.contains("install it"),
            "{msg}"
        );
    }
}
