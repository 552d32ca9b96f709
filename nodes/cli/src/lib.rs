//! The pure core of the `pneumarm` command-line tool (the binary in `src/main.rs` is its DDS
//! shell): its command line ([`args`]), messages as YAML both ways ([`yaml`]), and the rate
//! statistics of `topic hz` ([`hz`]).
//!
//! The tool shares everything else with the nodes: the message types and their by-name
//! dispatch ([`pneumarm_interfaces::visit_type`]), the DDS participant from the environment,
//! the ROS command line, typed publishers and subscriptions and the graph
//! ([`pneumarm_node`]), the parameter client ([`pneumarm_node::ParamClient`]) and the bag
//! reader ([`pneumarm_recorder::bag_info`]).
#![warn(missing_docs)]

pub mod args;
pub mod hz;
pub mod yaml;
