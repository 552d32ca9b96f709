//! What the tests of the `pneumarm` tool share: running it as a user does (on a domain of the
//! test's own, localhost only, with a state directory of the test's own), bounded in time.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The longest any one command may take.
pub const COMMAND_LIMIT: Duration = Duration::from_secs(30);

/// The repository root.
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// What one run of the tool gave.
pub struct Run {
    /// The exit status (-1: killed by a signal).
    pub code: i32,
    /// What it printed there.
    pub stdout: String,
    /// What it printed there.
    pub stderr: String,
}

/// The state directory the tool's runs here get (`XDG_STATE_HOME`): its log file goes there,
/// not to the user's.
pub fn state_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("cli_state_{}", std::process::id()))
}

/// `pneumarm ARGS` on `domain`, localhost only, `RUST_LOG` unset, the log file in
/// [`state_dir`], stdin closed, stdout and stderr piped: to spawn.
pub fn command(domain: u16, args: &[&str]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_pneumarm"));
    cmd.args(args)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env_remove("ROS_LOCALHOST_ONLY")
        .env_remove("RUST_LOG")
        .env("XDG_STATE_HOME", state_dir())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    cmd
}

/// The Python interpreter with the outside references (tests/setup.sh):
/// `$PNEUMARM_PYTHON`, else the repository's `.venv`, else `python3`.
pub fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("PNEUMARM_PYTHON") {
        return PathBuf::from(p);
    }
    let venv = repo_root().join(".venv/bin/python");
    if venv.exists() {
        venv
    } else {
        PathBuf::from("python3")
    }
}

/// Runs `pneumarm ARGS` on `domain`, localhost only, killing it after [`COMMAND_LIMIT`].
pub fn pneumarm(domain: u16, args: &[&str]) -> Run {
    pneumarm_with(domain, args, &[])
}

/// [`pneumarm`] with environment variables `env` (`RUST_LOG` is unset unless given).
pub fn pneumarm_with(domain: u16, args: &[&str], env: &[(&str, &str)]) -> Run {
    let mut child = command(domain, args)
        .envs(env.iter().copied())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > COMMAND_LIMIT {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "pneumarm {args:?} did not finish within {COMMAND_LIMIT:?}:\n{}\n{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let out = child.wait_with_output().unwrap();
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Runs and asserts exit status 0.
pub fn ok(domain: u16, args: &[&str]) -> String {
    let r = pneumarm(domain, args);
    assert_eq!(
        r.code, 0,
        "pneumarm {args:?} exited {}:\n{}\n{}",
        r.code, r.stdout, r.stderr
    );
    r.stdout
}
