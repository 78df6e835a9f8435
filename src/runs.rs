//! Run bookkeeping (paper §6.4): how long a run lasted, how many collisions it had, how it
//! ended, its solution quality (eq 14) and its idiotypic difference rate.

use std::fmt;
use std::time::Duration;

use serde::{Deserialize, Serialize};

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The stop test fired: three consecutive frames with more than 40 blue pixels (§6.4).
    Found,
    /// Failure: the run reached the time cap (4000 s).
    TimeCap,
    /// Failure: the run reached the collision cap (100).
    CollisionCap,
    /// The daemon was stopped (signal) before the run ended; not counted in the totals.
    Interrupted,
}

impl Outcome {
    /// True for the two failure outcomes of §6.4.
    pub const fn is_failure(self) -> bool {
        matches!(self, Outcome::TimeCap | Outcome::CollisionCap)
    }

    /// The name used in summary lines and JSON.
    pub const fn name(self) -> &'static str {
        match self {
            Outcome::Found => "found",
            Outcome::TimeCap => "time_cap",
            Outcome::CollisionCap => "collision_cap",
            Outcome::Interrupted => "interrupted",
        }
    }
}

/// The caps and weights that end and score a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunLimits {
    /// Time cap (§6.4: 4000 s).
    pub max_time: Duration,
    /// Collision cap (§6.4: 100).
    pub max_collisions: u32,
    /// Collision = rising edge of max(IR) ≥ this (2400).
    pub collision_threshold: u16,
    /// ρ of eq 14 (8).
    pub rho: f64,
}

impl Default for RunLimits {
    fn default() -> Self {
        RunLimits {
            max_time: Duration::from_secs(4000),
            max_collisions: 100,
            collision_threshold: 2400,
            rho: 8.0,
        }
    }
}

/// Solution quality of one run, eq 14: q = (T + ρ·C) / 2, T in seconds.
pub fn solution_quality(t_s: f64, collisions: u32, rho: f64) -> f64 {
    (t_s + rho * f64::from(collisions)) / 2.0
}

/// One finished run, as printed and saved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// 1-based run number (continues across restarts when a state file is used).
    pub run: u32,
    /// Task time T in seconds.
    pub t_s: f64,
    /// Collisions C (rising edges of max(IR) ≥ threshold).
    pub collisions: u32,
    /// Solution quality q = (T + ρC)/2 (eq 14).
    pub q: f64,
    /// How the run ended.
    pub outcome: Outcome,
    /// Share of cycles where the idiotypic winner β differed from the first-stage winner α.
    pub idiotypic_difference_rate: f64,
    /// Control cycles in the run.
    pub cycles: u64,
    /// Deadlines missed by the loop during the run.
    pub missed_ticks: u64,
    /// Link faults (each followed by a reconnect) during the run.
    pub link_faults: u32,
    /// Seconds the link was down (from a failed cycle to the link back) during the run.
    #[serde(default)]
    pub link_down_s: f64,
    /// Simulator only: physical contacts (ground truth, next to C as the robot counts them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contacts: Option<u32>,
}

impl fmt::Display for RunSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "run {} {}: T={:.1} s C={} q={:.1} idiotypic_difference_rate={:.1}% cycles={} missed_ticks={} link_faults={} link_down_s={:.1}",
            self.run,
            self.outcome.name(),
            self.t_s,
            self.collisions,
            self.q,
            100.0 * self.idiotypic_difference_rate,
            self.cycles,
            self.missed_ticks,
            self.link_faults,
            self.link_down_s
        )?;
        if let Some(c) = self.contacts {
            write!(f, " contacts={c}")?;
        }
        Ok(())
    }
}

/// What one control cycle contributes to the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleObservation {
    /// Time since the start of the run.
    pub elapsed: Duration,
    /// max(IR proximity) this cycle.
    pub max_proximity: u16,
    /// The stop test fired this cycle.
    pub found: bool,
    /// α ≠ β this cycle (an idiotypic difference).
    pub idiotypic_difference: bool,
}

/// Accumulates one run's T, C and difference count, and says when the run is over.
#[derive(Debug, Clone)]
pub struct RunTracker {
    limits: RunLimits,
    run: u32,
    elapsed: Duration,
    collisions: u32,
    above: bool,
    cycles: u64,
    differences: u64,
    missed_ticks: u64,
    link_faults: u32,
    link_down: std::time::Duration,
}

impl RunTracker {
    /// A fresh run numbered `run` (1-based).
    pub fn new(limits: RunLimits, run: u32) -> Self {
        RunTracker {
            limits,
            run,
            elapsed: Duration::ZERO,
            collisions: 0,
            above: false,
            cycles: 0,
            differences: 0,
            missed_ticks: 0,
            link_faults: 0,
            link_down: std::time::Duration::ZERO,
        }
    }

    /// The run number.
    pub fn run(&self) -> u32 {
        self.run
    }

    /// Collisions so far.
    pub fn collisions(&self) -> u32 {
        self.collisions
    }

    /// Cycles so far.
    pub fn cycles(&self) -> u64 {
        self.cycles
    }

    /// Count `n` missed deadlines.
    pub fn add_missed_ticks(&mut self, n: u64) {
        self.missed_ticks += n;
    }

    /// Add time the link was down.
    pub fn add_link_down(&mut self, d: std::time::Duration) {
        self.link_down += d;
    }

    /// Count one link fault.
    pub fn add_link_fault(&mut self) {
        self.link_faults += 1;
    }

    /// Account for one cycle; `Some(outcome)` when the run ends with it.
    pub fn observe(&mut self, o: CycleObservation) -> Option<Outcome> {
        self.cycles += 1;
        self.elapsed = o.elapsed;
        let above = o.max_proximity >= self.limits.collision_threshold;
        if above && !self.above {
            self.collisions += 1;
        }
        self.above = above;
        if o.idiotypic_difference {
            self.differences += 1;
        }
        if o.found {
            Some(Outcome::Found)
        } else if self.collisions >= self.limits.max_collisions {
            Some(Outcome::CollisionCap)
        } else if self.elapsed >= self.limits.max_time {
            Some(Outcome::TimeCap)
        } else {
            None
        }
    }

    /// The summary of the run so far, ended with `outcome`.
    pub fn summary(&self, outcome: Outcome) -> RunSummary {
        let t_s = self.elapsed.as_micros() as f64 / 1e6;
        RunSummary {
            run: self.run,
            t_s,
            collisions: self.collisions,
            q: solution_quality(t_s, self.collisions, self.limits.rho),
            outcome,
            idiotypic_difference_rate: if self.cycles == 0 {
                0.0
            } else {
                self.differences as f64 / self.cycles as f64
            },
            cycles: self.cycles,
            missed_ticks: self.missed_ticks,
            link_faults: self.link_faults,
            link_down_s: self.link_down.as_secs_f64(),
            contacts: None,
        }
    }
}

/// Totals over finished runs (interrupted runs are not counted).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Totals {
    /// Finished runs.
    pub runs: u32,
    /// Runs that found the target.
    pub found: u32,
    /// Runs that hit the time cap.
    pub time_cap: u32,
    /// Runs that hit the collision cap.
    pub collision_cap: u32,
    /// Sum of T over finished runs (s).
    pub sum_t_s: f64,
    /// Sum of C over finished runs.
    pub sum_collisions: u64,
    /// Sum of q over finished runs.
    pub sum_q: f64,
    /// Sum of the per-run idiotypic difference rates (their mean is the paper's "mean
    /// idiotypic difference rate", §6.4, as it reports every figure as a mean over trials).
    pub sum_difference_rate: f64,
    /// Cycles with α ≠ β over all runs (the pooled rate's numerator; absent in state files
    /// of earlier versions).
    #[serde(default)]
    pub differences: u64,
    /// Cycles over all runs.
    #[serde(default)]
    pub cycles: u64,
}

impl Totals {
    /// Add one run (ignored when interrupted).
    pub fn add(&mut self, s: &RunSummary) {
        match s.outcome {
            Outcome::Interrupted => return,
            Outcome::Found => self.found += 1,
            Outcome::TimeCap => self.time_cap += 1,
            Outcome::CollisionCap => self.collision_cap += 1,
        }
        self.runs += 1;
        self.sum_t_s += s.t_s;
        self.sum_collisions += u64::from(s.collisions);
        self.sum_q += s.q;
        self.sum_difference_rate += s.idiotypic_difference_rate;
        // The run's count of differences, back from its rate (exact: rate = d / cycles).
        self.differences += (s.idiotypic_difference_rate * s.cycles as f64).round() as u64;
        self.cycles += s.cycles;
    }

    /// The difference rate pooled over all cycles of the finished runs (0 without cycles).
    pub fn pooled_difference_rate(&self) -> f64 {
        if self.cycles == 0 {
            0.0
        } else {
            self.differences as f64 / self.cycles as f64
        }
    }

    fn mean(&self, sum: f64) -> f64 {
        if self.runs == 0 {
            0.0
        } else {
            sum / f64::from(self.runs)
        }
    }
}

impl fmt::Display for Totals {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "total: runs={} found={} failures={} (time_cap={} collision_cap={}) mean T={:.1} s mean C={:.2} mean q={:.1} mean idiotypic_difference_rate={:.1}% pooled_idiotypic_difference_rate={:.1}%",
            self.runs,
            self.found,
            self.time_cap + self.collision_cap,
            self.time_cap,
            self.collision_cap,
            self.mean(self.sum_t_s),
            self.mean(self.sum_collisions as f64),
            self.mean(self.sum_q),
            100.0 * self.mean(self.sum_difference_rate),
            100.0 * self.pooled_difference_rate()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(ms: u64, prox: u16) -> CycleObservation {
        CycleObservation {
            elapsed: Duration::from_millis(ms),
            max_proximity: prox,
            found: false,
            idiotypic_difference: false,
        }
    }

    #[test]
    fn eq14_by_hand() {
        // T = 100 s, C = 5, ρ = 8 → q = (100 + 40) / 2 = 70.
        assert_eq!(solution_quality(100.0, 5, 8.0), 70.0);
        assert_eq!(solution_quality(0.0, 0, 8.0), 0.0);
        assert_eq!(solution_quality(4000.0, 100, 8.0), 2400.0);
    }

    #[test]
    fn collisions_are_rising_edges_at_2400() {
        let mut t = RunTracker::new(RunLimits::default(), 1);
        for (i, p) in [0u16, 2399, 2400, 4000, 2400, 100, 2400, 2399, 2400]
            .into_iter()
            .enumerate()
        {
            assert_eq!(t.observe(obs(192 * i as u64, p)), None);
        }
        assert_eq!(t.collisions(), 3);
    }

    #[test]
    fn caps_end_the_run() {
        let limits = RunLimits {
            max_collisions: 2,
            ..RunLimits::default()
        };
        let mut t = RunTracker::new(limits, 1);
        assert_eq!(t.observe(obs(0, 3000)), None);
        assert_eq!(t.observe(obs(192, 0)), None);
        assert_eq!(t.observe(obs(384, 3000)), Some(Outcome::CollisionCap));

        let mut t = RunTracker::new(RunLimits::default(), 1);
        assert_eq!(t.observe(obs(3_999_999, 0)), None);
        assert_eq!(t.observe(obs(4_000_000, 0)), Some(Outcome::TimeCap));
        let s = t.summary(Outcome::TimeCap);
        assert_eq!(s.t_s, 4000.0);
        assert_eq!(s.q, 2000.0);
        assert!(s.outcome.is_failure());
    }

    #[test]
    fn found_and_difference_rate() {
        let mut t = RunTracker::new(RunLimits::default(), 7);
        for i in 0..4 {
            let mut o = obs(192 * i, 0);
            o.idiotypic_difference = i == 1;
            assert_eq!(t.observe(o), None);
        }
        let mut o = obs(192 * 4, 0);
        o.found = true;
        assert_eq!(t.observe(o), Some(Outcome::Found));
        let s = t.summary(Outcome::Found);
        assert_eq!(s.run, 7);
        assert_eq!(s.cycles, 5);
        assert!((s.idiotypic_difference_rate - 0.2).abs() < 1e-12);
        let line = s.to_string();
        assert!(line.starts_with("run 7 found: T=0.8 s C=0 q=0.4"), "{line}");
        assert!(line.contains("idiotypic_difference_rate=20.0%"), "{line}");
    }

    /// The paper's mean rate is the mean over runs; the pooled rate weighs runs by length.
    #[test]
    fn totals_mean_and_pooled_difference_rate() {
        let mut tot = Totals::default();
        for (rate, cycles) in [(0.5, 2), (0.1, 10)] {
            tot.add(&RunSummary {
                run: 1,
                t_s: 1.0,
                collisions: 0,
                q: 0.5,
                outcome: Outcome::Found,
                idiotypic_difference_rate: rate,
                cycles,
                missed_ticks: 0,
                link_faults: 0,
                link_down_s: 0.0,
                contacts: None,
            });
        }
        assert_eq!((tot.differences, tot.cycles), (2, 12));
        let line = tot.to_string();
        assert!(
            line.contains("mean idiotypic_difference_rate=30.0%"),
            "{line}"
        );
        assert!(
            line.contains("pooled_idiotypic_difference_rate=16.7%"),
            "{line}"
        );
    }

    #[test]
    fn totals_skip_interrupted_runs() {
        let mut tot = Totals::default();
        let mk = |outcome, t_s, c| RunSummary {
            run: 1,
            t_s,
            collisions: c,
            q: solution_quality(t_s, c, 8.0),
            outcome,
            idiotypic_difference_rate: 0.2,
            cycles: 1,
            missed_ticks: 0,
            link_faults: 0,
            link_down_s: 0.0,
            contacts: None,
        };
        tot.add(&mk(Outcome::Found, 100.0, 2));
        tot.add(&mk(Outcome::TimeCap, 4000.0, 10));
        tot.add(&mk(Outcome::Interrupted, 5.0, 0));
        assert_eq!(tot.runs, 2);
        assert_eq!(tot.found, 1);
        assert_eq!(tot.time_cap, 1);
        let line = tot.to_string();
        assert!(line.contains("mean T=2050.0 s"), "{line}");
        assert!(line.contains("mean C=6.00"), "{line}");
    }
}
