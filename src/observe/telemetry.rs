//! Telemetry: one JSON object per line, flushed per line so a `kill -9` loses nothing already
//! written. Every field is documented in `docs/telemetry.md`.
//!
//! * The first line of every session (and of every file after a rotation) is the session
//!   header, `"kind":"session"`, with the schema version [`TELEMETRY_SCHEMA`].
//! * Then one `"kind":"cycle"` line per control cycle and one `"kind":"run"` line per run, each
//!   with its wall-clock `time` and, on the simulator, the robot's `pose`.
//! * A file is opened for appending: a restarted daemon continues the same file, and its run
//!   numbers continue from the last one in it ([`last_run`]) even without a state file.
//! * Size-based rotation (`FILE` → `FILE.1` → … → `FILE.N`, oldest dropped) and reopening on
//!   request (SIGHUP, for logrotate's `postrotate`). `-` writes to stdout (never rotated).

use std::fs::{File, OpenOptions};
use std::io::{self, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use serde::Serialize;

use super::session::{SessionHeader, rfc3339};
use crate::record::{self, RunEnd, SinkError};
use crate::record::{CycleRecord, Planar};
use crate::runs::RunSummary;

pub use super::session::TELEMETRY_SCHEMA;

/// One control cycle as written to the telemetry file.
///
/// `p` and `concentration` are the paratope values P_{i,m} (eq 4, 6) and concentrations
/// C_{i,m} (eq 8) of the antibodies of every set i that match the presenting antigen m.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleLine<'a> {
    /// `"cycle"`, to tell cycle lines from run lines.
    pub kind: &'static str,
    /// Wall-clock time of the cycle, RFC 3339 UTC (the session clock: monotonic).
    pub time: String,
    /// Run number.
    pub run: u32,
    /// Cycle number within the run (0-based).
    pub cycle: u64,
    /// Seconds since the start of the run.
    pub t: f64,
    /// The presenting antigen's index (Table 1 / 11), when the controller reports one.
    pub antigen: Option<u8>,
    /// First-stage winner α: index of its antibody set (§5.2).
    pub alpha: Option<u8>,
    /// Third-stage winner β: index of its antibody set (equal to α without idiotypic effects).
    pub beta: Option<u8>,
    /// Left wheel speed sent, steps/s.
    pub left: i16,
    /// Right wheel speed sent, steps/s.
    pub right: i16,
    /// IR proximity ps0..ps7.
    pub proximity: [u16; 8],
    /// Whether a camera image was read this cycle.
    pub camera: bool,
    /// P_{i,m} for i = 0..v-1.
    pub p: &'a [f64],
    /// C_{i,m} for i = 0..v-1.
    pub concentration: &'a [f64],
    /// RL score awarded this cycle, when there is one.
    pub score: Option<f64>,
    /// Collisions so far in the run.
    pub collisions: u32,
    /// Tick to command sent, in ms.
    pub latency_ms: f64,
    /// Simulator only: the robot's pose after the cycle (m, m, rad).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pose: Option<Planar>,
}

impl<'a> CycleLine<'a> {
    /// The line for one cycle as the observers see it.
    pub fn from_record(rec: &CycleRecord<'a>) -> Self {
        CycleLine {
            kind: "cycle",
            time: rfc3339(rec.stamp_ns),
            run: rec.run,
            cycle: rec.cycle,
            t: rec.run_time.as_micros() as f64 / 1e6,
            antigen: rec.step.antigen,
            alpha: rec.step.alpha,
            beta: rec.step.beta,
            left: rec.step.command.left,
            right: rec.step.command.right,
            proximity: rec.frame.proximity,
            camera: rec.frame.image.is_some(),
            p: &rec.step.p,
            concentration: &rec.step.concentration,
            score: rec.step.score,
            collisions: rec.collisions,
            latency_ms: rec.timings.latency_ms,
            pose: rec.pose.map(|p| p.robot),
        }
    }
}

/// A finished run, written to the telemetry as well.
#[derive(Debug, Clone, Serialize)]
struct RunLine<'a> {
    kind: &'static str,
    time: String,
    #[serde(flatten)]
    summary: &'a RunSummary,
    #[serde(skip_serializing_if = "Option::is_none")]
    pose: Option<Planar>,
}

/// The session header line.
#[derive(Debug, Clone, Serialize)]
struct SessionLine<'a> {
    kind: &'static str,
    #[serde(flatten)]
    header: &'a SessionHeader,
}

/// Rotation of a telemetry file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rotation {
    /// Rotate once the file exceeds this many bytes (`None`: never).
    pub max_bytes: Option<u64>,
    /// Rotated files kept (`FILE.1` newest … `FILE.keep`); 0 = the old file is dropped.
    pub keep: u32,
}

impl Default for Rotation {
    fn default() -> Self {
        Rotation {
            max_bytes: None,
            keep: 5,
        }
    }
}

impl Rotation {
    /// From `[daemon] telemetry_max_mb` / `telemetry_keep` (0 MB: never).
    pub fn from_mb(max_mb: f64, keep: u32) -> Self {
        Rotation {
            max_bytes: (max_mb > 0.0).then_some((max_mb * 1e6) as u64),
            keep,
        }
    }
}

enum Sink {
    File { file: File, written: u64 },
    Other(Box<dyn Write + Send>),
}

impl Sink {
    fn writer(&mut self) -> &mut dyn Write {
        match self {
            Sink::File { file, .. } => file,
            Sink::Other(w) => w.as_mut(),
        }
    }
}

/// The telemetry sink (or nothing).
pub struct Telemetry {
    out: Option<Sink>,
    path: PathBuf,
    buf: Vec<u8>,
    rotation: Rotation,
    header: Option<Vec<u8>>,
    reopen: Arc<AtomicBool>,
}

impl std::fmt::Debug for Telemetry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Telemetry")
            .field("path", &self.path)
            .field("enabled", &self.out.is_some())
            .field("rotation", &self.rotation)
            .finish()
    }
}

fn open_append(path: &Path) -> io::Result<Sink> {
    let file = OpenOptions::new().create(true).append(true).open(path)?;
    let written = file.metadata()?.len();
    Ok(Sink::File { file, written })
}

/// `FILE.n`.
pub fn rotated(path: &Path, n: u32) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(format!(".{n}"));
    PathBuf::from(s)
}

impl Telemetry {
    /// No telemetry.
    pub fn off() -> Self {
        Telemetry {
            out: None,
            path: PathBuf::new(),
            buf: Vec::new(),
            rotation: Rotation::default(),
            header: None,
            reopen: Arc::new(AtomicBool::new(false)),
        }
    }

    /// Telemetry to `path` (appended; created if missing) or to stdout for `-`; never rotated.
    pub fn open(path: &Path) -> io::Result<Self> {
        Self::open_rotating(path, Rotation::default())
    }

    /// Telemetry to `path`, rotated by size.
    pub fn open_rotating(path: &Path, rotation: Rotation) -> io::Result<Self> {
        let out = if path.as_os_str() == "-" {
            Sink::Other(Box::new(io::stdout()))
        } else {
            open_append(path)?
        };
        let mut t = Self::off();
        t.out = Some(out);
        t.path = path.to_owned();
        t.buf.reserve(1024);
        t.rotation = rotation;
        Ok(t)
    }

    /// Telemetry to any writer (tests).
    pub fn to_writer(out: Box<dyn Write + Send>, name: &Path) -> Self {
        let mut t = Self::off();
        t.out = Some(Sink::Other(out));
        t.path = name.to_owned();
        t
    }

    /// True when lines are written somewhere.
    pub fn is_on(&self) -> bool {
        self.out.is_some()
    }

    /// Where lines go.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Setting this flag makes the next write close and reopen the file (SIGHUP, after
    /// logrotate moved it away).
    pub fn reopen_flag(&self) -> Arc<AtomicBool> {
        self.reopen.clone()
    }

    fn reopen_now(&mut self) -> io::Result<()> {
        if let Some(Sink::File { .. }) = &self.out {
            self.out = Some(open_append(&self.path)?);
            tracing::info!("telemetry {} reopened", self.path.display());
            if let Some(h) = self.header.clone() {
                self.write_raw(&h)?;
            }
        }
        Ok(())
    }

    fn rotate(&mut self) -> io::Result<()> {
        // Close the file before renaming it.
        self.out = None;
        let keep = self.rotation.keep;
        if keep == 0 {
            std::fs::remove_file(&self.path)?;
        } else {
            let _ = std::fs::remove_file(rotated(&self.path, keep));
            for n in (1..keep).rev() {
                let from = rotated(&self.path, n);
                if from.exists() {
                    std::fs::rename(&from, rotated(&self.path, n + 1))?;
                }
            }
            std::fs::rename(&self.path, rotated(&self.path, 1))?;
        }
        self.out = Some(open_append(&self.path)?);
        // Every file starts with the session header.
        if let Some(h) = self.header.clone() {
            self.write_raw(&h)?;
        }
        Ok(())
    }

    fn write_raw(&mut self, line: &[u8]) -> io::Result<()> {
        let Some(out) = self.out.as_mut() else {
            return Ok(());
        };
        let w = out.writer();
        w.write_all(line)?;
        w.flush()?;
        if let Sink::File { written, .. } = out {
            *written += line.len() as u64;
        }
        Ok(())
    }

    fn write_value<T: Serialize>(&mut self, v: &T) -> io::Result<()> {
        if self.out.is_none() {
            return Ok(());
        }
        if self.reopen.swap(false, Ordering::Relaxed) {
            self.reopen_now()?;
        }
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        serde_json::to_writer(&mut buf, v).map_err(io::Error::other)?;
        buf.push(b'\n');
        let r = self.write_raw(&buf);
        self.buf = buf;
        r?;
        if let (Some(Sink::File { written, .. }), Some(max)) = (&self.out, self.rotation.max_bytes)
            && *written >= max
        {
            self.rotate()?;
        }
        Ok(())
    }

    /// Write the session header (the first line of the session, and of every rotated file).
    pub fn session(&mut self, header: &SessionHeader) -> io::Result<()> {
        if self.out.is_none() {
            return Ok(());
        }
        let mut line = serde_json::to_vec(&SessionLine {
            kind: "session",
            header,
        })
        .map_err(io::Error::other)?;
        line.push(b'\n');
        self.header = Some(line.clone());
        self.write_raw(&line)
    }

    /// Write one cycle line and flush it.
    pub fn cycle(&mut self, rec: &CycleRecord<'_>) -> io::Result<()> {
        self.write_value(&CycleLine::from_record(rec))
    }

    /// Write one run summary line (`"kind":"run"`) and flush it; `stamp_ns` is the session
    /// clock's time, `pose` the robot's final pose on the simulator.
    pub fn run(
        &mut self,
        summary: &RunSummary,
        stamp_ns: u64,
        pose: Option<Planar>,
    ) -> io::Result<()> {
        self.write_value(&RunLine {
            kind: "run",
            time: rfc3339(stamp_ns),
            summary,
            pose,
        })
    }

    /// Flush whatever the writer buffers.
    pub fn flush(&mut self) -> io::Result<()> {
        match self.out.as_mut() {
            Some(o) => o.writer().flush(),
            None => Ok(()),
        }
    }
}

/// The telemetry file as one sink of the loop: a cycle line per record, a run line per run
/// end (with the robot's final pose on the simulator).
impl record::Sink for Telemetry {
    fn name(&self) -> String {
        format!("telemetry {}", self.path().display())
    }
    fn wants_pose(&self) -> bool {
        true
    }
    fn cycle(&mut self, rec: &CycleRecord<'_>) -> Result<(), SinkError> {
        Telemetry::cycle(self, rec).map_err(Into::into)
    }
    fn run_end(&mut self, end: &RunEnd<'_>) -> Result<(), SinkError> {
        self.run(end.summary, end.stamp_ns, end.robot)
            .map_err(Into::into)
    }
    fn flush(&mut self) -> Result<(), SinkError> {
        Telemetry::flush(self).map_err(Into::into)
    }
}

/// How much of a file's end [`last_run`] reads.
const TAIL: u64 = 1 << 20;

/// The highest run number in the last lines of a telemetry file, or of its newest rotated
/// file when the current one has none yet. `None`: no run recorded (or no file, or `-`).
pub fn last_run(path: &Path) -> Option<u32> {
    if path.as_os_str() == "-" {
        return None;
    }
    last_run_in(path).or_else(|| last_run_in(&rotated(path, 1)))
}

fn last_run_in(path: &Path) -> Option<u32> {
    let mut f = File::open(path).ok()?;
    let len = f.metadata().ok()?.len();
    f.seek(SeekFrom::Start(len.saturating_sub(TAIL))).ok()?;
    let mut tail = Vec::new();
    f.take(TAIL).read_to_end(&mut tail).ok()?;
    // Lines may be cut at the start of the window or torn at the end (kill -9): only whole
    // lines that parse count.
    tail.split(|&b| b == b'\n')
        .rev()
        .filter_map(|l| serde_json::from_slice::<serde_json::Value>(l).ok())
        .filter(|v| v["kind"] == "cycle" || v["kind"] == "run")
        .filter_map(|v| v["run"].as_u64())
        .map(|r| u32::try_from(r).unwrap_or(u32::MAX))
        .take(64)
        .max()
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;
    use crate::daemon::io::PilotStep;
    use crate::frame::SensorFrame;
    use crate::observe::{ArenaPose, ExchangeTimings};
    use crate::runs::Outcome;

    fn header() -> SessionHeader {
        SessionHeader {
            schema: TELEMETRY_SCHEMA,
            epuckd: "0",
            start: rfc3339(0),
            start_ns: 0,
            robot: "epuck1".into(),
            link: "sim:pen".into(),
            firmware: None,
            system: "sie".into(),
            seeds: Some("seeds.json".into()),
            seeds_digest: Some("00".into()),
            config_digest: "11".into(),
            seed: 1,
            first_run: 1,
        }
    }

    fn write_cycle(t: &mut Telemetry, run: u32, cycle: u64, pose: Option<&ArenaPose>) {
        let frame = SensorFrame {
            proximity: [1, 2, 3, 4, 5, 6, 7, 8],
            ..SensorFrame::default()
        };
        let step = PilotStep {
            antigen: Some(0),
            alpha: Some(1),
            beta: Some(0),
            p: vec![0.5, 0.25],
            concentration: vec![12.5, 12.5],
            score: Some(0.01),
            ..PilotStep::default()
        };
        t.cycle(&CycleRecord {
            run,
            cycle,
            run_time: Duration::from_millis(192 * cycle),
            stamp_ns: 1_797_292_800_000_000_000 + cycle * 192_000_000,
            frame: &frame,
            step: &step,
            matrices: None,
            collisions: 0,
            timings: ExchangeTimings::default(),
            pose,
            link: Default::default(),
        })
        .unwrap();
    }

    fn lines(path: &Path) -> Vec<serde_json::Value> {
        std::fs::read_to_string(path)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect()
    }

    #[test]
    fn header_then_cycles_then_runs_appended() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.jsonl");
        let pose = ArenaPose {
            robot: Planar {
                x: 0.1,
                y: 0.2,
                heading: 0.3,
            },
            wanderers: vec![],
        };
        {
            let mut t = Telemetry::open(&path).unwrap();
            t.session(&header()).unwrap();
            write_cycle(&mut t, 1, 3, Some(&pose));
            // Nothing is buffered: the file holds the line before the writer is dropped.
            assert_eq!(std::fs::read_to_string(&path).unwrap().lines().count(), 2);
            std::mem::forget(t);
        }
        let mut t = Telemetry::open(&path).unwrap();
        let s = crate::runs::RunTracker::new(Default::default(), 1).summary(Outcome::Found);
        t.run(&s, 0, None).unwrap();
        let l = lines(&path);
        assert_eq!(l.len(), 3);
        assert_eq!(l[0]["kind"], "session");
        assert_eq!(l[0]["schema"], TELEMETRY_SCHEMA);
        assert_eq!(l[0]["link"], "sim:pen");
        assert_eq!(l[1]["kind"], "cycle");
        assert_eq!(l[1]["time"], "2026-12-15T00:00:00.576Z");
        assert_eq!(l[1]["alpha"], 1);
        assert_eq!(l[1]["p"][1], 0.25);
        assert_eq!(l[1]["proximity"][7], 8);
        assert_eq!(l[1]["pose"]["x"], 0.1);
        assert_eq!(l[2]["kind"], "run");
        assert_eq!(l[2]["outcome"], "found");
        assert_eq!(l[2]["time"], "1970-01-01T00:00:00.000Z");
        assert!(l[2].get("pose").is_none(), "no pose off the simulator");
        assert_eq!(last_run(&path), Some(1));
    }

    #[test]
    fn rotation_by_size_keeps_n_files_each_with_the_header() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.jsonl");
        let rot = Rotation {
            max_bytes: Some(2_000),
            keep: 2,
        };
        let mut t = Telemetry::open_rotating(&path, rot).unwrap();
        t.session(&header()).unwrap();
        for c in 0..40 {
            write_cycle(&mut t, 7, c, None);
        }
        assert!(rotated(&path, 1).exists());
        assert!(rotated(&path, 2).exists());
        assert!(!rotated(&path, 3).exists(), "only two rotated files kept");
        let mut cycles = Vec::new();
        for p in [rotated(&path, 2), rotated(&path, 1), path.clone()] {
            let l = lines(&p);
            assert_eq!(l[0]["kind"], "session", "{}", p.display());
            // Each file stays near the limit (one line over at most).
            assert!(std::fs::metadata(&p).unwrap().len() < 2_000 + 600);
            cycles.extend(l[1..].iter().map(|v| v["cycle"].as_u64().unwrap()));
        }
        // The newest cycles, in order, none lost inside the kept files.
        assert!(cycles.windows(2).all(|w| w[1] == w[0] + 1), "{cycles:?}");
        assert_eq!(*cycles.last().unwrap(), 39);
        // Straight after a rotation the current file has only the header: the run number
        // comes from FILE.1.
        assert_eq!(last_run(&path), Some(7));
    }

    #[test]
    fn reopen_after_the_file_was_moved_away() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.jsonl");
        let mut t = Telemetry::open(&path).unwrap();
        t.session(&header()).unwrap();
        write_cycle(&mut t, 1, 0, None);
        // logrotate: rename, then SIGHUP.
        std::fs::rename(&path, dir.path().join("old.jsonl")).unwrap();
        write_cycle(&mut t, 1, 1, None);
        t.reopen_flag().store(true, Ordering::Relaxed);
        write_cycle(&mut t, 1, 2, None);
        let old = lines(&dir.path().join("old.jsonl"));
        assert_eq!(old.len(), 3, "written to the moved file until the reopen");
        let new = lines(&path);
        assert_eq!(new[0]["kind"], "session");
        assert_eq!(new[1]["cycle"], 2);
    }

    #[test]
    fn last_run_ignores_a_torn_last_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.jsonl");
        std::fs::write(
            &path,
            "{\"kind\":\"cycle\",\"run\":4}\n{\"kind\":\"run\",\"run\":5}\n{\"kind\":\"cycle\",\"ru",
        )
        .unwrap();
        assert_eq!(last_run(&path), Some(5));
        assert_eq!(last_run(&dir.path().join("missing")), None);
        assert_eq!(last_run(Path::new("-")), None);
    }

    #[test]
    fn a_non_finite_number_is_never_written_the_last_good_one_is() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.jsonl");
        let mut sinks = crate::record::Sinks::new().with(Box::new(Telemetry::open(&path).unwrap()));
        let frame = SensorFrame::default();
        for (cycle, p1, latency) in [(0, 0.25, 2.0), (1, f64::NAN, f64::INFINITY)] {
            let step = PilotStep {
                p: vec![0.5, p1],
                concentration: vec![1.0, 1.0],
                ..PilotStep::default()
            };
            sinks.cycle(&CycleRecord {
                run: 1,
                cycle,
                run_time: Duration::ZERO,
                stamp_ns: 0,
                frame: &frame,
                step: &step,
                matrices: None,
                collisions: 0,
                timings: ExchangeTimings {
                    latency_ms: latency,
                    ..ExchangeTimings::default()
                },
                pose: None,
                link: Default::default(),
            });
        }
        let text = std::fs::read_to_string(&path).unwrap();
        // serde_json would have written `null` for the NaN and the infinity.
        assert!(
            !text.contains("[0.5,null]") && !text.contains("\"latency_ms\":null"),
            "{text}"
        );
        let l = lines(&path);
        assert_eq!(l[1]["p"][1], 0.25);
        assert_eq!(l[1]["latency_ms"], 2.0);
        assert_eq!(sinks.non_finite_fields(), ["p", "timings.latency_ms"]);
    }
}
