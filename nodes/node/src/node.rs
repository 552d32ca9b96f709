//! The node: a ros2-client node with the command line's name, namespace, remaps and
//! parameters, and typed publishers and subscriptions of `pneumarm_interfaces` messages.
//!
//! Publishers and subscriptions borrow their [`Node`], so the compiler makes them go before
//! it; the node drops its ros2-client node before its DDS context. That is the order RustDDS
//! needs to shut down without errors.

use std::io;
use std::marker::PhantomData;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use pneumarm_interfaces::RosMessage;
use ros2_client::dds::rustdds::mio1;
use ros2_client::{
    MessageInfo, MessageTypeName, Name, NodeName, NodeOptions, QosProfile, ReadError,
};

use crate::args::{ArgsError, RosArgs};
use crate::dds::{DdsConfig, EnvError};
use crate::names::{NameError, NodeIdentity, Resolver};
use crate::param_service::{ParamRules, ParamServer};
use crate::params::{ParamError, Parameters};

/// Anything that stops a node from starting or from creating an endpoint.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// A bad command line.
    #[error(transparent)]
    Args(#[from] ArgsError),
    /// A bad `ROS_DOMAIN_ID` / `ROS_AUTOMATIC_DISCOVERY_RANGE`.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// A bad node, namespace or topic name.
    #[error(transparent)]
    Name(#[from] NameError),
    /// A bad parameter.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// DDS would not create something.
    #[error("DDS: {0}")]
    Dds(String),
}

/// Builds a [`Node`]. Whatever is not given comes from the process: the command line
/// ([`RosArgs::from_env`]) and the environment ([`DdsConfig::from_env`]).
#[derive(Debug, Clone)]
pub struct NodeBuilder {
    default_name: String,
    args: Option<RosArgs>,
    dds: Option<DdsConfig>,
    defaults: Option<(String, String)>,
}

impl NodeBuilder {
    /// The command line to use instead of the process's.
    pub fn args(mut self, args: RosArgs) -> Self {
        self.args = Some(args);
        self
    }

    /// The DDS settings to use instead of the environment's.
    pub fn dds(mut self, dds: DdsConfig) -> Self {
        self.dds = Some(dds);
        self
    }

    /// Built-in parameter defaults, as parameters-file text (`/**:` or `/<node>:` with
    /// `ros__parameters`), under the params files and `-p`; `origin` names them in errors.
    pub fn default_params(mut self, origin: &str, yaml: &str) -> Self {
        self.defaults = Some((origin.to_string(), yaml.to_string()));
        self
    }

    /// Resolves the name and loads the parameters, without touching DDS: check the
    /// parameters on the [`PendingNode`], then [`PendingNode::join`].
    pub fn load(self) -> Result<PendingNode, NodeError> {
        let args = match self.args {
            Some(a) => a,
            None => RosArgs::from_env()?,
        };
        let identity = NodeIdentity::from_args(&self.default_name, &args)?;
        let params = match &self.defaults {
            Some((origin, yaml)) => Parameters::load_with_defaults(&identity, &args, origin, yaml)?,
            None => Parameters::load(&identity, &args)?,
        };
        let use_sim_time = params.use_sim_time()?;
        let dds = match self.dds {
            Some(d) => d,
            None => DdsConfig::from_env()?,
        };
        Ok(PendingNode {
            identity,
            args,
            params,
            use_sim_time,
            dds,
        })
    }

    /// [`NodeBuilder::load`], then [`PendingNode::join`].
    pub fn build(self) -> Result<Node, NodeError> {
        self.load()?.join()
    }
}

/// A node whose name, parameters and DDS settings are known, not yet on DDS.
#[derive(Debug, Clone)]
pub struct PendingNode {
    identity: NodeIdentity,
    args: RosArgs,
    params: Parameters,
    use_sim_time: bool,
    dds: DdsConfig,
}

impl PendingNode {
    /// The node's name and namespace.
    pub fn identity(&self) -> &NodeIdentity {
        &self.identity
    }

    /// The command line.
    pub fn args(&self) -> &RosArgs {
        &self.args
    }

    /// The merged parameters.
    pub fn parameters(&self) -> &Parameters {
        &self.params
    }

    /// The DDS settings it will join with.
    pub fn dds_config(&self) -> &DdsConfig {
        &self.dds
    }

    /// Creates the DDS participant and the ros2-client node.
    pub fn join(self) -> Result<Node, NodeError> {
        let PendingNode {
            identity,
            args,
            params,
            use_sim_time,
            dds,
        } = self;
        let context = dds.context().map_err(NodeError::Dds)?;
        let node_name = NodeName::new(identity.namespace(), identity.name())
            .map_err(|e| NodeError::Dds(format!("node name {identity}: {e}")))?;
        // No rosout writer (logs go to stderr) and none of ros2-client's parameter services:
        // they need its async spinner and speak only the enhanced service mapping;
        // `Node::serve_parameters` serves them instead.
        let options = NodeOptions::new()
            .enable_rosout(false)
            .start_parameter_services(false);
        let inner = context
            .new_node(node_name, options)
            .map_err(|e| NodeError::Dds(format!("cannot create node {identity}: {e}")))?;
        let refresh = DiscoveryRefresh::start(&context)
            .map_err(|e| NodeError::Dds(format!("ros_discovery_info refresh: {e}")))?;
        Ok(Node {
            _refresh: refresh,
            inner: Mutex::new(inner),
            context,
            resolver: Resolver::new(identity, &args),
            args,
            params,
            use_sim_time,
            dds,
        })
    }
}

/// A ROS 2 node on DDS.
pub struct Node {
    // Drop order is field order: the refresh thread stops first, the ros2-client node goes
    // before its context.
    _refresh: DiscoveryRefresh,
    inner: Mutex<ros2_client::Node>,
    context: ros2_client::Context,
    resolver: Resolver,
    args: RosArgs,
    params: Parameters,
    use_sim_time: bool,
    dds: DdsConfig,
}

/// Re-announces this participant's nodes on `ros_discovery_info` every
/// [`DISCOVERY_REFRESH`], from a second writer of the participant (the same QoS as
/// ros2-client's own: reliable, transient local, keep last 1).
///
/// ROS 2 tools rely on the transient-local sample ros2-client writes when a node or one of
/// its endpoints is created. A Cyclone DDS reader (what `ros2 node list` uses with
/// rmw_cyclonedds) that joins later does not always get that sample from RustDDS: with the
/// whole suite running, a late Cyclone peer heard 6 to 8 of the 9 participants and never the
/// others, although it had matched all nine writers, while a peer started before the suite
/// heard all nine. Live samples do arrive, so a periodic re-announcement makes a late reader
/// see every node within one period. The sample is the context's current
/// ParticipantEntitiesInfo, exactly what ros2-client publishes.
struct DiscoveryRefresh {
    stop: Option<std::sync::mpsc::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

/// How often [`DiscoveryRefresh`] re-announces the nodes.
pub const DISCOVERY_REFRESH: std::time::Duration = std::time::Duration::from_secs(1);

impl DiscoveryRefresh {
    fn start(context: &ros2_client::Context) -> Result<DiscoveryRefresh, String> {
        use ros2_client::builtin_topics::ros_discovery;
        use ros2_client::dds::rustdds::TopicKind;
        let dp = context.domain_participant();
        let topic = dp
            .create_topic(
                ros_discovery::TOPIC_NAME.to_string(),
                ros_discovery::TYPE_NAME.to_string(),
                &ros_discovery::QOS_PUB,
                TopicKind::NoKey,
            )
            .map_err(|e| e.to_string())?;
        let writer = dp
            .create_publisher(&ros_discovery::QOS_PUB)
            .map_err(|e| e.to_string())?
            .create_datawriter_no_key_cdr::<ros2_client::entities_info::ParticipantEntitiesInfo>(
                &topic, None,
            )
            .map_err(|e| e.to_string())?;
        let context = context.clone();
        let (stop, stopped) = std::sync::mpsc::channel::<()>();
        let thread = std::thread::Builder::new()
            .name("ros_discovery_refresh".to_string())
            .spawn(move || {
                while let Err(std::sync::mpsc::RecvTimeoutError::Timeout) =
                    stopped.recv_timeout(DISCOVERY_REFRESH)
                {
                    if let Err(e) = writer.write(context.participant_entities_info(), None) {
                        log::debug!("ros_discovery_info refresh not written: {e}");
                    }
                }
            })
            .map_err(|e| e.to_string())?;
        Ok(DiscoveryRefresh {
            stop: Some(stop),
            thread: Some(thread),
        })
    }
}

impl Drop for DiscoveryRefresh {
    fn drop(&mut self) {
        drop(self.stop.take());
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Node {
    /// A builder for a node whose name is `default_name` unless `-r __node:=` says otherwise.
    pub fn builder(default_name: &str) -> NodeBuilder {
        NodeBuilder {
            default_name: default_name.to_string(),
            args: None,
            dds: None,
            defaults: None,
        }
    }

    /// The node's name and namespace.
    pub fn identity(&self) -> &NodeIdentity {
        self.resolver.node()
    }

    /// The fully qualified node name, e.g. `/plant`.
    pub fn fully_qualified_name(&self) -> String {
        self.identity().fully_qualified_name()
    }

    /// The command line the node was built from; [`RosArgs::node_args`] are its own.
    pub fn args(&self) -> &RosArgs {
        &self.args
    }

    /// The merged parameters; [`Parameters::typed`] gives the node's struct.
    pub fn parameters(&self) -> &Parameters {
        &self.params
    }

    /// The standard parameter `use_sim_time`.
    pub fn use_sim_time(&self) -> bool {
        self.use_sim_time
    }

    /// The DDS settings in use (see its `Display` for logs).
    pub fn dds_config(&self) -> &DdsConfig {
        &self.dds
    }

    /// The ros2-client context (for what this toolkit does not wrap).
    pub fn context(&self) -> &ros2_client::Context {
        &self.context
    }

    /// The topic name `name` resolves to for this node (namespace, `~`, remaps).
    pub fn resolve_topic(&self, name: &str) -> Result<String, NameError> {
        self.resolver.resolve(name)
    }

    /// How many writers on `topic` (resolved like this node's own topics) DDS discovery
    /// has seen on the domain, this process's included.
    pub fn discovered_publishers(&self, topic: &str) -> Result<usize, NameError> {
        let resolved = self.resolver.resolve(topic)?;
        Ok(self.lock().publisher_count(&resolved))
    }

    /// How many readers on `topic` DDS discovery has seen on the domain.
    pub fn discovered_subscriptions(&self, topic: &str) -> Result<usize, NameError> {
        let resolved = self.resolver.resolve(topic)?;
        Ok(self.lock().subscription_count(&resolved))
    }

    fn topic<T: RosMessage>(
        &self,
        name: &str,
        qos: &QosProfile,
    ) -> Result<(ros2_client::dds::rustdds::Topic, String), NodeError> {
        self.untyped_topic(name, T::PACKAGE, T::NAME, qos)
    }

    /// The DDS topic of `name` (resolved and remapped) for the ROS type `package/msg/type_name`,
    /// for the untyped endpoints of [`crate::raw`].
    pub(crate) fn untyped_topic(
        &self,
        name: &str,
        package: &str,
        type_name: &str,
        qos: &QosProfile,
    ) -> Result<(ros2_client::dds::rustdds::Topic, String), NodeError> {
        let resolved = self.resolver.resolve(name)?;
        let ros_name =
            Name::parse(&resolved).map_err(|e| NodeError::Dds(format!("topic {resolved}: {e}")))?;
        let inner = self.lock();
        let topic = inner
            .create_topic(&ros_name, MessageTypeName::new(package, type_name), qos)
            .map_err(|e| NodeError::Dds(format!("topic {resolved}: {e}")))?;
        Ok((topic, resolved))
    }

    pub(crate) fn lock(&self) -> std::sync::MutexGuard<'_, ros2_client::Node> {
        // A panic while creating an endpoint leaves nothing half-done that matters here.
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Serves this node's parameters (`ros2 param list|get|set|describe`) on a thread of
    /// its own, in the service mapping `RMW_IMPLEMENTATION` asks for; `validate` is the node's
    /// typed load, run on every proposed set (see [`crate::param_service`]). Accepted changes
    /// come out of [`ParamServer::take_change`].
    pub fn serve_parameters<T: Send + 'static>(
        &self,
        rules: ParamRules,
        validate: impl FnMut(&Parameters) -> Result<T, ParamError> + Send + 'static,
    ) -> Result<ParamServer<'_, T>, NodeError> {
        ParamServer::start(
            self,
            crate::param_service::mapping_from_env(),
            rules,
            Box::new(validate),
        )
    }

    /// A publisher of `T` on `topic` (resolved and remapped) with `qos`.
    pub fn publisher<T: RosMessage>(
        &self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<Publisher<'_, T>, NodeError> {
        let (t, resolved) = self.topic::<T>(topic, &qos)?;
        let inner = self
            .lock()
            .create_publisher::<T>(&t, Some(qos))
            .map_err(|e| NodeError::Dds(format!("publisher on {resolved}: {e}")))?;
        Ok(Publisher {
            inner,
            topic: resolved,
            failures: AtomicU64::new(0),
            _node: PhantomData,
        })
    }

    /// A subscription to `T` on `topic` (resolved and remapped) with `qos`.
    pub fn subscription<T: RosMessage>(
        &self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<Subscription<'_, T>, NodeError> {
        let (t, resolved) = self.topic::<T>(topic, &qos)?;
        let inner = self
            .lock()
            .create_subscription::<T>(&t, Some(qos))
            .map_err(|e| NodeError::Dds(format!("subscription to {resolved}: {e}")))?;
        Ok(Subscription {
            inner,
            topic: resolved,
            decode_errors: AtomicU64::new(0),
            read_errors: AtomicU64::new(0),
            readiness: Arc::new(Readiness::default()),
            more: AtomicBool::new(false),
            _node: PhantomData,
        })
    }
}

/// A message that was not published.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("publish on {topic}: {reason}")]
pub struct PublishError {
    /// The resolved topic.
    pub topic: String,
    /// Why not.
    pub reason: String,
}

/// A typed publisher; it lives no longer than its node.
pub struct Publisher<'n, T: RosMessage> {
    inner: ros2_client::Publisher<T>,
    topic: String,
    failures: AtomicU64,
    _node: PhantomData<&'n Node>,
}

impl<T: RosMessage> Publisher<'_, T> {
    /// Publishes `msg`. Never blocks with the presets of [`crate::qos`]: a message that DDS
    /// cannot take (reliable send window full) or that breaks a bound of its type is not sent
    /// and is counted in [`Publisher::failures`].
    pub fn publish(&self, msg: T) -> Result<(), PublishError> {
        let fail = |reason: String| {
            self.failures.fetch_add(1, Ordering::Relaxed);
            Err(PublishError {
                topic: self.topic.clone(),
                reason,
            })
        };
        if let Err(e) = msg.check_bounds() {
            return fail(format!("bound exceeded: {e}"));
        }
        match self.inner.publish(msg) {
            Ok(()) => Ok(()),
            Err(e) => fail(e.to_string()),
        }
    }

    /// The resolved topic name.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// How many messages were not published.
    pub fn failures(&self) -> u64 {
        self.failures.load(Ordering::Relaxed)
    }
}

/// Whether a subscription can have received something since it last came up empty, as its
/// [`WaitSet`]s saw it; shared by the subscription and the wait sets it is in.
///
/// RustDDS tells a reader's owner of each sample by a byte on a socket pair, and the
/// subscription reads that socket empty (a system call, two when there are bytes) before it
/// looks into the reader's cache. A node that wakes for one input and takes from all of them
/// would pay that for every input on every wake-up. A subscription in a wait set instead reads
/// it only after the wait set has reported it since its last empty take: the byte of every
/// sample that comes after that read wakes the wait set again, and what came before the read
/// is found by the take that follows it.
#[derive(Debug, Default)]
pub(crate) struct Readiness {
    /// The number of live wait sets the subscription is in; with none, every take reads the
    /// notifications (as when nobody waits for them).
    watched: AtomicUsize,
    /// A wait set reported the subscription since its last read of the notifications.
    ready: AtomicBool,
}

impl Readiness {
    /// Whether a take must look (and read the notifications first): `more` says the last take
    /// gave a sample. Clears the report, which the read that follows consumes.
    pub(crate) fn must_look(&self, more: bool) -> bool {
        let reported = self.ready.swap(false, Ordering::AcqRel);
        more || reported || self.watched.load(Ordering::Acquire) == 0
    }

    /// Look again at the next take (after a failed read, which took nothing).
    pub(crate) fn look_again(&self) {
        self.ready.store(true, Ordering::Release);
    }
}

/// A typed subscription; it lives no longer than its node.
pub struct Subscription<'n, T: RosMessage> {
    inner: ros2_client::Subscription<T>,
    topic: String,
    decode_errors: AtomicU64,
    read_errors: AtomicU64,
    readiness: Arc<Readiness>,
    /// The last take gave a sample (more may wait in the cache).
    more: AtomicBool,
    _node: PhantomData<&'n Node>,
}

impl<T: RosMessage> Subscription<'_, T> {
    /// The next received message, if any; never blocks. Samples that do not decode as `T`
    /// (or break a bound of `T`) are skipped and counted in [`Subscription::decode_errors`].
    pub fn take(&self) -> Option<T> {
        self.take_with_info().map(|(m, _)| m)
    }

    /// Like [`Subscription::take`], with the sample's metadata (source timestamp, publisher).
    ///
    /// In a [`WaitSet`], a subscription that the wait set has not reported since it last came
    /// up empty returns `None` without asking DDS (see [`Readiness`]).
    pub fn take_with_info(&self) -> Option<(T, MessageInfo)> {
        let more = self.more.swap(false, Ordering::AcqRel);
        if !self.readiness.must_look(more) {
            return None;
        }
        loop {
            // ros2-client reads the notifications before each take.
            match self.inner.take() {
                Ok(None) => return None,
                Ok(Some((msg, info))) => {
                    self.more.store(true, Ordering::Release);
                    match msg.check_bounds() {
                        Ok(()) => return Some((msg, info)),
                        Err(e) => self.count_decode_error(&format!("bound exceeded: {e}")),
                    }
                }
                Err(ReadError::Deserialization { reason }) => self.count_decode_error(&reason),
                Err(e) => {
                    // Not about one sample: report and give up for now (the next take tries
                    // again).
                    self.readiness.look_again();
                    if self.read_errors.fetch_add(1, Ordering::Relaxed) == 0 {
                        log::warn!("{}: read error: {e}", self.topic);
                    }
                    return None;
                }
            }
        }
    }

    /// Takes every received message and returns the last one.
    pub fn take_latest(&self) -> Option<T> {
        let mut last = None;
        while let Some(m) = self.take() {
            last = Some(m);
        }
        last
    }

    /// Takes every received message.
    pub fn take_all(&self) -> Vec<T> {
        std::iter::from_fn(|| self.take()).collect()
    }

    fn count_decode_error(&self, reason: &str) {
        let n = self.decode_errors.fetch_add(1, Ordering::Relaxed);
        if n == 0 {
            log::warn!(
                "{}: dropped a sample that does not decode as {}: {reason}",
                self.topic,
                T::type_name()
            );
        } else {
            log::debug!("{}: dropped an undecodable sample: {reason}", self.topic);
        }
    }

    /// The resolved topic name.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// How many samples were dropped because they did not decode.
    pub fn decode_errors(&self) -> u64 {
        self.decode_errors.load(Ordering::Relaxed)
    }

    /// How many reads failed for reasons other than one sample's content.
    pub fn read_errors(&self) -> u64 {
        self.read_errors.load(Ordering::Relaxed)
    }
}

/// Waits until one of several subscriptions has data, without spinning.
///
/// Readiness is edge-triggered: after [`WaitSet::wait`] returns, take from the
/// subscriptions until they return `None`, or the data that is left will not wake the next
/// wait. Take once after [`WaitSet::add`] too, for data that came before it.
///
/// A subscription in a wait set asks DDS only when the wait set has reported it since it last
/// came up empty (or when its last take gave a sample); taking from every subscription after
/// each wake-up is cheap. [`WaitSet::ready`] names the reported ones.
pub struct WaitSet {
    poll: mio1::Poll,
    events: mio1::Events,
    /// By token: the readiness of each added subscription.
    added: Vec<Arc<Readiness>>,
}

/// How many wake-ups one [`WaitSet::wait`] collects; more are reported by the next.
const EVENTS: usize = 64;

impl WaitSet {
    /// An empty wait set.
    pub fn new() -> io::Result<WaitSet> {
        Ok(WaitSet {
            poll: mio1::Poll::new()?,
            events: mio1::Events::with_capacity(EVENTS),
            added: Vec::new(),
        })
    }

    fn watch(&mut self, readiness: &Arc<Readiness>) {
        readiness.watched.fetch_add(1, Ordering::AcqRel);
        // Whatever came before it was watched is looked for at the next take.
        readiness.look_again();
        self.added.push(Arc::clone(readiness));
    }

    /// Wakes [`WaitSet::wait`] when `sub` receives data.
    pub fn add<T: RosMessage>(&mut self, sub: &mut Subscription<'_, T>) -> io::Result<()> {
        self.poll.registry().register(
            &mut sub.inner,
            mio1::Token(self.added.len()),
            mio1::Interest::READABLE,
        )?;
        self.watch(&sub.readiness);
        Ok(())
    }

    /// Wakes [`WaitSet::wait`] when `sub` receives data.
    pub fn add_raw(&mut self, sub: &mut crate::raw::RawSubscription<'_>) -> io::Result<()> {
        let readiness = Arc::clone(sub.readiness());
        self.poll.registry().register(
            sub.reader_mut(),
            mio1::Token(self.added.len()),
            mio1::Interest::READABLE,
        )?;
        self.watch(&readiness);
        Ok(())
    }

    /// Waits up to `timeout` for data on any added subscription; whether there was some.
    pub fn wait(&mut self, timeout: Duration) -> io::Result<bool> {
        match self.poll.poll(&mut self.events, Some(timeout)) {
            Ok(()) => {
                for e in self.events.iter() {
                    if let Some(r) = self.added.get(e.token().0) {
                        r.ready.store(true, Ordering::Release);
                    }
                }
                Ok(!self.events.is_empty())
            }
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {
                self.events.clear();
                Ok(false)
            }
            Err(e) => Err(e),
        }
    }

    /// The subscriptions that the last [`WaitSet::wait`] reported, by the order they were
    /// added in (the first added is 0); none after a timeout. A subscription that is not
    /// among them and came up empty since it was last reported has nothing new.
    pub fn ready(&self) -> impl Iterator<Item = usize> + '_ {
        self.events.iter().map(|e| e.token().0)
    }
}

impl Drop for WaitSet {
    fn drop(&mut self) {
        // Its subscriptions go back to asking DDS at every take.
        for r in &self.added {
            r.watched.fetch_sub(1, Ordering::AcqRel);
        }
    }
}
