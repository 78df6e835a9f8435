//! The 192 ms loop (the control cycle of [`crate::controller`]; paper §5, §6.4), generic over the robot link and
//! the controller.
//!
//! Every tick: `plan` → one exchange → (camera follow-up when there is no obstacle) → `step`
//! → the wheel command out at once → telemetry → watchdog. Missed deadlines are counted and
//! logged, never bunched up (tokio `MissedTickBehavior::Skip`/`Delay`, never `Burst`). A
//! link fault makes the loop reconnect with backoff (the link sends a stop first) and carry
//! on with the same controller, the same run and the same counters.

use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

use tokio::sync::mpsc;
use tokio::time::{Instant, MissedTickBehavior};

use super::config::{MissedTick, SystemKind};
use super::io::{LinkFault, Pilot, RobotIo};
use super::notify::Notifier;
use super::runs::{CycleObservation, Outcome, RunLimits, RunSummary, RunTracker, Totals};
use super::state::{self, LearnedState, StateError};
use super::telemetry::Telemetry;
use crate::frame::{SensorRequest, WheelCommand};
use crate::observe::{CycleRecord, ExchangeTimings, Heartbeat, Observer, SessionClock};

/// Requests to the running loop, from signals (or from tests).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// SIGTERM / SIGINT: stop the robot, save, flush, exit.
    Shutdown,
    /// SIGUSR1: start the next run (hardware: the robot has been put back).
    NextRun,
}

/// The simulator side of run bookkeeping: its clock and its supervisor.
pub trait Arena {
    /// Simulated time since the start of the current run.
    fn run_time(&self) -> Duration;
    /// Re-place robot, target and obstacles for the next run (the supervisor, §6.4).
    fn next_run(&mut self);
    /// A run starts now: its clock starts from zero.
    fn begin_run(&mut self) {}
    /// Physical contacts in the current run (ground truth), when the arena knows them.
    fn contacts(&self) -> Option<u32> {
        None
    }
    /// Ground truth now: the robot's and the wanderers' poses (observers, telemetry).
    fn pose(&self) -> Option<crate::observe::ArenaPose> {
        None
    }
    /// The static shapes of the current run (walls, obstacles, target; observers).
    fn statics(&self) -> Option<Vec<epuck_sim::sim::Static>> {
        None
    }
}

/// How the next run starts after one ends.
pub enum RunStarts {
    /// Simulator: the supervisor re-places everything and the next run starts at once.
    Automatic(Box<dyn Arena + Send>),
    /// Hardware: wait for SIGUSR1, or (optionally) for the target to be out of view this
    /// long after a success — the experimenter has picked the robot up.
    Manual {
        /// Out-of-view trigger; `None` = SIGUSR1 only.
        out_of_view: Option<Duration>,
    },
}

impl std::fmt::Debug for RunStarts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunStarts::Automatic(_) => f.write_str("Automatic"),
            RunStarts::Manual { out_of_view } => f
                .debug_struct("Manual")
                .field("out_of_view", out_of_view)
                .finish(),
        }
    }
}

/// The loop's fixed settings.
#[derive(Debug, Clone)]
pub struct LoopSettings {
    /// Real-time tick period (the control period divided by the sim speed factor).
    pub tick: Duration,
    /// Missed-deadline policy.
    pub missed_tick: MissedTick,
    /// Caps and weights of a run.
    pub limits: RunLimits,
    /// Stop after this many runs in this process (`None`: until stopped).
    pub runs: Option<u32>,
    /// First reconnect delay (doubled per failed attempt).
    pub backoff_min: Duration,
    /// Longest reconnect delay.
    pub backoff_max: Duration,
    /// Failed reconnect attempts after which the daemon gives up (exit status 2); 0 =
    /// never give up (a robot that is switched off is waited for).
    pub reconnect_attempts: u32,
    /// The system, recorded in the state file.
    pub system: SystemKind,
    /// Where the learned state is saved after each run and on exit.
    pub state_path: Option<PathBuf>,
    /// Record every cycle's timing in [`Report::timing`] (the loop bench).
    pub record_timing: bool,
    /// The instant the runtime's timer driver started (taken right after building the
    /// runtime), to put the ticks on tokio's 64 ms timer-wheel boundaries; `None`: no
    /// alignment. See [`aligned_start`].
    pub wheel_origin: Option<Instant>,
}

/// Granularity of the second level of tokio's timer wheel (64 slots of 1 ms).
const WHEEL_LEVEL1: Duration = Duration::from_millis(64);
/// How far before a wheel boundary an aligned tick is scheduled.
const ALIGN_MARGIN: Duration = Duration::from_micros(100);

/// The first tick at or after `now` that falls exactly on a 64 ms boundary of tokio's timer
/// wheel (counted from `origin`, the driver's start), when `period` is a multiple of 64 ms
/// (192 ms is 3 × 64).
///
/// A timer more than 64 ms away sits in the wheel's second level; the driver wakes at the
/// start of its 64 ms slot and then again at the deadline. A deadline *on* the slot start
/// fires at the first wake-up: one sleep per cycle instead of two. Deadlines are rounded up
/// to the next millisecond, hence a 100 µs margin (for the time between the driver's start
/// and the caller's reading of `origin`).
pub fn aligned_start(origin: Instant, now: Instant, period: Duration) -> Instant {
    if period.is_zero() || !period.as_micros().is_multiple_of(WHEEL_LEVEL1.as_micros()) {
        return now;
    }
    let since = now.saturating_duration_since(origin);
    let slots = since.as_micros().div_ceil(WHEEL_LEVEL1.as_micros()) as u32;
    let mut start = origin + WHEEL_LEVEL1 * slots - ALIGN_MARGIN;
    if start < now {
        start += WHEEL_LEVEL1;
    }
    start
}

/// When one cycle ran, for the loop bench.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleTiming {
    /// When the loop woke up for the cycle.
    pub woke: Instant,
    /// How late that was against the tick's deadline.
    pub late: Duration,
    /// From the wake-up to the wheel command sent.
    pub busy: Duration,
}

/// What a finished daemon reports.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Report {
    /// Every run of this process, in order (an interrupted last run included).
    pub summaries: Vec<RunSummary>,
    /// Totals including runs from a loaded state file.
    pub totals: Totals,
    /// Link faults in this process.
    pub link_faults: u32,
    /// 192 ms ticks without a completed cycle in this process: late wake-ups, failed
    /// cycles and every tick while the link was being recovered.
    pub missed_ticks: u64,
    /// Time the link was down in this process (failed cycle → link back).
    pub link_down: Duration,
    /// Per-cycle timing, when [`LoopSettings::record_timing`] is set.
    pub timing: Vec<CycleTiming>,
}

/// Errors that end the daemon (after the robot has been stopped).
#[derive(Debug, thiserror::Error)]
pub enum DaemonError {
    /// The state file could not be saved on exit.
    #[error(transparent)]
    State(#[from] StateError),
    /// A link fault no retry can cure (wrong robot for the protocol, ...): exit status 1.
    #[error("{0}")]
    LinkPermanent(String),
    /// The reconnect budget is spent: exit status 2.
    #[error("gave up on the link after {attempts} failed reconnect attempts: {last}")]
    LinkGaveUp {
        /// Failed attempts.
        attempts: u32,
        /// The last failure.
        last: String,
    },
}

impl DaemonError {
    /// The process exit status for this error: 1 for a configuration problem, 2 when the
    /// link gave up.
    pub fn exit_code(&self) -> u8 {
        match self {
            DaemonError::LinkGaveUp { .. } => 2,
            DaemonError::State(_) | DaemonError::LinkPermanent(_) => 1,
        }
    }
}

enum Phase {
    Running,
    /// Between runs on hardware; `out_since` = when the target was first seen missing.
    Waiting {
        out_since: Option<Instant>,
    },
}

/// Why the loop stops before its runs are done.
enum Stop {
    /// SIGTERM / SIGINT (or the control channel closed).
    Shutdown,
    /// The link cannot be had (permanent fault or spent budget).
    Link(DaemonError),
}

/// Run `fut` (an exchange, a reconnect), petting the watchdog, until it completes or a
/// shutdown request arrives: a shutdown cuts it at once (the session's final stop is safe
/// in any state). A next-run request is remembered in `deferred` for after the cycle.
async fn until_shutdown<T>(
    fut: impl std::future::Future<Output = T>,
    control: &mut mpsc::UnboundedReceiver<Control>,
    deferred: &mut bool,
    notifier: &Notifier,
    watchdog: &mut tokio::time::Interval,
) -> Result<T, Stop> {
    tokio::pin!(fut);
    loop {
        tokio::select! {
            biased;
            c = control.recv() => match c {
                Some(Control::NextRun) => *deferred = true,
                Some(Control::Shutdown) | None => return Err(Stop::Shutdown),
            },
            r = &mut fut => return Ok(r),
            _ = watchdog.tick() => notifier.watchdog(),
        }
    }
}

/// Open the link, retrying with exponential backoff (the robot may be switched off, the
/// Bluetooth device not bound yet) until it answers. `Ok(None)` when a shutdown request
/// arrives first (also in the middle of an attempt); `Err` for a permanent fault or when
/// [`LoopSettings::reconnect_attempts`] failed attempts are spent. The watchdog is petted
/// while waiting.
pub async fn connect<R, F, Fut>(
    mut open: F,
    settings: &LoopSettings,
    control: &mut mpsc::UnboundedReceiver<Control>,
    notifier: &Notifier,
) -> Result<Option<R>, DaemonError>
where
    F: FnMut() -> Fut,
    Fut: std::future::Future<Output = Result<R, LinkFault>>,
{
    let mut delay = settings.backoff_min;
    let mut failures = 0u32;
    loop {
        let attempt = {
            let fut = open();
            tokio::pin!(fut);
            loop {
                tokio::select! {
                    biased;
                    c = control.recv() => match c {
                        Some(Control::NextRun) => {}
                        Some(Control::Shutdown) | None => return Ok(None),
                    },
                    r = &mut fut => break r,
                    () = tokio::time::sleep(Duration::from_secs(1)) => notifier.watchdog(),
                }
            }
        };
        match attempt {
            Ok(io) => return Ok(Some(io)),
            Err(e) if e.permanent => return Err(DaemonError::LinkPermanent(e.message)),
            Err(e) => {
                failures += 1;
                if settings.reconnect_attempts != 0 && failures >= settings.reconnect_attempts {
                    return Err(DaemonError::LinkGaveUp {
                        attempts: failures,
                        last: e.message,
                    });
                }
                tracing::warn!("cannot reach the robot: {e}; next try in {delay:?}");
                notifier.status(&format!("cannot reach the robot: {e}"));
            }
        }
        let deadline = Instant::now() + delay;
        while Instant::now() < deadline {
            let nap = (deadline - Instant::now()).min(Duration::from_secs(1));
            tokio::select! {
                biased;
                c = control.recv() => match c {
                    Some(Control::NextRun) => {}
                    Some(Control::Shutdown) | None => return Ok(None),
                },
                () = tokio::time::sleep(nap) => {}
            }
            notifier.watchdog();
        }
        delay = (delay * 2).min(settings.backoff_max);
    }
}

/// Milliseconds.
fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// The daemon: a controller, a robot link and the bookkeeping around them.
pub struct Daemon<P, R> {
    settings: LoopSettings,
    pilot: P,
    io: R,
    starts: RunStarts,
    telemetry: Telemetry,
    notifier: Notifier,
    out: Box<dyn Write + Send>,
    next_run: u32,
    totals: Totals,
    report: Report,
    telemetry_failed: bool,
    observer: Option<Observer>,
    #[cfg(feature = "ros2")]
    ros2: Option<crate::observe::ros2::Ros2Node>,
    heartbeat: Heartbeat,
    clock: SessionClock,
}

impl<P: Pilot, R: RobotIo> Daemon<P, R> {
    /// A daemon over an open link. `out` receives the run summary lines and the total.
    pub fn new(
        settings: LoopSettings,
        pilot: P,
        io: R,
        starts: RunStarts,
        telemetry: Telemetry,
        notifier: Notifier,
        out: Box<dyn Write + Send>,
    ) -> Self {
        Daemon {
            settings,
            pilot,
            io,
            starts,
            telemetry,
            notifier,
            out,
            next_run: 1,
            totals: Totals::default(),
            report: Report::default(),
            telemetry_failed: false,
            observer: None,
            #[cfg(feature = "ros2")]
            ros2: None,
            heartbeat: Heartbeat::new(None),
            clock: SessionClock::start(),
        }
    }

    /// Add the observers: an MCAP recording / Foxglove live view and the heartbeat line.
    pub fn with_observers(mut self, observer: Option<Observer>, heartbeat: Heartbeat) -> Self {
        if let Some(o) = &observer {
            self.clock = *o.clock();
        }
        self.observer = observer;
        self.heartbeat = heartbeat;
        self
    }

    /// Add the ROS 2 node (`--ros2`): one more observer, fed where the others are.
    #[cfg(feature = "ros2")]
    pub fn with_ros2(mut self, node: Option<crate::observe::ros2::Ros2Node>) -> Self {
        self.ros2 = node;
        self
    }

    /// Continue from a loaded state: restore the controller, the run counter and totals.
    pub fn resume(&mut self, state: LearnedState) -> Result<(), String> {
        self.pilot.restore(state.controller)?;
        self.next_run = state.runs_completed + 1;
        self.totals = state.totals;
        Ok(())
    }

    /// Number the next run `n` (run numbers continue from an earlier session's telemetry).
    pub fn set_next_run(&mut self, n: u32) {
        self.next_run = n.max(1);
    }

    /// The controller (tests inspect its state).
    pub fn pilot(&self) -> &P {
        &self.pilot
    }

    /// The controller, once the daemon is done.
    pub fn into_pilot(self) -> P {
        self.pilot
    }

    fn say(&mut self, line: &str) {
        // The summary stream is for people; a closed stdout must not stop the robot.
        let _ = writeln!(self.out, "{line}");
        let _ = self.out.flush();
    }

    fn save_state(&mut self) -> Result<(), StateError> {
        let Some(path) = self.settings.state_path.clone() else {
            return Ok(());
        };
        let snapshot = self
            .pilot
            .snapshot()
            .map_err(|message| StateError::NotFinite {
                path: path.clone(),
                message,
            })?;
        let s = LearnedState::new(
            self.settings.system,
            self.next_run - 1,
            self.totals.clone(),
            snapshot,
        );
        state::save(&path, &s)
    }

    fn run_time(&self, run_start: Instant) -> Duration {
        match &self.starts {
            RunStarts::Automatic(arena) => arena.run_time(),
            RunStarts::Manual { .. } => run_start.elapsed(),
        }
    }

    fn telemetry_error(&mut self, e: std::io::Error) {
        if !self.telemetry_failed {
            self.telemetry_failed = true;
            tracing::error!(
                "telemetry {}: {e} (further telemetry errors are not logged)",
                self.telemetry.path().display()
            );
        }
    }

    /// One control cycle (the control cycle of [`crate::controller`]). `Some(outcome)` when the run ends.
    async fn cycle(
        &mut self,
        tracker: &mut RunTracker,
        tick: Instant,
        run_start: Instant,
    ) -> Result<Option<Outcome>, LinkFault> {
        let woke = Instant::now();
        #[cfg_attr(not(feature = "ros2"), allow(unused_mut))]
        let mut req = self.pilot.plan();
        // The ROS 2 node publishes odometry and ambient light: read them every cycle.
        #[cfg(feature = "ros2")]
        if self.ros2.is_some() {
            req.steps = true;
            req.ambient = true;
        }
        let mut frame = self.io.sense(req).await?;
        let sensed = Instant::now();
        let mut camera_ms = None;
        if frame.image.is_none() && self.pilot.wants_camera(&frame) {
            let t = Instant::now();
            frame.image = self.io.sense(SensorRequest::CAMERA).await?.image;
            camera_ms = Some(ms(t.elapsed()));
        }
        let step = self.pilot.step(&frame);
        let t_act = Instant::now();
        self.io.actuate(step.command).await?;
        let latency = tick.elapsed();
        let timings = ExchangeTimings {
            sense_ms: ms(sensed - woke),
            camera_ms,
            actuate_ms: ms(t_act.elapsed()),
            latency_ms: ms(latency),
            late_ms: ms(woke.saturating_duration_since(tick)),
        };
        let elapsed = self.run_time(run_start);
        let max_proximity = frame.proximity.iter().copied().max().unwrap_or(0);
        let cycle = tracker.cycles();
        let outcome = tracker.observe(CycleObservation {
            elapsed,
            max_proximity,
            found: step.found,
            idiotypic_difference: step.idiotypic_difference(),
        });
        self.publish(tracker, cycle, elapsed, &frame, &step, timings);
        Ok(outcome)
    }

    /// Hand one finished cycle to every observer: telemetry, recording / live view,
    /// heartbeat. The one place the loop feeds them.
    fn publish(
        &mut self,
        tracker: &RunTracker,
        cycle: u64,
        run_time: Duration,
        frame: &crate::frame::SensorFrame,
        step: &super::io::PilotStep,
        timings: ExchangeTimings,
    ) {
        #[cfg(feature = "ros2")]
        let ros2_matrices = self.ros2.as_ref().is_some_and(|r| r.wants_matrices());
        #[cfg(not(feature = "ros2"))]
        let ros2_matrices = false;
        let watching = self.telemetry.is_on() || self.observer.is_some();
        let pose = match &self.starts {
            RunStarts::Automatic(arena) if watching => arena.pose(),
            _ => None,
        };
        let matrices = match &self.observer {
            Some(o) if o.wants_matrices() => self.pilot.matrices(),
            _ if ros2_matrices => self.pilot.matrices(),
            _ => None,
        };
        let rec = CycleRecord {
            run: tracker.run(),
            cycle,
            run_time,
            stamp_ns: self.clock.now_ns(),
            frame,
            step,
            matrices: matrices.as_ref(),
            collisions: tracker.collisions(),
            timings,
            pose: pose.as_ref(),
        };
        if self.telemetry.is_on()
            && let Err(e) = self.telemetry.cycle(&rec)
        {
            self.telemetry_error(e);
        }
        if let Some(o) = self.observer.as_mut() {
            o.cycle(&rec);
        }
        #[cfg(feature = "ros2")]
        if let Some(r) = self.ros2.as_mut() {
            r.link_health(crate::observe::ros2::LinkHealth {
                link_faults: self.report.link_faults,
                missed_ticks: self.report.missed_ticks,
                link_down_s: self.report.link_down.as_secs_f64(),
            });
            r.cycle(&rec);
        }
        if let Some(line) = self.heartbeat.observe(&rec) {
            tracing::info!("{line}");
        }
    }

    /// Reconnect with exponential backoff until the link is back, petting the watchdog and
    /// honouring a shutdown request at once (also in the middle of an attempt). A permanent
    /// fault, or [`LoopSettings::reconnect_attempts`] failed attempts, end the loop.
    /// Returns how long the link was down.
    async fn recover(
        &mut self,
        fault: LinkFault,
        control: &mut mpsc::UnboundedReceiver<Control>,
    ) -> Result<Duration, Stop> {
        let t0 = Instant::now();
        self.report.link_faults += 1;
        if fault.permanent {
            tracing::error!("link fault: {fault}");
            return Err(Stop::Link(DaemonError::LinkPermanent(fault.message)));
        }
        if fault.recovered {
            tracing::warn!(
                "link fault: {fault}; the link recovered, the same network state continues"
            );
            return Ok(Duration::ZERO);
        }
        tracing::warn!("link fault: {fault}; reconnecting");
        self.notifier
            .status(&format!("link fault: {fault}; reconnecting"));
        let mut delay = self.settings.backoff_min;
        let mut failures = 0u32;
        loop {
            let attempt = {
                let reconnect = self.io.reconnect();
                tokio::pin!(reconnect);
                loop {
                    tokio::select! {
                        biased;
                        c = control.recv() => match c {
                            Some(Control::NextRun) => {
                                tracing::info!("next-run request ignored while the link is down");
                            }
                            Some(Control::Shutdown) | None => return Err(Stop::Shutdown),
                        },
                        r = &mut reconnect => break r,
                        () = tokio::time::sleep(Duration::from_secs(1)) => self.notifier.watchdog(),
                    }
                }
            };
            match attempt {
                Ok(()) => {
                    tracing::info!("link re-established; the same network state continues");
                    self.notifier.status("running");
                    return Ok(t0.elapsed());
                }
                Err(e) if e.permanent => {
                    tracing::error!("reconnect failed: {e}");
                    return Err(Stop::Link(DaemonError::LinkPermanent(e.message)));
                }
                Err(e) => {
                    failures += 1;
                    if self.settings.reconnect_attempts != 0
                        && failures >= self.settings.reconnect_attempts
                    {
                        return Err(Stop::Link(DaemonError::LinkGaveUp {
                            attempts: failures,
                            last: e.message,
                        }));
                    }
                    tracing::warn!("reconnect failed: {e}; next try in {delay:?}");
                }
            }
            let deadline = Instant::now() + delay;
            while Instant::now() < deadline {
                let nap = (deadline - Instant::now()).min(Duration::from_secs(1));
                tokio::select! {
                    biased;
                    c = control.recv() => match c {
                        Some(Control::NextRun) => {
                            tracing::info!("next-run request ignored while the link is down");
                        }
                        Some(Control::Shutdown) | None => return Err(Stop::Shutdown),
                    },
                    () = tokio::time::sleep(nap) => {}
                }
                self.notifier.watchdog();
            }
            delay = (delay * 2).min(self.settings.backoff_max);
        }
    }

    /// Send a stop (end of a run); on a fault, recover and send it again.
    async fn stop_robot(
        &mut self,
        control: &mut mpsc::UnboundedReceiver<Control>,
        deferred: &mut bool,
        watchdog: &mut tokio::time::Interval,
    ) -> Result<(), Stop> {
        loop {
            let wd = self.notifier.clone();
            let r = until_shutdown(
                self.io.actuate(WheelCommand::STOP),
                control,
                deferred,
                &wd,
                watchdog,
            )
            .await?;
            match r {
                Ok(()) => return Ok(()),
                Err(fault) => {
                    self.recover(fault, control).await?;
                }
            }
        }
    }

    fn finish_run(&mut self, tracker: &RunTracker, outcome: Outcome) {
        let mut summary = tracker.summary(outcome);
        if let RunStarts::Automatic(arena) = &self.starts {
            summary.contacts = arena.contacts();
        }
        self.say(&summary.to_string());
        let pose = match &self.starts {
            RunStarts::Automatic(arena) if self.telemetry.is_on() => arena.pose(),
            _ => None,
        };
        if let Err(e) = self
            .telemetry
            .run(&summary, self.clock.now_ns(), pose.map(|p| p.robot))
        {
            self.telemetry_error(e);
        }
        if let Some(o) = self.observer.as_mut() {
            o.run_end(&summary);
        }
        #[cfg(feature = "ros2")]
        if let Some(r) = self.ros2.as_mut() {
            r.run_end(&summary);
        }
        self.totals.add(&summary);
        if outcome != Outcome::Interrupted {
            self.next_run = tracker.run() + 1;
            if let Err(e) = self.save_state() {
                tracing::error!("saving the learned state: {e}");
            }
        }
        self.notifier.status(&summary.to_string());
        self.report.summaries.push(summary);
    }

    fn start_run(&mut self) -> (RunTracker, Instant) {
        self.pilot.begin_run();
        if let RunStarts::Automatic(arena) = &mut self.starts {
            arena.begin_run();
        }
        tracing::info!("run {} starts", self.next_run);
        if let Some(o) = self.observer.as_mut() {
            let statics = match &self.starts {
                RunStarts::Automatic(arena) => arena.statics(),
                RunStarts::Manual { .. } => None,
            };
            o.run_start(self.next_run, statics);
        }
        #[cfg(feature = "ros2")]
        if let Some(r) = self.ros2.as_mut() {
            r.run_start(self.next_run, self.clock.now_ns());
        }
        (
            RunTracker::new(self.settings.limits, self.next_run),
            Instant::now(),
        )
    }

    fn runs_done(&self) -> bool {
        self.settings
            .runs
            .is_some_and(|n| self.report.summaries.len() >= n as usize)
    }

    /// Run until the requested number of runs is done or a shutdown request arrives; then
    /// stop the robot (the last command on the wire), save the state, flush telemetry.
    ///
    /// The daemon can be inspected afterwards ([`Daemon::pilot`]).
    pub async fn run(
        &mut self,
        control: &mut mpsc::UnboundedReceiver<Control>,
    ) -> Result<Report, DaemonError> {
        let tick_len = self.settings.tick;
        let origin = self.settings.wheel_origin;
        let next_start = move || match origin {
            Some(o) => aligned_start(o, Instant::now(), tick_len),
            None => Instant::now(),
        };
        let mut interval = tokio::time::interval_at(next_start(), tick_len);
        // Five ticks: on the same wheel boundaries as the loop (wakes up with it).
        let mut watchdog = tokio::time::interval_at(next_start() + tick_len * 5, tick_len * 5);
        watchdog.set_missed_tick_behavior(MissedTickBehavior::Delay);
        interval.set_missed_tick_behavior(match self.settings.missed_tick {
            MissedTick::Skip => MissedTickBehavior::Skip,
            MissedTick::Delay => MissedTickBehavior::Delay,
        });
        let (mut tracker, mut run_start) = self.start_run();
        let mut phase = Phase::Running;
        // A next-run request that arrived during a cycle, handled after it.
        let mut deferred = false;
        let mut ended: Option<DaemonError> = None;
        self.notifier.ready("running");

        'main: loop {
            let event = if std::mem::take(&mut deferred) {
                Err(Control::NextRun)
            } else {
                tokio::select! {
                    biased;
                    c = control.recv() => Err(c.unwrap_or(Control::Shutdown)),
                    t = interval.tick() => Ok(t),
                }
            };
            let tick = match event {
                Err(Control::NextRun) => {
                    if let Phase::Running = phase {
                        tracing::info!("next-run request: run {} interrupted", tracker.run());
                        if let Err(stop) =
                            self.stop_robot(control, &mut deferred, &mut watchdog).await
                        {
                            if let Stop::Link(e) = stop {
                                ended = Some(e);
                            }
                            break 'main;
                        }
                        self.finish_run(&tracker, Outcome::Interrupted);
                        self.next_run = tracker.run() + 1;
                        if let RunStarts::Automatic(arena) = &mut self.starts {
                            arena.next_run();
                        }
                    }
                    (tracker, run_start) = self.start_run();
                    phase = Phase::Running;
                    interval.reset_at(next_start());
                    continue 'main;
                }
                Err(Control::Shutdown) => break 'main,
                Ok(t) => t,
            };
            let woke = Instant::now();
            let late = woke.saturating_duration_since(tick);
            if late >= tick_len {
                let missed = (late.as_nanos() / tick_len.as_nanos()) as u64;
                tracker.add_missed_ticks(missed);
                self.report.missed_ticks += missed;
                tracing::warn!(
                    "missed {missed} deadline(s): the cycle started {:.1} ms late",
                    late.as_secs_f64() * 1e3
                );
            }
            self.notifier.watchdog();

            let fault = match phase {
                Phase::Running => {
                    let wd = self.notifier.clone();
                    let r = until_shutdown(
                        self.cycle(&mut tracker, tick, run_start),
                        control,
                        &mut deferred,
                        &wd,
                        &mut watchdog,
                    )
                    .await;
                    match r {
                        Err(_) => break 'main,
                        Ok(Ok(None)) => {
                            if self.settings.record_timing {
                                self.report.timing.push(CycleTiming {
                                    woke,
                                    late,
                                    busy: woke.elapsed(),
                                });
                            }
                            None
                        }
                        Ok(Ok(Some(outcome))) => {
                            // The stop test fired or a cap was reached: the robot stands still.
                            if let Err(stop) =
                                self.stop_robot(control, &mut deferred, &mut watchdog).await
                            {
                                if let Stop::Link(e) = stop {
                                    ended = Some(e);
                                }
                                break 'main;
                            }
                            self.finish_run(&tracker, outcome);
                            if self.runs_done() {
                                phase = Phase::Waiting { out_since: None };
                                break 'main;
                            }
                            match &mut self.starts {
                                RunStarts::Automatic(arena) => {
                                    arena.next_run();
                                    (tracker, run_start) = self.start_run();
                                }
                                RunStarts::Manual { .. } => {
                                    tracing::info!(
                                        "waiting for the next run: put the robot back and send SIGUSR1"
                                    );
                                    self.notifier.status("waiting for SIGUSR1 (next run)");
                                    phase = Phase::Waiting { out_since: None };
                                }
                            }
                            None
                        }
                        Ok(Err(fault)) => {
                            tracker.add_link_fault();
                            Some(fault)
                        }
                    }
                }
                Phase::Waiting { ref mut out_since } => {
                    let RunStarts::Manual {
                        out_of_view: Some(limit),
                    } = self.starts
                    else {
                        continue;
                    };
                    let wd = self.notifier.clone();
                    let r = until_shutdown(
                        self.io.sense(SensorRequest::PROXIMITY_CAMERA),
                        control,
                        &mut deferred,
                        &wd,
                        &mut watchdog,
                    )
                    .await;
                    match r {
                        Err(_) => break 'main,
                        Ok(Ok(frame)) => {
                            if frame.image.is_some() && self.pilot.target_in_view(&frame) {
                                *out_since = None;
                            } else {
                                let since = *out_since.get_or_insert(tick);
                                if tick.duration_since(since) >= limit {
                                    tracing::info!("target out of view for {limit:?}: next run");
                                    self.next_run = tracker.run() + 1;
                                    (tracker, run_start) = self.start_run();
                                    phase = Phase::Running;
                                }
                            }
                            None
                        }
                        Ok(Err(fault)) => Some(fault),
                    }
                }
            };
            if let Some(fault) = fault {
                // This tick had no completed cycle; neither has any tick until the link is
                // back (the grid restarts then).
                let down_from = tick.min(woke);
                let r = self.recover(fault, control).await;
                let down = down_from.elapsed();
                let missed = 1 + (down.as_nanos() / tick_len.as_nanos()) as u64;
                tracker.add_missed_ticks(missed);
                self.report.missed_ticks += missed;
                tracker.add_link_down(down);
                self.report.link_down += down;
                match r {
                    Ok(_) => interval.reset_at(next_start()),
                    Err(Stop::Shutdown) => break 'main,
                    Err(Stop::Link(e)) => {
                        ended = Some(e);
                        break 'main;
                    }
                }
            }
        }

        // Shutdown: the last thing we intend the robot to do is stand still.
        self.notifier.stopping();
        if let Phase::Running = phase
            && tracker.cycles() > 0
        {
            self.finish_run(&tracker, Outcome::Interrupted);
        }
        if let Err(e) = self.io.close().await {
            tracing::warn!("final stop: {e}");
        }
        let saved = self.save_state();
        if let Err(e) = self.telemetry.flush() {
            self.telemetry_error(e);
        }
        if let Some(o) = self.observer.take()
            && let Err(e) = o.close().await
        {
            tracing::error!("{e}");
        }
        #[cfg(feature = "ros2")]
        if let Some(r) = self.ros2.take()
            && let Err(e) = r.close().await
        {
            tracing::error!("{e}");
        }
        let total = self.totals.to_string();
        self.say(&total);
        if let Some(e) = ended {
            if let Err(s) = saved {
                tracing::error!("saving the learned state: {s}");
            }
            return Err(e);
        }
        saved?;
        self.report.totals = self.totals.clone();
        Ok(std::mem::take(&mut self.report))
    }
}

#[cfg(test)]
mod tests {
    use std::sync::{Arc, Mutex};

    use super::*;
    use crate::daemon::io::PilotStep;
    use crate::frame::SensorFrame;

    #[derive(Debug, Clone, PartialEq)]
    enum Wire {
        Sense(SensorRequest),
        Actuate(WheelCommand),
        Reconnect(bool),
        Close,
    }

    #[derive(Clone, Default)]
    struct FakeRobot {
        log: Arc<Mutex<Vec<Wire>>>,
        /// Fail the n-th sense (0-based) and the next `reconnect_failures` reconnects.
        fail_sense_at: Option<usize>,
        reconnect_failures: usize,
        senses: usize,
        prox_senses: usize,
    }

    impl RobotIo for FakeRobot {
        async fn sense(&mut self, req: SensorRequest) -> Result<SensorFrame, LinkFault> {
            let n = self.senses;
            self.senses += 1;
            tokio::time::sleep(Duration::from_millis(10)).await;
            if self.fail_sense_at == Some(n) {
                return Err(LinkFault::new("robot went away"));
            }
            self.log.lock().unwrap().push(Wire::Sense(req));
            let k = self.prox_senses;
            if req.proximity {
                self.prox_senses += 1;
            }
            Ok(SensorFrame {
                proximity: [if k % 10 == 5 { 3000 } else { 10 }; 8],
                image: req.camera.then(Default::default),
                ..SensorFrame::default()
            })
        }
        async fn actuate(&mut self, cmd: WheelCommand) -> Result<(), LinkFault> {
            self.log.lock().unwrap().push(Wire::Actuate(cmd));
            Ok(())
        }
        async fn reconnect(&mut self) -> Result<(), LinkFault> {
            let ok = self.reconnect_failures == 0;
            self.log.lock().unwrap().push(Wire::Reconnect(ok));
            if ok {
                // A real session sends a stop first.
                self.log
                    .lock()
                    .unwrap()
                    .push(Wire::Actuate(WheelCommand::STOP));
                Ok(())
            } else {
                self.reconnect_failures -= 1;
                Err(LinkFault::new("no robot"))
            }
        }
        async fn close(&mut self) -> Result<(), LinkFault> {
            self.log.lock().unwrap().push(Wire::Close);
            Ok(())
        }
    }

    /// Finds the target after `find_after` steps in each run; "learns" a counter.
    struct FakePilot {
        find_after: Option<u64>,
        poisoned: bool,
        steps_in_run: u64,
        learned: u64,
        runs_begun: u32,
    }

    impl Pilot for FakePilot {
        fn plan(&mut self) -> SensorRequest {
            SensorRequest::PROXIMITY
        }
        fn wants_camera(&mut self, frame: &SensorFrame) -> bool {
            frame.proximity[0] < 250
        }
        fn step(&mut self, _frame: &SensorFrame) -> PilotStep {
            self.steps_in_run += 1;
            self.learned += 1;
            PilotStep {
                command: WheelCommand::speeds(300, 300),
                found: self.find_after.is_some_and(|n| self.steps_in_run >= n),
                alpha: Some(0),
                beta: Some(u8::from(self.learned.is_multiple_of(5))),
                ..PilotStep::default()
            }
        }
        fn target_in_view(&self, _frame: &SensorFrame) -> bool {
            false
        }
        fn begin_run(&mut self) {
            self.steps_in_run = 0;
            self.runs_begun += 1;
        }
        fn snapshot(&self) -> Result<serde_json::Value, String> {
            if self.poisoned {
                return Err("learned = NaN".into());
            }
            Ok(serde_json::json!({ "learned": self.learned }))
        }
        fn restore(&mut self, state: serde_json::Value) -> Result<(), String> {
            self.learned = state["learned"].as_u64().ok_or("no learned")?;
            Ok(())
        }
    }

    struct FakeArena {
        start: Instant,
        nexts: Arc<Mutex<u32>>,
    }

    impl Arena for FakeArena {
        fn run_time(&self) -> Duration {
            self.start.elapsed()
        }
        fn next_run(&mut self) {
            self.start = Instant::now();
            *self.nexts.lock().unwrap() += 1;
        }
    }

    fn settings(runs: Option<u32>, state_path: Option<PathBuf>) -> LoopSettings {
        LoopSettings {
            tick: Duration::from_millis(192),
            missed_tick: MissedTick::Skip,
            limits: RunLimits::default(),
            runs,
            backoff_min: Duration::from_millis(250),
            backoff_max: Duration::from_secs(8),
            reconnect_attempts: 0,
            system: SystemKind::Sie,
            state_path,
            record_timing: false,
            wheel_origin: None,
        }
    }

    fn pilot(find_after: Option<u64>) -> FakePilot {
        FakePilot {
            find_after,
            poisoned: false,
            steps_in_run: 0,
            learned: 0,
            runs_begun: 0,
        }
    }

    fn daemon(
        s: LoopSettings,
        p: FakePilot,
        r: FakeRobot,
        starts: RunStarts,
    ) -> Daemon<FakePilot, FakeRobot> {
        Daemon::new(
            s,
            p,
            r,
            starts,
            Telemetry::off(),
            Notifier::disabled(),
            Box::new(std::io::sink()),
        )
    }

    #[tokio::test(start_paused = true)]
    async fn automatic_runs_end_with_stop_and_close() {
        let robot = FakeRobot::default();
        let log = robot.log.clone();
        let nexts = Arc::new(Mutex::new(0));
        let arena = FakeArena {
            start: Instant::now(),
            nexts: nexts.clone(),
        };
        let (_tx, mut rx) = mpsc::unbounded_channel();
        let mut d = daemon(
            settings(Some(3), None),
            pilot(Some(20)),
            robot,
            RunStarts::Automatic(Box::new(arena)),
        );
        let report = d.run(&mut rx).await.unwrap();
        assert_eq!(report.summaries.len(), 3);
        for (i, s) in report.summaries.iter().enumerate() {
            assert_eq!(s.run, i as u32 + 1);
            assert_eq!(s.outcome, Outcome::Found);
            assert_eq!(s.cycles, 20);
            assert_eq!(
                s.collisions, 2,
                "prox spikes at senses 5 and 15 of each run"
            );
        }
        assert_eq!(report.totals.found, 3);
        assert_eq!(*nexts.lock().unwrap(), 2);
        let log = log.lock().unwrap();
        assert_eq!(log.last(), Some(&Wire::Close));
        assert_eq!(log[log.len() - 2], Wire::Actuate(WheelCommand::STOP));
        // The camera follow-up only when the IR showed no obstacle.
        assert!(log.contains(&Wire::Sense(SensorRequest::CAMERA)));
        let spikes = log
            .windows(2)
            .filter(|w| {
                w[0] == Wire::Sense(SensorRequest::PROXIMITY)
                    && w[1] != Wire::Sense(SensorRequest::CAMERA)
            })
            .count();
        assert_eq!(spikes, 6);
    }

    #[tokio::test(start_paused = true)]
    async fn shutdown_mid_run_stops_the_robot_last() {
        let robot = FakeRobot::default();
        let log = robot.log.clone();
        let (tx, mut rx) = mpsc::unbounded_channel();
        let mut d = daemon(
            settings(None, None),
            pilot(None),
            robot,
            RunStarts::Manual { out_of_view: None },
        );
        let h = tokio::spawn(async move { d.run(&mut rx).await });
        tokio::time::sleep(Duration::from_secs(10)).await;
        tx.send(Control::Shutdown).unwrap();
        let report = h.await.unwrap().unwrap();
        assert_eq!(report.summaries.len(), 1);
        assert_eq!(report.summaries[0].outcome, Outcome::Interrupted);
        assert_eq!(report.totals.runs, 0);
        let log = log.lock().unwrap();
        assert_eq!(log.last(), Some(&Wire::Close));
        // Cycles at 0, 192, ... 9792 ms complete: 52 of them; the one started at 9984 ms
        // is still in its camera exchange at 10 s and is cut by the shutdown (the final
        // stop is safe in any state of the link).
        assert_eq!(report.summaries[0].cycles, 52);
        assert_eq!(report.missed_ticks, 0);
    }

    #[tokio::test(start_paused = true)]
    async fn link_fault_reconnects_with_backoff_and_carries_on() {
        let robot = FakeRobot {
            fail_sense_at: Some(30),
            reconnect_failures: 2,
            ..FakeRobot::default()
        };
        let log = robot.log.clone();
        let (_tx, mut rx) = mpsc::unbounded_channel();
        let mut d = daemon(
            settings(Some(1), None),
            pilot(Some(50)),
            robot,
            RunStarts::Manual { out_of_view: None },
        );
        let report = d.run(&mut rx).await.unwrap();
        let s = &report.summaries[0];
        assert_eq!(s.outcome, Outcome::Found);
        assert_eq!(s.cycles, 50, "the same run continues after the reconnect");
        assert_eq!(s.link_faults, 1);
        assert_eq!(report.link_faults, 1);
        let log = log.lock().unwrap();
        let reconnects: Vec<_> = log
            .iter()
            .enumerate()
            .filter(|(_, w)| matches!(w, Wire::Reconnect(_)))
            .collect();
        assert_eq!(reconnects.len(), 3);
        let (i_ok, _) = reconnects[2];
        assert_eq!(log[i_ok], Wire::Reconnect(true));
        assert_eq!(log[i_ok + 1], Wire::Actuate(WheelCommand::STOP));
        assert_eq!(log.last(), Some(&Wire::Close));
    }

    #[tokio::test(start_paused = true)]
    async fn manual_next_run_on_sigusr1_and_state_saved() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("state.json");
        let robot = FakeRobot::default();
        let (tx, mut rx) = mpsc::unbounded_channel();
        let mut d = daemon(
            settings(Some(2), Some(path.clone())),
            pilot(Some(10)),
            robot.clone(),
            RunStarts::Manual { out_of_view: None },
        );
        let h = tokio::spawn(async move { d.run(&mut rx).await });
        tokio::time::sleep(Duration::from_secs(5)).await;
        // Run 1 has ended; the daemon waits, the robot stopped.
        let st = state::load(&path, SystemKind::Sie).unwrap().unwrap();
        assert_eq!(st.runs_completed, 1);
        assert_eq!(st.controller["learned"], 10);
        assert_eq!(
            robot.log.lock().unwrap().last(),
            Some(&Wire::Actuate(WheelCommand::STOP))
        );
        tx.send(Control::NextRun).unwrap();
        let report = h.await.unwrap().unwrap();
        assert_eq!(report.summaries.len(), 2);
        assert_eq!(report.summaries[1].run, 2);
        let st = state::load(&path, SystemKind::Sie).unwrap().unwrap();
        assert_eq!(st.runs_completed, 2);
        assert_eq!(st.controller["learned"], 20);
        assert_eq!(st.totals.found, 2);

        // A restart resumes: run 3, the learned counter carries on.
        let (_tx, mut rx) = mpsc::unbounded_channel();
        let mut d = daemon(
            settings(Some(1), Some(path.clone())),
            pilot(Some(10)),
            FakeRobot::default(),
            RunStarts::Manual { out_of_view: None },
        );
        d.resume(st).unwrap();
        let report = d.run(&mut rx).await.unwrap();
        assert_eq!(report.summaries[0].run, 3);
        assert_eq!(report.totals.runs, 3);
        let st = state::load(&path, SystemKind::Sie).unwrap().unwrap();
        assert_eq!(st.controller["learned"], 30);
    }

    #[tokio::test(start_paused = true)]
    async fn out_of_view_starts_the_next_run() {
        let (_tx, mut rx) = mpsc::unbounded_channel();
        let mut d = daemon(
            settings(Some(2), None),
            pilot(Some(10)),
            FakeRobot::default(),
            RunStarts::Manual {
                out_of_view: Some(Duration::from_secs(3)),
            },
        );
        let report = d.run(&mut rx).await.unwrap();
        assert_eq!(report.summaries.len(), 2);
        assert!(report.summaries.iter().all(|s| s.outcome == Outcome::Found));
    }

    #[tokio::test(start_paused = true)]
    async fn connect_retries_with_backoff_and_yields_to_shutdown() {
        let s = settings(None, None);
        let (tx, mut rx) = mpsc::unbounded_channel();
        let mut tries = 0;
        let t0 = Instant::now();
        let io = connect(
            || {
                tries += 1;
                let ok = tries > 3;
                async move {
                    if ok {
                        Ok(FakeRobot::default())
                    } else {
                        Err(LinkFault::new("no such device"))
                    }
                }
            },
            &s,
            &mut rx,
            &Notifier::disabled(),
        )
        .await;
        assert!(io.unwrap().is_some());
        assert_eq!(tries, 4);
        // 250 + 500 + 1000 ms of backoff.
        assert_eq!(t0.elapsed(), Duration::from_millis(1750));

        tx.send(Control::Shutdown).unwrap();
        let none = connect(
            || async { Err::<FakeRobot, _>(LinkFault::new("no such device")) },
            &s,
            &mut rx,
            &Notifier::disabled(),
        )
        .await;
        assert!(none.unwrap().is_none());
    }

    #[tokio::test(start_paused = true)]
    async fn ticks_are_put_on_the_timer_wheel_boundaries() {
        let o = Instant::now();
        let ms = Duration::from_millis;
        let us = Duration::from_micros;
        let p = ms(192);
        assert_eq!(aligned_start(o, o + ms(100), p), o + ms(128) - us(100));
        assert_eq!(aligned_start(o, o + us(127_950), p), o + ms(192) - us(100));
        assert_eq!(aligned_start(o, o, p), o + ms(64) - us(100));
        // Not a multiple of 64 ms (e.g. --speed 10): no alignment.
        assert_eq!(aligned_start(o, o + ms(100), ms(100)), o + ms(100));
    }

    #[tokio::test(start_paused = true)]
    async fn a_spent_reconnect_budget_ends_the_daemon_with_exit_status_2() {
        let robot = FakeRobot {
            fail_sense_at: Some(3),
            reconnect_failures: 100,
            ..FakeRobot::default()
        };
        let log = robot.log.clone();
        let (_tx, mut rx) = mpsc::unbounded_channel();
        let mut s = settings(None, None);
        s.reconnect_attempts = 4;
        let mut d = daemon(
            s,
            pilot(None),
            robot,
            RunStarts::Manual { out_of_view: None },
        );
        let e = d.run(&mut rx).await.unwrap_err();
        assert!(
            matches!(e, DaemonError::LinkGaveUp { attempts: 4, .. }),
            "{e}"
        );
        assert_eq!(e.exit_code(), 2);
        let log = log.lock().unwrap();
        assert_eq!(
            log.iter().filter(|w| **w == Wire::Reconnect(false)).count(),
            4
        );
        // Even so, the final stop is attempted.
        assert_eq!(log.last(), Some(&Wire::Close));
    }

    #[tokio::test(start_paused = true)]
    async fn a_permanent_fault_is_not_retried() {
        let (_tx, mut rx) = mpsc::unbounded_channel();
        let s = settings(None, None);
        let r: Result<Option<FakeRobot>, _> = connect(
            || async { Err(LinkFault::permanent("wrong robot")) },
            &s,
            &mut rx,
            &Notifier::disabled(),
        )
        .await;
        let Err(e) = r else { panic!("connected") };
        assert_eq!(e.exit_code(), 1);
        let mut tries = 0;
        let mut s = settings(None, None);
        s.reconnect_attempts = 3;
        let r: Result<Option<FakeRobot>, _> = connect(
            || {
                tries += 1;
                async { Err(LinkFault::new("robot off")) }
            },
            &s,
            &mut rx,
            &Notifier::disabled(),
        )
        .await;
        let Err(e) = r else { panic!("connected") };
        assert_eq!(e.exit_code(), 2);
        assert_eq!(tries, 3);
    }

    #[tokio::test(start_paused = true)]
    async fn missed_ticks_count_every_tick_spent_recovering() {
        // Sense 30 fails; two reconnects fail (backoff 250 + 500 ms), the third works.
        let robot = FakeRobot {
            fail_sense_at: Some(30),
            reconnect_failures: 2,
            ..FakeRobot::default()
        };
        let (tx, mut rx) = mpsc::unbounded_channel();
        let mut d = daemon(
            settings(None, None),
            pilot(None),
            robot,
            RunStarts::Manual { out_of_view: None },
        );
        let h = tokio::spawn(async move { d.run(&mut rx).await });
        tokio::time::sleep(Duration::from_secs(20)).await;
        tx.send(Control::Shutdown).unwrap();
        let report = h.await.unwrap().unwrap();
        let down = report.link_down;
        assert!(down >= Duration::from_millis(750), "{down:?}");
        let expected = 1 + (down.as_nanos() / Duration::from_millis(192).as_nanos()) as u64;
        assert_eq!(report.missed_ticks, expected, "link down {down:?}");
        assert!(report.missed_ticks >= 4);
        let s = &report.summaries[0];
        assert_eq!(s.missed_ticks, report.missed_ticks);
        assert!((s.link_down_s - down.as_secs_f64()).abs() < 1e-9);
    }

    #[tokio::test(start_paused = true)]
    async fn a_non_finite_state_is_never_saved_and_the_old_file_is_kept() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("state.json");
        std::fs::write(&path, "previous").unwrap();
        let (_tx, mut rx) = mpsc::unbounded_channel();
        let mut p = pilot(Some(5));
        p.poisoned = true;
        let mut d = daemon(
            settings(Some(2), Some(path.clone())),
            p,
            FakeRobot::default(),
            RunStarts::Automatic(Box::new(FakeArena {
                start: Instant::now(),
                nexts: Arc::default(),
            })),
        );
        // Both runs still happen (saving after run 1 fails and is logged), and the exit
        // reports the refused save.
        let e = d.run(&mut rx).await.unwrap_err();
        assert!(e.to_string().contains("not a finite number"), "{e}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "previous");
    }
}
