//! The thin-shell toolkit of every pneumarm ROS 2 node, on ros2-client (RustDDS):
//!
//! - [`dds`]: the DDS participant from `ROS_DOMAIN_ID` and `ROS_AUTOMATIC_DISCOVERY_RANGE`;
//! - [`args`]: the ROS 2 command line (`--ros-args -r -p --params-file --log-level`);
//! - [`names`]: node identity, topic name expansion and remapping as in rcl;
//! - [`params`]: parameters files and `-p` merged into the node's typed struct;
//! - [`param_service`]: the ROS 2 parameter services (list/get/set/describe) with online
//!   validation, and [`ParamClient`] for tools;
//! - [`qos`]: QoS presets named for what they are;
//! - [`time`]: `builtin_interfaces/Time` conversions and the wall or simulated [`Clock`];
//! - [`node`]: the [`Node`] with typed [`Publisher`]s and [`Subscription`]s;
//! - [`raw`]: subscriptions that hand out each sample's CDR bytes as they came, by type name;
//! - [`graph`]: the nodes and topics on the domain, as `ros2 node list` / `topic list` see them;
//! - [`runtime`]: the one start-up of every node binary (arguments, parameters, exit
//!   status) and the real-time [`runtime::Ticker`];
//! - [`sync`]: the exact-time synchroniser, with the one rule for stale and future stamps;
//! - [`diagnostics`]: a node's counters on `/diagnostics`, and throttled warnings;
//! - [`logging`] and [`shutdown`]: ROS-style console logs (in a program on the user's
//!   terminal, the DDS layer's only in a log file), Ctrl-C and SIGTERM.
//!
//! ```no_run
//! use pneumarm_interfaces::std_msgs::String as RosString;
//! use pneumarm_node::{qos, Node, Shutdown};
//!
//! fn main() -> Result<(), Box<dyn std::error::Error>> {
//!     let shutdown = Shutdown::install()?;
//!     let node = Node::builder("talker").build()?; // command line and environment
//!     pneumarm_node::logging::init(node.identity().name(), &node.args().log_levels);
//!     log::info!("{} on {}", node.fully_qualified_name(), node.dds_config());
//!     let publisher = node.publisher::<RosString>("chatter", qos::ros_default())?;
//!     while !shutdown.requested() {
//!         publisher.publish(RosString { data: "hello".into() })?;
//!         std::thread::sleep(std::time::Duration::from_millis(100));
//!     }
//!     Ok(()) // publisher, then node (and its context), dropped in that order
//! }
//! ```
#![warn(missing_docs)]

pub mod args;
pub mod dds;
pub mod diagnostics;
pub mod graph;
pub mod logging;
pub mod names;
pub mod node;
pub mod param_service;
pub mod params;
pub mod qos;
pub mod raw;
pub mod runtime;
pub mod shutdown;
pub mod sync;
pub mod time;

pub use args::RosArgs;
pub use dds::{DdsConfig, DiscoveryRange};
pub use names::NodeIdentity;
pub use node::{
    Node, NodeBuilder, NodeError, PendingNode, PublishError, Publisher, Subscription, WaitSet,
};
pub use param_service::{Change, ParamClient, ParamClientError, ParamRules, ParamServer};
pub use params::{ParamError, Parameters};
pub use shutdown::Shutdown;
pub use time::Clock;

/// ros2-client, at the version this crate uses.
pub use ros2_client;
