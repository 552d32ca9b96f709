//! A command run to its end, its output collected, killed when it takes too long.

use std::io::Read;
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// What a run of [`output_within`] gave.
#[derive(Debug)]
pub struct Finished {
    /// Its exit status; None if it was killed at the limit.
    pub status: Option<ExitStatus>,
    /// Everything it wrote to stdout.
    pub stdout: String,
    /// Everything it wrote to stderr.
    pub stderr: String,
}

impl Finished {
    /// Whether it exited by itself, with status 0.
    pub fn success(&self) -> bool {
        self.status.is_some_and(|s| s.success())
    }
}

/// Runs `cmd` (stdin closed, stdout and stderr read as they come, so that a talkative program
/// never blocks on a full pipe) and waits up to `limit` for its exit; SIGKILL after that.
pub fn output_within(cmd: &mut Command, limit: Duration) -> Finished {
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot run {:?}: {e}", cmd.get_program()));
    let reader = |mut r: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            let _ = r.read_to_end(&mut buf);
            String::from_utf8_lossy(&buf).into_owned()
        })
    };
    let out = reader(Box::new(child.stdout.take().expect("piped stdout")));
    let err = reader(Box::new(child.stderr.take().expect("piped stderr")));
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait for a child") {
            break Some(s);
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    Finished {
        status,
        stdout: out.join().unwrap_or_default(),
        stderr: err.join().unwrap_or_default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_is_collected_and_a_slow_run_is_killed() {
        // More than a pipe holds, on both streams.
        let r = output_within(
            Command::new("/bin/sh")
                .args(["-c", "yes o | head -c 300000; yes e | head -c 300000 >&2"]),
            Duration::from_secs(20),
        );
        assert!(r.success());
        assert_eq!((r.stdout.len(), r.stderr.len()), (300_000, 300_000));
        let t = Instant::now();
        let r = output_within(
            Command::new("/bin/sh").args(["-c", "echo begun; exec sleep 30"]),
            Duration::from_millis(300),
        );
        assert!(r.status.is_none() && !r.success());
        assert_eq!(r.stdout, "begun\n");
        assert!(t.elapsed() < Duration::from_secs(10));
    }
}
