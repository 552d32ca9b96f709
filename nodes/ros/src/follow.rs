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
use pneumarm_node::{qos, Node, NodeError, Subscription};

/// A controller's subscription to `/pressure_bridge/state` (best effort, keep last 10: only
/// the newest is of use), if it waits for the bridge (`on`).
pub fn subscription(
    node: &Node,
    on: bool,
) -> Result<Option<Subscription<'_, BridgeState>>, NodeError> {
    if !on {
        return Ok(None);
    }
    let topic = pneumarm_interfaces::topics::BRIDGE_STATE.name();
    Ok(Some(node.subscription(topic, qos::control_input(false))?))
}

/// The newest state of the bridge, what it says, and the spells in which it did not follow.
#[derive(Debug, Default)]
pub struct BridgeFollow {
    newest: Option<Newest>,
    /// Whether the controller waits for the bridge at all ([`BridgeFollow::set_waiting`]).
    waiting: bool,
    /// Since when (s) the bridge has not followed, during a spell.
    since: Option<f64>,
    /// Periods not followed; spells that ended with the bridge following again.
    not_followed: u64,
    resumed: u64,
}

#[derive(Debug, Clone)]
struct Newest {
    stamp_s: f64,
    mode: u8,
    setpoints: Option<[f64; CHAMBERS]>,
}

/// What a controller does while the bridge does not follow, and when it follows again, for
/// the log.
#[derive(Debug, Clone, Copy)]
pub struct Words {
    /// Meanwhile, e.g. "commanding the set points it applies".
    pub meanwhile: &'static str,
    /// Once it follows again, e.g. "taking over bumplessly".
    pub resumed: &'static str,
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
    /// Nothing heard from the bridge yet; not waiting for it (as in a replay) until
    /// [`BridgeFollow::set_waiting`].
    pub fn new() -> BridgeFollow {
        BridgeFollow::default()
    }

    /// Whether to wait for the bridge: the node's `wait_for_bridge` unless the plant waits
    /// for the set points (a lock-step experiment, `--no-clock`), where the valves follow
    /// every command by construction. Set by the node binary.
    pub fn set_waiting(&mut self, on: bool) {
        self.waiting = on;
    }

    /// Whether the controller waits for the bridge.
    pub fn waiting(&self) -> bool {
        self.waiting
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

    /// Why the bridge does not follow at `now_s` (the node's clock), if it does not: its
    /// newest state missing, not ACTIVE, or stamped more than `timeout_s` before `now_s`.
    fn why_not(&self, now_s: f64, timeout_s: f64) -> Option<String> {
        match &self.newest {
            None => Some("no state from the pressure bridge yet".into()),
            Some(n) if now_s - n.stamp_s > timeout_s => Some(format!(
                "the pressure bridge's newest state is {:.3} s old (more than {timeout_s} s)",
                now_s - n.stamp_s
            )),
            Some(n) if n.mode != BridgeState::ACTIVE => Some(format!(
                "the pressure bridge is {}, not following the commands",
                mode_name(n.mode)
            )),
            Some(_) => None,
        }
    }

    /// Whether the controller steps at `now_s`: not waiting, or the bridge follows (its
    /// newest state ACTIVE and at most `timeout_s` old). Counts the periods not followed; logs the start of each
    /// spell (info before the controller's first step, `first`, warn after it) and its end.
    pub fn follows(&mut self, now_s: f64, timeout_s: f64, first: bool, words: &Words) -> bool {
        if !self.waiting {
            return true;
        }
        match self.why_not(now_s, timeout_s) {
            Some(why) => {
                self.not_followed += 1;
                if self.since.is_none() {
                    self.since = Some(now_s);
                    let line = format!(
                        "t = {now_s:.3} s: {why}: {} until it follows",
                        words.meanwhile
                    );
                    if first {
                        log::info!("{line}");
                    } else {
                        log::warn!("{line}");
                    }
                }
                false
            }
            None => {
                if let Some(since) = self.since.take() {
                    self.resumed += 1;
                    log::info!(
                        "t = {now_s:.3} s: the pressure bridge follows the commands: {} after \
                         {:.3} s",
                        words.resumed,
                        now_s - since
                    );
                }
                true
            }
        }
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

    /// Periods in which the bridge did not follow.
    pub fn not_followed(&self) -> u64 {
        self.not_followed
    }

    /// Spells not followed that ended with the bridge following again.
    pub fn resumed(&self) -> u64 {
        self.resumed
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

    const WORDS: Words = Words {
        meanwhile: "waiting",
        resumed: "on",
    };

    #[test]
    fn follows_only_while_the_newest_state_is_active_and_fresh() {
        let mut f = BridgeFollow::new();
        // Not waiting: every period steps, nothing is counted.
        assert!(f.follows(1.0, 0.25, true, &WORDS));
        assert_eq!(f.not_followed(), 0);
        f.set_waiting(true);
        assert_eq!(
            f.why_not(1.0, 0.25).as_deref(),
            Some("no state from the pressure bridge yet")
        );
        assert!(!f.follows(1.0, 0.25, true, &WORDS));
        f.keep(&state(1.0, BridgeState::HOLDING, vec![]));
        assert!(f.why_not(1.01, 0.25).unwrap().contains("HOLDING"));
        assert!(!f.follows(1.01, 0.25, true, &WORDS));
        f.keep(&state(1.02, BridgeState::ACTIVE, vec![]));
        assert!(f.follows(1.03, 0.25, true, &WORDS));
        // An older state does not replace a newer one.
        f.keep(&state(1.01, BridgeState::LINK_LOST, vec![]));
        assert!(f.follows(1.04, 0.25, false, &WORDS));
        // Too old.
        assert!(f.why_not(1.30, 0.25).unwrap().contains("old"));
        assert!(!f.follows(1.30, 0.25, false, &WORDS));
        f.keep(&state(1.31, BridgeState::STOPPED, vec![]));
        assert!(f.why_not(1.32, 0.25).unwrap().contains("STOPPED"));
        assert!(!f.follows(1.32, 0.25, false, &WORDS));
        // Four periods not followed, in two spells (1.0-1.01 and 1.30-1.32), one ended.
        assert_eq!((f.not_followed(), f.resumed()), (4, 1));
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
