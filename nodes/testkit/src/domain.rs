//! The DDS domains of the tests: one table, a range of domains per test binary, and the claim
//! of a domain for the length of one test.
//!
//! Tests on the same domain see each other's topics (discovery is on localhost, but every
//! process on this machine is on localhost). So no two test binaries share a range, and
//! within a range a test [claims](Domains::claim) a domain that no other test on this machine
//! holds at that moment: other tests of the same binary (cargo test runs them on threads,
//! cargo-nextest in processes of their own), or the same binary run again from another
//! checkout. Tests of different binaries can then run at the same time in any mix.
//!
//! A claim is a Unix socket bound to the abstract name `pneumarm-test-ros-domain-<id>`. The
//! kernel allows one bind of a name per network namespace — DDS on localhost is confined to
//! the same namespace — and frees it when the [`Domain`] is dropped or its process ends, in
//! whatever way: no lock files, nothing to clean up after a killed test.
//!
//! The table (checked against [`TABLE`] by a test of this crate). Claimed ranges stay at or
//! below 101: the RTPS ports of a domain d are 7400 + 250·d and up, and from d = 102 on they
//! fall into Linux's ephemeral ports (32768–60999), where any socket may already hold one.
//! The launcher's whole-run tests have fixed domains (in their file and in the README), which
//! they claim the same way, waiting while another run holds one.
//!
//! | domains | test binary | how |
//! | --- | --- | --- |
//! | 1..=6 | pneumarm_node: tests/dds_roundtrip.rs | claimed |
//! | 7 | pneumarm: tests/ros2_interop.rs, loopback capture | fixed, in a network namespace of its own |
//! | 8..=13 | pneumarm_node: tests/param_service.rs | claimed |
//! | 14..=19 | pneumarm_ros: tests/plant_node.rs | claimed |
//! | 20..=25 | pneumarm_ros: tests/impedance_node.rs | claimed |
//! | 26..=31 | pneumarm_ros: tests/sac_node.rs | claimed |
//! | 32..=37 | pneumarm_ros: tests/bridge_node.rs | claimed |
//! | 38..=43 | pneumarm_ros: tests/ball_task_node.rs | claimed |
//! | 44..=49 | pneumarm_recorder: tests/node.rs | claimed |
//! | 50..=55 | pneumarm_cli: tests/cli_node.rs | claimed |
//! | 56..=61 | pneumarm_cli: tests/bag_play.rs | claimed |
//! | 62..=67 | pneumarm: tests/ros2_interop.rs | claimed |
//! | 68..=70 | pneumarm: tests/ros2_parameters.rs | claimed |
//! | 71..=86 | pneumarm: tests/ball_handling.rs | fixed |
//! | 87..=90 | pneumarm: tests/two_hosts.rs | fixed |
//! | 91..=93 | pneumarm: tests/foxglove.rs | fixed |
//! | 94..=96 | pneumarm_node: examples/dds_pingpong.rs | claimed |
//! | 97..=99 | pneumarm_ros: tests/replay.rs | claimed |
//! | 100..=101 | pneumarm: tests/ball_handling.rs, more | fixed |
//! | 102..=232 | free | |
//!
//! Domain 0, the default, is left to the user's own runs.

use std::fmt;
use std::os::linux::net::SocketAddrExt;
use std::os::unix::net::{SocketAddr, UnixListener};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

/// The largest `ROS_DOMAIN_ID` (pneumarm_node's `MAX_DOMAIN_ID`).
pub const MAX_DOMAIN_ID: u16 = 232;

/// How long [`Domains::claim`] waits for a domain of its range to become free.
pub const CLAIM_WAIT: Duration = Duration::from_secs(300);

/// How long [`Domains::claim_fixed`] waits for its domain (another whole run may hold it).
pub const FIXED_CLAIM_WAIT: Duration = Duration::from_secs(1200);

/// How a range's domains are handed out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Allot {
    /// A test claims any free domain of the range.
    Claimed,
    /// A test names its domain (it is written in the test, and maybe in the README).
    Fixed,
    /// Named by the test and used only inside a network namespace of its own: no claim.
    OwnNetns,
}

/// A range of domains of one test binary: a row of [`TABLE`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Domains {
    /// The crate and test file, as `pneumarm_bridge: tests/bridge_node.rs`.
    pub binary: &'static str,
    /// The first domain of the range.
    pub first: u16,
    /// The last domain of the range (inclusive).
    pub last: u16,
    /// How its domains are handed out.
    pub allot: Allot,
}

const fn claimed(binary: &'static str, first: u16, last: u16) -> Domains {
    Domains {
        binary,
        first,
        last,
        allot: Allot::Claimed,
    }
}

const fn fixed(binary: &'static str, first: u16, last: u16) -> Domains {
    Domains {
        binary,
        first,
        last,
        allot: Allot::Fixed,
    }
}

/// pneumarm_node: tests/dds_roundtrip.rs.
pub const DDS_ROUNDTRIP: Domains = claimed("pneumarm_node: tests/dds_roundtrip.rs", 1, 6);
/// pneumarm: tests/ros2_interop.rs, the loopback capture (inside its own network namespace).
pub const ROS2_INTEROP_NETNS: Domains = Domains {
    binary: "pneumarm: tests/ros2_interop.rs, loopback capture",
    first: 7,
    last: 7,
    allot: Allot::OwnNetns,
};
/// pneumarm_node: tests/param_service.rs.
pub const PARAM_SERVICE: Domains = claimed("pneumarm_node: tests/param_service.rs", 8, 13);
/// pneumarm_ros: tests/plant_node.rs.
pub const PLANT_NODE: Domains = claimed("pneumarm_ros: tests/plant_node.rs", 14, 19);
/// pneumarm_ros: tests/impedance_node.rs.
pub const IMPEDANCE_NODE: Domains = claimed("pneumarm_ros: tests/impedance_node.rs", 20, 25);
/// pneumarm_ros: tests/sac_node.rs.
pub const SAC_NODE: Domains = claimed("pneumarm_ros: tests/sac_node.rs", 26, 31);
/// pneumarm_ros: tests/bridge_node.rs.
pub const BRIDGE_NODE: Domains = claimed("pneumarm_ros: tests/bridge_node.rs", 32, 37);
/// pneumarm_ros: tests/ball_task_node.rs.
pub const BALL_TASK_NODE: Domains = claimed("pneumarm_ros: tests/ball_task_node.rs", 38, 43);
/// pneumarm_recorder: tests/node.rs.
pub const RECORDER_NODE: Domains = claimed("pneumarm_recorder: tests/node.rs", 44, 49);
/// pneumarm_cli: tests/cli_node.rs.
pub const CLI_NODE: Domains = claimed("pneumarm_cli: tests/cli_node.rs", 50, 55);
/// pneumarm_cli: tests/bag_play.rs.
pub const BAG_PLAY: Domains = claimed("pneumarm_cli: tests/bag_play.rs", 56, 61);
/// pneumarm: tests/ros2_interop.rs.
pub const ROS2_INTEROP: Domains = claimed("pneumarm: tests/ros2_interop.rs", 62, 67);
/// pneumarm: tests/ros2_parameters.rs.
pub const ROS2_PARAMETERS: Domains = claimed("pneumarm: tests/ros2_parameters.rs", 68, 70);
/// pneumarm: tests/ball_handling.rs (fixed domains, one or two per test).
pub const BALL_HANDLING: Domains = fixed("pneumarm: tests/ball_handling.rs", 71, 86);
/// pneumarm: tests/two_hosts.rs (fixed domains, in the README).
pub const TWO_HOSTS: Domains = fixed("pneumarm: tests/two_hosts.rs", 87, 90);
/// pneumarm: tests/foxglove.rs (fixed domains).
pub const FOXGLOVE: Domains = fixed("pneumarm: tests/foxglove.rs", 91, 93);
/// pneumarm_node: examples/dds_pingpong.rs (a measurement, not a test; claimed all the same).
pub const DDS_PINGPONG: Domains = claimed("pneumarm_node: examples/dds_pingpong.rs", 94, 96);
/// pneumarm_ros: tests/replay.rs (the run it records).
pub const REPLAY: Domains = claimed("pneumarm_ros: tests/replay.rs", 97, 99);
/// pneumarm: tests/ball_handling.rs, its tests past the first range's.
pub const BALL_HANDLING_MORE: Domains = fixed("pneumarm: tests/ball_handling.rs, more", 100, 101);

/// Every range, in the order of the domains.
pub const TABLE: &[Domains] = &[
    DDS_ROUNDTRIP,
    ROS2_INTEROP_NETNS,
    PARAM_SERVICE,
    PLANT_NODE,
    IMPEDANCE_NODE,
    SAC_NODE,
    BRIDGE_NODE,
    BALL_TASK_NODE,
    RECORDER_NODE,
    CLI_NODE,
    BAG_PLAY,
    ROS2_INTEROP,
    ROS2_PARAMETERS,
    BALL_HANDLING,
    TWO_HOSTS,
    FOXGLOVE,
    DDS_PINGPONG,
    REPLAY,
    BALL_HANDLING_MORE,
];

/// A domain held by this test until dropped: no other test on this machine (in this network
/// namespace) is handed it meanwhile. Keep it alive as long as anything runs on the domain.
#[must_use = "the domain is free for others again once this is dropped"]
pub struct Domain {
    id: u16,
    _claim: UnixListener,
}

impl Domain {
    /// The `ROS_DOMAIN_ID`.
    pub fn id(&self) -> u16 {
        self.id
    }
}

impl fmt::Display for Domain {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.id)
    }
}

impl fmt::Debug for Domain {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Domain({})", self.id)
    }
}

/// The claim of `id`, or None while another holds it.
fn try_claim(id: u16) -> Option<Domain> {
    let name = format!("pneumarm-test-ros-domain-{id}");
    let addr = SocketAddr::from_abstract_name(name.as_bytes()).expect("an abstract socket name");
    match UnixListener::bind_addr(&addr) {
        Ok(claim) => Some(Domain { id, _claim: claim }),
        Err(e) if e.kind() == std::io::ErrorKind::AddrInUse => None,
        Err(e) => panic!("cannot claim DDS domain {id} (socket {name:?}): {e}"),
    }
}

/// Where in a range a claim starts looking: spread by process and by call, so that the tests
/// of one binary and of its other runs rarely try the same domain first.
fn start_offset(len: u32) -> u32 {
    static CALLS: AtomicU32 = AtomicU32::new(0);
    let n = CALLS.fetch_add(1, Ordering::Relaxed);
    (std::process::id().wrapping_mul(7).wrapping_add(n)) % len
}

impl Domains {
    /// Whether `id` is in the range.
    pub fn contains(&self, id: u16) -> bool {
        (self.first..=self.last).contains(&id)
    }

    /// How many domains the range has.
    pub fn len(&self) -> u32 {
        u32::from(self.last - self.first) + 1
    }

    /// Never: a range has at least one domain.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// A free domain of this (claimed) range, held until the [`Domain`] is dropped. Waits up
    /// to [`CLAIM_WAIT`] while every one is held, then panics.
    pub fn claim(&self) -> Domain {
        assert_eq!(
            self.allot,
            Allot::Claimed,
            "{}: its domains are fixed; use claim_fixed",
            self.binary
        );
        self.claim_within(CLAIM_WAIT)
    }

    /// [`claim`](Self::claim), waiting at most `wait`.
    pub fn claim_within(&self, wait: Duration) -> Domain {
        let start = Instant::now();
        let len = self.len();
        loop {
            let first = start_offset(len);
            for k in 0..len {
                let id = self.first + ((first + k) % len) as u16;
                if let Some(claimed) = try_claim(id) {
                    return claimed;
                }
            }
            assert!(
                start.elapsed() < wait,
                "no free DDS domain in {}..={} ({}) within {wait:?}: other tests hold all",
                self.first,
                self.last,
                self.binary
            );
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    /// The fixed domain `id` of this range, held until the [`Domain`] is dropped. Waits up to
    /// [`FIXED_CLAIM_WAIT`] while another test holds it (another run of the same test), then
    /// panics.
    pub fn claim_fixed(&self, id: u16) -> Domain {
        self.claim_fixed_within(id, FIXED_CLAIM_WAIT)
    }

    /// [`claim_fixed`](Self::claim_fixed), waiting at most `wait`.
    pub fn claim_fixed_within(&self, id: u16, wait: Duration) -> Domain {
        assert!(
            self.contains(id),
            "domain {id} is not in {}..={}, the range of {} (domain::TABLE)",
            self.first,
            self.last,
            self.binary
        );
        assert_ne!(self.allot, Allot::OwnNetns, "{}: no claim", self.binary);
        let start = Instant::now();
        let mut told = false;
        loop {
            if let Some(claimed) = try_claim(id) {
                return claimed;
            }
            assert!(
                start.elapsed() < wait,
                "DDS domain {id} ({}) still held by another test after {wait:?}",
                self.binary
            );
            if !told {
                eprintln!("DDS domain {id} is held by another test; waiting for it");
                told = true;
            }
            std::thread::sleep(Duration::from_millis(500));
        }
    }

    /// The domain `id` of a range used only inside a network namespace of the test's own,
    /// where no other test can see it: nothing to claim.
    pub fn in_own_netns(&self, id: u16) -> u16 {
        assert_eq!(self.allot, Allot::OwnNetns, "{}: claim it", self.binary);
        assert!(self.contains(id), "domain {id} is not in {self:?}");
        id
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ranges_are_apart_in_order_and_valid() {
        for r in TABLE {
            assert!(r.first <= r.last && r.last <= MAX_DOMAIN_ID, "{r:?}");
            assert!(r.first > 0, "domain 0 is the user's: {r:?}");
            if r.allot == Allot::Claimed {
                assert!(r.last <= 101, "in the ephemeral ports: {r:?}");
            }
        }
        for w in TABLE.windows(2) {
            assert!(w[0].last < w[1].first, "{:?} and {:?} overlap", w[0], w[1]);
        }
        let mut names: Vec<_> = TABLE.iter().map(|r| r.binary).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), TABLE.len(), "a binary named twice");
    }

    /// The table in this module's documentation is [`TABLE`].
    #[test]
    fn the_documented_table_is_the_table() {
        let doc: Vec<(String, String)> = include_str!("domain.rs")
            .lines()
            .filter_map(|l| l.strip_prefix("//! | "))
            .filter(|l| l.starts_with(|c: char| c.is_ascii_digit()))
            .map(|l| {
                let cells: Vec<&str> = l.split(" | ").collect();
                (cells[0].to_string(), cells[1].to_string())
            })
            .filter(|(_, binary)| binary != "free")
            .collect();
        let table: Vec<(String, String)> = TABLE
            .iter()
            .map(|r| {
                let range = if r.first == r.last {
                    r.first.to_string()
                } else {
                    format!("{}..={}", r.first, r.last)
                };
                (range, r.binary.to_string())
            })
            .collect();
        assert_eq!(doc, table);
    }

    #[test]
    fn a_claimed_domain_is_not_handed_out_again_until_dropped() {
        // The kit's own range for this test: one nobody else claims (free in the table).
        let r = Domains {
            binary: "pneumarm_testkit: unit test",
            first: 228,
            last: 229,
            allot: Allot::Claimed,
        };
        let a = r.claim_within(Duration::from_secs(30));
        let b = r.claim_within(Duration::from_secs(30));
        assert_ne!(a.id(), b.id());
        assert!(r.contains(a.id()) && r.contains(b.id()));
        let full = std::panic::catch_unwind(|| r.claim_within(Duration::from_millis(300)));
        assert!(full.is_err(), "a third claim in a range of two");
        let again = Domains {
            allot: Allot::Fixed,
            ..r
        };
        let id = a.id();
        assert!(
            std::panic::catch_unwind(|| again.claim_fixed_within(id, Duration::from_millis(300)))
                .is_err(),
            "a held fixed domain handed out"
        );
        drop(a);
        assert_eq!(
            again.claim_fixed_within(id, Duration::from_secs(5)).id(),
            id
        );
    }
}
