//! Whether the valves follow the controllers' commands, from the pressure bridge's state
//! (`/pressure_bridge/state`), for the controllers' real-time loops.
//!
//! The joint loops integrate (SAC's integral D(s) and its adaptive gains K_I) and the
//! impedance model moves θ_m on its own; none of that may go on while the commands go
//! nowhere. The bridge holds its set points before its first command (at start, after a
//! release) and when commands stop coming, and ramps to P0 when it vents or is stopped.
//! Meanwhile a controller that went on stepping would wind up on an error it cannot act on
//! (measured on the two-host link: discovery that took 6 s before the first command reached
//! the bridge, SAC stepping from 0.1 s on, the arms swung off the ball within 1 s of that
//! command; the in-process twin, `pneumarm_stack`'s `ball_run::Link`, shows the same).
//!
//! So the controllers step only while the bridge's newest state says ACTIVE and is at most
//! `bridge_state_timeout_s` older than the node's clock. Otherwise SAC tracks the bridge's
//! set points (commands them, integrates and adapts nothing; `pneumarm_sac::ArmSac::track`)
//! and the impedance controller starts again from the measured arm each period, so that
//! both take over bumplessly once the bridge follows: the bridge goes ACTIVE on the first
//! tracked command, which equals its own set points. In lock-step none of this applies: the
//! plant waits for the set points of every stamp, so the valves follow every command.

use pneumarm_description::{arm_delta_p, Side, ARM_CHAMBERS, CHAMBERS};
use pneumarm_interfaces::pneumarm_msgs::BridgeState;
use pneumarm_node::time::secs_from_time;

/// The newest state of the bridge and what it says.
#[derive(Debug, Default)]
pub struct BridgeFollow {
    newest: Option<Newest>,
    /// Whether the controller stepped (followed) at the last period asked about.
    following: Option<bool>,
    /// Periods not stepped for the bridge; times that began.
    not_following_periods: u64,
    not_following_count: u64,
}

#[derive(Debug, Clone)]
struct Newest {
    stamp_s: f64,
    mode: u8,
    setpoints: Option<[f64; CHAMBERS]>,
}

/// The answer for one period.
#[derive(Debug, Clone, PartialEq)]
pub enum Follow {
    /// The bridge follows the commands: step.
    Yes,
    /// It does not (or is not known to): why, for the log.
    No(String),
}

/// A bridge mode's name as the bridge logs it.
pub fn mode_name(mode: u8) -> &'static str {
    match mode {
        BridgeState::ACTIVE => "ACTIVE",
        BridgeState::HOLDING => "HOLDING",
        BridgeState::VENTING => "VENTING",
        BridgeState::STOPPED => "STOPPED",
        BridgeState::LINK_LOST => "LINK_LOST",
        _ => "in an unknown mode",
    }
}

impl BridgeFollow {
    /// Nothing heard from the bridge yet.
    pub fn new() -> BridgeFollow {
        BridgeFollow::default()
    }

    /// Keeps `msg` if it is not older than the newest kept. Its set points are kept only if
    /// there are 28 and all are finite.
    pub fn keep(&mut self, msg: &BridgeState) {
        let stamp_s = secs_from_time(&msg.header.stamp);
        if self.newest.as_ref().is_some_and(|n| stamp_s < n.stamp_s) {
            return;
        }
        let setpoints = <[f64; CHAMBERS]>::try_from(msg.setpoints_pa.as_slice())
            .ok()
            .filter(|s| s.iter().all(|v| v.is_finite()));
        self.newest = Some(Newest {
            stamp_s,
            mode: msg.mode,
            setpoints,
        });
    }

    /// Whether the bridge follows at `now_s` (the node's clock): its newest state ACTIVE
    /// and stamped at most `timeout_s` before `now_s`. Counts and remembers the answer (see
    /// [`BridgeFollow::changed`]).
    pub fn ask(&mut self, now_s: f64, timeout_s: f64) -> Follow {
        let answer = match &self.newest {
            None => Follow::No("no state from the pressure bridge yet".into()),
            Some(n) if now_s - n.stamp_s > timeout_s => Follow::No(format!(
                "the pressure bridge's newest state is {:.3} s old (more than {timeout_s} s)",
                now_s - n.stamp_s
            )),
            Some(n) if n.mode != BridgeState::ACTIVE => Follow::No(format!(
                "the pressure bridge is {}, not following the commands",
                mode_name(n.mode)
            )),
            Some(_) => Follow::Yes,
        };
        let yes = answer == Follow::Yes;
        if !yes {
            self.not_following_periods += 1;
            if self.following != Some(false) {
                self.not_following_count += 1;
            }
        }
        self.following = Some(yes);
        answer
    }

    /// The ΔPc per twin cylinder of `side` that the bridge's newest set points apply (eq. 13
    /// inverted), if a state with set points has come.
    pub fn applied_delta_p(&self, side: Side) -> Option<[f64; 7]> {
        let s = self.newest.as_ref()?.setpoints?;
        let start = side.index() * ARM_CHAMBERS;
        let arm: [f64; ARM_CHAMBERS] = s[start..start + ARM_CHAMBERS]
            .try_into()
            .expect("28 chambers, two arms");
        Some(arm_delta_p(&arm))
    }

    /// Periods in which the bridge did not follow, and the times that began.
    pub fn not_following(&self) -> (u64, u64) {
        (self.not_following_periods, self.not_following_count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pneumarm_interfaces::std_msgs::Header;
    use pneumarm_node::time::time_from_secs;

    fn state(t: f64, mode: u8, setpoints: Vec<f64>) -> BridgeState {
        BridgeState {
            header: Header {
                stamp: time_from_secs(t),
                frame_id: String::new(),
            },
            mode,
            accepted: 0,
            rejected: 0,
            holds: 0,
            vents: 0,
            backend_errors: 0,
            setpoints_pa: setpoints,
        }
    }

    #[test]
    fn follows_only_while_the_newest_state_is_active_and_fresh() {
        let mut f = BridgeFollow::new();
        assert!(matches!(f.ask(1.0, 0.25), Follow::No(w) if w.contains("no state")));
        f.keep(&state(1.0, BridgeState::HOLDING, vec![]));
        assert!(matches!(f.ask(1.01, 0.25), Follow::No(w) if w.contains("HOLDING")));
        f.keep(&state(1.02, BridgeState::ACTIVE, vec![]));
        assert_eq!(f.ask(1.03, 0.25), Follow::Yes);
        // An older state does not replace a newer one.
        f.keep(&state(1.01, BridgeState::LINK_LOST, vec![]));
        assert_eq!(f.ask(1.04, 0.25), Follow::Yes);
        // Too old.
        assert!(matches!(f.ask(1.30, 0.25), Follow::No(w) if w.contains("old")));
        f.keep(&state(1.31, BridgeState::STOPPED, vec![]));
        assert!(matches!(f.ask(1.32, 0.25), Follow::No(w) if w.contains("STOPPED")));
        // Four periods not followed, in two spells (1.0-1.01 and 1.30-1.32).
        assert_eq!(f.not_following(), (4, 2));
    }

    #[test]
    fn the_applied_pressure_differences_are_those_of_the_arms_chambers() {
        let mut f = BridgeFollow::new();
        assert_eq!(f.applied_delta_p(Side::Left), None);
        // Chamber k of the plant order at 400 kPa + k kPa: each cylinder's ΔPc =
        // (P2 − P1)/2 = 0.5 kPa.
        let sp: Vec<f64> = (0..CHAMBERS).map(|k| 400e3 + 1e3 * k as f64).collect();
        f.keep(&state(1.0, BridgeState::ACTIVE, sp.clone()));
        for side in Side::BOTH {
            let d = f.applied_delta_p(side).unwrap();
            assert!(d.iter().all(|v| (v - 500.0).abs() < 1e-9), "{d:?}");
        }
        // Non-finite or short set points are not taken.
        let mut bad = sp;
        bad[3] = f64::NAN;
        f.keep(&state(1.1, BridgeState::ACTIVE, bad));
        assert_eq!(f.applied_delta_p(Side::Right), None);
    }
}
