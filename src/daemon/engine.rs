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

use super::io::{LinkFault, Pilot, RobotIo};
use super::notify::Notifier;
use super::state::{self, LearnedState, StateError};
use crate::config::daemon::{MissedTick, SystemKind};
use crate::frame::{SensorRequest, WheelCommand};
use crate::observe::SessionClock;
use crate::record::{CycleRecord, ExchangeTimings, LinkCounters, RunEnd, RunStart, Sinks};
use crate::runs::{CycleObservation, Outcome, RunLimits, RunSummary, RunTracker, Totals};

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
    /// Real time only (never under a paused clock): start each cycle this long after its
    /// timer's deadline, spinning for what is left after the wake-up. tokio wakes up to 1 ms
    /// after a deadline (its timer counts whole milliseconds from the moment it parks), so
    /// a fixed lead a little over 1 ms turns that lateness into a constant phase and the
    /// cycles start on an exact 192 ms grid. `None`: a cycle starts when the timer fires.
    pub wake_lead: Option<Duration>,
}

/// The [`LoopSettings::wake_lead`] the daemon uses: tokio's 1 ms resolution, its 100 µs
/// rounding margin of [`aligned_start`], and 150 µs for the scheduler.
pub const WAKE_LEAD: Duration = Duration::from_micros(1250);

/// Busy-waits (yielding the CPU to other threads) until `target`; returns the instant the
/// wait ended. Only for short waits on a running clock: under a paused tokio clock time
/// does not move while a task spins.
fn spin_until(target: Instant) -> Instant {
    loop {
        let now = Instant::now();
        if now >= target {
            return now;
        }
        std::thread::yield_now();
    }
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
    sinks: Sinks,
    notifier: Notifier,
    out: Box<dyn Write + Send>,
    next_run: u32,
    totals: Totals,
    report: Report,
    clock: SessionClock,
}

impl<P: Pilot, R: RobotIo> Daemon<P, R> {
    /// A daemon over an open link, feeding its records to `sinks` (telemetry, recording,
    /// live view, heartbeat, ROS 2: whatever the composition root built). `out` receives the
    /// run summary lines and the total.
    pub fn new(
        settings: LoopSettings,
        pilot: P,
        io: R,
        starts: RunStarts,
        sinks: Sinks,
        notifier: Notifier,
        out: Box<dyn Write + Send>,
    ) -> Self {
        Daemon {
            settings,
            pilot,
            io,
            starts,
            sinks,
            notifier,
            out,
            next_run: 1,
            totals: Totals::default(),
            report: Report::default(),
            clock: SessionClock::start(),
        }
    }

    /// Stamp the records with `clock` (the one the sinks were started with).
    pub fn with_clock(mut self, clock: SessionClock) -> Self {
        self.clock = clock;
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

    /// One control cycle (the control cycle of [`crate::controller`]). `Some(outcome)` when the run ends.
    async fn cycle(
        &mut self,
        tracker: &mut RunTracker,
        tick: Instant,
        run_start: Instant,
    ) -> Result<Option<Outcome>, LinkFault> {
        let woke = Instant::now();
        let mut req = self.pilot.plan();
        // A sink that publishes odometry and ambient light (ROS 2) needs them every cycle.
        if self.sinks.wants_full_frame() {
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

    /// Hand one finished cycle to every sink: the one place the loop makes the record.
    fn publish(
        &mut self,
        tracker: &RunTracker,
        cycle: u64,
        run_time: Duration,
        frame: &crate::frame::SensorFrame,
        step: &super::io::PilotStep,
        timings: ExchangeTimings,
    ) {
        if self.sinks.is_empty() {
            return;
        }
        let pose = match &self.starts {
            RunStarts::Automatic(arena) if self.sinks.wants_pose() => arena.pose(),
            _ => None,
        };
        let matrices = if self.sinks.wants_matrices() {
            self.pilot.matrices()
        } else {
            None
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
            link: LinkCounters {
                link_faults: self.report.link_faults,
                missed_ticks: self.report.missed_ticks,
                link_down_s: self.report.link_down.as_secs_f64(),
            },
        };
        self.sinks.cycle(&rec);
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
            match self.reconnect_once(control).await? {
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
            self.back_off(delay, control).await?;
            delay = (delay * 2).min(self.settings.backoff_max);
        }
    }

    /// One reconnect attempt, petting the watchdog every second; a shutdown request cuts it
    /// at once, a next-run request is ignored while the link is down.
    async fn reconnect_once(
        &mut self,
        control: &mut mpsc::UnboundedReceiver<Control>,
    ) -> Result<Result<(), LinkFault>, Stop> {
        let reconnect = self.io.reconnect();
        tokio::pin!(reconnect);
        loop {
            tokio::select! {
                biased;
                c = control.recv() => while_link_down(c)?,
                r = &mut reconnect => return Ok(r),
                () = tokio::time::sleep(Duration::from_secs(1)) => self.notifier.watchdog(),
            }
        }
    }

    /// Wait `delay` before the next attempt, in naps of at most a second (the watchdog is
    /// petted after each); a shutdown request ends the wait at once.
    async fn back_off(
        &mut self,
        delay: Duration,
        control: &mut mpsc::UnboundedReceiver<Control>,
    ) -> Result<(), Stop> {
        let deadline = Instant::now() + delay;
        while Instant::now() < deadline {
            let nap = (deadline - Instant::now()).min(Duration::from_secs(1));
            tokio::select! {
                biased;
                c = control.recv() => while_link_down(c)?,
                () = tokio::time::sleep(nap) => {}
            }
            self.notifier.watchdog();
        }
        Ok(())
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
            RunStarts::Automatic(arena) if self.sinks.wants_pose() => arena.pose(),
            _ => None,
        };
        self.sinks.run_end(&RunEnd {
            summary: &summary,
            stamp_ns: self.clock.now_ns(),
            robot: pose.map(|p| p.robot),
        });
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
        if !self.sinks.is_empty() {
            let statics = match &self.starts {
                RunStarts::Automatic(arena) => arena.statics(),
                RunStarts::Manual { .. } => None,
            };
            self.sinks.run_start(&RunStart {
                run: self.next_run,
                stamp_ns: self.clock.now_ns(),
                statics: statics.as_deref(),
            });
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
    /// stop the robot (the last command on the wire), save the state, flush the sinks.
    ///
    /// The daemon can be inspected afterwards ([`Daemon::pilot`]).
    pub async fn run(
        &mut self,
        control: &mut mpsc::UnboundedReceiver<Control>,
    ) -> Result<Report, DaemonError> {
        let mut lp = self.begin_loop();
        let ended = loop {
            let event = if std::mem::take(&mut lp.deferred) {
                Err(Control::NextRun)
            } else {
                tokio::select! {
                    biased;
                    c = control.recv() => Err(c.unwrap_or(Control::Shutdown)),
                    t = lp.interval.tick() => Ok(t),
                }
            };
            let step = match event {
                Err(Control::NextRun) => self.on_next_run(&mut lp, control).await,
                Err(Control::Shutdown) => Err(None),
                Ok(tick) => self.on_tick(&mut lp, control, tick).await,
            };
            if let Err(ended) = step {
                break ended;
            }
        };
        self.end_loop(lp, ended).await
    }

    /// The loop's timers (on the timer wheel's boundaries when known) and the first run.
    fn begin_loop(&mut self) -> LoopState {
        let tick = self.settings.tick;
        let origin = self.settings.wheel_origin;
        let start = next_start(origin, tick);
        let mut interval = tokio::time::interval_at(start, tick);
        // Five ticks: on the same wheel boundaries as the loop (wakes up with it).
        let mut watchdog = tokio::time::interval_at(start + tick * 5, tick * 5);
        watchdog.set_missed_tick_behavior(MissedTickBehavior::Delay);
        interval.set_missed_tick_behavior(match self.settings.missed_tick {
            MissedTick::Skip => MissedTickBehavior::Skip,
            MissedTick::Delay => MissedTickBehavior::Delay,
        });
        let (tracker, run_start) = self.start_run();
        self.notifier.ready("running");
        LoopState {
            tracker,
            run_start,
            phase: Phase::Running,
            deferred: false,
            interval,
            watchdog,
        }
    }

    /// SIGUSR1: during a run, stop the robot and end the run as interrupted; then start the
    /// next run on a fresh tick grid.
    async fn on_next_run(
        &mut self,
        lp: &mut LoopState,
        control: &mut mpsc::UnboundedReceiver<Control>,
    ) -> Result<(), Option<DaemonError>> {
        if let Phase::Running = lp.phase {
            tracing::info!("next-run request: run {} interrupted", lp.tracker.run());
            self.stop_robot(control, &mut lp.deferred, &mut lp.watchdog)
                .await
                .map_err(Stop::into_ended)?;
            self.finish_run(&lp.tracker, Outcome::Interrupted);
            self.next_run = lp.tracker.run() + 1;
            if let RunStarts::Automatic(arena) = &mut self.starts {
                arena.next_run();
            }
        }
        (lp.tracker, lp.run_start) = self.start_run();
        lp.phase = Phase::Running;
        lp.interval
            .reset_at(next_start(self.settings.wheel_origin, self.settings.tick));
        Ok(())
    }

    /// One tick of the grid: count a late wake-up, pet the watchdog, then a control cycle
    /// (or, between runs on hardware, a look for the target), and recover from a fault.
    async fn on_tick(
        &mut self,
        lp: &mut LoopState,
        control: &mut mpsc::UnboundedReceiver<Control>,
        tick: Instant,
    ) -> Result<(), Option<DaemonError>> {
        let tick_len = self.settings.tick;
        let (tick, woke) = match self.settings.wake_lead {
            Some(lead) => (tick + lead, spin_until(tick + lead)),
            None => (tick, Instant::now()),
        };
        let late = woke.saturating_duration_since(tick);
        if late >= tick_len {
            let missed = (late.as_nanos() / tick_len.as_nanos()) as u64;
            lp.tracker.add_missed_ticks(missed);
            self.report.missed_ticks += missed;
            tracing::warn!(
                "missed {missed} deadline(s): the cycle started {:.1} ms late",
                late.as_secs_f64() * 1e3
            );
        }
        self.notifier.watchdog();
        let fault = match lp.phase {
            Phase::Running => self.running_tick(lp, control, tick, woke, late).await?,
            Phase::Waiting { .. } => self.waiting_tick(lp, control, tick).await?,
        };
        match fault {
            Some(fault) => self.after_fault(lp, control, fault, tick.min(woke)).await,
            None => Ok(()),
        }
    }

    /// A control cycle; at the end of a run, the robot is stopped and the next run starts
    /// (simulator) or the loop waits for SIGUSR1 (hardware). `Ok(Some(fault))`: the link
    /// failed during the cycle.
    async fn running_tick(
        &mut self,
        lp: &mut LoopState,
        control: &mut mpsc::UnboundedReceiver<Control>,
        tick: Instant,
        woke: Instant,
        late: Duration,
    ) -> Result<Option<LinkFault>, Option<DaemonError>> {
        let wd = self.notifier.clone();
        let r = until_shutdown(
            self.cycle(&mut lp.tracker, tick, lp.run_start),
            control,
            &mut lp.deferred,
            &wd,
            &mut lp.watchdog,
        )
        .await
        .map_err(Stop::into_ended)?;
        match r {
            Ok(None) => {
                if self.settings.record_timing {
                    self.report.timing.push(CycleTiming {
                        woke,
                        late,
                        busy: woke.elapsed(),
                    });
                }
                Ok(None)
            }
            Ok(Some(outcome)) => {
                self.run_ended(lp, control, outcome).await?;
                Ok(None)
            }
            Err(fault) => {
                lp.tracker.add_link_fault();
                Ok(Some(fault))
            }
        }
    }

    /// The stop test fired or a cap was reached: the robot stands still, the run is
    /// summarised, and the next one starts (simulator) or is waited for (hardware).
    /// `Err(None)` once the requested runs are done.
    async fn run_ended(
        &mut self,
        lp: &mut LoopState,
        control: &mut mpsc::UnboundedReceiver<Control>,
        outcome: Outcome,
    ) -> Result<(), Option<DaemonError>> {
        self.stop_robot(control, &mut lp.deferred, &mut lp.watchdog)
            .await
            .map_err(Stop::into_ended)?;
        self.finish_run(&lp.tracker, outcome);
        if self.runs_done() {
            lp.phase = Phase::Waiting { out_since: None };
            return Err(None);
        }
        match &mut self.starts {
            RunStarts::Automatic(arena) => {
                arena.next_run();
                (lp.tracker, lp.run_start) = self.start_run();
            }
            RunStarts::Manual { .. } => {
                tracing::info!("waiting for the next run: put the robot back and send SIGUSR1");
                self.notifier.status("waiting for SIGUSR1 (next run)");
                lp.phase = Phase::Waiting { out_since: None };
            }
        }
        Ok(())
    }

    /// Between runs on hardware with `out_of_view_next_run_s`: look for the target; once it
    /// has been out of view that long (the experimenter moved the robot), the next run starts.
    async fn waiting_tick(
        &mut self,
        lp: &mut LoopState,
        control: &mut mpsc::UnboundedReceiver<Control>,
        tick: Instant,
    ) -> Result<Option<LinkFault>, Option<DaemonError>> {
        let RunStarts::Manual {
            out_of_view: Some(limit),
        } = self.starts
        else {
            return Ok(None);
        };
        let wd = self.notifier.clone();
        let r = until_shutdown(
            self.io.sense(SensorRequest::PROXIMITY_CAMERA),
            control,
            &mut lp.deferred,
            &wd,
            &mut lp.watchdog,
        )
        .await
        .map_err(Stop::into_ended)?;
        let frame = match r {
            Ok(frame) => frame,
            Err(fault) => return Ok(Some(fault)),
        };
        let Phase::Waiting { out_since } = &mut lp.phase else {
            return Ok(None);
        };
        if frame.image.is_some() && self.pilot.target_in_view(&frame) {
            *out_since = None;
        } else {
            let since = *out_since.get_or_insert(tick);
            if tick.duration_since(since) >= limit {
                tracing::info!("target out of view for {limit:?}: next run");
                self.next_run = lp.tracker.run() + 1;
                (lp.tracker, lp.run_start) = self.start_run();
                lp.phase = Phase::Running;
            }
        }
        Ok(None)
    }

    /// This tick had no completed cycle; neither has any tick until the link is back (the
    /// grid restarts then). Every tick spent counts as missed, and the time as link-down.
    async fn after_fault(
        &mut self,
        lp: &mut LoopState,
        control: &mut mpsc::UnboundedReceiver<Control>,
        fault: LinkFault,
        down_from: Instant,
    ) -> Result<(), Option<DaemonError>> {
        let r = self.recover(fault, control).await;
        let down = down_from.elapsed();
        let missed = 1 + (down.as_nanos() / self.settings.tick.as_nanos()) as u64;
        lp.tracker.add_missed_ticks(missed);
        self.report.missed_ticks += missed;
        lp.tracker.add_link_down(down);
        self.report.link_down += down;
        r.map_err(Stop::into_ended)?;
        lp.interval
            .reset_at(next_start(self.settings.wheel_origin, self.settings.tick));
        Ok(())
    }

    /// Shutdown: the last thing we intend the robot to do is stand still. Then the state is
    /// saved, the sinks flushed and closed, and the total printed.
    async fn end_loop(
        &mut self,
        lp: LoopState,
        ended: Option<DaemonError>,
    ) -> Result<Report, DaemonError> {
        self.notifier.stopping();
        if let Phase::Running = lp.phase
            && lp.tracker.cycles() > 0
        {
            self.finish_run(&lp.tracker, Outcome::Interrupted);
        }
        if let Err(e) = self.io.close().await {
            tracing::warn!("final stop: {e}");
        }
        let saved = self.save_state();
        self.sinks.flush();
        std::mem::take(&mut self.sinks).close().await;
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

/// A control request while the link is down: a shutdown ends the wait, a next-run request
/// is ignored (there is no robot to start a run with).
fn while_link_down(c: Option<Control>) -> Result<(), Stop> {
    match c {
        Some(Control::NextRun) => {
            tracing::info!("next-run request ignored while the link is down");
            Ok(())
        }
        Some(Control::Shutdown) | None => Err(Stop::Shutdown),
    }
}

/// The loop's own state between ticks.
struct LoopState {
    tracker: RunTracker,
    run_start: Instant,
    phase: Phase,
    /// A next-run request that arrived during a cycle, handled after it.
    deferred: bool,
    interval: tokio::time::Interval,
    watchdog: tokio::time::Interval,
}

/// The next tick-grid start: on the timer wheel's boundary after now when its origin is
/// known (see [`LoopSettings::wheel_origin`]), else now.
fn next_start(origin: Option<Instant>, tick: Duration) -> Instant {
    match origin {
        Some(o) => aligned_start(o, Instant::now(), tick),
        None => Instant::now(),
    }
}

impl Stop {
    /// How the loop ends for this stop: a shutdown ends it cleanly (`None`), a lost link
    /// with its error.
    fn into_ended(self) -> Option<DaemonError> {
        match self {
            Stop::Shutdown => None,
            Stop::Link(e) => Some(e),
        }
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
            wake_lead: None,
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
            crate::record::Sinks::new(),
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
