//! Message rate over a sliding window of arrival times, as `ros2 topic hz` computes it: the
//! rate is one over the mean interval; min, max and the (population) standard deviation are
//! of the intervals; the window counts messages.

use std::collections::VecDeque;
use std::fmt;

/// The last intervals between arrivals.
#[derive(Debug, Clone)]
pub struct RateWindow {
    intervals: VecDeque<f64>,
    last_s: Option<f64>,
    window: usize,
    total: u64,
}

/// What `ros2 topic hz` prints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateStats {
    /// Messages per second: 1 / mean interval.
    pub rate_hz: f64,
    /// Shortest interval, s.
    pub min_s: f64,
    /// Longest interval, s.
    pub max_s: f64,
    /// Standard deviation of the intervals, s.
    pub std_dev_s: f64,
    /// Messages in the window (intervals + 1).
    pub window: usize,
}

impl RateWindow {
    /// Keeps the intervals of the last `window` messages (at least 2).
    pub fn new(window: usize) -> RateWindow {
        let window = window.max(2);
        RateWindow {
            intervals: VecDeque::with_capacity(window.min(100_000)),
            last_s: None,
            window,
            total: 0,
        }
    }

    /// A message arrived at `t_s` (any monotonic clock, seconds).
    pub fn add(&mut self, t_s: f64) {
        self.total += 1;
        if let Some(last) = self.last_s.replace(t_s) {
            if self.intervals.len() + 1 >= self.window {
                self.intervals.pop_front();
            }
            self.intervals.push_back(t_s - last);
        }
    }

    /// Messages seen in all.
    pub fn total(&self) -> u64 {
        self.total
    }

    /// The statistics of the window; `None` before two messages.
    pub fn stats(&self) -> Option<RateStats> {
        let n = self.intervals.len();
        if n == 0 {
            return None;
        }
        let mean = self.intervals.iter().sum::<f64>() / n as f64;
        let var = self
            .intervals
            .iter()
            .map(|d| (d - mean) * (d - mean))
            .sum::<f64>()
            / n as f64;
        Some(RateStats {
            rate_hz: if mean > 0.0 { 1.0 / mean } else { 0.0 },
            min_s: self.intervals.iter().copied().fold(f64::INFINITY, f64::min),
            max_s: self
                .intervals
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max),
            std_dev_s: var.sqrt(),
            window: n + 1,
        })
    }
}

impl fmt::Display for RateStats {
    /// Two lines, as `ros2 topic hz`:
    /// `average rate: 100.002` / `\tmin: 0.009s max: 0.011s std dev: 0.00031s window: 101`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "average rate: {:.3}\n\tmin: {:.3}s max: {:.3}s std dev: {:.5}s window: {}",
            self.rate_hz, self.min_s, self.max_s, self.std_dev_s, self.window
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steady_arrivals_give_their_rate() {
        let mut w = RateWindow::new(10_000);
        assert!(w.stats().is_none());
        for k in 0..101 {
            w.add(k as f64 * 0.01);
        }
        let s = w.stats().unwrap();
        assert!((s.rate_hz - 100.0).abs() < 1e-9, "{s:?}");
        assert!((s.min_s - 0.01).abs() < 1e-12 && (s.max_s - 0.01).abs() < 1e-12);
        assert!(s.std_dev_s < 1e-12);
        assert_eq!(s.window, 101);
        assert_eq!(w.total(), 101);
    }

    #[test]
    fn statistics_of_uneven_intervals() {
        // Intervals 0.1, 0.3: mean 0.2 (5 Hz), std dev 0.1.
        let mut w = RateWindow::new(100);
        for t in [1.0, 1.1, 1.4] {
            w.add(t);
        }
        let s = w.stats().unwrap();
        assert!((s.rate_hz - 5.0).abs() < 1e-9);
        assert!((s.min_s - 0.1).abs() < 1e-9 && (s.max_s - 0.3).abs() < 1e-9);
        assert!((s.std_dev_s - 0.1).abs() < 1e-9);
        assert_eq!(
            s.to_string(),
            "average rate: 5.000\n\tmin: 0.100s max: 0.300s std dev: 0.10000s window: 3"
        );
    }

    #[test]
    fn the_window_slides() {
        // 5 messages in the window: only the last 4 intervals (all 0.5 s) count.
        let mut w = RateWindow::new(5);
        for t in [0.0, 0.1, 0.2, 0.7, 1.2, 1.7, 2.2] {
            w.add(t);
        }
        let s = w.stats().unwrap();
        assert_eq!(s.window, 5);
        assert!((s.rate_hz - 2.0).abs() < 1e-9, "{s:?}");
        assert_eq!(w.total(), 7);
    }
}
