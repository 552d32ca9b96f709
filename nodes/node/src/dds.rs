//! The DDS domain participant, configured from the environment as ROS 2 Jazzy does.
//!
//! | variable | values | default |
//! |---|---|---|
//! | `ROS_DOMAIN_ID` | `0` ..= `232` | `0` (also when empty) |
//! | `ROS_AUTOMATIC_DISCOVERY_RANGE` | `LOCALHOST`, `SUBNET`, `OFF`, `SYSTEM_DEFAULT` | `SUBNET` (also when empty) |
//! | `ROS_LOCALHOST_ONLY` | `1` forces `LOCALHOST` (deprecated in Jazzy, still honoured) | |
//!
//! What each range means here, on RustDDS:
//!
//! - `LOCALHOST`: only 127.0.0.1 is used for multicast and advertised for unicast
//!   (`with_only_networks([127.0.0.1])`), and participants on this host are also found by
//!   unicast to the first participant ports on 127.0.0.1. Nothing is sent to another host.
//! - `SUBNET`: every interface, RustDDS's normal behaviour.
//! - `SYSTEM_DEFAULT`: RustDDS's defaults untouched (the same as `SUBNET` on RustDDS).
//! - `OFF`: no interface is used or advertised and no localhost peers are contacted, so no
//!   other participant finds this one. (rmw's `OFF` still allows same-process traffic; here
//!   there is none, not even between a publisher and a subscription of one participant.)
//!
//! `ROS_STATIC_PEERS` is not supported (ignored).

use std::fmt;
use std::net::{IpAddr, Ipv4Addr};

use ros2_client::dds::rustdds::{DomainParticipant, DomainParticipantBuilder};

/// The largest valid `ROS_DOMAIN_ID` (the RTPS port formula runs out after it).
pub const MAX_DOMAIN_ID: u16 = 232;

/// `ROS_AUTOMATIC_DISCOVERY_RANGE`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// `OFF`: no discovery with other participants.
    Off,
    /// `LOCALHOST`: this host only, over 127.0.0.1.
    Localhost,
    /// `SUBNET`: every interface (the ROS 2 default).
    Subnet,
    /// `SYSTEM_DEFAULT`: the middleware's own defaults.
    SystemDefault,
}

impl DiscoveryRange {
    /// The ROS spelling, e.g. `LOCALHOST`.
    pub fn as_str(self) -> &'static str {
        match self {
            DiscoveryRange::Off => "OFF",
            DiscoveryRange::Localhost => "LOCALHOST",
            DiscoveryRange::Subnet => "SUBNET",
            DiscoveryRange::SystemDefault => "SYSTEM_DEFAULT",
        }
    }
}

/// A bad `ROS_DOMAIN_ID` or `ROS_AUTOMATIC_DISCOVERY_RANGE`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("environment: {var}={value:?}: {reason}")]
pub struct EnvError {
    /// The variable.
    pub var: &'static str,
    /// Its value.
    pub value: String,
    /// What is wrong with it.
    pub reason: &'static str,
}

/// The DDS settings of a node: domain and discovery range.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DdsConfig {
    /// The DDS domain, 0 ..= [`MAX_DOMAIN_ID`].
    pub domain_id: u16,
    /// The discovery range.
    pub range: DiscoveryRange,
}

impl DdsConfig {
    /// Localhost-only on `domain_id`: what the suite's launchers and tests use.
    pub fn localhost(domain_id: u16) -> DdsConfig {
        DdsConfig {
            domain_id,
            range: DiscoveryRange::Localhost,
        }
    }

    /// From this process's environment.
    pub fn from_env() -> Result<DdsConfig, EnvError> {
        DdsConfig::from_lookup(|name| std::env::var(name).ok())
    }

    /// From the variables `lookup` gives (`None` = unset), for tests and launchers.
    pub fn from_lookup(lookup: impl Fn(&str) -> Option<String>) -> Result<DdsConfig, EnvError> {
        let domain_id = match lookup("ROS_DOMAIN_ID") {
            None => 0,
            Some(v) if v.trim().is_empty() => 0,
            Some(v) => match v.trim().parse::<u16>() {
                Ok(d) if d <= MAX_DOMAIN_ID => d,
                _ => {
                    return Err(EnvError {
                        var: "ROS_DOMAIN_ID",
                        value: v,
                        reason: "expected an integer from 0 to 232",
                    })
                }
            },
        };
        let range = match lookup("ROS_AUTOMATIC_DISCOVERY_RANGE") {
            None => DiscoveryRange::Subnet,
            Some(v) => match v.trim() {
                "" | "SUBNET" => DiscoveryRange::Subnet,
                "LOCALHOST" => DiscoveryRange::Localhost,
                "OFF" => DiscoveryRange::Off,
                "SYSTEM_DEFAULT" => DiscoveryRange::SystemDefault,
                _ => {
                    return Err(EnvError {
                        var: "ROS_AUTOMATIC_DISCOVERY_RANGE",
                        value: v,
                        reason: "expected LOCALHOST, SUBNET, OFF or SYSTEM_DEFAULT",
                    })
                }
            },
        };
        // Jazzy still honours the deprecated ROS_LOCALHOST_ONLY=1, over the range.
        let range = if lookup("ROS_LOCALHOST_ONLY").is_some_and(|v| v.trim() == "1") {
            DiscoveryRange::Localhost
        } else {
            range
        };
        Ok(DdsConfig { domain_id, range })
    }

    /// A RustDDS participant builder with these settings.
    pub fn participant_builder(&self) -> DomainParticipantBuilder {
        let builder = DomainParticipantBuilder::new(self.domain_id);
        match self.range {
            DiscoveryRange::Localhost => builder
                .with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)])
                .same_host_loopback(true),
            DiscoveryRange::Off => builder
                .with_only_networks(Vec::<IpAddr>::new())
                .same_host_loopback(false),
            DiscoveryRange::Subnet | DiscoveryRange::SystemDefault => builder,
        }
    }

    /// A new RustDDS participant with these settings.
    pub fn domain_participant(&self) -> Result<DomainParticipant, String> {
        self.participant_builder()
            .build()
            .map_err(|e| format!("cannot create the DDS participant on {self}: {e}"))
    }

    /// A new ros2-client context on a participant with these settings.
    pub fn context(&self) -> Result<ros2_client::Context, String> {
        let participant = self.domain_participant()?;
        ros2_client::Context::from_domain_participant(participant)
            .map_err(|e| format!("cannot create the ROS 2 context on {self}: {e}"))
    }
}

impl fmt::Display for DdsConfig {
    /// For logs: `domain 0, discovery LOCALHOST (127.0.0.1 only)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let what = match self.range {
            DiscoveryRange::Localhost => "127.0.0.1 only",
            DiscoveryRange::Subnet => "all interfaces",
            DiscoveryRange::SystemDefault => "RustDDS defaults",
            DiscoveryRange::Off => "no peers",
        };
        write!(
            f,
            "domain {}, discovery {} ({what})",
            self.domain_id,
            self.range.as_str()
        )
    }
}
