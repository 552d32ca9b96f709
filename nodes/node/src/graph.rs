//! The ROS graph as `ros2 node list` and `ros2 topic list` see it: nodes from ROS 2's
//! `ros_discovery_info` topic, topics and their endpoints from DDS discovery.
//!
//! ROS 2 nodes are not DDS entities: each DDS participant publishes, on `ros_discovery_info`
//! (reliable, transient local), which nodes it hosts and which readers and writers belong to
//! each. ros2-client reads that topic only in a node's spinner, which this toolkit does not
//! run, so [`GraphWatcher`] has its own reader on the node's participant. Topics come from
//! what DDS discovery (SEDP) has seen of the other participants' writers and readers: a
//! `rt/…` DDS topic is a ROS topic, the rest (`rq/`, `rr/` services, DDS-internal
//! topics) is not listed.
//!
//! Discovery takes time: call [`GraphWatcher::update`] for a while (ros2's command line
//! without its daemon waits about a second) before trusting the lists.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use ros2_client::builtin_topics::ros_discovery;
use ros2_client::dds::rustdds::no_key::SimpleDataReaderCdr;
use ros2_client::dds::rustdds::policy::{Durability, Reliability};
use ros2_client::dds::rustdds::{DomainParticipant, QosPolicies, Subscriber, Topic, TopicKind};
use ros2_client::entities_info::ParticipantEntitiesInfo;
use ros2_client::Gid;

use crate::node::{Node, NodeError};

/// The ROS topic name of a DDS topic: `rt/joint_states` → `/joint_states`; `None` for DDS
/// topics that are not ROS topics (services, `ros_discovery_info`, DDS's own).
pub fn ros_topic_name(dds_topic: &str) -> Option<String> {
    let rest = dds_topic.strip_prefix("rt/")?;
    (!rest.is_empty()).then(|| format!("/{rest}"))
}

/// The ROS type name of a DDS type name: `sensor_msgs::msg::dds_::JointState_` →
/// `sensor_msgs/msg/JointState`. A name not in that form is returned as it is.
pub fn ros_type_name(dds_type: &str) -> String {
    let parts: Vec<&str> = dds_type.split("::").collect();
    match parts.as_slice() {
        [package, kind, "dds_", name] if name.ends_with('_') && name.len() > 1 => {
            format!("{package}/{kind}/{}", &name[..name.len() - 1])
        }
        _ => dds_type.to_string(),
    }
}

/// The QoS one discovered endpoint announced, as far as matching is concerned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EndpointQos {
    /// Reliable (else best effort).
    pub reliable: bool,
    /// Transient local (else volatile).
    pub transient_local: bool,
}

/// One ROS topic on the graph.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct GraphTopic {
    /// The ROS name, e.g. `/joint_states`.
    pub name: String,
    /// The ROS type names its endpoints announced (normally one), sorted.
    pub types: Vec<String>,
    /// What each discovered writer offers.
    pub publishers: Vec<EndpointQos>,
    /// What each discovered reader asks for.
    pub subscriptions: Vec<EndpointQos>,
}

/// Follows the ROS graph of a node's DDS domain. It lives no longer than its node.
pub struct GraphWatcher<'n> {
    // Drop order is field order: the reader before its subscriber and topic.
    reader: SimpleDataReaderCdr<ParticipantEntitiesInfo>,
    _subscriber: Subscriber,
    _topic: Topic,
    participant: DomainParticipant,
    /// The latest node list of each participant, by participant.
    nodes: HashMap<Gid, Vec<String>>,
    _node: std::marker::PhantomData<&'n Node>,
}

impl<'n> GraphWatcher<'n> {
    /// Starts reading `ros_discovery_info` on `node`'s participant.
    pub fn new(node: &'n Node) -> Result<GraphWatcher<'n>, NodeError> {
        let participant = node.context().domain_participant();
        let dds = |what: &str, e: String| NodeError::Dds(format!("{what}: {e}"));
        let topic = participant
            .create_topic(
                ros_discovery::TOPIC_NAME.to_string(),
                ros_discovery::TYPE_NAME.to_string(),
                &ros_discovery::QOS_PUB,
                TopicKind::NoKey,
            )
            .map_err(|e| dds(ros_discovery::TOPIC_NAME, e.to_string()))?;
        let subscriber = participant
            .create_subscriber(&QosPolicies::qos_none())
            .map_err(|e| dds("subscriber for the graph", e.to_string()))?;
        // The writers' QoS (reliable, transient local), with a deep history: the topic has
        // no key, so with keep-last-1 one participant's update would replace another's.
        let qos = ros_discovery::QOS_PUB.modify_by(
            &ros2_client::dds::rustdds::QosPolicyBuilder::new()
                .history(ros2_client::dds::rustdds::policy::History::KeepLast { depth: 256 })
                .build(),
        );
        let reader = subscriber
            .create_simple_datareader_no_key(&topic, Some(qos))
            .map_err(|e| dds(ros_discovery::TOPIC_NAME, e.to_string()))?;
        Ok(GraphWatcher {
            reader,
            _subscriber: subscriber,
            _topic: topic,
            participant,
            nodes: HashMap::new(),
            _node: std::marker::PhantomData,
        })
    }

    /// Takes what has arrived on `ros_discovery_info`; how many updates there were.
    pub fn update(&mut self) -> usize {
        self.reader.drain_read_notifications();
        let mut n = 0;
        loop {
            match self.reader.try_take_one() {
                Ok(Some(change)) => {
                    let info = change.into_value();
                    let names = info
                        .nodes()
                        .iter()
                        .map(|node| node.fully_qualified_name())
                        .collect();
                    self.nodes.insert(info.gid(), names);
                    n += 1;
                }
                Ok(None) => break,
                Err(e) => {
                    log::debug!("{}: skipped a sample: {e}", ros_discovery::TOPIC_NAME);
                    n += 1;
                }
            }
        }
        n
    }

    /// The fully qualified names of the nodes seen, this process's included, sorted and
    /// without duplicates (as `ros2 node list -a`).
    pub fn node_names(&self) -> Vec<String> {
        let set: BTreeSet<&String> = self.nodes.values().flatten().collect();
        set.into_iter().cloned().collect()
    }

    /// How many participants announce a node named `name` (fully qualified), this process's
    /// included. More than one is two nodes of one name on the domain (`ros2 node list`
    /// warns of it): e.g. two runs of the suite on one domain.
    pub fn participants_with_node(&self, name: &str) -> usize {
        self.nodes
            .values()
            .filter(|names| names.iter().any(|n| n == name))
            .count()
    }

    /// The ROS topics of the other participants, sorted by name.
    pub fn topics(&self) -> Vec<GraphTopic> {
        type Topics = BTreeMap<String, (BTreeSet<String>, GraphTopic)>;
        fn entry<'t>(
            topics: &'t mut Topics,
            dds_name: &str,
            dds_type: &str,
        ) -> Option<&'t mut GraphTopic> {
            let name = ros_topic_name(dds_name)?;
            let (types, topic) = topics.entry(name.clone()).or_insert_with(|| {
                (
                    BTreeSet::new(),
                    GraphTopic {
                        name,
                        ..GraphTopic::default()
                    },
                )
            });
            types.insert(ros_type_name(dds_type));
            Some(topic)
        }
        let mut topics = Topics::new();
        for w in self.participant.discovered_writers() {
            let d = &w.publication_topic_data;
            if let Some(t) = entry(&mut topics, &d.topic_name, &d.type_name) {
                t.publishers.push(endpoint_qos(d.reliability, d.durability));
            }
        }
        for r in self.participant.discovered_readers() {
            let d = &r.subscription_topic_data;
            let q = d.qos();
            let qos = endpoint_qos(q.reliability(), q.durability());
            if let Some(t) = entry(&mut topics, d.topic_name(), d.type_name()) {
                t.subscriptions.push(qos);
            }
        }
        topics
            .into_values()
            .map(|(types, mut t)| {
                t.types = types.into_iter().collect();
                t
            })
            .collect()
    }

    /// The topic named `name` (a fully qualified ROS name), if discovered.
    pub fn topic(&self, name: &str) -> Option<GraphTopic> {
        self.topics().into_iter().find(|t| t.name == name)
    }
}

/// DDS defaults where an endpoint did not say: readers best effort, writers reliable (the
/// RTPS defaults), both volatile.
fn endpoint_qos(reliability: Option<Reliability>, durability: Option<Durability>) -> EndpointQos {
    EndpointQos {
        reliable: matches!(reliability, Some(Reliability::Reliable { .. })),
        transient_local: matches!(
            durability,
            Some(Durability::TransientLocal | Durability::Transient | Durability::Persistent)
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dds_names_map_to_ros_names() {
        assert_eq!(
            ros_topic_name("rt/joint_states").as_deref(),
            Some("/joint_states")
        );
        assert_eq!(
            ros_topic_name("rt/left_arm/wrench").as_deref(),
            Some("/left_arm/wrench")
        );
        assert_eq!(ros_topic_name("rq/plant/get_parametersRequest"), None);
        assert_eq!(ros_topic_name("ros_discovery_info"), None);
        assert_eq!(ros_topic_name("rt/"), None);
        assert_eq!(
            ros_type_name("sensor_msgs::msg::dds_::JointState_"),
            "sensor_msgs/msg/JointState"
        );
        assert_eq!(
            ros_type_name("rcl_interfaces::srv::dds_::GetParameters_Request_"),
            "rcl_interfaces/srv/GetParameters_Request"
        );
        assert_eq!(ros_type_name("Plain"), "Plain");
        assert_eq!(ros_type_name("a::msg::dds_::_"), "a::msg::dds_::_");
    }
}
