//! Subscriptions that hand out each sample's serialized CDR as it came off the wire, for a
//! type known only by name at run time: what a bridge that forwards messages unchanged (the
//! Foxglove bridge) needs, where a typed [`Subscription`](crate::Subscription) would decode
//! and re-encode.
//!
//! A [`RawSubscription`] is a RustDDS reader on the node's participant whose deserializer
//! only copies the bytes. The payload is returned with its 4-byte encapsulation header
//! (`CDR_LE` or `CDR_BE`, options zero), as ROS 2 bags and the Foxglove WebSocket protocol
//! carry CDR. Only plain CDR (XCDR1) is accepted, as for the typed readers.
//!
//! The reader is not announced in `ros_discovery_info` under the node (ros2-client does that
//! for its own endpoints only), so `ros2 node info` does not list it; DDS discovery, and so
//! `ros2 topic info`, sees it as any other reader.

use std::marker::PhantomData;
use std::sync::Arc;

use ros2_client::dds::rustdds::dds::adapters::no_key::{
    Decode, DefaultDecoder, DeserializerAdapter,
};
use ros2_client::dds::rustdds::no_key::SimpleDataReader;
use ros2_client::dds::rustdds::{QosPolicies, RepresentationIdentifier, Subscriber};

use ros2_client::QosProfile;

use crate::node::{Node, NodeError, Readiness};

/// A sample's bytes: the encapsulation header, then the CDR body.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawCdr(pub Vec<u8>);

/// Why a sample could not be taken as bytes (never: any bytes are a [`RawCdr`]).
#[derive(Debug, thiserror::Error)]
#[error("raw CDR: {0}")]
pub struct RawError(String);

/// The adapter that keeps the bytes.
pub struct RawAdapter;

/// The decoder of [`RawAdapter`].
#[derive(Clone, Copy)]
pub struct RawDecoder;

impl DeserializerAdapter<RawCdr> for RawAdapter {
    type Error = RawError;
    type Decoded = RawCdr;

    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &[
            RepresentationIdentifier::CDR_LE,
            RepresentationIdentifier::CDR_BE,
        ]
    }

    fn transform_decoded(decoded: RawCdr) -> RawCdr {
        decoded
    }
}

impl DefaultDecoder<RawCdr> for RawAdapter {
    type Decoder = RawDecoder;
    const DECODER: RawDecoder = RawDecoder;
}

impl<'de> Decode<'de, RawCdr> for RawDecoder {
    type Error = RawError;

    fn decode_bytes(
        self,
        input_bytes: &'de [u8],
        encoding: RepresentationIdentifier,
    ) -> Result<RawCdr, RawError> {
        if encoding != RepresentationIdentifier::CDR_LE
            && encoding != RepresentationIdentifier::CDR_BE
        {
            return Err(RawError(format!("unsupported encoding {encoding:?}")));
        }
        let mut out = Vec::with_capacity(4 + input_bytes.len());
        out.extend_from_slice(&encoding.to_bytes());
        out.extend_from_slice(&[0, 0]);
        out.extend_from_slice(input_bytes);
        Ok(RawCdr(out))
    }
}

/// One received sample.
#[derive(Debug, Clone)]
pub struct RawSample {
    /// The encapsulation header and the CDR body.
    pub cdr: Vec<u8>,
    /// The writer that published it: its DDS GUID, 16 bytes (the ROS 2 publisher GID).
    pub writer: [u8; 16],
    /// Its sequence number from that writer (from 1).
    pub sequence: i64,
    /// When this participant received it, ns since the Unix epoch (wall time).
    pub received_ns: Option<u64>,
}

/// A subscription that yields CDR bytes; it lives no longer than its node.
pub struct RawSubscription<'n> {
    // Drop order is field order: the reader before its subscriber.
    reader: SimpleDataReader<RawCdr, RawAdapter>,
    _subscriber: Subscriber,
    topic: String,
    type_name: String,
    read_errors: u64,
    readiness: Arc<Readiness>,
    _node: PhantomData<&'n Node>,
}

impl Node {
    /// A subscription to `topic` (resolved and remapped) of the ROS type `type_name`
    /// (`pkg/msg/Type`) with `qos`, handing out the samples' bytes.
    pub fn raw_subscription(
        &self,
        topic: &str,
        type_name: &str,
        qos: QosProfile,
    ) -> Result<RawSubscription<'_>, NodeError> {
        let bad = || {
            NodeError::Dds(format!(
                "{topic}: type name {type_name:?} is not pkg/msg/Type"
            ))
        };
        let (package, rest) = type_name.split_once('/').ok_or_else(bad)?;
        let name = rest.strip_prefix("msg/").unwrap_or(rest);
        if package.is_empty() || name.is_empty() || name.contains('/') {
            return Err(bad());
        }
        let (t, resolved) = self.untyped_topic(topic, package, name, &qos)?;
        let participant = self.context().domain_participant();
        let subscriber = participant
            .create_subscriber(&QosPolicies::qos_none())
            .map_err(|e| NodeError::Dds(format!("subscriber for {resolved}: {e}")))?;
        let reader = subscriber
            .create_simple_datareader_no_key::<RawCdr, RawAdapter>(&t, Some(QosPolicies::from(qos)))
            .map_err(|e| NodeError::Dds(format!("raw reader of {resolved}: {e}")))?;
        Ok(RawSubscription {
            reader,
            _subscriber: subscriber,
            topic: resolved,
            type_name: format!("{package}/msg/{name}"),
            read_errors: 0,
            readiness: Arc::new(Readiness::default()),
            _node: PhantomData,
        })
    }
}

impl RawSubscription<'_> {
    /// The next received sample, if any; never blocks.
    ///
    /// Looks into the reader's cache first; the notifications are read (a system call) only
    /// when it is empty, and, in a [`WaitSet`](crate::WaitSet), only if the wait set has
    /// reported the subscription since then (see [`Readiness`]): a run of takes until `None`
    /// reads them once.
    pub fn take(&mut self) -> Option<RawSample> {
        if let Some(s) = self.take_cached() {
            return Some(s);
        }
        if !self.readiness.must_look(false) {
            return None;
        }
        self.reader.drain_read_notifications();
        self.take_cached()
    }

    fn take_cached(&mut self) -> Option<RawSample> {
        loop {
            match self.reader.try_take_one() {
                Ok(Some(change)) => {
                    let received_ns = ros2_client::ROSTime::try_from(change.receive_instant)
                        .ok()
                        .map(|t| t.to_nanos())
                        .filter(|&t| t > 0)
                        .map(|t| t as u64);
                    return Some(RawSample {
                        writer: change.writer_guid.to_bytes(),
                        sequence: change.sequence_number.into(),
                        received_ns,
                        cdr: change.into_value().0,
                    });
                }
                Ok(None) => return None,
                Err(e) => {
                    self.read_errors += 1;
                    if self.read_errors == 1 {
                        log::warn!("{}: read error: {e}", self.topic);
                    }
                    // A sample that failed is gone; try the next one, but not forever.
                    if self.read_errors.is_multiple_of(1000) {
                        self.readiness.look_again();
                        return None;
                    }
                }
            }
        }
    }

    /// The resolved topic name.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// The ROS type name, `pkg/msg/Type`.
    pub fn type_name(&self) -> &str {
        &self.type_name
    }

    /// How many samples could not be read.
    pub fn read_errors(&self) -> u64 {
        self.read_errors
    }

    pub(crate) fn reader_mut(&mut self) -> &mut SimpleDataReader<RawCdr, RawAdapter> {
        &mut self.reader
    }

    pub(crate) fn readiness(&self) -> &Arc<Readiness> {
        &self.readiness
    }
}
