//! The one start-up and the real-time ticker of every pneumarm node binary.
//!
//! [`main`] is a node's `main`: the ROS 2 command line and the node's own arguments
//! (`--help`, `--lock-step` for the nodes of the lock-step chain, then the node's own flags),
//! the signal handlers, the console log, the node's parameters (its built-in file, files and
//! `-p`), then the node's [`Start`]. [`Start::run`] checks the configuration before the node
//! joins DDS, joins, makes the node's [`Clock`] and hands the [`Context`] to the node's loop.
//!
//! Exit status: 0 when the loop ended on SIGINT/SIGTERM (or by itself); 2 for a bad
//! configuration (a bad argument, or a parameter naming its file, node and key); 1 for a
//! failure at run time; [`EXIT_DDS_LOST`] (75) when the process was stopped and continued
//! and its DDS context is gone ([`crate::shutdown`]). An error is printed as
//! `NODE: error: MESSAGE` on standard error.
//!
//! [`Ticker`] is the period of a real-time loop on the node's clock (the system clock, or
//! `/clock` under `use_sim_time`): when the clock reaches the next tick; one period on from
//! it, or from now when the loop is behind (the periods skipped are counted as missed); under
//! sim time nothing before the first `/clock`, and a clock that goes back more than ten
//! periods (the plant restarted) is followed.

use std::fmt::Display;
use std::process::ExitCode;
use std::time::Duration;

use pneumarm_interfaces::builtin_interfaces::Time;

use pneumarm_interfaces::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};

use crate::node::{Node, NodeError, PendingNode, Publisher};
use crate::param_service::{ParamRules, ParamServer};
use crate::params::{ParamError, Parameters};
use crate::shutdown::{Shutdown, DDS_LOST, EXIT_DDS_LOST};
use crate::time::{secs_from_time, Clock};
use crate::RosArgs;

/// Why a node exits with a status other than 0.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Failure {
    /// The exit status: 2 a bad configuration, 1 a failure at run time, 75 DDS lost.
    pub code: u8,
    /// What went wrong.
    pub message: String,
}

impl Failure {
    /// A bad configuration: exit status 2.
    pub fn config(e: impl Display) -> Failure {
        Failure {
            code: 2,
            message: e.to_string(),
        }
    }

    /// A failure at run time: exit status 1.
    pub fn run(e: impl Display) -> Failure {
        Failure {
            code: 1,
            message: e.to_string(),
        }
    }

    /// A failure at run time of `what`: `.map_err(Failure::of("arm model"))`.
    pub fn of<E: Display>(what: &'static str) -> impl FnOnce(E) -> Failure {
        move |e| Failure::run(format!("{what}: {e}"))
    }
}

impl From<ParamError> for Failure {
    fn from(e: ParamError) -> Failure {
        Failure::config(e)
    }
}

impl From<NodeError> for Failure {
    fn from(e: NodeError) -> Failure {
        Failure::run(e)
    }
}

impl From<std::io::Error> for Failure {
    fn from(e: std::io::Error) -> Failure {
        Failure::run(e)
    }
}

/// How a node of the lock-step chain is driven.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// On its own clock (default).
    RealTime,
    /// `--lock-step` (the plant's `--stepped`): one step per complete set of inputs stamped
    /// alike.
    LockStep,
}

impl Mode {
    /// Whether this is lock-step.
    pub fn lock_step(self) -> bool {
        self == Mode::LockStep
    }
}

/// What a node is, for its start-up.
#[derive(Debug, Clone, Copy)]
pub struct Spec {
    /// The node's name unless `-r __node:=` says otherwise.
    pub name: &'static str,
    /// The text of `--help`.
    pub usage: &'static str,
    /// The built-in parameters file: (origin as errors name it, YAML).
    pub defaults: Option<(&'static str, &'static str)>,
    /// The flag that asks for lock-step, if the node has one ([`LOCK_STEP`]; the plant's
    /// `--stepped`).
    pub lock_step: Option<&'static str>,
    /// Whether the node follows `/clock` under `use_sim_time`. When not (the plant makes the
    /// clock; the recorder records it and keeps its own time), the context's clock is the
    /// system clock, and the node has no `/clock` reader of the runtime's.
    pub follows_clock: bool,
    /// Whether the node can end a run by itself (the task, the plant), so that [`LINGER`]
    /// means something for it; the others refuse the flag.
    pub ends_runs: bool,
}

/// The flag of the lock-step chain's nodes.
pub const LOCK_STEP: Option<&str> = Some("--lock-step");

/// With the lock-step flag, for a node that follows `/clock`: keep no clock, so no `/clock`
/// reader. The node's time is then its inputs' stamps: a stamp is judged from the future
/// against the newest one it has taken ([`crate::sync::ExactTime`]). For a chain whose plant
/// waits for it (a lock-step experiment), where no input can run ahead of the node; not with
/// a plant in real time, which runs on while a node is stopped.
pub const NO_CLOCK: &str = "--no-clock";

/// For a node that can end a run by itself (the task after DONE, the plant after its
/// `--duration`): at that end, say so on `/diagnostics` and stay on DDS, every endpoint
/// alive, until SIGINT/SIGTERM ([`Context::finished`]).
///
/// A reliable writer can repair what a reader has not yet received only while it exists. A
/// node that left DDS the moment it was done took with it its last messages that a recorder
/// short of CPU had still to receive, and the bag ended early with no gap to show for it.
/// The launcher stops a lingering node once the recorder has everything.
pub const LINGER: &str = "--linger";

/// The runtime's own flags of a node's command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Flags {
    /// Real time, or lock-step (the spec's flag).
    pub mode: Mode,
    /// [`NO_CLOCK`].
    pub no_clock: bool,
    /// [`LINGER`].
    pub linger: bool,
}

/// The node's own arguments past `--help` and `--lock-step`: none.
pub fn no_args(args: &[String]) -> Result<(), String> {
    match args.first() {
        None => Ok(()),
        Some(a) => Err(format!("unknown argument {a:?} (see --help)")),
    }
}

/// The node's own arguments (before `--ros-args`): `Ok(None)` for `--help`, else the
/// runtime's [`Flags`] and what `rest` makes of the others.
pub fn parse_own<O>(
    spec: &Spec,
    args: &[String],
    rest: impl FnOnce(&[String]) -> Result<O, String>,
) -> Result<Option<(Flags, O)>, String> {
    if args.iter().any(|a| a == "-h" || a == "--help") {
        return Ok(None);
    }
    let mut flags = Flags {
        mode: Mode::RealTime,
        no_clock: false,
        linger: false,
    };
    let mut others = Vec::new();
    for a in args {
        if spec.lock_step == Some(a.as_str()) {
            flags.mode = Mode::LockStep;
        } else if a == NO_CLOCK && spec.lock_step.is_some() && spec.follows_clock {
            flags.no_clock = true;
        } else if a == LINGER && spec.ends_runs {
            flags.linger = true;
        } else {
            others.push(a.clone());
        }
    }
    if flags.no_clock && !flags.mode.lock_step() {
        return Err(format!(
            "{NO_CLOCK} goes only with {}",
            spec.lock_step.unwrap_or_default()
        ));
    }
    Ok(Some((flags, rest(&others)?)))
}

/// A node started: its parameters loaded, not yet on DDS.
pub struct Start<O> {
    /// SIGINT, SIGTERM and SIGCONT.
    pub shutdown: Shutdown,
    /// `--lock-step` or not.
    pub mode: Mode,
    /// The node's own arguments.
    pub own: O,
    /// The node, its parameters merged, to join DDS.
    pub pending: PendingNode,
    /// [`Spec::follows_clock`].
    pub follows_clock: bool,
    /// [`NO_CLOCK`] was given (only ever with lock-step, for a node that follows `/clock`).
    pub no_clock: bool,
    /// [`LINGER`] was given.
    pub linger: bool,
}

/// A node running: what its loop needs besides its own state.
pub struct Context<'n, O> {
    /// The node on DDS.
    pub node: &'n Node,
    /// The node's clock (`use_sim_time`).
    pub clock: &'n Clock<'n>,
    /// SIGINT, SIGTERM and SIGCONT.
    pub shutdown: &'n Shutdown,
    /// `--lock-step` or not.
    pub mode: Mode,
    /// [`NO_CLOCK`] was given: a lock-step experiment, whose plant waits for the chain.
    pub no_clock: bool,
    /// The node's own arguments.
    pub own: O,
    /// With [`LINGER`]: the publisher of the end's announcement, made at the start so that
    /// it is matched by then.
    ending: Option<Publisher<'n, DiagnosticArray>>,
}

/// How often a lingering node repeats that it has finished.
const FINISHED_REPEAT: Duration = Duration::from_secs(1);

/// The `/diagnostics` key of a finished node's status: the last stamp it handled, s.
pub const FINISHED_AT: &str = "finished_at";

impl<O> Context<'_, O> {
    /// Whether the plant waits for this node's outputs: a lock-step experiment
    /// (`--lock-step` with [`NO_CLOCK`]). Then every stamp is a step the chain waits for, the
    /// inputs are read reliably and the valves follow every command; beside a real-time plant
    /// (a clock) they are not ([`crate::qos::control_input`]).
    pub fn plant_waits(&self) -> bool {
        self.mode.lock_step() && self.no_clock
    }

    /// The loop ended by itself (the task's DONE held, the plant's duration up) after the
    /// stamp `last`. With [`LINGER`] the node says so on `/diagnostics` (a status named
    /// after it, message `finished`, key [`FINISHED_AT`]: `last` as `SEC.NANOSEC`, s),
    /// repeated every second, and waits for SIGINT/SIGTERM with its endpoints alive;
    /// otherwise, or when a stop was asked for already, it returns at once.
    pub fn finished(&self, last: &Time) {
        let Some(publisher) = &self.ending else {
            return;
        };
        if self.shutdown.requested() {
            return;
        }
        log::info!(
            "finished at t = {:.3} s; staying on DDS until stopped ({LINGER}), so that a slow \
             reader still gets everything",
            crate::time::secs_from_time(last)
        );
        let status = crate::diagnostics::status(
            crate::time::wall_now(),
            &self.node.fully_qualified_name(),
            DiagnosticStatus::OK,
            "finished".to_string(),
            vec![KeyValue {
                key: FINISHED_AT.to_string(),
                value: format!("{}.{:09}", last.sec, last.nanosec),
            }],
        );
        let mut last = None::<std::time::Instant>;
        while !self.shutdown.requested() {
            if last.is_none_or(|l| l.elapsed() >= FINISHED_REPEAT) {
                last = Some(std::time::Instant::now());
                // A failure is the publisher's to count; the next repeat tries again.
                let _ = publisher.publish(status.clone());
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Whether the loop ended because the process was stopped and continued (its DDS
    /// context is gone; see [`Start::run_rejoining`]).
    pub fn continued(&self) -> bool {
        self.shutdown.requested() && !self.shutdown.stop_requested()
    }

    /// The parameter services: `rules`, and `load` for every change asked for.
    pub fn serve_parameters<T: Send + 'static>(
        &self,
        rules: ParamRules,
        load: impl FnMut(&Parameters) -> Result<T, ParamError> + Send + 'static,
    ) -> Result<ParamServer<'_, T>, Failure> {
        Ok(self.node.serve_parameters(rules, load)?)
    }

    /// The parameter services of a node whose parameters do not change while it runs:
    /// `ros2 param list|get|describe` with `rules`' declarations (docs/PARAMETERS.md); every
    /// change is refused.
    pub fn serve_read_only_parameters(
        &self,
        rules: ParamRules,
    ) -> Result<ParamServer<'_, ()>, Failure> {
        self.serve_parameters(rules, |_| Ok(()))
    }

    /// "real time every P s of the system|/clock clock" or `lock_step`, for the start line.
    pub fn describe_mode(&self, period_s: f64, lock_step: &str) -> String {
        match self.mode {
            Mode::RealTime => format!(
                "real time every {period_s} s of the {} clock",
                if self.clock.is_sim() {
                    pneumarm_interfaces::topics::CLOCK.name()
                } else {
                    "system"
                }
            ),
            Mode::LockStep => lock_step.to_string(),
        }
    }
}

/// A loop's end as the node's exit: its error, or [`EXIT_DDS_LOST`] when it ended because
/// the process was stopped and continued.
fn outcome(shutdown: &Shutdown, result: Result<(), Failure>) -> Result<(), Failure> {
    match result {
        Err(e) => Err(e),
        Ok(()) if !shutdown.stop_requested() && shutdown.take_continued() => Err(Failure {
            code: EXIT_DDS_LOST,
            message: DDS_LOST.to_string(),
        }),
        Ok(()) => Ok(()),
    }
}

impl<O: Clone> Start<O> {
    /// Checks the configuration with `configure` (before the node joins DDS: a bad one exits
    /// 2 without the node ever appearing), joins, makes the clock and runs `body`; the
    /// endpoints `body` made go first, then the clock's subscription, then the node.
    pub fn run<P>(
        self,
        configure: impl FnOnce(&Parameters, &O) -> Result<P, Failure>,
        body: impl FnOnce(Context<'_, O>, P) -> Result<(), Failure>,
    ) -> Result<(), Failure> {
        let prepared = configure(self.pending.parameters(), &self.own)?;
        let result = self.session(self.own.clone(), |ctx| body(ctx, prepared));
        outcome(&self.shutdown, result)
    }

    /// [`Start::run`] for a node whose state is the process's own (the simulated plant):
    /// when its loop ended because the process was stopped and continued, it joins DDS again
    /// with a new participant and runs `body` again (`again` true) on the state it keeps,
    /// until the loop ends otherwise ([`Context::continued`] tells the body which it is).
    pub fn run_rejoining<P>(
        self,
        configure: impl FnOnce(&Parameters, &O) -> Result<P, Failure>,
        mut body: impl FnMut(Context<'_, O>, &mut P, bool) -> Result<(), Failure>,
    ) -> Result<(), Failure> {
        let mut state = configure(self.pending.parameters(), &self.own)?;
        let mut again = false;
        loop {
            let result = self.session(self.own.clone(), |ctx| body(ctx, &mut state, again));
            if result.is_ok() && !self.shutdown.stop_requested() && self.shutdown.take_continued() {
                again = true;
                continue;
            }
            return result;
        }
    }

    /// The node on DDS with its clock (`/clock` under `use_sim_time` if it follows it, else
    /// the system's) for `body`; the endpoints `body` made go first, then the clock's
    /// subscription, then the node.
    fn session(
        &self,
        own: O,
        body: impl FnOnce(Context<'_, O>) -> Result<(), Failure>,
    ) -> Result<(), Failure> {
        let node = self.pending.clone().join()?;
        let ending = if self.linger {
            Some(node.publisher::<DiagnosticArray>(
                pneumarm_interfaces::topics::DIAGNOSTICS.name(),
                crate::qos::profile(pneumarm_interfaces::topics::DIAGNOSTICS.qos()),
            )?)
        } else {
            None
        };
        let clock = if self.no_clock {
            // The inputs' stamps are the node's time.
            Clock::none()
        } else if self.follows_clock {
            Clock::for_node(&node)?
        } else {
            Clock::wall()
        };
        let result = body(Context {
            node: &node,
            clock: &clock,
            shutdown: &self.shutdown,
            mode: self.mode,
            no_clock: self.no_clock,
            own,
            ending,
        });
        drop(clock);
        drop(node);
        result
    }
}

/// A node's `main`: its command line, signals, log and parameters, then `run`, and the
/// exit status of what `run` returns.
pub fn main<O>(
    spec: &Spec,
    own_args: impl FnOnce(&[String]) -> Result<O, String>,
    run: impl FnOnce(Start<O>) -> Result<(), Failure>,
) -> ExitCode {
    let result = (|| {
        let args = RosArgs::from_env().map_err(Failure::config)?;
        let name = args.node_name(spec.name).to_string();
        let Some((flags, own)) =
            parse_own(spec, &args.node_args, own_args).map_err(Failure::config)?
        else {
            print!("{}", spec.usage);
            return Ok(());
        };
        let shutdown = Shutdown::install().map_err(Failure::of("signal handlers"))?;
        crate::logging::init(&name, &args.log_levels);
        let mut builder = Node::builder(spec.name).args(args);
        if let Some((origin, yaml)) = spec.defaults {
            builder = builder.default_params(origin, yaml);
        }
        let pending = builder.load().map_err(Failure::config)?;
        run(Start {
            shutdown,
            mode: flags.mode,
            own,
            pending,
            follows_clock: spec.follows_clock,
            no_clock: flags.no_clock,
            linger: flags.linger,
        })
    })();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure { code, message }) => {
            eprintln!("{}: error: {message}", spec.name);
            ExitCode::from(code)
        }
    }
}

/// Whether a [`Ticker`] is due.
#[derive(Debug, Clone, PartialEq)]
pub enum Tick {
    /// A period is due: the clock's time now.
    Due(Time),
    /// Not yet (or no time yet under sim time).
    Wait,
    /// The simulated clock went back by more than ten periods (the plant restarted): the
    /// ticker follows it, and the loop forgets what it keeps from the old time.
    ClockWentBack,
}

/// The period of a real-time loop on the node's clock (see the module's text).
#[derive(Debug, Clone)]
pub struct Ticker {
    period_s: f64,
    next_due: Option<f64>,
    ticks: u64,
    missed: u64,
}

impl Ticker {
    /// Every `period_s` of the node's clock, the first at the clock's first time.
    pub fn new(period_s: f64) -> Ticker {
        Ticker {
            period_s,
            next_due: None,
            ticks: 0,
            missed: 0,
        }
    }

    /// The same, the first tick at `t_s`.
    pub fn starting_at(period_s: f64, t_s: f64) -> Ticker {
        Ticker {
            next_due: Some(t_s),
            ..Ticker::new(period_s)
        }
    }

    /// Whether a period is due at the clock's time now.
    pub fn poll(&mut self, clock: &Clock<'_>) -> Tick {
        let now_t = clock.now();
        self.poll_at(clock.is_sim(), now_t)
    }

    /// [`Ticker::poll`] at `now` of a clock that is simulated (`sim`) or not.
    pub fn poll_at(&mut self, sim: bool, now: Time) -> Tick {
        let now_s = secs_from_time(&now);
        if sim && now_s == 0.0 {
            // No /clock yet.
            return Tick::Wait;
        }
        let due = *self.next_due.get_or_insert(now_s);
        if now_s >= due {
            let mut next = due + self.period_s;
            if next <= now_s {
                // Behind (or the clock jumped): the next tick one period from now.
                self.missed += ((now_s - due) / self.period_s).floor() as u64;
                next = now_s + self.period_s;
            }
            self.next_due = Some(next);
            self.ticks += 1;
            Tick::Due(now)
        } else if sim && now_s < due - 10.0 * self.period_s {
            self.next_due = Some(now_s);
            Tick::ClockWentBack
        } else {
            Tick::Wait
        }
    }

    /// How long to sleep before polling again: until the next tick on the system clock (at
    /// most a period), a millisecond under sim time (its time comes in messages).
    pub fn wait(&self, clock: &Clock<'_>) -> Duration {
        match (clock.is_sim(), self.next_due) {
            (false, Some(d)) => {
                Duration::from_secs_f64((d - clock.now_secs()).clamp(0.0, self.period_s))
            }
            _ => Duration::from_millis(1),
        }
    }

    /// Sleeps for [`Ticker::wait`].
    pub fn sleep(&self, clock: &Clock<'_>) {
        std::thread::sleep(self.wait(clock));
    }

    /// The periods ticked.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// The periods missed: skipped because the loop (or the clock) was a period or more
    /// behind.
    pub fn missed(&self) -> u64 {
        self.missed
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time::time_from_secs;

    const SPEC: Spec = Spec {
        name: "n",
        usage: "",
        defaults: None,
        lock_step: LOCK_STEP,
        follows_clock: true,
        ends_runs: true,
    };

    fn own(s: &str) -> Result<Option<(Mode, bool, ())>, String> {
        let args: Vec<String> = s.split_whitespace().map(String::from).collect();
        Ok(parse_own(&SPEC, &args, no_args)?.map(|(f, o)| (f.mode, f.no_clock, o)))
    }

    fn lingers(s: &str) -> bool {
        let args: Vec<String> = s.split_whitespace().map(String::from).collect();
        parse_own(&SPEC, &args, no_args).unwrap().unwrap().0.linger
    }

    #[test]
    fn own_arguments() {
        assert_eq!(own("").unwrap(), Some((Mode::RealTime, false, ())));
        assert_eq!(
            own("--lock-step").unwrap(),
            Some((Mode::LockStep, false, ()))
        );
        assert_eq!(
            own("--lock-step --no-clock").unwrap(),
            Some((Mode::LockStep, true, ()))
        );
        assert!(!lingers("--lock-step"));
        assert!(lingers("--lock-step --linger"));
        assert!(lingers("--linger"), "in real time too");
        assert_eq!(
            own("--linger --lock-step").unwrap(),
            Some((Mode::LockStep, false, ()))
        );
        let controller = Spec {
            ends_runs: false,
            ..SPEC
        };
        let args = vec!["--linger".to_string()];
        assert!(
            parse_own(&controller, &args, no_args).is_err(),
            "a node that never ends a run by itself has nothing to linger after"
        );
        assert!(own("--no-clock").is_err(), "only with --lock-step");
        assert_eq!(own("--help").unwrap(), None);
        assert_eq!(own("-h").unwrap(), None);
        assert!(own("--fast").is_err());
        let recorder = Spec {
            lock_step: None,
            ..SPEC
        };
        let args = vec!["--lock-step".to_string()];
        assert!(parse_own(&recorder, &args, no_args).is_err());
        let plant = Spec {
            lock_step: Some("--stepped"),
            ..SPEC
        };
        assert!(parse_own(&plant, &args, no_args).is_err());
        let args = vec!["--stepped".to_string()];
        assert_eq!(
            parse_own(&plant, &args, no_args)
                .unwrap()
                .map(|(f, _)| f.mode),
            Some(Mode::LockStep)
        );
        // The plant makes the clock: it has none to give up.
        let plant_args = vec!["--stepped".to_string(), "--no-clock".to_string()];
        let plant = Spec {
            follows_clock: false,
            ..plant
        };
        assert!(parse_own(&plant, &plant_args, no_args).is_err());
    }

    #[test]
    fn the_exit_status_says_what_failed() {
        assert_eq!(Failure::config("x").code, 2);
        assert_eq!(
            Failure::of::<&str>("arm model")("bad").message,
            "arm model: bad"
        );
        assert_eq!(Failure::of::<&str>("arm model")("bad").code, 1);
        let s = Shutdown::manual();
        assert_eq!(outcome(&s, Ok(())), Ok(()));
        s.mark_continued();
        assert_eq!(
            outcome(&s, Ok(())).unwrap_err().code,
            EXIT_DDS_LOST,
            "a continued node exits to be started again"
        );
        s.request();
        s.mark_continued();
        assert_eq!(outcome(&s, Ok(())), Ok(()), "a stop asked for wins");
        assert_eq!(outcome(&s, Err(Failure::run("x"))).unwrap_err().code, 1);
    }

    fn at(t: &mut Ticker, sim: bool, s: f64) -> Tick {
        t.poll_at(sim, time_from_secs(s))
    }

    #[test]
    fn the_ticker_steps_each_period_and_counts_what_it_missed() {
        let mut t = Ticker::new(0.01);
        // Sim time before the first /clock: nothing.
        assert_eq!(at(&mut t, true, 0.0), Tick::Wait);
        assert!(matches!(at(&mut t, true, 5.0), Tick::Due(_)));
        assert_eq!(at(&mut t, true, 5.005), Tick::Wait);
        assert!(matches!(at(&mut t, true, 5.01), Tick::Due(_)));
        assert_eq!(t.missed(), 0);
        // 35 ms late: three periods missed, the next one period from now.
        assert!(matches!(at(&mut t, true, 5.055), Tick::Due(_)));
        assert_eq!(t.missed(), 3);
        assert_eq!(at(&mut t, true, 5.06), Tick::Wait);
        assert!(matches!(at(&mut t, true, 5.065), Tick::Due(_)));
        assert_eq!(t.ticks(), 4);
        // The simulated clock goes back (a restart): followed.
        assert_eq!(at(&mut t, true, 1.0), Tick::ClockWentBack);
        assert!(matches!(at(&mut t, true, 1.0), Tick::Due(_)));
        // A little back is only waiting.
        assert_eq!(at(&mut t, true, 0.995), Tick::Wait);
    }

    #[test]
    fn a_ticker_may_start_at_a_given_time() {
        let mut t = Ticker::starting_at(0.01, 2.0);
        assert_eq!(at(&mut t, false, 1.999), Tick::Wait);
        assert!(matches!(at(&mut t, false, 2.0), Tick::Due(_)));
    }
}
