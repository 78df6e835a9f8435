//! The 192 ms loop (TEAM.md decision 3; paper §5, §6.4), generic over the robot link and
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
use super::telemetry::{CycleLine, Telemetry};
use crate::frame::{SensorRequest, WheelCommand};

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
    /// The system, recorded in the state file.
    pub system: SystemKind,
    /// Where the learned state is saved after each run and on exit.
    pub state_path: Option<PathBuf>,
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
    /// Missed deadlines in this process.
    pub missed_ticks: u64,
}

/// Errors that end the daemon (after the robot has been stopped).
#[derive(Debug, thiserror::Error)]
pub enum DaemonError {
    /// The state file could not be saved on exit.
    #[error(transparent)]
    State(#[from] StateError),
}

enum Phase {
    Running,
    /// Between runs on hardware; `out_since` = when the target was first seen missing.
    Waiting {
        out_since: Option<Instant>,
    },
}

struct Shutdown;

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
        }
    }

    /// Continue from a loaded state: restore the controller, the run counter and totals.
    pub fn resume(&mut self, state: LearnedState) -> Result<(), String> {
        self.pilot.restore(state.controller)?;
        self.next_run = state.runs_completed + 1;
        self.totals = state.totals;
        Ok(())
    }

    /// The controller (tests inspect its state).
    pub fn pilot(&self) -> &P {
        &self.pilot
    }

    fn say(&mut self, line: &str) {
        tracing::info!("{line}");
        // The summary stream is for people; a closed stdout must not stop the robot.
        let _ = writeln!(self.out, "{line}");
        let _ = self.out.flush();
    }

    fn save_state(&mut self) -> Result<(), StateError> {
        let Some(path) = self.settings.state_path.clone() else {
            return Ok(());
        };
        let s = LearnedState::new(
            self.settings.system,
            self.next_run - 1,
            self.totals.clone(),
            self.pilot.snapshot(),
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

    /// One control cycle (TEAM.md decision 3). `Some(outcome)` when the run ends.
    async fn cycle(
        &mut self,
        tracker: &mut RunTracker,
        tick: Instant,
        run_start: Instant,
    ) -> Result<Option<Outcome>, LinkFault> {
        let req = self.pilot.plan();
        let mut frame = self.io.sense(req).await?;
        if frame.image.is_none() && self.pilot.wants_camera(&frame) {
            frame.image = self.io.sense(SensorRequest::CAMERA).await?.image;
        }
        let step = self.pilot.step(&frame);
        self.io.actuate(step.command).await?;
        let latency = tick.elapsed();
        let elapsed = self.run_time(run_start);
        let max_proximity = frame.proximity.iter().copied().max().unwrap_or(0);
        let cycle = tracker.cycles();
        let outcome = tracker.observe(CycleObservation {
            elapsed,
            max_proximity,
            found: step.found,
            idiotypic_difference: step.idiotypic_difference(),
        });
        if self.telemetry.is_on() {
            let line = CycleLine {
                kind: "cycle",
                run: tracker.run(),
                cycle,
                t: elapsed.as_secs_f64(),
                antigen: step.antigen,
                alpha: step.alpha,
                beta: step.beta,
                left: step.command.left,
                right: step.command.right,
                proximity: frame.proximity,
                camera: frame.image.is_some(),
                p: &step.p,
                concentration: &step.concentration,
                score: step.score,
                collisions: tracker.collisions(),
                latency_ms: latency.as_secs_f64() * 1e3,
            };
            if let Err(e) = self.telemetry.cycle(&line) {
                self.telemetry_error(e);
            }
        }
        Ok(outcome)
    }

    /// Reconnect with exponential backoff until the link is back, petting the watchdog and
    /// honouring a shutdown request meanwhile.
    async fn recover(
        &mut self,
        fault: LinkFault,
        control: &mut mpsc::UnboundedReceiver<Control>,
    ) -> Result<(), Shutdown> {
        self.report.link_faults += 1;
        tracing::warn!("link fault: {fault}; reconnecting");
        self.notifier
            .status(&format!("link fault: {fault}; reconnecting"));
        let mut delay = self.settings.backoff_min;
        loop {
            match self.io.reconnect().await {
                Ok(()) => {
                    tracing::info!("link re-established; the same network state continues");
                    self.notifier.status("running");
                    return Ok(());
                }
                Err(e) => tracing::warn!("reconnect failed: {e}; next try in {delay:?}"),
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
                        Some(Control::Shutdown) | None => return Err(Shutdown),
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
    ) -> Result<(), Shutdown> {
        while let Err(fault) = self.io.actuate(WheelCommand::STOP).await {
            self.recover(fault, control).await?;
        }
        Ok(())
    }

    fn finish_run(&mut self, tracker: &RunTracker, outcome: Outcome) {
        let summary = tracker.summary(outcome);
        self.say(&summary.to_string());
        if let Err(e) = self.telemetry.run(&summary) {
            self.telemetry_error(e);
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
        tracing::info!("run {} starts", self.next_run);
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
    pub async fn run(
        mut self,
        mut control: mpsc::UnboundedReceiver<Control>,
    ) -> Result<Report, DaemonError> {
        let mut interval = tokio::time::interval(self.settings.tick);
        interval.set_missed_tick_behavior(match self.settings.missed_tick {
            MissedTick::Skip => MissedTickBehavior::Skip,
            MissedTick::Delay => MissedTickBehavior::Delay,
        });
        let (mut tracker, mut run_start) = self.start_run();
        let mut phase = Phase::Running;
        self.notifier.ready("running");
        let tick_len = self.settings.tick;

        'main: loop {
            let tick = tokio::select! {
                biased;
                c = control.recv() => match c {
                    Some(Control::NextRun) => {
                        if let Phase::Running = phase {
                            tracing::info!("next-run request: run {} interrupted", tracker.run());
                            if self.stop_robot(&mut control).await.is_err() {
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
                        interval.reset();
                        continue 'main;
                    }
                    Some(Control::Shutdown) | None => break 'main,
                },
                t = interval.tick() => t,
            };
            let late = tick.elapsed();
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

            match phase {
                Phase::Running => match self.cycle(&mut tracker, tick, run_start).await {
                    Ok(None) => {}
                    Ok(Some(outcome)) => {
                        // The stop test fired or a cap was reached: the robot stands still.
                        if self.stop_robot(&mut control).await.is_err() {
                            break 'main;
                        }
                        self.finish_run(&tracker, outcome);
                        if self.runs_done() {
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
                    }
                    Err(fault) => {
                        tracker.add_link_fault();
                        if self.recover(fault, &mut control).await.is_err() {
                            break 'main;
                        }
                        interval.reset();
                    }
                },
                Phase::Waiting { ref mut out_since } => {
                    let RunStarts::Manual {
                        out_of_view: Some(limit),
                    } = self.starts
                    else {
                        continue;
                    };
                    match self.io.sense(SensorRequest::PROXIMITY_CAMERA).await {
                        Ok(frame) => {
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
                        }
                        Err(fault) => {
                            if self.recover(fault, &mut control).await.is_err() {
                                break 'main;
                            }
                            interval.reset();
                        }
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
        let total = self.totals.to_string();
        self.say(&total);
        saved?;
        self.report.totals = self.totals.clone();
        Ok(self.report)
    }
}
