//! Task time, absolute fitness (eq 2), relative fitness (eq 1) and solution quality (§6.1).

use serde::{Deserialize, Serialize};

use super::error::GaError;
use super::knobs::{FailureTime, GaKnobs};

/// What the supervisor reports about one evaluation run (paper §4.2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunOutcome {
    /// True when the robot crossed the finish line within the time limit.
    pub finished: bool,
    /// Simulated seconds until the finish line, or until the run was stopped.
    pub time_s: f64,
    /// Doors passed (0, 1 or 2 in world1 and world2).
    pub doors_passed: u32,
    /// Collisions counted during the run (`^L C`).
    pub collisions: u32,
}

impl RunOutcome {
    /// The task time `^L T` of this run: the time to the finish line, or for a failure the
    /// time limit plus (or only) the door penalty of §4.2 — 1000 s for no door, 750 s for one
    /// door, 500 s for two or more.
    pub fn task_time(&self, knobs: &GaKnobs) -> f64 {
        if self.finished {
            return self.time_s;
        }
        let idx = (self.doors_passed as usize).min(knobs.door_penalties_s.len() - 1);
        let penalty = knobs.door_penalties_s[idx];
        match knobs.failure_time {
            FailureTime::LimitPlusPenalty => knobs.time_limit_s + penalty,
            FailureTime::PenaltyOnly => penalty,
        }
    }

    /// Absolute fitness `^L f = ^L T + ρ ^L C` (eq 2) with `ρ = knobs.rho` (1 in the LTL).
    pub fn absolute_fitness(&self, knobs: &GaKnobs) -> f64 {
        absolute_fitness(self.task_time(knobs), f64::from(self.collisions), knobs.rho)
    }
}

/// Absolute fitness, eq 2: `f = T + ρ C`. Lower is better.
pub fn absolute_fitness(task_time: f64, collisions: f64, rho: f64) -> f64 {
    task_time + rho * collisions
}

/// Solution quality `^L q = (T + 8 C) / 2` (§6.1): half of eq 2 with `ρ = 8`.
pub fn solution_quality(task_time: f64, collisions: f64) -> f64 {
    absolute_fitness(task_time, collisions, 8.0) / 2.0
}

/// Relative fitness, eq 1: `μ_i = 1 / (f_i Σ_k 1/f_k)`. The values sum to 1 and a lower
/// absolute fitness gives a higher relative fitness.
///
/// Every `f_i` must be finite and positive; otherwise the error names the index and value.
pub fn relative_fitness(absolute: &[f64]) -> Result<Vec<f64>, GaError> {
    if absolute.is_empty() {
        return Err(GaError::EmptyPopulation);
    }
    for (index, &value) in absolute.iter().enumerate() {
        if !(value.is_finite() && value > 0.0) {
            return Err(GaError::BadFitness { index, value });
        }
    }
    let inv_sum: f64 = absolute.iter().map(|f| 1.0 / f).sum();
    Ok(absolute.iter().map(|f| 1.0 / (f * inv_sum)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn knobs() -> GaKnobs {
        GaKnobs::default()
    }

    #[test]
    fn eq1_hand_computed() {
        // f = [100, 200, 400]: Σ 1/f = 0.01 + 0.005 + 0.0025 = 0.0175
        let mu = relative_fitness(&[100.0, 200.0, 400.0]).unwrap();
        let expect = [1.0 / 1.75, 1.0 / 3.5, 1.0 / 7.0];
        for (m, e) in mu.iter().zip(expect) {
            assert!((m - e).abs() < 1e-12, "{m} vs {e}");
        }
        assert!((mu.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // Equal fitness: equal shares.
        let mu = relative_fitness(&[300.0; 5]).unwrap();
        assert!(mu.iter().all(|m| (m - 0.2).abs() < 1e-12));
    }

    #[test]
    fn eq1_rejects_non_positive() {
        assert!(matches!(
            relative_fitness(&[1.0, 0.0]),
            Err(GaError::BadFitness { index: 1, .. })
        ));
        assert!(matches!(
            relative_fitness(&[f64::NAN]),
            Err(GaError::BadFitness { index: 0, .. })
        ));
        assert!(matches!(
            relative_fitness(&[]),
            Err(GaError::EmptyPopulation)
        ));
    }

    #[test]
    fn eq2_and_quality() {
        assert_eq!(absolute_fitness(312.0, 21.0, 1.0), 333.0);
        assert_eq!(absolute_fitness(312.0, 21.0, 8.0), 480.0);
        assert_eq!(solution_quality(312.0, 21.0), 240.0);
    }

    #[test]
    fn failure_penalties() {
        let k = knobs();
        let run = |finished, doors| RunOutcome {
            finished,
            time_s: 1250.0,
            doors_passed: doors,
            collisions: 7,
        };
        assert_eq!(run(false, 0).task_time(&k), 2250.0);
        assert_eq!(run(false, 1).task_time(&k), 2000.0);
        assert_eq!(run(false, 2).task_time(&k), 1750.0);
        assert_eq!(run(false, 3).task_time(&k), 1750.0);
        assert_eq!(run(false, 1).absolute_fitness(&k), 2007.0);
        let ok = RunOutcome {
            finished: true,
            time_s: 301.5,
            doors_passed: 2,
            collisions: 4,
        };
        assert_eq!(ok.task_time(&k), 301.5);
        assert_eq!(ok.absolute_fitness(&k), 305.5);
        let lit = GaKnobs {
            failure_time: FailureTime::PenaltyOnly,
            ..knobs()
        };
        assert_eq!(run(false, 0).task_time(&lit), 1000.0);
        assert_eq!(run(false, 1).task_time(&lit), 750.0);
        assert_eq!(run(false, 2).task_time(&lit), 500.0);
    }
}
