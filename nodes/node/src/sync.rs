//! The exact-time synchroniser every node uses for inputs that must share a stamp (the
//! plant's `/joint_states` and `wrench` of one period, the impedance controller's output for
//! it, both arms' pressure commands for it): `message_filters`' ExactTime policy, bounded, with
//! one rule for bad stamps.
//!
//! The rule, for every node:
//! - a stamp not after the last one stepped is **stale**: refused and counted (a late message,
//!   or a second writer replaying old stamps);
//! - a stamp more than `max_ahead_s` after the node's clock now is from the **future**:
//!   refused and counted, so that one message stamped 1000 s ahead cannot make every real one
//!   stale afterwards; a node without a time (no clock: a lock-step node with `--no-clock`,
//!   or before the first `/clock` under sim time) judges by the newest stamp it has taken
//!   (the very first is taken as it comes);
//! - when a newer stamp becomes complete, the older ones still waiting will never be, and are
//!   dropped as **incomplete** and counted;
//! - at most `capacity` stamps wait; beyond it the oldest are dropped as **overflow**.
//!
//! A message whose content is unusable is the node's to reject before it reaches a slot (it
//! counts it by kind; content first, then the stamp, so that each sample is counted once, by
//! its first fault); the stamp then still completes or not as the node decides (the
//! impedance controller fills the slot with the rejection, so the period is answered with a
//! hold).

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use pneumarm_interfaces::builtin_interfaces::Time;

/// A stamp as an exact key: (sec, nanosec), ordered in time.
pub type Stamp = (i32, u32);

/// The key of a message stamp.
pub fn stamp_key(t: &Time) -> Stamp {
    (t.sec, t.nanosec)
}

/// The message stamp of a key.
pub fn stamp_time(k: Stamp) -> Time {
    Time {
        sec: k.0,
        nanosec: k.1,
    }
}

fn secs(k: Stamp) -> f64 {
    k.0 as f64 + k.1 as f64 * 1e-9
}

/// The newest time of the node's clock as a stamp, the `now` the rule judges the future by;
/// None under sim time before the first `/clock`.
pub fn clock_stamp(clock: &crate::Clock<'_>) -> Option<Stamp> {
    clock
        .high_water_secs()
        .map(|t| stamp_key(&crate::time::time_from_secs(t)))
}

/// Whether stamp `t` is from the **future**: more than `max_ahead_s` after `now` (never
/// before the node has a time). The rule's test for a node that keeps no [`ExactTime`]
/// (a real-time loop that takes the newest input).
pub fn is_future(t: Stamp, now: Option<Stamp>, max_ahead_s: f64) -> bool {
    now.is_some_and(|n| secs(t) > secs(n) + max_ahead_s)
}

/// Why a stamp was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refused {
    /// Not after the last stamp stepped.
    Stale,
    /// Too far after the node's clock.
    Future,
}

impl Refused {
    /// As the counters and logs name it.
    pub fn name(self) -> &'static str {
        match self {
            Refused::Stale => "stale stamp",
            Refused::Future => "stamp in the future",
        }
    }
}

/// What the synchroniser refused or dropped, by reason.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct SyncCounts {
    /// Messages stamped not after the last stamp stepped.
    pub stale: u64,
    /// Messages stamped more than `max_ahead_s` after the node's clock.
    pub future: u64,
    /// Stamps dropped unfinished because a newer one completed.
    pub incomplete: u64,
    /// Stamps dropped because `capacity` were waiting.
    pub overflow: u64,
}

impl SyncCounts {
    /// The counts as `/diagnostics` names them.
    pub fn values(&self) -> Vec<(String, u64)> {
        [
            ("stale stamps", self.stale),
            ("future stamps", self.future),
            ("incomplete stamps", self.incomplete),
            ("overflowed stamps", self.overflow),
        ]
        .map(|(k, v)| (k.to_string(), v))
        .to_vec()
    }

    /// The stamps refused (stale and future): inputs rejected.
    pub fn refused(&self) -> u64 {
        self.stale + self.future
    }

    /// The stamps refused or dropped for any reason.
    pub fn total(&self) -> u64 {
        self.stale + self.future + self.incomplete + self.overflow
    }
}

/// Slots of inputs by exact stamp. `S` is the node's slot: one `Option` per input.
#[derive(Debug)]
pub struct ExactTime<S> {
    slots: BTreeMap<Stamp, (S, Instant)>,
    last: Option<Stamp>,
    /// The newest stamp taken into a slot: the time judged by without a clock.
    newest: Option<Stamp>,
    capacity: usize,
    max_ahead_s: f64,
    repeats: bool,
    counts: SyncCounts,
}

impl<S: Default> ExactTime<S> {
    /// At most `capacity` stamps wait (at least one); stamps more than `max_ahead_s` after
    /// the node's clock are refused.
    pub fn new(capacity: usize, max_ahead_s: f64) -> Self {
        ExactTime {
            slots: BTreeMap::new(),
            last: None,
            newest: None,
            capacity: capacity.max(1),
            max_ahead_s,
            repeats: false,
            counts: SyncCounts::default(),
        }
    }

    /// The same, answering the last stamp stepped again: its inputs fill a slot of their own,
    /// and [`ExactTime::take_complete`] hands it out again once complete (the plant's
    /// start-up heartbeat re-publishes its first state until set points come, and a node
    /// that answered it once answers it again, for a consumer that joined late). Only
    /// stamps before the last are then stale.
    pub fn answering_repeats(capacity: usize, max_ahead_s: f64) -> Self {
        ExactTime {
            repeats: true,
            ..ExactTime::new(capacity, max_ahead_s)
        }
    }

    /// Why stamp `t` would be refused now, if it would (nothing counted): for a message the
    /// node has refused for its content already, which is counted once, by that.
    pub fn check(&self, t: Stamp, now: Option<Stamp>) -> Option<Refused> {
        if self
            .last
            .is_some_and(|l| t < l || (t == l && !self.repeats))
        {
            return Some(Refused::Stale);
        }
        if is_future(t, now.or(self.newest), self.max_ahead_s) {
            return Some(Refused::Future);
        }
        None
    }

    /// The slot of stamp `t` (made if new), or why `t` is refused (counted). `now`: the
    /// node's clock, None when it has no time yet.
    pub fn slot(&mut self, t: Stamp, now: Option<Stamp>) -> Result<&mut S, Refused> {
        match self.check(t, now) {
            Some(Refused::Stale) => {
                self.counts.stale += 1;
                return Err(Refused::Stale);
            }
            Some(Refused::Future) => {
                self.counts.future += 1;
                return Err(Refused::Future);
            }
            None => {}
        }
        self.newest = self.newest.max(Some(t));
        if !self.slots.contains_key(&t) {
            while self.slots.len() >= self.capacity {
                self.slots.pop_first();
                self.counts.overflow += 1;
            }
        }
        Ok(&mut self
            .slots
            .entry(t)
            .or_insert_with(|| (S::default(), Instant::now()))
            .0)
    }

    /// The oldest stamp whose slot is `complete`, taken out with its slot; it becomes the
    /// last stamp stepped, and the older ones still waiting are dropped (counted incomplete).
    pub fn take_complete(&mut self, complete: impl Fn(&S) -> bool) -> Option<(Stamp, S)> {
        let t = *self.slots.iter().find(|(_, (s, _))| complete(s))?.0;
        let newer = self.slots.split_off(&t);
        self.counts.incomplete += self.slots.len() as u64;
        self.slots = newer;
        let (s, _) = self.slots.remove(&t).expect("found above");
        self.last = Some(t);
        Some((t, s))
    }

    /// The oldest stamp waiting, taken out with its slot if `take(stamp, slot)` says so; it
    /// becomes the last stamp stepped. For a node that steps an incomplete stamp by a rule of
    /// its own (a SAC controller holding its last reference while the impedance controller
    /// is silent).
    pub fn take_oldest_if(&mut self, take: impl Fn(Stamp, &S) -> bool) -> Option<(Stamp, S)> {
        let (&t, (s, _)) = self.slots.iter().next()?;
        if !take(t, s) {
            return None;
        }
        let (s, _) = self.slots.remove(&t).expect("found above");
        self.last = Some(t);
        Some((t, s))
    }

    /// The newest stamp waiting.
    pub fn newest_waiting(&self) -> Option<Stamp> {
        self.slots.last_key_value().map(|(t, _)| *t)
    }

    /// The last stamp stepped.
    pub fn last(&self) -> Option<Stamp> {
        self.last
    }

    /// The oldest stamp waiting, its slot and how long it has waited.
    pub fn oldest_waiting(&self) -> Option<(Stamp, &S, Duration)> {
        self.slots
            .iter()
            .next()
            .map(|(t, (s, since))| (*t, s, since.elapsed()))
    }

    /// Whether any stamp is waiting.
    pub fn is_waiting(&self) -> bool {
        !self.slots.is_empty()
    }

    /// Forgets the slots and the last stamp (the clock went back: a restart of the plant).
    pub fn restart(&mut self) {
        self.slots.clear();
        self.last = None;
        self.newest = None;
    }

    /// The counts so far.
    pub fn counts(&self) -> SyncCounts {
        self.counts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Default, Debug)]
    struct Two {
        a: Option<u8>,
        b: Option<u8>,
    }

    fn full(s: &Two) -> bool {
        s.a.is_some() && s.b.is_some()
    }

    const NOW: Option<Stamp> = Some((10, 0));

    #[test]
    fn pairs_by_exact_stamp_and_drops_older_incomplete_ones() {
        let mut x: ExactTime<Two> = ExactTime::new(10, 1.0);
        x.slot((9, 0), NOW).unwrap().a = Some(1);
        x.slot((9, 10), NOW).unwrap().a = Some(2);
        x.slot((9, 20), NOW).unwrap().a = Some(3);
        assert!(x.take_complete(full).is_none());
        x.slot((9, 10), NOW).unwrap().b = Some(20);
        let (t, s) = x.take_complete(full).unwrap();
        assert_eq!((t, s.a, s.b), ((9, 10), Some(2), Some(20)));
        // (9, 0) will never complete now.
        assert_eq!(x.counts().incomplete, 1);
        assert_eq!(x.last(), Some((9, 10)));
        assert_eq!(x.oldest_waiting().map(|w| w.0), Some((9, 20)));
    }

    #[test]
    fn the_oldest_stamp_is_taken_by_the_nodes_rule_and_becomes_the_last() {
        let mut x: ExactTime<Two> = ExactTime::new(10, 1.0);
        assert!(x.take_oldest_if(|_, _| true).is_none());
        x.slot((9, 0), NOW).unwrap().a = Some(1);
        // Alone: no newer stamp.
        let newest = x.newest_waiting().unwrap();
        assert!(x.take_oldest_if(|t, _| newest > t).is_none());
        x.slot((9, 10), NOW).unwrap().a = Some(2);
        let newest = x.newest_waiting().unwrap();
        let (t, s) = x
            .take_oldest_if(|t, s| newest == (9, 10) && t < newest && s.b.is_none())
            .unwrap();
        assert_eq!((t, s.a), ((9, 0), Some(1)));
        assert_eq!(x.last(), Some((9, 0)));
        // Its b, late, is stale now; the newer stamp still waits.
        assert_eq!(x.slot((9, 0), NOW).unwrap_err(), Refused::Stale);
        assert_eq!(x.oldest_waiting().map(|w| w.0), Some((9, 10)));
        assert_eq!(x.counts().incomplete, 0);
    }

    #[test]
    fn stale_and_future_stamps_are_refused_and_counted() {
        let mut x: ExactTime<Two> = ExactTime::new(10, 1.0);
        x.slot((9, 0), NOW).unwrap().a = Some(1);
        x.slot((9, 0), NOW).unwrap().b = Some(1);
        x.take_complete(full).unwrap();
        assert_eq!(x.slot((9, 0), NOW).unwrap_err(), Refused::Stale);
        assert_eq!(x.slot((8, 0), NOW).unwrap_err(), Refused::Stale);
        // 1000 s ahead of the clock: refused, and the real stamps after it still pass.
        assert_eq!(x.slot((1010, 0), NOW).unwrap_err(), Refused::Future);
        assert!(x.slot((10, 500_000_000), NOW).is_ok());
        // Without a time, the newest stamp taken (10.5 s) is what the future is judged by.
        assert_eq!(x.slot((1010, 0), None).unwrap_err(), Refused::Future);
        assert!(x.slot((11, 400_000_000), None).is_ok());
        let c = x.counts();
        assert_eq!((c.stale, c.future), (2, 2));
    }

    #[test]
    fn without_a_clock_the_newest_stamp_taken_is_the_time() {
        let mut x: ExactTime<Two> = ExactTime::new(10, 1.0);
        // The first is taken as it comes; each period after it is within the margin.
        for k in 0..300u32 {
            let t = ((k / 100) as i32, (k % 100) * 10_000_000);
            x.slot(t, None).unwrap().a = Some(1);
            x.slot(t, None).unwrap().b = Some(1);
            assert_eq!(x.take_complete(full).map(|c| c.0), Some(t));
        }
        // A second writer's stamp 1000 s ahead: refused, and the chain goes on.
        assert_eq!(x.slot((1002, 0), None).unwrap_err(), Refused::Future);
        assert!(x.slot((3, 0), None).is_ok());
        // A clock, when there is one, is what counts.
        assert!(x.slot((1002, 0), Some((1001, 500_000_000))).is_ok());
        // A restart forgets the newest too.
        x.restart();
        assert!(x.slot((0, 10_000_000), None).is_ok());
        assert_eq!(x.counts().future, 1);
    }

    #[test]
    fn at_most_capacity_stamps_wait() {
        let mut x: ExactTime<Two> = ExactTime::new(3, 1.0);
        for k in 0..5u32 {
            x.slot((9, k), NOW).unwrap().a = Some(k as u8);
        }
        assert_eq!(x.counts().overflow, 2);
        assert_eq!(x.oldest_waiting().map(|w| w.0), Some((9, 2)));
        x.restart();
        assert!(!x.is_waiting() && x.last().is_none());
    }

    #[test]
    fn the_last_stamp_again_is_answered_when_asked_for() {
        let mut x: ExactTime<Two> = ExactTime::answering_repeats(10, 1.0);
        x.slot((9, 0), NOW).unwrap().a = Some(1);
        x.slot((9, 0), NOW).unwrap().b = Some(1);
        assert_eq!(x.take_complete(full).map(|c| c.0), Some((9, 0)));
        // The same stamp again: a slot of its own, handed out again once complete.
        assert_eq!(x.check((9, 0), NOW), None);
        x.slot((9, 0), NOW).unwrap().a = Some(2);
        x.slot((9, 0), NOW).unwrap().b = Some(2);
        let (t, s) = x.take_complete(full).unwrap();
        assert_eq!((t, s.a), ((9, 0), Some(2)));
        // Older ones are still stale; check counts nothing, slot does.
        assert_eq!(x.check((8, 0), NOW), Some(Refused::Stale));
        assert_eq!(x.counts().stale, 0);
        assert!(x.slot((8, 0), NOW).is_err());
        assert_eq!(x.counts().stale, 1);
    }
}
