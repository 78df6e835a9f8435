//! The per-cycle record and its fan-out: what one control cycle was, made once by the loop
//! and handed to every sink (the telemetry file, the MCAP recording and Foxglove live view,
//! the heartbeat line, the ROS 2 node). A new sink is one implementation of [`Sink`]; the
//! loop only knows [`Sinks`]. Nothing here feeds back into the controller: sinks only read.
//!
//! This module sits below both the daemon (which makes the records) and `observe` (which
//! holds the sinks), so neither imports the other for the record's types.

use std::borrow::Cow;
use std::collections::HashMap;
use std::future::Future;
use std::pin::Pin;
use std::time::Duration;

use epuck_sim::sim::Static;
use serde::Serialize;

use crate::frame::{Epuck2Extras, SensorFrame, WheelCommand};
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
///
/// Every number of a record passes one [`FiniteGuard`] before the fan-out: no sink ever sees
/// (and so no file, recording or topic ever carries) a NaN or an infinity.
#[derive(Default)]
pub struct Sinks {
    sinks: Vec<Entry>,
    guard: FiniteGuard,
}

impl std::fmt::Debug for Sinks {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list()
            .entries(self.sinks.iter().map(|e| e.sink.name()))
            .finish()?;
        if !self.guard.reported.is_empty() {
            write!(f, " non-finite: {:?}", self.guard.reported)?;
        }
        Ok(())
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

    /// One control cycle. A non-finite number in it is replaced by that field's last good
    /// value (0 before there is one) and the field is logged once, as an error.
    pub fn cycle(&mut self, rec: &CycleRecord<'_>) {
        if self.sinks.is_empty() {
            return;
        }
        let g = &mut self.guard;
        let step = g.step(rec.step);
        let matrices = rec.matrices.map(|m| g.matrices(m));
        let frame = g.frame(rec.frame);
        let pose = rec.pose.map(|p| g.pose(p));
        let rec = CycleRecord {
            frame: &frame,
            step: &step,
            matrices: matrices.as_deref(),
            timings: g.timings(rec.timings),
            pose: pose.as_deref(),
            link: LinkCounters {
                link_down_s: g.scalar("link.link_down_s", rec.link.link_down_s),
                ..rec.link
            },
            ..*rec
        };
        self.each("cycle", |s| s.cycle(&rec));
    }

    /// A run ended (its numbers guarded as [`Sinks::cycle`]'s).
    pub fn run_end(&mut self, end: &RunEnd<'_>) {
        if self.sinks.is_empty() {
            return;
        }
        let g = &mut self.guard;
        let summary = g.summary(end.summary);
        let end = RunEnd {
            summary: &summary,
            robot: end.robot.map(|r| g.planar("run_end.robot", r)),
            ..*end
        };
        self.each("run end", |s| s.run_end(&end));
    }

    /// The fields that carried a non-finite number so far (each was logged once).
    pub fn non_finite_fields(&self) -> &[&'static str] {
        &self.guard.reported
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

/// Keeps non-finite numbers out of the sinks: each field's last good values, and the fields
/// already reported. Fields are named after the record's (`p`, `timings.latency_ms`,
/// `pose.robot`, `run_end.summary`, …); a slice is checked element by element against its own
/// last values, and the log line gives the first bad element's index (for `pose.robot`:
/// 0 x, 1 y, 2 heading; for `run_end.summary`: 0 T, 1 q, 2 difference rate, 3 link-down s).
#[derive(Debug, Default)]
struct FiniteGuard {
    last: HashMap<&'static str, Vec<f64>>,
    reported: Vec<&'static str>,
}

impl FiniteGuard {
    /// `values` if all are finite (remembered as the last good ones); otherwise a copy with
    /// each non-finite element replaced by the last good value at its index, or 0.
    fn slice<'v>(&mut self, field: &'static str, values: &'v [f64]) -> Cow<'v, [f64]> {
        let last = self.last.entry(field).or_default();
        if values.iter().all(|v| v.is_finite()) {
            last.clear();
            last.extend_from_slice(values);
            return Cow::Borrowed(values);
        }
        let fixed: Vec<f64> = values
            .iter()
            .enumerate()
            .map(|(i, &v)| match v.is_finite() {
                true => v,
                false => last.get(i).copied().unwrap_or(0.0),
            })
            .collect();
        last.clone_from(&fixed);
        if !self.reported.contains(&field) {
            self.reported.push(field);
            let (i, bad) = values
                .iter()
                .enumerate()
                .find(|(_, v)| !v.is_finite())
                .map_or((0, 0.0), |(i, &v)| (i, v));
            let at = if values.len() > 1 {
                format!("[{i}]")
            } else {
                String::new()
            };
            tracing::error!(
                "{field}{at}: not a finite number ({bad}); the sinks get its last good value \
                 instead (further non-finite values of {field} are not logged)"
            );
        }
        Cow::Owned(fixed)
    }

    fn scalar(&mut self, field: &'static str, v: f64) -> f64 {
        self.slice(field, &[v])[0]
    }

    fn array<const N: usize>(&mut self, field: &'static str, v: [f64; N]) -> [f64; N] {
        let mut out = v;
        out.copy_from_slice(&self.slice(field, &v));
        out
    }

    fn step<'v>(&mut self, step: &'v PilotStep) -> Cow<'v, PilotStep> {
        let score = step.score.map(|s| self.scalar("score", s));
        let p = self.slice("p", &step.p);
        let c = self.slice("concentration", &step.concentration);
        if score == step.score && matches!((&p, &c), (Cow::Borrowed(_), Cow::Borrowed(_))) {
            return Cow::Borrowed(step);
        }
        Cow::Owned(PilotStep {
            score,
            p: p.into_owned(),
            concentration: c.into_owned(),
            ..step.clone()
        })
    }

    fn matrices<'v>(&mut self, m: &'v Matrices) -> Cow<'v, Matrices> {
        let p = self.slice("matrices.p", &m.p);
        let c = self.slice("matrices.c", &m.c);
        if let (Cow::Borrowed(_), Cow::Borrowed(_)) = (&p, &c) {
            return Cow::Borrowed(m);
        }
        Cow::Owned(Matrices {
            p: p.into_owned(),
            c: c.into_owned(),
            ..*m
        })
    }

    fn timings(&mut self, t: ExchangeTimings) -> ExchangeTimings {
        ExchangeTimings {
            sense_ms: self.scalar("timings.sense_ms", t.sense_ms),
            camera_ms: t.camera_ms.map(|v| self.scalar("timings.camera_ms", v)),
            actuate_ms: self.scalar("timings.actuate_ms", t.actuate_ms),
            latency_ms: self.scalar("timings.latency_ms", t.latency_ms),
            late_ms: self.scalar("timings.late_ms", t.late_ms),
        }
    }

    fn planar(&mut self, field: &'static str, p: Planar) -> Planar {
        let [x, y, heading] = self.array(field, [p.x, p.y, p.heading]);
        Planar { x, y, heading }
    }

    fn pose<'v>(&mut self, pose: &'v ArenaPose) -> Cow<'v, ArenaPose> {
        let robot = self.planar("pose.robot", pose.robot);
        let flat: Vec<f64> = pose
            .wanderers
            .iter()
            .flat_map(|w| [w.x, w.y, w.heading])
            .collect();
        let wanderers = self.slice("pose.wanderers", &flat);
        if robot == pose.robot && matches!(wanderers, Cow::Borrowed(_)) {
            return Cow::Borrowed(pose);
        }
        Cow::Owned(ArenaPose {
            robot,
            wanderers: wanderers
                .chunks_exact(3)
                .map(|w| Planar {
                    x: w[0],
                    y: w[1],
                    heading: w[2],
                })
                .collect(),
        })
    }

    /// The e-puck2's float readings (decoded from the robot's bytes, so any bit pattern).
    fn frame<'v>(&mut self, frame: &'v SensorFrame) -> Cow<'v, SensorFrame> {
        let Some(x) = frame.epuck2 else {
            return Cow::Borrowed(frame);
        };
        let mut f32s = |field, v: [f32; 3]| {
            let fixed = self.array(field, v.map(f64::from));
            match v.iter().all(|a| a.is_finite()) {
                true => v,
                false => fixed.map(|a| a as f32),
            }
        };
        let fixed = Epuck2Extras {
            acc_spherical: f32s("epuck2.acc_spherical", x.acc_spherical),
            magnetometer: f32s("epuck2.magnetometer", x.magnetometer),
            ..x
        };
        if fixed == x {
            return Cow::Borrowed(frame);
        }
        Cow::Owned(SensorFrame {
            epuck2: Some(fixed),
            ..frame.clone()
        })
    }

    fn summary<'v>(&mut self, s: &'v RunSummary) -> Cow<'v, RunSummary> {
        let [t_s, q, idiotypic_difference_rate, link_down_s] = self.array(
            "run_end.summary",
            [s.t_s, s.q, s.idiotypic_difference_rate, s.link_down_s],
        );
        let fixed = RunSummary {
            t_s,
            q,
            idiotypic_difference_rate,
            link_down_s,
            ..s.clone()
        };
        match fixed == *s {
            true => Cow::Borrowed(s),
            false => Cow::Owned(fixed),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matrix_rows() {
        let m = Matrices {
            sets: 2,
            antigens: 3,
            p: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
            c: vec![0.0; 6],
        };
        assert_eq!(m.rows(&m.p), vec![vec![1.0, 2.0, 3.0], vec![4.0, 5.0, 6.0]]);
    }

    use std::sync::{Arc, Mutex};

    /// What a sink was given: step, timings, pose, link-down time.
    type Got = (PilotStep, ExchangeTimings, Option<ArenaPose>, f64);

    /// Keeps what it was given.
    #[derive(Default, Clone)]
    struct Capture(Arc<Mutex<Vec<Got>>>);

    impl Sink for Capture {
        fn name(&self) -> String {
            "capture".into()
        }
        fn cycle(&mut self, rec: &CycleRecord<'_>) -> Result<(), SinkError> {
            let got = (
                rec.step.clone(),
                rec.timings,
                rec.pose.cloned(),
                rec.link.link_down_s,
            );
            self.0.lock().unwrap().push(got);
            Ok(())
        }
        fn run_end(&mut self, end: &RunEnd<'_>) -> Result<(), SinkError> {
            let s = end.summary;
            let step = PilotStep {
                p: vec![s.t_s, s.q, s.idiotypic_difference_rate],
                ..PilotStep::default()
            };
            self.0
                .lock()
                .unwrap()
                .push((step, ExchangeTimings::default(), None, 0.0));
            Ok(())
        }
    }

    fn cycle(sinks: &mut Sinks, step: &PilotStep, latency_ms: f64, x: f64) {
        let frame = SensorFrame::default();
        let pose = ArenaPose {
            robot: Planar {
                x,
                y: 0.5,
                heading: 0.25,
            },
            wanderers: vec![Planar::default()],
        };
        sinks.cycle(&CycleRecord {
            run: 1,
            cycle: 0,
            run_time: Duration::ZERO,
            stamp_ns: 0,
            frame: &frame,
            step,
            matrices: None,
            collisions: 0,
            timings: ExchangeTimings {
                latency_ms,
                ..ExchangeTimings::default()
            },
            pose: Some(&pose),
            link: LinkCounters::default(),
        });
    }

    fn step(p: [f64; 3], score: f64) -> PilotStep {
        PilotStep {
            p: p.to_vec(),
            concentration: vec![1.0, 2.0, 3.0],
            score: Some(score),
            ..PilotStep::default()
        }
    }

    #[test]
    fn non_finite_numbers_never_reach_a_sink_the_last_good_value_does() {
        let cap = Capture::default();
        let mut sinks = Sinks::new().with(Box::new(cap.clone()));
        cycle(&mut sinks, &step([0.5, 0.25, 0.125], 0.01), 3.0, 0.1);
        assert!(sinks.non_finite_fields().is_empty());
        cycle(
            &mut sinks,
            &step([0.5, f64::NAN, 0.75], f64::INFINITY),
            f64::NAN,
            f64::NAN,
        );
        cycle(
            &mut sinks,
            &step([f64::NEG_INFINITY, 0.3, 0.7], 0.02),
            4.0,
            0.2,
        );
        let got = cap.0.lock().unwrap().clone();
        // The first cycle goes through as it was.
        assert_eq!(got[0].0.p, [0.5, 0.25, 0.125]);
        // The second: each bad element replaced by its own last good value, the good ones kept.
        assert_eq!(got[1].0.p, [0.5, 0.25, 0.75]);
        assert_eq!(got[1].0.score, Some(0.01));
        assert_eq!(got[1].1.latency_ms, 3.0);
        let robot = got[1].2.as_ref().unwrap().robot;
        assert_eq!((robot.x, robot.y, robot.heading), (0.1, 0.5, 0.25));
        // The third: the last good value is the one the sinks got last (0.5 at index 0).
        assert_eq!(got[2].0.p, [0.5, 0.3, 0.7]);
        assert_eq!(got[2].1.latency_ms, 4.0);
        assert_eq!(got[2].2.as_ref().unwrap().robot.x, 0.2);
        // Each field once, in the order they went bad.
        assert_eq!(
            sinks.non_finite_fields(),
            ["score", "p", "pose.robot", "timings.latency_ms"]
        );
    }

    #[test]
    fn a_field_bad_from_the_start_reads_zero_and_run_ends_are_guarded_too() {
        let cap = Capture::default();
        let mut sinks = Sinks::new().with(Box::new(cap.clone()));
        cycle(&mut sinks, &step([f64::NAN, 1.0, 1.0], 0.0), 1.0, 0.0);
        let mut summary = crate::runs::RunTracker::new(Default::default(), 1)
            .summary(crate::runs::Outcome::Found);
        summary.q = f64::NAN;
        sinks.run_end(&RunEnd {
            summary: &summary,
            stamp_ns: 0,
            robot: None,
        });
        let got = cap.0.lock().unwrap().clone();
        assert_eq!(got[0].0.p, [0.0, 1.0, 1.0]);
        assert_eq!(got[1].0.p[1], 0.0);
        assert!(got[1].0.p.iter().all(|v| v.is_finite()));
        assert_eq!(sinks.non_finite_fields(), ["p", "run_end.summary"]);
    }

    #[test]
    fn finite_records_are_passed_without_a_copy() {
        let mut g = FiniteGuard::default();
        let s = step([0.1, 0.2, 0.3], 0.5);
        assert!(matches!(g.step(&s), Cow::Borrowed(_)));
        let v = [1.0, 2.0];
        assert!(matches!(g.slice("x", &v), Cow::Borrowed(_)));
        assert!(matches!(g.slice("x", &[1.0, f64::NAN]), Cow::Owned(ref o) if o == &[1.0, 2.0]));
    }
}
