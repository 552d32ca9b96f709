//! The CPU time each node used: user and system seconds, taken from the kernel's account of
//! reaped children (getrusage(RUSAGE_CHILDREN) before and after each reap; only the launcher's
//! main thread reaps), and the launcher's own.

use nix::sys::resource::{getrusage, UsageWho};

/// User and system CPU seconds.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Cpu {
    /// In user space, s.
    pub user_s: f64,
    /// In the kernel on the process's behalf, s.
    pub system_s: f64,
}

impl Cpu {
    /// User plus system, s.
    pub fn total_s(&self) -> f64 {
        self.user_s + self.system_s
    }

    fn of(who: UsageWho) -> Cpu {
        match getrusage(who) {
            Ok(u) => {
                let s = |t: nix::sys::time::TimeVal| t.tv_sec() as f64 + t.tv_usec() as f64 * 1e-6;
                Cpu {
                    user_s: s(u.user_time()),
                    system_s: s(u.system_time()),
                }
            }
            Err(_) => Cpu::default(),
        }
    }

    /// Everything reaped so far (children and their reaped descendants).
    pub fn children() -> Cpu {
        Cpu::of(UsageWho::RUSAGE_CHILDREN)
    }

    /// This process's own.
    pub fn own() -> Cpu {
        Cpu::of(UsageWho::RUSAGE_SELF)
    }

    /// `self − before`, for the child reaped in between.
    pub fn since(&self, before: &Cpu) -> Cpu {
        Cpu {
            user_s: (self.user_s - before.user_s).max(0.0),
            system_s: (self.system_s - before.system_s).max(0.0),
        }
    }
}

/// The run's `cpu.json`: each process's user and system seconds (`processes`, in start
/// order, the launcher's own last), their sums, and the run's wall and simulated seconds with
/// their ratio (the real-time factor).
pub fn json(per_node: &[(&str, Cpu)], wall_s: f64, sim_s: f64) -> serde_json::Value {
    let processes: Vec<serde_json::Value> = per_node
        .iter()
        .map(|(n, c)| {
            serde_json::json!({
                "name": n,
                "user_s": round_ms(c.user_s),
                "system_s": round_ms(c.system_s),
            })
        })
        .collect();
    let user: f64 = per_node.iter().map(|(_, c)| c.user_s).sum();
    let system: f64 = per_node.iter().map(|(_, c)| c.system_s).sum();
    serde_json::json!({
        "wall_s": round_ms(wall_s),
        "simulated_s": round_ms(sim_s),
        "real_time_factor": if wall_s > 0.0 { (sim_s / wall_s * 100.0).round() / 100.0 } else { 0.0 },
        "user_s": round_ms(user),
        "system_s": round_ms(system),
        "processes": processes,
    })
}

fn round_ms(s: f64) -> f64 {
    (s * 1000.0).round() / 1000.0
}

/// One line: `name user+system`, largest first, and the sum.
pub fn summary(per_node: &[(&str, Cpu)]) -> String {
    let mut v: Vec<(&str, Cpu)> = per_node.to_vec();
    v.sort_by(|a, b| b.1.total_s().total_cmp(&a.1.total_s()));
    let total: f64 = v.iter().map(|(_, c)| c.total_s()).sum();
    let parts: Vec<String> = v
        .iter()
        .map(|(n, c)| format!("{n} {:.1}+{:.1}", c.user_s, c.system_s))
        .collect();
    format!(
        "CPU per process (user+system s): {}; total {total:.1} s",
        parts.join(", ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reaped_child_is_accounted_to_it() {
        let before = Cpu::children();
        // A child that burns some CPU in user space.
        let status = std::process::Command::new("sh")
            .args(["-c", "i=0; while [ $i -lt 200000 ]; do i=$((i+1)); done"])
            .status()
            .expect("sh");
        assert!(status.success());
        let used = Cpu::children().since(&before);
        assert!(used.total_s() > 0.0, "{used:?}");
        let line = summary(&[("a", used), ("b", Cpu::default())]);
        assert!(
            line.starts_with("CPU per process (user+system s): a "),
            "{line}"
        );
        let j = json(&[("a", used), ("b", Cpu::default())], 2.0, 10.0);
        assert_eq!(j["real_time_factor"], 5.0);
        assert_eq!(j["processes"][0]["name"], "a");
        assert_eq!(j["processes"][1]["user_s"], 0.0);
        assert!(j["user_s"].as_f64().unwrap() + j["system_s"].as_f64().unwrap() > 0.0);
    }
}
