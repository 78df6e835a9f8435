//! The heartbeat: every N seconds (`[daemon] heartbeat_s`, default 30; 0 = off) one INFO
//! line, so `journalctl -f` shows a live robot between "run N starts" and its summary:
//!
//! ```text
//! heartbeat: run 3, 61.4 s, 320 cycles, antigens [0:12 3:101 6:207], collisions 2, α 4 β 1, difference rate 0.084
//! ```
//!
//! Counts are for the current run; the difference rate is the fraction of its cycles with
//! α ≠ β (§6.4). Time is the loop's clock (tokio), so it follows virtual time under `--fast`.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::time::Duration;

use tokio::time::Instant;

use crate::record::CycleRecord;

/// Per-run counters and the next due time.
#[derive(Debug, Clone)]
pub struct Heartbeat {
    every: Option<Duration>,
    next: Option<Instant>,
    run: u32,
    cycles: u64,
    antigens: BTreeMap<u8, u64>,
    differences: u64,
    chosen: u64,
    collisions: u32,
    alpha: Option<u8>,
    beta: Option<u8>,
    run_time: Duration,
}

impl Heartbeat {
    /// A heartbeat every `every` (`None` or zero: never).
    pub fn new(every: Option<Duration>) -> Self {
        Heartbeat {
            every: every.filter(|d| !d.is_zero()),
            next: None,
            run: 0,
            cycles: 0,
            antigens: BTreeMap::new(),
            differences: 0,
            chosen: 0,
            collisions: 0,
            alpha: None,
            beta: None,
            run_time: Duration::ZERO,
        }
    }

    /// Count one cycle; the heartbeat line when one is due.
    pub fn observe(&mut self, rec: &CycleRecord<'_>) -> Option<String> {
        let every = self.every?;
        if rec.run != self.run {
            self.run = rec.run;
            self.cycles = 0;
            self.antigens.clear();
            self.differences = 0;
            self.chosen = 0;
        }
        self.cycles += 1;
        if let Some(a) = rec.step.antigen {
            *self.antigens.entry(a).or_default() += 1;
        }
        if let (Some(a), Some(b)) = (rec.step.alpha, rec.step.beta) {
            self.chosen += 1;
            if a != b {
                self.differences += 1;
            }
        }
        self.alpha = rec.step.alpha;
        self.beta = rec.step.beta;
        self.collisions = rec.collisions;
        self.run_time = rec.run_time;
        let now = Instant::now();
        let next = *self.next.get_or_insert(now + every);
        if now < next {
            return None;
        }
        // The next beat on the original grid, skipping beats missed while the link was down.
        let mut n = next + every;
        while n <= now {
            n += every;
        }
        self.next = Some(n);
        Some(self.line())
    }

    /// The line as it is logged.
    pub fn line(&self) -> String {
        let mut hist = String::new();
        for (i, (a, n)) in self.antigens.iter().enumerate() {
            if i > 0 {
                hist.push(' ');
            }
            let _ = write!(hist, "{a}:{n}");
        }
        let opt = |v: Option<u8>| v.map_or_else(|| "-".to_owned(), |x| x.to_string());
        let rate = if self.chosen > 0 {
            format!("{:.3}", self.differences as f64 / self.chosen as f64)
        } else {
            "-".to_owned()
        };
        format!(
            "heartbeat: run {}, {:.1} s, {} cycles, antigens [{hist}], collisions {}, α {} β {}, difference rate {rate}",
            self.run,
            self.run_time.as_secs_f64(),
            self.cycles,
            self.collisions,
            opt(self.alpha),
            opt(self.beta),
        )
    }
}

/// The heartbeat as a sink: its line goes to the log at INFO.
impl crate::record::Sink for Heartbeat {
    fn name(&self) -> String {
        "heartbeat".into()
    }
    fn cycle(&mut self, rec: &CycleRecord<'_>) -> Result<(), crate::record::SinkError> {
        if let Some(line) = self.observe(rec) {
            tracing::info!("{line}");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::io::PilotStep;
    use crate::frame::SensorFrame;
    use crate::observe::ExchangeTimings;

    fn rec<'a>(frame: &'a SensorFrame, step: &'a PilotStep, cycle: u64) -> CycleRecord<'a> {
        CycleRecord {
            run: 2,
            cycle,
            run_time: Duration::from_millis(192 * cycle),
            stamp_ns: 0,
            frame,
            step,
            matrices: None,
            collisions: 1,
            timings: ExchangeTimings::default(),
            pose: None,
            link: Default::default(),
        }
    }

    #[tokio::test(start_paused = true)]
    async fn one_line_per_interval_with_the_counts() {
        let frame = SensorFrame::default();
        let same = PilotStep {
            antigen: Some(3),
            alpha: Some(1),
            beta: Some(1),
            ..PilotStep::default()
        };
        let diff = PilotStep {
            antigen: Some(0),
            alpha: Some(1),
            beta: Some(4),
            ..PilotStep::default()
        };
        let mut h = Heartbeat::new(Some(Duration::from_secs(1)));
        let mut lines = Vec::new();
        for c in 0..12u64 {
            let step = if c % 4 == 0 { &diff } else { &same };
            if let Some(l) = h.observe(&rec(&frame, step, c)) {
                lines.push(l);
            }
            tokio::time::advance(Duration::from_millis(192)).await;
        }
        // 12 cycles, the last at 2.112 s: beats at 1 s (cycle 6) and 2 s (cycle 11).
        assert_eq!(lines.len(), 2, "{lines:?}");
        assert!(lines[0].starts_with("heartbeat: run 2, "), "{}", lines[0]);
        // At the first beat (cycle 6): antigen 0 at cycles 0 and 4, antigen 3 five times.
        assert!(lines[0].contains("7 cycles"), "{}", lines[0]);
        assert!(lines[0].contains("antigens [0:2 3:5]"), "{}", lines[0]);
        assert!(lines[0].contains("difference rate 0.286"), "{}", lines[0]);
        assert!(lines[0].contains("α 1 β 1"), "{}", lines[0]);
    }

    #[test]
    fn off_when_zero() {
        let frame = SensorFrame::default();
        let step = PilotStep::default();
        let mut h = Heartbeat::new(Some(Duration::ZERO));
        assert!(h.observe(&rec(&frame, &step, 0)).is_none());
    }
}
