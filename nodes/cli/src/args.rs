//! The command line of `pneumarm`: subcommands in `ros2`'s spelling, each with its `--help`.
//! The ROS arguments (`--ros-args …`) are taken out before (by `pneumarm_node`'s
//! [`RosArgs`](pneumarm_node::RosArgs)); what is parsed here is the rest.

/// How long the list commands wait for discovery by default, s: about what `ros2` without its
/// daemon takes, and enough for a localhost graph of a few nodes.
pub const DEFAULT_SPIN_TIME_S: f64 = 1.5;

/// The overview (`pneumarm --help`).
pub const USAGE: &str = "\
pneumarm: the ROS 2 graph and bags of the pneumarm suite, without a ROS 2 installation

usage: pneumarm <command> [options] [--ros-args ...]

commands:
  node list                      the nodes on the graph
  topic list [-t]                the topics (with their types)
  topic echo TOPIC               print messages as YAML
  topic hz TOPIC                 the rate of a topic
  topic pub TOPIC TYPE [YAML]    publish a message given as YAML
  bag info BAG                   what a bag holds
  bag reindex BAG                rebuild its metadata.yaml from the .mcap files
  sweep --runs N --out DIR       ball tasks in process over the plant's unknowns
  bag play BAG [-r RATE] [--clock [HZ]] [--topics T ...] [--loop]
                                 publish its messages, timed as recorded
  param list|get|set|describe NODE [NAME] [VALUE]
                                 a node's parameters

`pneumarm <command> --help` tells more. DDS settings come from ROS_DOMAIN_ID and
ROS_AUTOMATIC_DISCOVERY_RANGE as for every node of the suite; `--ros-args -r __ns:=/x`
resolves relative topic names in /x. Exit status: 0 ok, 1 failure, 2 bad usage.

The DDS layer's log messages (RustDDS, ros2-client) go to $XDG_STATE_HOME/pneumarm/cli.log
(default ~/.local/state/pneumarm/cli.log), not to the terminal:
  --verbose          (with any command) print them on stderr too
  RUST_LOG=rustdds=debug   (TARGET=LEVEL, comma separated) print those targets at those
                     levels on stderr; `--ros-args --log-level rustdds:=debug` sets the
                     level only
";

const NODE_USAGE: &str = "\
usage: pneumarm node list [-a] [--spin-time S]

The nodes on the graph (from ROS 2's ros_discovery_info), fully qualified, sorted.
  -a, --all          also hidden nodes (names starting with `_`, such as this tool's own)
  --spin-time S      wait S seconds for discovery (default 1.5)
";

const TOPIC_USAGE: &str = "\
usage: pneumarm topic <list|echo|hz|pub> ... (`pneumarm topic <command> --help`)
";

const TOPIC_LIST_USAGE: &str = "\
usage: pneumarm topic list [-t] [--spin-time S]

The topics other participants publish or subscribe, sorted.
  -t, --show-types   print each topic's type: `/joint_states [sensor_msgs/msg/JointState]`
  --spin-time S      wait S seconds for discovery (default 1.5)
";

const TOPIC_ECHO_USAGE: &str = "\
usage: pneumarm topic echo TOPIC [--type TYPE] [--once | -n N] [--qos reliable|best_effort]
                           [--full-length | --truncate-length L] [--timeout S] [--spin-time S]

Prints each message on TOPIC as YAML, `---` after each, as `ros2 topic echo` does.
  --type TYPE        pkg/msg/Type; default: the type the publishers announce
  --once             stop after the first message (same as -n 1)
  -n N               stop after N messages
  --qos Q            reliable or best_effort; default: reliable (and transient local) if
                     every publisher offers it, else best effort, as ros2 chooses
  --full-length, -f  print long strings and sequences whole
  --truncate-length L  cut strings and sequences after L elements (default 128)
  --timeout S        fail (exit 1) if nothing arrives within S seconds
  --spin-time S      wait up to S seconds for the topic's publishers to be discovered
";

const TOPIC_HZ_USAGE: &str = "\
usage: pneumarm topic hz TOPIC [--type TYPE] [--window N] [--duration S]
                         [--qos reliable|best_effort] [--spin-time S]

The rate of TOPIC, printed every second as `ros2 topic hz` does:
average rate, then min, max and standard deviation of the interval.
  --window N         over the last N messages (default 10000)
  --duration S       stop after S seconds (default: at Ctrl-C) and print the final rate
  --type, --qos, --spin-time   as for `topic echo`
";

const TOPIC_PUB_USAGE: &str = "\
usage: pneumarm topic pub TOPIC TYPE [YAML] [--once | -t TIMES] [-r RATE] [-w N]
                          [--keep-alive S] [--qos reliable|best_effort]

Publishes a TYPE message (pkg/msg/Type) on TOPIC, given as YAML as `ros2 topic pub` takes it,
e.g. pneumarm topic pub /emergency_stop std_msgs/msg/Bool '{data: true}'.
Fields the YAML leaves out keep their defaults (as in the .msg); default YAML: '{}'.
  -1, --once         publish once, then stay --keep-alive seconds and exit
  -t, --times N      publish N times, then exit
  -r, --rate RATE    messages per second (default 1)
  -w N               first wait for N matching subscriptions (default 1 with --once or
                     --times, else 0)
  --keep-alive S     stay S seconds after the last message so that reliable readers get it
                     (default 0.5)
  --qos Q            reliable (default: reliable, volatile, keep last 10) or best_effort
";

const BAG_USAGE: &str = "\
usage: pneumarm bag info BAG
       pneumarm bag reindex BAG
       pneumarm bag play BAG [options] (`pneumarm bag play --help`)

info: what a rosbag2 bag (a directory with metadata.yaml and .mcap, or a bare .mcap) holds,
as `ros2 bag info` prints it: files, size, duration, start and end, messages, and per topic
its type, count and serialization format.

reindex: rewrites the bag directory's metadata.yaml from its .mcap files, as `ros2 bag
reindex` does (for a bag whose metadata.yaml is lost, or a killed recorder's, whose file is
read up to its last complete chunk): per topic its type, QoS, type hash and count, per file
and in all the first time and the duration.
";

const BAG_PLAY_USAGE: &str = "\
usage: pneumarm bag play BAG [-r RATE] [--clock [HZ]] [--topics TOPIC ...] [-l]
                         [--start-offset S] [--delay S]

Publishes the messages of a rosbag2 bag (a directory or a bare .mcap) on their topics, with
their types, in log-time order and timed by their log times, as `ros2 bag play` does. Each
topic's publisher has the QoS the bag recorded for it (reliable or best effort, volatile or
transient local, history depth; reliable volatile keep last 10 where it recorded none).
  -r, --rate RATE    play RATE times as fast (default 1.0)
  --clock [HZ]       publish /clock with the bag's time, HZ times per second of wall time
                     (default 40), for nodes with use_sim_time; the bag's own /clock is then
                     not played
  --topics T ...     play only these topics (the names up to the next option)
  -l, --loop         start over at the end, until Ctrl-C
  --start-offset S   skip the first S seconds of the bag
  --delay S          wait S seconds before the first message, so that discovery can match
                     the subscribers (default 1)
On a terminal: space pauses and resumes, s (while paused) plays the next message, and a
status line shows the bag time. Ctrl-C stops.
";

const PARAM_USAGE: &str = "\
usage: pneumarm param list NODE
       pneumarm param get NODE NAME
       pneumarm param set NODE NAME VALUE
       pneumarm param describe NODE NAME
       [--timeout S] [--spin-time S]

A node's parameters through its ROS 2 parameter services, as `ros2 param` does. NODE is the
fully qualified node name (`/plant`, `/left_arm/sac_controller`); VALUE is YAML (`0.5`,
`[1, 2]`, `true`, `text`).
  --timeout S        wait S seconds for each answer (default 5)
  --spin-time S      wait up to S seconds for the node's services to be discovered
";

/// A usage error: the message and the usage text of the command concerned (exit status 2).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UsageError {
    /// What is wrong.
    pub message: String,
    /// The usage text to show with it.
    pub usage: &'static str,
}

/// The QoS a subscription or publisher asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QosChoice {
    /// Chosen from what the publishers offer (subscriptions), reliable (publishers).
    Auto,
    /// Reliable.
    Reliable,
    /// Best effort.
    BestEffort,
}

/// `topic echo`.
#[derive(Debug, Clone, PartialEq)]
pub struct Echo {
    /// The topic as given.
    pub topic: String,
    /// `--type`.
    pub type_name: Option<String>,
    /// Stop after this many messages.
    pub count: Option<u64>,
    /// `--qos`.
    pub qos: QosChoice,
    /// Cut strings and sequences after this many elements (`None`: full length).
    pub truncate: Option<usize>,
    /// Fail if no message within this time, s.
    pub timeout_s: Option<f64>,
    /// Discovery wait, s.
    pub spin_time_s: f64,
}

/// `topic hz`.
#[derive(Debug, Clone, PartialEq)]
pub struct Hz {
    /// The topic as given.
    pub topic: String,
    /// `--type`.
    pub type_name: Option<String>,
    /// Messages in the window.
    pub window: usize,
    /// Stop after this time, s.
    pub duration_s: Option<f64>,
    /// `--qos`.
    pub qos: QosChoice,
    /// Discovery wait, s.
    pub spin_time_s: f64,
}

/// `topic pub`.
#[derive(Debug, Clone, PartialEq)]
pub struct Pub {
    /// The topic as given.
    pub topic: String,
    /// `pkg/msg/Type`.
    pub type_name: String,
    /// The message as YAML.
    pub yaml: String,
    /// Publish this many times (`None`: until Ctrl-C).
    pub times: Option<u64>,
    /// Messages per second.
    pub rate_hz: f64,
    /// Matching subscriptions to wait for first.
    pub wait_matching: usize,
    /// Time to stay after the last message, s.
    pub keep_alive_s: f64,
    /// `--qos`.
    pub qos: QosChoice,
}

/// How long `bag play` waits before its first message by default, s.
pub const DEFAULT_PLAY_DELAY_S: f64 = 1.0;

/// The default rate of `bag play --clock`, Hz (as `ros2 bag play`'s).
pub const DEFAULT_CLOCK_HZ: f64 = 40.0;

/// `bag play`.
#[derive(Debug, Clone, PartialEq)]
pub struct Play {
    /// The bag, as given.
    pub bag: String,
    /// Speed factor.
    pub rate: f64,
    /// `--clock`: publish /clock at this many Hz.
    pub clock_hz: Option<f64>,
    /// `--topics` (`None`: every topic).
    pub topics: Option<Vec<String>>,
    /// `--loop`.
    pub looped: bool,
    /// Bag time skipped at the start, s.
    pub start_offset_s: f64,
    /// Wait before the first message, s.
    pub delay_s: f64,
}

/// `param ...`.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamAction {
    /// `param list NODE`.
    List,
    /// `param get NODE NAME`.
    Get(String),
    /// `param set NODE NAME VALUE`.
    Set(String, String),
    /// `param describe NODE NAME`.
    Describe(String),
}

/// `param ...` with its node.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// The node, as given.
    pub node: String,
    /// What to do.
    pub action: ParamAction,
    /// Per answer, s.
    pub timeout_s: f64,
    /// Discovery wait, s.
    pub spin_time_s: f64,
}

/// A parsed command line.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// Print this text and exit 0.
    Help(&'static str),
    /// `node list`.
    NodeList {
        /// `-a`.
        all: bool,
        /// Discovery wait, s.
        spin_time_s: f64,
    },
    /// `topic list`.
    TopicList {
        /// `-t`.
        show_types: bool,
        /// Discovery wait, s.
        spin_time_s: f64,
    },
    /// `topic echo`.
    Echo(Echo),
    /// `topic hz`.
    Hz(Hz),
    /// `topic pub`.
    Pub(Pub),
    /// `bag info`.
    BagInfo(String),
    /// `bag reindex`.
    BagReindex(String),
    /// `bag play`.
    BagPlay(Play),
    /// `param ...`.
    Param(Param),
}

/// Options and positionals of one subcommand.
struct Parser<'a> {
    args: std::slice::Iter<'a, String>,
    usage: &'static str,
    positional: Vec<String>,
}

impl<'a> Parser<'a> {
    fn err(&self, message: impl Into<String>) -> UsageError {
        UsageError {
            message: message.into(),
            usage: self.usage,
        }
    }

    /// The next option (returned) or positional (collected); `None` at the end.
    fn next_option(&mut self) -> Option<&'a str> {
        for a in self.args.by_ref() {
            // Negative numbers are values, except `-1` (pub's --once, as in ros2).
            if a.len() > 1 && a.starts_with('-') && (a == "-1" || a.parse::<f64>().is_err()) {
                return Some(a.as_str());
            }
            self.positional.push(a.clone());
        }
        None
    }

    fn value(&mut self, option: &str) -> Result<&'a str, UsageError> {
        self.args
            .next()
            .map(String::as_str)
            .ok_or_else(|| self.err(format!("{option} needs a value")))
    }

    fn number<T: std::str::FromStr>(&mut self, option: &str) -> Result<T, UsageError> {
        let v = self.value(option)?;
        v.parse()
            .map_err(|_| self.err(format!("{option} {v:?}: not a valid number")))
    }

    fn seconds(&mut self, option: &str) -> Result<f64, UsageError> {
        let v: f64 = self.number(option)?;
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(self.err(format!("{option} {v}: expected seconds >= 0")))
        }
    }

    fn positive(&mut self, option: &str) -> Result<f64, UsageError> {
        let v: f64 = self.number(option)?;
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(format!("{option} {v}: expected > 0")))
        }
    }

    /// The next argument, if it is a value (not an option), without taking it.
    fn peek_value(&self) -> Option<&'a str> {
        self.args
            .as_slice()
            .first()
            .map(String::as_str)
            .filter(|a| !(a.len() > 1 && a.starts_with('-') && a.parse::<f64>().is_err()))
    }

    fn qos(&mut self, option: &str) -> Result<QosChoice, UsageError> {
        match self.value(option)? {
            "reliable" => Ok(QosChoice::Reliable),
            "best_effort" => Ok(QosChoice::BestEffort),
            v => Err(self.err(format!("{option} {v:?}: expected reliable or best_effort"))),
        }
    }

    fn unknown(&self, option: &str) -> UsageError {
        self.err(format!("unknown option {option}"))
    }

    /// The positionals, exactly `min..=max` of them.
    fn positionals(&self, min: usize, max: usize, what: &str) -> Result<Vec<String>, UsageError> {
        let n = self.positional.len();
        if n < min {
            Err(self.err(format!("missing {what}")))
        } else if n > max {
            Err(self.err(format!("unexpected argument {:?}", self.positional[max])))
        } else {
            Ok(self.positional.clone())
        }
    }
}

fn is_help(a: &str) -> bool {
    a == "-h" || a == "--help"
}

/// Takes every `--verbose` out of `args` (it may stand anywhere): whether there was one.
pub fn take_verbose(args: &mut Vec<String>) -> bool {
    let before = args.len();
    args.retain(|a| a != "--verbose");
    args.len() != before
}

/// Parses the arguments after the program name, `--ros-args` sections already removed.
pub fn parse(args: &[String]) -> Result<Command, UsageError> {
    let usage_err = |message: String, usage| Err(UsageError { message, usage });
    let word = |i: usize| args.get(i).map(String::as_str);
    let (usage, rest) = match (word(0), word(1)) {
        (None, _) => return usage_err("missing command".into(), USAGE),
        (Some(a), _) if is_help(a) => return Ok(Command::Help(USAGE)),
        (Some("node"), Some("list")) => (NODE_USAGE, 2),
        (Some("node"), Some(a)) if is_help(a) => return Ok(Command::Help(NODE_USAGE)),
        (Some("node"), _) => return usage_err("expected `node list`".into(), NODE_USAGE),
        (Some("topic"), Some("list")) => (TOPIC_LIST_USAGE, 2),
        (Some("topic"), Some("echo")) => (TOPIC_ECHO_USAGE, 2),
        (Some("topic"), Some("hz")) => (TOPIC_HZ_USAGE, 2),
        (Some("topic"), Some("pub")) => (TOPIC_PUB_USAGE, 2),
        (Some("topic"), Some(a)) if is_help(a) => return Ok(Command::Help(TOPIC_USAGE)),
        (Some("topic"), Some(a)) => {
            return usage_err(format!("unknown topic command {a:?}"), TOPIC_USAGE)
        }
        (Some("topic"), None) => return usage_err("missing topic command".into(), TOPIC_USAGE),
        (Some("bag"), Some("info" | "reindex")) => (BAG_USAGE, 2),
        (Some("bag"), Some("play")) => (BAG_PLAY_USAGE, 2),
        (Some("bag"), Some(a)) if is_help(a) => return Ok(Command::Help(BAG_USAGE)),
        (Some("bag"), _) => {
            return usage_err(
                "expected `bag info BAG`, `bag reindex BAG` or `bag play BAG`".into(),
                BAG_USAGE,
            )
        }
        (Some("param"), Some("list" | "get" | "set" | "describe")) => (PARAM_USAGE, 2),
        (Some("param"), Some(a)) if is_help(a) => return Ok(Command::Help(PARAM_USAGE)),
        (Some("param"), _) => {
            return usage_err("expected `param list|get|set|describe`".into(), PARAM_USAGE)
        }
        (Some(a), _) => return usage_err(format!("unknown command {a:?}"), USAGE),
    };
    let tail = &args[rest..];
    if tail.iter().any(|a| is_help(a)) {
        return Ok(Command::Help(usage));
    }
    let mut p = Parser {
        args: tail.iter(),
        usage,
        positional: Vec::new(),
    };
    match (args[0].as_str(), args[1].as_str()) {
        ("node", _) => {
            let mut all = false;
            let mut spin_time_s = DEFAULT_SPIN_TIME_S;
            while let Some(o) = p.next_option() {
                match o {
                    "-a" | "--all" => all = true,
                    "--spin-time" => spin_time_s = p.seconds(o)?,
                    _ => return Err(p.unknown(o)),
                }
            }
            p.positionals(0, 0, "")?;
            Ok(Command::NodeList { all, spin_time_s })
        }
        ("topic", "list") => {
            let mut show_types = false;
            let mut spin_time_s = DEFAULT_SPIN_TIME_S;
            while let Some(o) = p.next_option() {
                match o {
                    "-t" | "--show-types" => show_types = true,
                    "--spin-time" => spin_time_s = p.seconds(o)?,
                    _ => return Err(p.unknown(o)),
                }
            }
            p.positionals(0, 0, "")?;
            Ok(Command::TopicList {
                show_types,
                spin_time_s,
            })
        }
        ("topic", "echo") => {
            let mut e = Echo {
                topic: String::new(),
                type_name: None,
                count: None,
                qos: QosChoice::Auto,
                truncate: Some(crate::yaml::DEFAULT_TRUNCATE_LENGTH),
                timeout_s: None,
                spin_time_s: DEFAULT_SPIN_TIME_S,
            };
            while let Some(o) = p.next_option() {
                match o {
                    "--type" => e.type_name = Some(p.value(o)?.to_string()),
                    "--once" => e.count = Some(1),
                    "-n" => {
                        let n: u64 = p.number(o)?;
                        if n == 0 {
                            return Err(p.err("-n 0: expected at least 1 message"));
                        }
                        e.count = Some(n);
                    }
                    "--qos" => e.qos = p.qos(o)?,
                    "-f" | "--full-length" => e.truncate = None,
                    "-l" | "--truncate-length" => e.truncate = Some(p.number(o)?),
                    "--timeout" => e.timeout_s = Some(p.seconds(o)?),
                    "--spin-time" => e.spin_time_s = p.seconds(o)?,
                    _ => return Err(p.unknown(o)),
                }
            }
            e.topic = p.positionals(1, 1, "TOPIC")?.remove(0);
            Ok(Command::Echo(e))
        }
        ("topic", "hz") => {
            let mut h = Hz {
                topic: String::new(),
                type_name: None,
                window: 10_000,
                duration_s: None,
                qos: QosChoice::Auto,
                spin_time_s: DEFAULT_SPIN_TIME_S,
            };
            while let Some(o) = p.next_option() {
                match o {
                    "--type" => h.type_name = Some(p.value(o)?.to_string()),
                    "-w" | "--window" => {
                        h.window = p.number(o)?;
                        if h.window < 2 {
                            return Err(p.err("--window: at least 2 messages"));
                        }
                    }
                    "--duration" => h.duration_s = Some(p.seconds(o)?),
                    "--qos" => h.qos = p.qos(o)?,
                    "--spin-time" => h.spin_time_s = p.seconds(o)?,
                    _ => return Err(p.unknown(o)),
                }
            }
            h.topic = p.positionals(1, 1, "TOPIC")?.remove(0);
            Ok(Command::Hz(h))
        }
        ("topic", "pub") => {
            let mut times = None;
            let mut rate_hz: f64 = 1.0;
            let mut wait = None;
            let mut keep_alive_s = 0.5;
            let mut qos = QosChoice::Auto;
            while let Some(o) = p.next_option() {
                match o {
                    "-1" | "--once" => times = Some(1),
                    "-t" | "--times" => {
                        let n: u64 = p.number(o)?;
                        if n == 0 {
                            return Err(p.err("--times 0: expected at least 1"));
                        }
                        times = Some(n);
                    }
                    "-r" | "--rate" => {
                        rate_hz = p.number(o)?;
                        if !(rate_hz.is_finite() && rate_hz > 0.0) {
                            return Err(p.err(format!("--rate {rate_hz}: expected > 0")));
                        }
                    }
                    "-w" | "--wait-matching-subscriptions" => wait = Some(p.number(o)?),
                    "--keep-alive" => keep_alive_s = p.seconds(o)?,
                    "--qos" => qos = p.qos(o)?,
                    _ => return Err(p.unknown(o)),
                }
            }
            let mut pos = p.positionals(2, 3, "TOPIC and TYPE")?.into_iter();
            let topic = pos.next().unwrap_or_default();
            let type_name = pos.next().unwrap_or_default();
            let yaml = pos.next().unwrap_or_else(|| "{}".to_string());
            Ok(Command::Pub(Pub {
                topic,
                type_name,
                yaml,
                times,
                rate_hz,
                wait_matching: wait.unwrap_or(usize::from(times.is_some())),
                keep_alive_s,
                qos,
            }))
        }
        ("bag", "play") => {
            let mut play = Play {
                bag: String::new(),
                rate: 1.0,
                clock_hz: None,
                topics: None,
                looped: false,
                start_offset_s: 0.0,
                delay_s: DEFAULT_PLAY_DELAY_S,
            };
            while let Some(o) = p.next_option() {
                match o {
                    "-r" | "--rate" => play.rate = p.positive(o)?,
                    "--clock" => {
                        play.clock_hz = Some(match p.peek_value() {
                            Some(v) if v.parse::<f64>().is_ok() => p.positive(o)?,
                            _ => DEFAULT_CLOCK_HZ,
                        })
                    }
                    "--topics" => {
                        let mut topics = Vec::new();
                        while let Some(t) = p.peek_value() {
                            topics.push(t.to_string());
                            p.args.next();
                        }
                        if topics.is_empty() {
                            return Err(p.err("--topics needs at least one topic"));
                        }
                        play.topics.get_or_insert_with(Vec::new).extend(topics);
                    }
                    "-l" | "--loop" => play.looped = true,
                    "--start-offset" => play.start_offset_s = p.seconds(o)?,
                    "--delay" | "-d" => play.delay_s = p.seconds(o)?,
                    _ => return Err(p.unknown(o)),
                }
            }
            play.bag = p.positionals(1, 1, "BAG")?.remove(0);
            Ok(Command::BagPlay(play))
        }
        ("bag", action) => {
            if let Some(o) = p.next_option() {
                return Err(p.unknown(o));
            }
            let bag = p.positionals(1, 1, "BAG")?.remove(0);
            Ok(if action == "reindex" {
                Command::BagReindex(bag)
            } else {
                Command::BagInfo(bag)
            })
        }
        ("param", action) => {
            let mut timeout_s = 5.0;
            let mut spin_time_s = DEFAULT_SPIN_TIME_S;
            while let Some(o) = p.next_option() {
                match o {
                    "--timeout" => timeout_s = p.seconds(o)?,
                    "--spin-time" => spin_time_s = p.seconds(o)?,
                    _ => return Err(p.unknown(o)),
                }
            }
            let (n, what) = match action {
                "list" => (1, "NODE"),
                "set" => (3, "NODE, NAME and VALUE"),
                _ => (2, "NODE and NAME"),
            };
            let mut pos = p.positionals(n, n, what)?.into_iter();
            let node = pos.next().unwrap_or_default();
            let mut next = || pos.next().unwrap_or_default();
            let action = match action {
                "list" => ParamAction::List,
                "get" => ParamAction::Get(next()),
                "set" => ParamAction::Set(next(), next()),
                _ => ParamAction::Describe(next()),
            };
            Ok(Command::Param(Param {
                node,
                action,
                timeout_s,
                spin_time_s,
            }))
        }
        _ => usage_err("unknown command".into(), USAGE),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_str(line: &str) -> Result<Command, UsageError> {
        let args: Vec<String> = line.split_whitespace().map(String::from).collect();
        parse(&args)
    }

    #[test]
    fn verbose_stands_anywhere() {
        let mut args: Vec<String> = "--verbose topic echo /x --verbose --once"
            .split_whitespace()
            .map(String::from)
            .collect();
        assert!(take_verbose(&mut args));
        assert_eq!(args, ["topic", "echo", "/x", "--once"]);
        assert!(!take_verbose(&mut args));
        assert!(parse(&args).is_ok());
        assert!(USAGE.contains("--verbose"));
    }

    #[test]
    fn list_commands() {
        assert_eq!(
            parse_str("node list").unwrap(),
            Command::NodeList {
                all: false,
                spin_time_s: DEFAULT_SPIN_TIME_S
            }
        );
        assert_eq!(
            parse_str("topic list -t --spin-time 0.5").unwrap(),
            Command::TopicList {
                show_types: true,
                spin_time_s: 0.5
            }
        );
        assert_eq!(
            parse_str("node list -a").unwrap(),
            Command::NodeList {
                all: true,
                spin_time_s: DEFAULT_SPIN_TIME_S
            }
        );
    }

    #[test]
    fn echo_and_hz_options() {
        let Command::Echo(e) =
            parse_str("topic echo /joint_states --once --qos best_effort -f").unwrap()
        else {
            panic!()
        };
        assert_eq!(e.topic, "/joint_states");
        assert_eq!(e.count, Some(1));
        assert_eq!(e.qos, QosChoice::BestEffort);
        assert_eq!(e.truncate, None);
        let Command::Echo(e) = parse_str("topic echo x -n 3 --type std_msgs/msg/String").unwrap()
        else {
            panic!()
        };
        assert_eq!(
            (e.count, e.type_name.as_deref()),
            (Some(3), Some("std_msgs/msg/String"))
        );
        assert_eq!(e.truncate, Some(128));
        let Command::Hz(h) = parse_str("topic hz /clock --window 50 --duration 2").unwrap() else {
            panic!()
        };
        assert_eq!((h.window, h.duration_s), (50, Some(2.0)));
    }

    #[test]
    fn pub_takes_yaml_and_repetition() {
        let args: Vec<String> = [
            "topic",
            "pub",
            "/emergency_stop",
            "std_msgs/msg/Bool",
            "{data: true}",
            "--once",
        ]
        .map(String::from)
        .to_vec();
        let Command::Pub(p) = parse(&args).unwrap() else {
            panic!()
        };
        assert_eq!(p.yaml, "{data: true}");
        assert_eq!((p.times, p.wait_matching), (Some(1), 1));
        let Command::Pub(p) = parse_str("topic pub /x std_msgs/msg/Bool -r 10").unwrap() else {
            panic!()
        };
        assert_eq!(
            (p.yaml.as_str(), p.times, p.rate_hz, p.wait_matching),
            ("{}", None, 10.0, 0)
        );
        let args: Vec<String> = [
            "topic",
            "pub",
            "/x",
            "std_msgs/msg/Float64",
            "{data: -1.5}",
            "-t",
            "3",
        ]
        .map(String::from)
        .to_vec();
        let Command::Pub(p) = parse(&args).unwrap() else {
            panic!()
        };
        assert_eq!(
            (p.yaml.as_str(), p.times, p.wait_matching),
            ("{data: -1.5}", Some(3), 1)
        );
        // `-1` is --once; other numbers are values.
        let Command::Pub(p) = parse_str("topic pub /x std_msgs/msg/Float64 -2.5 -1").unwrap()
        else {
            panic!()
        };
        assert_eq!((p.yaml.as_str(), p.times), ("-2.5", Some(1)));
    }

    #[test]
    fn help_and_usage_errors() {
        assert_eq!(parse_str("--help").unwrap(), Command::Help(USAGE));
        assert_eq!(
            parse_str("topic echo --help").unwrap(),
            Command::Help(TOPIC_ECHO_USAGE)
        );
        assert_eq!(
            parse_str("topic pub -h").unwrap(),
            Command::Help(TOPIC_PUB_USAGE)
        );
        assert_eq!(parse_str("bag --help").unwrap(), Command::Help(BAG_USAGE));
        for (line, what) in [
            ("", "missing command"),
            ("nodes list", "unknown command"),
            ("topic list --bogus", "unknown option --bogus"),
            ("topic echo", "missing TOPIC"),
            ("topic echo /a /b", "unexpected argument"),
            ("topic echo /a -n", "-n needs a value"),
            ("topic echo /a -n x", "not a valid number"),
            (
                "topic echo /a --qos fast",
                "expected reliable or best_effort",
            ),
            ("topic hz /a --window 1", "at least 2"),
            ("topic pub /a", "missing TOPIC and TYPE"),
            ("topic pub /a T -r 0", "expected > 0"),
            ("bag info", "missing BAG"),
            ("param get /plant", "missing NODE and NAME"),
        ] {
            let e = parse_str(line).unwrap_err();
            assert!(e.message.contains(what), "{line:?}: {e:?}");
        }
    }

    #[test]
    fn bag_play_options() {
        let Command::BagPlay(p) = parse_str("bag play /b").unwrap() else {
            panic!()
        };
        assert_eq!(
            p,
            Play {
                bag: "/b".into(),
                rate: 1.0,
                clock_hz: None,
                topics: None,
                looped: false,
                start_offset_s: 0.0,
                delay_s: DEFAULT_PLAY_DELAY_S,
            }
        );
        let Command::BagPlay(p) =
            parse_str("bag play /b -r 2 --clock --topics /a /c --loop --start-offset 1.5").unwrap()
        else {
            panic!()
        };
        assert_eq!(p.rate, 2.0);
        assert_eq!(p.clock_hz, Some(DEFAULT_CLOCK_HZ));
        assert_eq!(p.topics, Some(vec!["/a".to_string(), "/c".to_string()]));
        assert!(p.looped);
        assert_eq!((p.start_offset_s, p.delay_s), (1.5, DEFAULT_PLAY_DELAY_S));
        let Command::BagPlay(p) = parse_str("bag play --clock 100 /b --delay 0 -l").unwrap() else {
            panic!()
        };
        assert_eq!(
            (p.clock_hz, p.delay_s, p.bag.as_str()),
            (Some(100.0), 0.0, "/b")
        );
        assert!(p.looped);
        assert_eq!(
            parse_str("bag play --help").unwrap(),
            Command::Help(BAG_PLAY_USAGE)
        );
        for (line, what) in [
            ("bag play", "missing BAG"),
            ("bag play /b -r 0", "expected > 0"),
            ("bag play /b -r fast", "not a valid number"),
            ("bag play /b --clock 0", "expected > 0"),
            ("bag play /b --start-offset -1", "expected seconds >= 0"),
            ("bag play /b --topics", "--topics needs at least one topic"),
            (
                "bag play /b --topics --loop",
                "--topics needs at least one topic",
            ),
            ("bag play /b --bogus", "unknown option --bogus"),
            ("bag play /b /c", "unexpected argument"),
            ("bag replay /b", "expected `bag info BAG`"),
        ] {
            let e = parse_str(line).unwrap_err();
            assert!(e.message.contains(what), "{line:?}: {e:?}");
        }
    }

    #[test]
    fn param_commands() {
        let Command::Param(p) = parse_str("param set /plant dt_s 0.002").unwrap() else {
            panic!()
        };
        assert_eq!(p.node, "/plant");
        assert_eq!(p.action, ParamAction::Set("dt_s".into(), "0.002".into()));
        let Command::Param(p) = parse_str("param list /plant --timeout 2").unwrap() else {
            panic!()
        };
        assert_eq!((p.action, p.timeout_s), (ParamAction::List, 2.0));
    }
}
