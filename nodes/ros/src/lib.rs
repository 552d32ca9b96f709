//! The loops of pneumarm's ROS 2 nodes without their transport, one module per node: what a
//! node does with each message it takes and which messages it returns to publish. Each node
//! binary (src/bin/) is its start-up on `pneumarm_node::runtime`, its DDS endpoints and the
//! wait or the ticker that feeds its loop; the replay tests feed a loop a recorded bag's
//! inputs instead and compare what it returns with the bag's outputs.

pub mod bridge;
pub mod follow;
pub mod impedance;
pub mod plant;
pub mod sac;
pub mod task;
