//! The per-cycle record and its fan-out: what one control cycle was, made once by the loop
//! and handed to every sink (the telemetry file, the MCAP recording and Foxglove live view,
//! the heartbeat line, the ROS 2 node). A new sink is one implementation of [`Sink`]; the
//! loop only knows [`Sinks`]. Nothing here feeds back into the controller: sinks only read.
//!
//! This module sits below both the daemon (which makes the records) and `observe` (which
//! holds the sinks), so neither imports the other for the record's types.

use std::future::Future;
use std::pin::Pin;
use std::time::Duration;

use epuck_sim::sim::Static;
use serde::Serialize;

use crate::frame::{SensorFrame, WheelCommand};
use crate::runs::RunSummary;

/// One controller step as the loop records it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PilotStep {
    /// The wheel command to send now.
    pub command: WheelCommand,
    /// The stop test fired (§6.4): the target is found and the run is over.
    pub found: bool,
    /// The presenting antigen (Table 1 / 11).
    pub antigen: Option<u8>,
    /// Set index of the first-stage winner α (§5.2).
    pub alpha: Option<u8>,
    /// Set index of the third-stage winner β (§5.2).
    pub beta: Option<u8>,
    /// RL score awarded this step (§5.3), when there is one.
    pub score: Option<f64>,
    /// P_{i,m} of the presenting antigen m for every set i.
    pub p: Vec<f64>,
    /// C_{i,m} of the presenting antigen m for every set i.
    pub concentration: Vec<f64>,
}

impl PilotStep {
    /// α ≠ β: an idiotypic difference (§6.4).
    pub fn idiotypic_difference(&self) -> bool {
        matches!((self.alpha, self.beta), (Some(a), Some(b)) if a != b)
    }
}

/// The AIS's full paratope and concentration matrices (v sets × m antigens), row-major by
/// set: `p[i * antigens + j]` = P_{i,j} (eq 4, 6), `c[i * antigens + j]` = C_{i,j} (eq 8).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Matrices {
    /// Number of antibody sets v (rows).
    pub sets: usize,
    /// Number of antigens m (columns; Table 1 / 11).
    pub antigens: usize,
    /// P, row-major.
    pub p: Vec<f64>,
    /// C, row-major.
    pub c: Vec<f64>,
}

impl Matrices {
    /// Row `i` of a row-major matrix as nested vectors (for JSON).
    pub fn rows(&self, m: &[f64]) -> Vec<Vec<f64>> {
        if self.antigens == 0 {
            return Vec::new();
        }
        m.chunks(self.antigens).map(<[f64]>::to_vec).collect()
    }
}

/// How long each link exchange of a cycle took (the loop measures them around each await).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ExchangeTimings {
    /// The first sensor exchange (proximity, and the camera when planned), ms.
    pub sense_ms: f64,
    /// The camera follow-up exchange, ms (`None` when there was none).
    pub camera_ms: Option<f64>,
    /// Sending the wheel command (until it has left the process), ms.
    pub actuate_ms: f64,
    /// From the tick's deadline to the command sent, ms.
    pub latency_ms: f64,
    /// How late the loop woke up for the tick, ms.
    pub late_ms: f64,
}

/// The link's health over the session so far (every sink can show it; ROS 2 `diagnostics`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct LinkCounters {
    /// Link faults (each followed by a resync or reconnect).
    pub link_faults: u32,
    /// Control deadlines missed.
    pub missed_ticks: u64,
    /// Time the link was down, s.
    pub link_down_s: f64,
}

/// One control cycle, as every observer sees it.
#[derive(Debug, Clone, Copy)]
pub struct CycleRecord<'a> {
    /// Run number.
    pub run: u32,
    /// Cycle number within the run (0-based).
    pub cycle: u64,
    /// Time since the start of the run (simulated time on the simulator).
    pub run_time: Duration,
    /// Wall-clock time of the cycle, ns since the Unix epoch (monotonic within a session:
    /// see [`SessionClock`]).
    pub stamp_ns: u64,
    /// What was read.
    pub frame: &'a SensorFrame,
    /// What the controller decided.
    pub step: &'a PilotStep,
    /// The full P and C matrices, when the controller has them and an observer wants them.
    pub matrices: Option<&'a Matrices>,
    /// Collisions so far in the run.
    pub collisions: u32,
    /// Link exchange timings.
    pub timings: ExchangeTimings,
    /// Simulator ground truth (robot and wanderer poses), when on the simulator.
    pub pose: Option<&'a ArenaPose>,
    /// The link's health over the session so far.
    pub link: LinkCounters,
}

/// A planar pose in the simulator's world frame: metres, heading in radians counter-clockwise
/// from east.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Planar {
    /// x (m, east).
    pub x: f64,
    /// y (m, north).
    pub y: f64,
    /// Heading (rad).
    pub heading: f64,
}

/// The simulator's ground truth at one cycle.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ArenaPose {
    /// The mission robot.
    pub robot: Planar,
    /// The wandering dummies.
    pub wanderers: Vec<Planar>,
}

/// A run begins.
#[derive(Debug, Clone, Copy)]
pub struct RunStart<'a> {
    /// Run number.
    pub run: u32,
    /// Session time, ns since the Unix epoch.
    pub stamp_ns: u64,
    /// On the simulator: the world's static shapes for this run (walls, obstacles, target).
    pub statics: Option<&'a [Static]>,
}

/// A run ended.
#[derive(Debug, Clone, Copy)]
pub struct RunEnd<'a> {
    /// The run's summary (T, C, q, outcome, difference rate; §6.4).
    pub summary: &'a RunSummary,
    /// Session time, ns since the Unix epoch.
    pub stamp_ns: u64,
    /// On the simulator: where the robot ended.
    pub robot: Option<Planar>,
}

/// Why a sink could not take a record (one line; the fan-out logs the first of each sink).
pub type SinkError = Box<dyn std::error::Error + Send + Sync>;

/// A sink's closing work (flush and rename a file, stop a server).
pub type Closing = Pin<Box<dyn Future<Output = Result<(), SinkError>> + Send>>;

/// One consumer of the loop's records.
pub trait Sink: Send {
    /// What it is, for the log (`telemetry /var/log/epuckd.jsonl`).
    fn name(&self) -> String;
    /// Whether it wants the full P and C matrices in [`CycleRecord::matrices`].
    fn wants_matrices(&self) -> bool {
        false
    }
    /// Whether it wants the simulator's ground truth in [`CycleRecord::pose`].
    fn wants_pose(&self) -> bool {
        false
    }
    /// Whether it wants the step counters and ambient light read every cycle (odometry,
    /// illuminance), not only when the controller asks for them.
    fn wants_full_frame(&self) -> bool {
        false
    }
    /// A run begins.
    fn run_start(&mut self, _start: &RunStart<'_>) -> Result<(), SinkError> {
        Ok(())
    }
    /// One control cycle.
    fn cycle(&mut self, rec: &CycleRecord<'_>) -> Result<(), SinkError>;
    /// A run ended.
    fn run_end(&mut self, _end: &RunEnd<'_>) -> Result<(), SinkError> {
        Ok(())
    }
    /// Make what was written durable (at the end, and where the loop flushes).
    fn flush(&mut self) -> Result<(), SinkError> {
        Ok(())
    }
    /// The session is over.
    fn close(self: Box<Self>) -> Closing {
        Box::pin(async { Ok(()) })
    }
}

struct Entry {
    sink: Box<dyn Sink>,
    failed: bool,
}

/// The fan-out: every sink gets every record, in the order they were added. A failing sink
/// is logged once (its first error) and keeps receiving records, so a full disk stops the
/// telemetry, not the robot.
#[derive(Default)]
pub struct Sinks {
    sinks: Vec<Entry>,
}

impl std::fmt::Debug for Sinks {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list()
            .entries(self.sinks.iter().map(|e| e.sink.name()))
            .finish()
    }
}

impl Sinks {
    /// No sinks.
    pub fn new() -> Self {
        Sinks::default()
    }

    /// Add a sink.
    pub fn push(&mut self, sink: Box<dyn Sink>) {
        self.sinks.push(Entry {
            sink,
            failed: false,
        });
    }

    /// Add a sink (builder style).
    pub fn with(mut self, sink: Box<dyn Sink>) -> Self {
        self.push(sink);
        self
    }

    /// No sink at all: the loop can skip building records.
    pub fn is_empty(&self) -> bool {
        self.sinks.is_empty()
    }

    /// Whether any sink wants the P and C matrices.
    pub fn wants_matrices(&self) -> bool {
        self.sinks.iter().any(|e| e.sink.wants_matrices())
    }

    /// Whether any sink wants the step counters and ambient light every cycle.
    pub fn wants_full_frame(&self) -> bool {
        self.sinks.iter().any(|e| e.sink.wants_full_frame())
    }

    /// Whether any sink wants the simulator's ground truth.
    pub fn wants_pose(&self) -> bool {
        self.sinks.iter().any(|e| e.sink.wants_pose())
    }

    fn each(&mut self, what: &str, mut f: impl FnMut(&mut dyn Sink) -> Result<(), SinkError>) {
        for e in &mut self.sinks {
            if let Err(err) = f(e.sink.as_mut())
                && !e.failed
            {
                e.failed = true;
                tracing::error!(
                    "{} ({what}): {err} (further errors of this sink are not logged)",
                    e.sink.name()
                );
            }
        }
    }

    /// A run begins.
    pub fn run_start(&mut self, start: &RunStart<'_>) {
        self.each("run start", |s| s.run_start(start));
    }

    /// One control cycle.
    pub fn cycle(&mut self, rec: &CycleRecord<'_>) {
        self.each("cycle", |s| s.cycle(rec));
    }

    /// A run ended.
    pub fn run_end(&mut self, end: &RunEnd<'_>) {
        self.each("run end", |s| s.run_end(end));
    }

    /// Flush every sink.
    pub fn flush(&mut self) {
        self.each("flush", |s| s.flush());
    }

    /// Close every sink, in order; each error is logged.
    pub async fn close(self) {
        for e in self.sinks {
            let name = e.sink.name();
            if let Err(err) = e.sink.close().await {
                tracing::error!("{name}: {err}");
            }
        }
    }
}
