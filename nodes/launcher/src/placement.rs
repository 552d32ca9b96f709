//! Lock-step: which CPUs each node may run on.
//!
//! The chain hands every period from node to node (plant → task → impedance → SAC → bridge
//! → plant), each hand-over a datagram between two DDS threads and a wake-up of a node's own
//! thread by its DDS thread. Measured on a 2-CPU machine (the 93 s experiment, medians of 3):
//! letting the scheduler place the threads freely costs more wall time than keeping each
//! node's threads on one half of the CPUs, the left arm's controllers, the plant and the
//! recorder on one half and the task, the right arm's controllers and the bridge on the other,
//! so that the two arms' branches of the chain run side by side and a node's DDS thread wakes
//! its own thread on the CPU it is on. No message changes; only where the threads run.

use nix::sched::{sched_getaffinity, CpuSet};
use nix::unistd::Pid;

/// The half of the CPUs a node goes on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Half {
    /// The plant, the recorder and the left arm's controllers.
    First,
    /// The task, the right arm's controllers and the pressure bridge.
    Second,
}

/// The half of node `name` (the launcher's names), or `None` for one that may run anywhere.
pub fn half(name: &str) -> Option<Half> {
    match name {
        "plant" | "recorder" | "left_impedance" | "left_sac" => Some(Half::First),
        "ball_task" | "right_impedance" | "right_sac" | "pressure_bridge" => Some(Half::Second),
        _ => None,
    }
}

/// The CPUs of each half, split from `allowed` (in order: the first half gets the first
/// ⌈n/2⌉); `None` with fewer than two.
pub fn split(allowed: &[usize]) -> Option<(Vec<usize>, Vec<usize>)> {
    if allowed.len() < 2 {
        return None;
    }
    let (a, b) = allowed.split_at(allowed.len().div_ceil(2));
    Some((a.to_vec(), b.to_vec()))
}

/// The CPUs this process may run on.
pub fn allowed_cpus() -> Vec<usize> {
    match sched_getaffinity(Pid::from_raw(0)) {
        Ok(set) => (0..CpuSet::count())
            .filter(|&c| set.is_set(c).unwrap_or(false))
            .collect(),
        Err(_) => Vec::new(),
    }
}

/// A CPU set of `cpus`.
pub fn cpu_set(cpus: &[usize]) -> Option<CpuSet> {
    let mut set = CpuSet::new();
    for &c in cpus {
        set.set(c).ok()?;
    }
    Some(set)
}

/// Starts `cmd` on `cpus` only: every thread it starts inherits the set.
// The launcher's second unsafe block (see `twohosts::join_netns`): `pre_exec` is unsafe
// because the closure runs in the child between fork and exec, where only async-signal-safe
// calls are allowed; sched_setaffinity is a plain system call.
#[allow(unsafe_code)]
pub fn keep_on(cmd: &mut std::process::Command, cpus: &[usize]) {
    use std::os::unix::process::CommandExt;
    let Some(set) = cpu_set(cpus) else { return };
    // SAFETY: see above; the set is moved into the closure, nothing is allocated in it.
    unsafe {
        cmd.pre_exec(move || {
            nix::sched::sched_setaffinity(Pid::from_raw(0), &set).map_err(std::io::Error::from)
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_chain_alternates_between_the_halves_and_the_arms_are_apart() {
        assert_eq!(half("plant"), Some(Half::First));
        assert_eq!(half("ball_task"), Some(Half::Second));
        assert_ne!(half("left_impedance"), half("right_impedance"));
        assert_ne!(half("left_sac"), half("right_sac"));
        assert_eq!(half("left_impedance"), half("left_sac"));
        assert_eq!(half("foxglove_bridge"), None);
        for n in crate::NODES.iter().chain(["plant"].iter()) {
            assert!(half(n).is_some(), "{n}");
        }
    }

    #[test]
    fn the_cpus_split_in_two_halves() {
        assert_eq!(split(&[0]), None);
        assert_eq!(split(&[]), None);
        assert_eq!(split(&[0, 1]), Some((vec![0], vec![1])));
        assert_eq!(split(&[0, 1, 2]), Some((vec![0, 1], vec![2])));
        assert_eq!(split(&[2, 3, 6, 7]), Some((vec![2, 3], vec![6, 7])));
        assert!(!allowed_cpus().is_empty());
        assert!(cpu_set(&[0]).is_some());
    }
}
