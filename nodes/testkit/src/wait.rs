//! Bounded polling: a test that waits for something fails when it does not come.

use std::time::{Duration, Instant};

/// Calls `f` every `every` until it gives a value or `within` has passed (then None). `f` is
/// called at least once, and once more at the end of the time.
pub fn poll_within<T>(
    within: Duration,
    every: Duration,
    mut f: impl FnMut() -> Option<T>,
) -> Option<T> {
    let start = Instant::now();
    loop {
        if let Some(v) = f() {
            return Some(v);
        }
        if start.elapsed() >= within {
            return f();
        }
        std::thread::sleep(every);
    }
}

/// [`poll_within`] every 5 ms; panics with "no {what} within …" when nothing comes.
pub fn within<T>(within: Duration, what: &str, f: impl FnMut() -> Option<T>) -> T {
    poll_within(within, Duration::from_millis(5), f)
        .unwrap_or_else(|| panic!("no {what} within {within:?}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polls_until_a_value_or_the_end_of_the_time() {
        let mut n = 0;
        assert_eq!(
            poll_within(Duration::from_secs(5), Duration::from_millis(1), || {
                n += 1;
                (n == 3).then_some(n)
            }),
            Some(3)
        );
        let t = Instant::now();
        assert_eq!(
            poll_within(
                Duration::from_millis(50),
                Duration::from_millis(5),
                || None::<()>
            ),
            None
        );
        assert!(t.elapsed() >= Duration::from_millis(50));
        let r =
            std::panic::catch_unwind(|| within(Duration::from_millis(10), "sample", || None::<()>));
        let msg = *r.unwrap_err().downcast::<String>().unwrap();
        assert!(msg.starts_with("no sample within"), "{msg}");
    }
}
