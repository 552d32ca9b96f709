//! The run's progress on the console: on a terminal one line that updates in place
//! (simulated time, phase, real-time factor, the ball so far); otherwise (CI logs, a pipe)
//! a plain line every `PLAIN_PERIOD` of wall time, or as often as `--progress-every` says.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

/// How often the in-place line is redrawn.
const TERMINAL_PERIOD: Duration = Duration::from_millis(250);
/// How often a plain line is printed when the output is not a terminal, by default.
pub const PLAIN_PERIOD: Duration = Duration::from_secs(10);
/// The ball counts as dropped once its centre is this far below its first height (the
/// report's `drop_margin_m`, criterion (b)).
pub const DROP_MARGIN_M: f64 = 0.05;

/// What the line shows.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Status {
    /// Simulated time, s.
    pub sim_s: f64,
    /// The task's phase label (`/task_phase`), if any yet.
    pub phase: Option<String>,
    /// The ball centre's first height and its newest, m (`/ball/pose`).
    pub ball_z: Option<(f64, f64)>,
    /// Simulated time at which the ball first fell more than the margin, s.
    pub dropped_at_s: Option<f64>,
}

impl Status {
    /// Takes a ball height at simulated time `t`.
    pub fn ball(&mut self, t: f64, z: f64) {
        let first = self.ball_z.map_or(z, |(f, _)| f);
        self.ball_z = Some((first, z));
        if self.dropped_at_s.is_none() && z < first - DROP_MARGIN_M {
            self.dropped_at_s = Some(t);
        }
    }

    /// One line: `t = 34.2 s  lift  3.3x real time  ball held so far`.
    pub fn line(&self, wall_s: f64, total_s: Option<f64>) -> String {
        let t = match total_s {
            Some(total) => format!("t = {:.1} s of {total:.0} s", self.sim_s),
            None => format!("t = {:.1} s", self.sim_s),
        };
        let phase = self.phase.as_deref().unwrap_or("-");
        let rtf = if wall_s > 0.0 {
            format!("{:.1}x real time", self.sim_s / wall_s)
        } else {
            "-".to_string()
        };
        let ball = match (self.dropped_at_s, self.ball_z) {
            (Some(at), _) => format!("ball DROPPED at t = {at:.1} s"),
            (None, Some(_)) => "ball not dropped so far".to_string(),
            (None, None) => "no ball pose yet".to_string(),
        };
        format!("{t}  {phase}  {rtf}  {ball}")
    }
}

/// Prints the status now and then.
pub struct Progress {
    terminal: bool,
    start: Instant,
    last: Option<Instant>,
    drawn: bool,
    total_s: Option<f64>,
    /// The plain line's period.
    plain: Duration,
}

impl Progress {
    /// On stdout; `total_s` the simulated length of the run if known; a plain line every
    /// `plain` when stdout is not a terminal.
    pub fn new(total_s: Option<f64>, plain: Duration) -> Progress {
        Progress {
            terminal: std::io::stdout().is_terminal(),
            start: Instant::now(),
            last: None,
            drawn: false,
            total_s,
            plain,
        }
    }

    /// Shows `s` if it is time to.
    pub fn update(&mut self, s: &Status) {
        let period = if self.terminal {
            TERMINAL_PERIOD
        } else {
            self.plain
        };
        if self.last.is_some_and(|l| l.elapsed() < period) {
            return;
        }
        self.last = Some(Instant::now());
        let line = s.line(self.start.elapsed().as_secs_f64(), self.total_s);
        let mut out = std::io::stdout().lock();
        if self.terminal {
            // Back to the line's start, the line, erase what a longer one left.
            let _ = write!(out, "\r{line}\x1b[K");
            self.drawn = true;
        } else {
            let _ = writeln!(out, "{line}");
        }
        let _ = out.flush();
    }

    /// Ends the in-place line, so that what follows starts on a line of its own.
    pub fn finish(&mut self) {
        if self.drawn {
            let mut out = std::io::stdout().lock();
            let _ = writeln!(out);
            let _ = out.flush();
            self.drawn = false;
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.finish();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_says_time_phase_speed_and_the_ball() {
        let mut s = Status {
            sim_s: 34.2,
            phase: Some("lift".into()),
            ..Status::default()
        };
        assert_eq!(
            s.line(10.0, Some(93.0)),
            "t = 34.2 s of 93 s  lift  3.4x real time  no ball pose yet"
        );
        s.ball(20.0, 0.80);
        s.ball(30.0, 0.92);
        assert_eq!(s.dropped_at_s, None);
        assert!(s.line(10.0, None).ends_with("ball not dropped so far"));
        // Out of the hands, on its way to the floor.
        s.ball(40.0, 0.74);
        assert_eq!(s.dropped_at_s, Some(40.0));
        s.ball(41.0, 0.1);
        assert_eq!(s.dropped_at_s, Some(40.0));
        assert!(s.line(10.0, None).ends_with("ball DROPPED at t = 40.0 s"));
    }
}
