//! Telemetry: one JSON object per control cycle, one line each, flushed per line so a
//! `kill -9` loses nothing already written. A file is opened for appending (a restarted
//! daemon continues the same file); `-` writes to stdout.

use std::fs::OpenOptions;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::runs::RunSummary;
use crate::observe::CycleRecord;

/// One control cycle as written to the telemetry file.
///
/// `p` and `concentration` are the paratope values P_{i,m} (eq 4, 6) and concentrations
/// C_{i,m} (eq 8) of the antibodies of every set i that match the presenting antigen m.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleLine<'a> {
    /// `"cycle"`, to tell cycle lines from run lines.
    pub kind: &'static str,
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
}

impl<'a> CycleLine<'a> {
    /// The line for one cycle as the observers see it.
    pub fn from_record(rec: &CycleRecord<'a>) -> Self {
        CycleLine {
            kind: "cycle",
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
        }
    }
}

/// A finished run, written to the telemetry as well.
#[derive(Debug, Clone, Serialize)]
struct RunLine<'a> {
    kind: &'static str,
    #[serde(flatten)]
    summary: &'a RunSummary,
}

/// The telemetry sink (or nothing).
pub struct Telemetry {
    out: Option<Box<dyn Write + Send>>,
    path: PathBuf,
    buf: Vec<u8>,
}

impl std::fmt::Debug for Telemetry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Telemetry")
            .field("path", &self.path)
            .field("enabled", &self.out.is_some())
            .finish()
    }
}

impl Telemetry {
    /// No telemetry.
    pub fn off() -> Self {
        Telemetry {
            out: None,
            path: PathBuf::new(),
            buf: Vec::new(),
        }
    }

    /// Telemetry to `path` (appended; created if missing) or to stdout for `-`.
    pub fn open(path: &Path) -> io::Result<Self> {
        let out: Box<dyn Write + Send> = if path.as_os_str() == "-" {
            Box::new(io::stdout())
        } else {
            Box::new(OpenOptions::new().create(true).append(true).open(path)?)
        };
        Ok(Self::to_writer(out, path))
    }

    /// Telemetry to any writer (tests).
    pub fn to_writer(out: Box<dyn Write + Send>, name: &Path) -> Self {
        Telemetry {
            out: Some(out),
            path: name.to_owned(),
            buf: Vec::with_capacity(1024),
        }
    }

    /// True when lines are written somewhere.
    pub fn is_on(&self) -> bool {
        self.out.is_some()
    }

    /// Where lines go.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn write_value<T: Serialize>(&mut self, v: &T) -> io::Result<()> {
        let Some(out) = self.out.as_mut() else {
            return Ok(());
        };
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, v).map_err(io::Error::other)?;
        self.buf.push(b'\n');
        out.write_all(&self.buf)?;
        out.flush()
    }

    /// Write one cycle line and flush it.
    pub fn cycle(&mut self, rec: &CycleRecord<'_>) -> io::Result<()> {
        self.write_value(&CycleLine::from_record(rec))
    }

    /// Write one run summary line (`"kind":"run"`) and flush it.
    pub fn run(&mut self, summary: &RunSummary) -> io::Result<()> {
        self.write_value(&RunLine {
            kind: "run",
            summary,
        })
    }

    /// Flush whatever the writer buffers.
    pub fn flush(&mut self) -> io::Result<()> {
        match self.out.as_mut() {
            Some(o) => o.flush(),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::runs::Outcome;

    #[test]
    fn one_json_line_per_cycle_appended() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.jsonl");
        let p = [0.5, 0.25];
        let c = [12.5, 12.5];
        let line = CycleLine {
            kind: "cycle",
            run: 1,
            cycle: 3,
            t: 0.576,
            antigen: Some(0),
            alpha: Some(1),
            beta: Some(0),
            left: 300,
            right: -300,
            proximity: [1, 2, 3, 4, 5, 6, 7, 8],
            camera: true,
            p: &p,
            concentration: &c,
            score: Some(0.01),
            collisions: 0,
            latency_ms: 3.5,
        };
        {
            let mut t = Telemetry::open(&path).unwrap();
            t.write_value(&line).unwrap();
            // Nothing is buffered: the file holds the line before the writer is dropped.
            let text = std::fs::read_to_string(&path).unwrap();
            assert_eq!(text.lines().count(), 1);
            std::mem::forget(t);
        }
        let mut t = Telemetry::open(&path).unwrap();
        let s = crate::daemon::runs::RunTracker::new(Default::default(), 1).summary(Outcome::Found);
        t.run(&s).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<serde_json::Value> = text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(lines.len(), 2);
        assert_eq!(lines[0]["kind"], "cycle");
        assert_eq!(lines[0]["alpha"], 1);
        assert_eq!(lines[0]["p"][1], 0.25);
        assert_eq!(lines[0]["proximity"][7], 8);
        assert_eq!(lines[1]["kind"], "run");
        assert_eq!(lines[1]["outcome"], "found");
    }
}
