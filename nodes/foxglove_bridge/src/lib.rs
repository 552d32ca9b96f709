//! The Foxglove bridge: the suite's topics live in Foxglove (or Lichtblick) over the Foxglove
//! WebSocket protocol, subprotocol `foxglove.websocket.v1`, with no ROS installation.
//!
//! What of the protocol is spoken (its published specification, "Foxglove WebSocket protocol
//! v1"): the server sends `serverInfo` on connection (capability `time` under simulated
//! time), `advertise` for every channel (one per ROS topic: encoding `cdr`, schema name
//! `pkg/msg/Type`, the `ros2msg` schema text with its dependencies as MCAP holds it,
//! schemaEncoding `ros2msg`), `unadvertise` when a topic's publishers are gone, binary
//! Message Data (opcode 0x01: u32 subscription id, u64 timestamp ns, the CDR with its
//! encapsulation header) and Time (0x02: u64 ns), and `status` for a request it refuses; the
//! client's `subscribe` and `unsubscribe` are served, anything else is answered with a
//! warning status and ignored (no client publishing, parameters or services).
//!
//! - [`Hub`] is the protocol's state, without I/O: the channels, the clients with their
//!   subscriptions, and what goes out to whom; [`Hub::wanted`] is what the DDS side must
//!   subscribe to.
//! - [`server`] runs the WebSocket connections (one thread per client) on a [`Hub`].
//! - The `foxglove_bridge` binary is the ROS 2 node: it finds the topics on the graph,
//!   advertises them, and subscribes in DDS to those a client has subscribed to.
#![warn(missing_docs)]

use std::collections::{BTreeMap, BTreeSet};
use std::sync::mpsc::{SyncSender, TrySendError};

use serde_json::{json, Value};

pub mod server;

/// The WebSocket subprotocol of this protocol version.
pub const SUBPROTOCOL: &str = "foxglove.websocket.v1";

/// The port Foxglove's "Foxglove WebSocket" connection opens by default.
pub const DEFAULT_PORT: u16 = 8765;

/// Binary opcode of Message Data (server to client).
pub const OP_MESSAGE_DATA: u8 = 0x01;

/// Binary opcode of Time (server to client).
pub const OP_TIME: u8 = 0x02;

/// One advertised channel: a ROS topic with its type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Channel {
    /// The channel id (unique while the server runs; never reused).
    pub id: u32,
    /// The ROS topic, e.g. `/joint_states`.
    pub topic: String,
    /// The ROS type, e.g. `sensor_msgs/msg/JointState`.
    pub schema_name: String,
    /// The `ros2msg` schema text (the type's definition, then each nested type's).
    pub schema: String,
}

impl Channel {
    fn to_json(&self) -> Value {
        json!({
            "id": self.id,
            "topic": self.topic,
            "encoding": "cdr",
            "schemaName": self.schema_name,
            "schema": self.schema,
            "schemaEncoding": "ros2msg",
        })
    }
}

/// A message to one client.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outgoing {
    /// A JSON message.
    Text(String),
    /// A binary message.
    Binary(Vec<u8>),
}

/// The `serverInfo` message.
pub fn server_info(name: &str, time: bool, session_id: &str) -> String {
    let capabilities: Vec<&str> = if time { vec!["time"] } else { vec![] };
    json!({
        "op": "serverInfo",
        "name": name,
        "capabilities": capabilities,
        "sessionId": session_id,
    })
    .to_string()
}

/// The `advertise` message for `channels`.
pub fn advertise<'c>(channels: impl IntoIterator<Item = &'c Channel>) -> String {
    let list: Vec<Value> = channels.into_iter().map(Channel::to_json).collect();
    json!({ "op": "advertise", "channels": list }).to_string()
}

/// The `unadvertise` message for the channels `ids`.
pub fn unadvertise(ids: &[u32]) -> String {
    json!({ "op": "unadvertise", "channelIds": ids }).to_string()
}

/// Status levels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// 0.
    Info = 0,
    /// 1.
    Warning = 1,
    /// 2.
    Error = 2,
}

/// A `status` message.
pub fn status(level: Level, message: &str) -> String {
    json!({ "op": "status", "level": level as u8, "message": message }).to_string()
}

/// A binary Message Data message: opcode, subscription id, timestamp, payload (little
/// endian).
pub fn message_data(subscription: u32, timestamp_ns: u64, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(13 + payload.len());
    out.push(OP_MESSAGE_DATA);
    out.extend_from_slice(&subscription.to_le_bytes());
    out.extend_from_slice(&timestamp_ns.to_le_bytes());
    out.extend_from_slice(payload);
    out
}

/// A binary Time message.
pub fn time_message(timestamp_ns: u64) -> Vec<u8> {
    let mut out = Vec::with_capacity(9);
    out.push(OP_TIME);
    out.extend_from_slice(&timestamp_ns.to_le_bytes());
    out
}

/// A client's JSON request, as far as the server serves it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Request {
    /// `subscribe`: (subscription id, channel id) pairs.
    Subscribe(Vec<(u32, u32)>),
    /// `unsubscribe`: subscription ids.
    Unsubscribe(Vec<u32>),
    /// Any other op (not supported by this server).
    Unsupported(String),
}

fn u32_field(v: &Value, key: &str) -> Result<u32, String> {
    v.get(key)
        .and_then(Value::as_u64)
        .and_then(|n| u32::try_from(n).ok())
        .ok_or_else(|| format!("{key}: expected an unsigned 32-bit number"))
}

/// Parses a client's text message.
pub fn parse_request(text: &str) -> Result<Request, String> {
    let v: Value = serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
    let op = v
        .get("op")
        .and_then(Value::as_str)
        .ok_or("no \"op\" field")?;
    match op {
        "subscribe" => {
            let subs = v
                .get("subscriptions")
                .and_then(Value::as_array)
                .ok_or("subscribe: no \"subscriptions\" array")?;
            let pairs = subs
                .iter()
                .map(|s| Ok((u32_field(s, "id")?, u32_field(s, "channelId")?)))
                .collect::<Result<Vec<_>, String>>()
                .map_err(|e| format!("subscribe: {e}"))?;
            Ok(Request::Subscribe(pairs))
        }
        "unsubscribe" => {
            let ids = v
                .get("subscriptionIds")
                .and_then(Value::as_array)
                .ok_or("unsubscribe: no \"subscriptionIds\" array")?;
            let ids = ids
                .iter()
                .map(|n| {
                    n.as_u64()
                        .and_then(|n| u32::try_from(n).ok())
                        .ok_or("unsubscribe: ids must be unsigned 32-bit numbers".to_string())
                })
                .collect::<Result<Vec<_>, String>>()?;
            Ok(Request::Unsubscribe(ids))
        }
        other => Ok(Request::Unsupported(other.to_string())),
    }
}

/// A connected client.
struct Client {
    queue: SyncSender<Outgoing>,
    /// Subscription id → channel id.
    subscriptions: BTreeMap<u32, u32>,
    /// Messages not queued because the queue was full (a slow client).
    dropped: u64,
}

/// The protocol's state: channels and clients. Shared by the DDS side and the client
/// threads behind a mutex; nothing in it blocks (a full client queue drops the message).
pub struct Hub {
    name: String,
    time: bool,
    session_id: String,
    channels: BTreeMap<u32, Channel>,
    next_channel: u32,
    clients: BTreeMap<u64, Client>,
    next_client: u64,
    /// Per latched channel (a transient local topic, such as `/robot_description`), the
    /// newest message its DDS reader received: a client that subscribes after it came gets
    /// it at once, as a late ROS subscriber would from the latching writer.
    latched: BTreeMap<u32, (u64, Vec<u8>)>,
}

impl Hub {
    /// A hub for a server named `name`; `time`: it sends Time messages (simulated time).
    pub fn new(name: &str, time: bool, session_id: &str) -> Hub {
        Hub {
            name: name.to_string(),
            time,
            session_id: session_id.to_string(),
            channels: BTreeMap::new(),
            next_channel: 1,
            clients: BTreeMap::new(),
            next_client: 1,
            latched: BTreeMap::new(),
        }
    }

    fn send(client: &mut Client, msg: Outgoing) {
        match client.queue.try_send(msg) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => client.dropped += 1,
            // The client thread has gone; it removes itself.
            Err(TrySendError::Disconnected(_)) => {}
        }
    }

    fn broadcast(&mut self, msg: Outgoing) {
        for c in self.clients.values_mut() {
            Hub::send(c, msg.clone());
        }
    }

    /// The channel of `topic`, if advertised.
    pub fn channel_of(&self, topic: &str) -> Option<&Channel> {
        self.channels.values().find(|c| c.topic == topic)
    }

    /// The channel `id`.
    pub fn channel(&self, id: u32) -> Option<&Channel> {
        self.channels.get(&id)
    }

    /// The advertised channels.
    pub fn channels(&self) -> impl Iterator<Item = &Channel> {
        self.channels.values()
    }

    /// Advertises `topic` of type `schema_name` (to every client, now and later); its id.
    /// A topic already advertised with the same type keeps its channel.
    pub fn add_channel(&mut self, topic: &str, schema_name: &str, schema: &str) -> u32 {
        if let Some(c) = self.channel_of(topic) {
            if c.schema_name == schema_name {
                return c.id;
            }
            let id = c.id;
            self.remove_channel(id);
        }
        let id = self.next_channel;
        self.next_channel += 1;
        let channel = Channel {
            id,
            topic: topic.to_string(),
            schema_name: schema_name.to_string(),
            schema: schema.to_string(),
        };
        let msg = Outgoing::Text(advertise([&channel]));
        self.channels.insert(id, channel);
        self.broadcast(msg);
        id
    }

    /// Withdraws channel `id` (unadvertise, and every subscription to it ends).
    pub fn remove_channel(&mut self, id: u32) {
        if self.channels.remove(&id).is_none() {
            return;
        }
        self.latched.remove(&id);
        for c in self.clients.values_mut() {
            c.subscriptions.retain(|_, ch| *ch != id);
        }
        self.broadcast(Outgoing::Text(unadvertise(&[id])));
    }

    /// A new client whose messages go to `queue`: it gets `serverInfo` and the advertisement
    /// of every channel so far first. Its id.
    pub fn connect(&mut self, queue: SyncSender<Outgoing>) -> u64 {
        let mut client = Client {
            queue,
            subscriptions: BTreeMap::new(),
            dropped: 0,
        };
        Hub::send(
            &mut client,
            Outgoing::Text(server_info(&self.name, self.time, &self.session_id)),
        );
        // The specification: at least one advertise is always sent on connection.
        Hub::send(
            &mut client,
            Outgoing::Text(advertise(self.channels.values())),
        );
        let id = self.next_client;
        self.next_client += 1;
        self.clients.insert(id, client);
        id
    }

    /// Forgets client `id` and its subscriptions; how many messages it missed (queue full).
    pub fn disconnect(&mut self, id: u64) -> u64 {
        self.clients.remove(&id).map_or(0, |c| c.dropped)
    }

    /// Serves a text message of client `id`.
    pub fn handle(&mut self, id: u64, text: &str) {
        let request = parse_request(text);
        let Some(client) = self.clients.get_mut(&id) else {
            return;
        };
        let mut problems = Vec::new();
        match request {
            Ok(Request::Subscribe(pairs)) => {
                for (sub, channel) in pairs {
                    if !self.channels.contains_key(&channel) {
                        problems.push(format!("subscribe: no channel {channel}"));
                    } else if client.subscriptions.contains_key(&sub) {
                        problems.push(format!("subscribe: subscription id {sub} is in use"));
                    } else if client.subscriptions.values().any(|&c| c == channel) {
                        problems.push(format!("subscribe: channel {channel} already subscribed"));
                    } else {
                        client.subscriptions.insert(sub, channel);
                        if let Some((ts, payload)) = self.latched.get(&channel) {
                            let m = message_data(sub, *ts, payload);
                            Hub::send(client, Outgoing::Binary(m));
                        }
                    }
                }
            }
            Ok(Request::Unsubscribe(ids)) => {
                for sub in ids {
                    if client.subscriptions.remove(&sub).is_none() {
                        problems.push(format!("unsubscribe: no subscription {sub}"));
                    }
                }
            }
            Ok(Request::Unsupported(op)) => problems.push(format!("op {op:?} is not supported")),
            Err(e) => problems.push(e),
        }
        for p in problems {
            Hub::send(client, Outgoing::Text(status(Level::Warning, &p)));
        }
    }

    /// The channels some client is subscribed to.
    pub fn wanted(&self) -> BTreeSet<u32> {
        self.clients
            .values()
            .flat_map(|c| c.subscriptions.values().copied())
            .collect()
    }

    /// Whether a client is connected.
    pub fn has_clients(&self) -> bool {
        !self.clients.is_empty()
    }

    /// Sends a message of channel `channel` (CDR with its header) to each subscriber.
    pub fn publish(&mut self, channel: u32, timestamp_ns: u64, payload: &[u8]) {
        for c in self.clients.values_mut() {
            let subs: Vec<u32> = c
                .subscriptions
                .iter()
                .filter(|(_, &ch)| ch == channel)
                .map(|(&s, _)| s)
                .collect();
            for s in subs {
                Hub::send(c, Outgoing::Binary(message_data(s, timestamp_ns, payload)));
            }
        }
    }

    /// [`Hub::publish`] for a latched channel: the message is also kept for the clients that
    /// subscribe later (until [`Hub::forget_latched`]).
    pub fn publish_latched(&mut self, channel: u32, timestamp_ns: u64, payload: &[u8]) {
        self.publish(channel, timestamp_ns, payload);
        self.latched
            .insert(channel, (timestamp_ns, payload.to_vec()));
    }

    /// Drops what [`Hub::publish_latched`] kept for `channel`: for when its DDS reader goes
    /// (a new reader receives the latched message again, and then every subscriber gets it
    /// from [`Hub::publish_latched`]).
    pub fn forget_latched(&mut self, channel: u32) {
        self.latched.remove(&channel);
    }

    /// Sends the server's time to every client (only with the `time` capability).
    pub fn publish_time(&mut self, timestamp_ns: u64) {
        if self.time {
            self.broadcast(Outgoing::Binary(time_message(timestamp_ns)));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::mpsc::{sync_channel, Receiver};

    fn drain(rx: &Receiver<Outgoing>) -> Vec<Outgoing> {
        rx.try_iter().collect()
    }

    fn json_of(o: &Outgoing) -> Value {
        match o {
            Outgoing::Text(t) => serde_json::from_str(t).unwrap(),
            Outgoing::Binary(_) => panic!("binary where JSON was expected"),
        }
    }

    #[test]
    fn message_data_layout_is_little_endian() {
        let m = message_data(0x0403_0201, 0x0c0b_0a09_0807_0605, &[0xaa, 0xbb]);
        assert_eq!(m, [1, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 0xaa, 0xbb]);
        assert_eq!(time_message(258), [2, 2, 1, 0, 0, 0, 0, 0, 0]);
    }

    #[test]
    fn a_client_gets_server_info_then_every_channel() {
        let mut hub = Hub::new("test", true, "s1");
        hub.add_channel("/a", "std_msgs/msg/String", "string data\n");
        let (tx, rx) = sync_channel(16);
        hub.connect(tx);
        let out = drain(&rx);
        assert_eq!(out.len(), 2);
        let info = json_of(&out[0]);
        assert_eq!(info["op"], "serverInfo");
        assert_eq!(info["capabilities"], json!(["time"]));
        let adv = json_of(&out[1]);
        assert_eq!(adv["op"], "advertise");
        let ch = &adv["channels"][0];
        assert_eq!(ch["topic"], "/a");
        assert_eq!(ch["encoding"], "cdr");
        assert_eq!(ch["schemaEncoding"], "ros2msg");
        assert_eq!(ch["schemaName"], "std_msgs/msg/String");
        // A channel that comes later is advertised to it at once.
        let b = hub.add_channel("/b", "std_msgs/msg/Bool", "bool data\n");
        let out = drain(&rx);
        assert_eq!(json_of(&out[0])["channels"][0]["id"], b);
        // The same topic and type again: no new channel.
        assert_eq!(hub.add_channel("/b", "std_msgs/msg/Bool", "bool data\n"), b);
        assert!(drain(&rx).is_empty());
    }

    #[test]
    fn only_subscribed_channels_are_sent_and_wanted() {
        let mut hub = Hub::new("test", false, "s1");
        let a = hub.add_channel("/a", "std_msgs/msg/String", "string data\n");
        let b = hub.add_channel("/b", "std_msgs/msg/Bool", "bool data\n");
        let (tx, rx) = sync_channel(16);
        let c = hub.connect(tx);
        drain(&rx);
        assert!(hub.wanted().is_empty());
        hub.handle(
            c,
            &json!({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": a}]}).to_string(),
        );
        assert_eq!(hub.wanted(), BTreeSet::from([a]));
        hub.publish(b, 5, &[1]);
        hub.publish(a, 6, &[2]);
        assert_eq!(drain(&rx), vec![Outgoing::Binary(message_data(7, 6, &[2]))]);
        // Time only with the capability.
        hub.publish_time(9);
        assert!(drain(&rx).is_empty());
        hub.handle(c, r#"{"op":"unsubscribe","subscriptionIds":[7]}"#);
        assert!(hub.wanted().is_empty());
        hub.publish(a, 6, &[2]);
        assert!(drain(&rx).is_empty());
    }

    #[test]
    fn bad_requests_get_a_warning_status() {
        let mut hub = Hub::new("test", false, "s1");
        let a = hub.add_channel("/a", "std_msgs/msg/String", "string data\n");
        let (tx, rx) = sync_channel(16);
        let c = hub.connect(tx);
        drain(&rx);
        for text in [
            "not json".to_string(),
            r#"{"op":"getParameters","parameterNames":[]}"#.to_string(),
            json!({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 99}]}).to_string(),
            r#"{"op":"unsubscribe","subscriptionIds":[5]}"#.to_string(),
        ] {
            hub.handle(c, &text);
            let out = drain(&rx);
            assert_eq!(out.len(), 1, "{text}");
            assert_eq!(json_of(&out[0])["op"], "status");
            assert_eq!(json_of(&out[0])["level"], 1);
        }
        // A reused subscription id is refused; the first subscription stays.
        let b = hub.add_channel("/b", "std_msgs/msg/Bool", "bool data\n");
        drain(&rx);
        let sub = |id: u32, ch: u32| {
            json!({"op": "subscribe", "subscriptions": [{"id": id, "channelId": ch}]}).to_string()
        };
        hub.handle(c, &sub(1, a));
        hub.handle(c, &sub(1, b));
        assert_eq!(drain(&rx).len(), 1);
        assert_eq!(hub.wanted(), BTreeSet::from([a]));
    }

    #[test]
    fn a_removed_channel_is_unadvertised_and_unsubscribed() {
        let mut hub = Hub::new("test", false, "s1");
        let a = hub.add_channel("/a", "std_msgs/msg/String", "string data\n");
        let (tx, rx) = sync_channel(16);
        let c = hub.connect(tx);
        hub.handle(
            c,
            &json!({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": a}]}).to_string(),
        );
        drain(&rx);
        hub.remove_channel(a);
        let out = drain(&rx);
        assert_eq!(
            json_of(&out[0]),
            json!({"op": "unadvertise", "channelIds": [a]})
        );
        assert!(hub.wanted().is_empty());
        // Ids are not reused.
        assert_ne!(
            hub.add_channel("/a", "std_msgs/msg/String", "string data\n"),
            a
        );
    }

    #[test]
    fn a_latched_message_reaches_a_later_subscriber_once() {
        let mut hub = Hub::new("test", false, "s1");
        let a = hub.add_channel("/robot_description", "std_msgs/msg/String", "string data\n");
        let sub = |id: u32| {
            json!({"op": "subscribe", "subscriptions": [{"id": id, "channelId": a}]}).to_string()
        };
        let (tx1, rx1) = sync_channel(16);
        let c1 = hub.connect(tx1);
        hub.handle(c1, &sub(1));
        drain(&rx1);
        // The first subscriber gets it as it comes.
        hub.publish_latched(a, 5, &[7, 7]);
        assert_eq!(
            drain(&rx1),
            vec![Outgoing::Binary(message_data(1, 5, &[7, 7]))]
        );
        // A second client, later: at once on its subscribe, with its subscription id.
        let (tx2, rx2) = sync_channel(16);
        let c2 = hub.connect(tx2);
        drain(&rx2);
        hub.handle(c2, &sub(9));
        assert_eq!(
            drain(&rx2),
            vec![Outgoing::Binary(message_data(9, 5, &[7, 7]))]
        );
        assert!(drain(&rx1).is_empty(), "nothing again for the first");
        // Forgotten (its reader went): a new subscriber waits for the new reader's copy.
        hub.forget_latched(a);
        let (tx3, rx3) = sync_channel(16);
        let c3 = hub.connect(tx3);
        drain(&rx3);
        hub.handle(c3, &sub(2));
        assert!(drain(&rx3).is_empty());
        // A plain publish is not kept.
        hub.publish(a, 6, &[1]);
        let (tx4, rx4) = sync_channel(16);
        let c4 = hub.connect(tx4);
        drain(&rx4);
        hub.handle(c4, &sub(3));
        assert!(drain(&rx4).is_empty());
    }

    #[test]
    fn a_full_queue_drops_instead_of_blocking() {
        let mut hub = Hub::new("test", false, "s1");
        let a = hub.add_channel("/a", "std_msgs/msg/String", "string data\n");
        let (tx, rx) = sync_channel(3);
        let c = hub.connect(tx);
        hub.handle(
            c,
            &json!({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": a}]}).to_string(),
        );
        for i in 0..10 {
            hub.publish(a, i, &[0]);
        }
        assert_eq!(drain(&rx).len(), 3);
        assert_eq!(hub.disconnect(c), 9);
    }
}
