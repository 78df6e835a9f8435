//! The GA's knobs (paper §4.2–4.4, §6.1, and docs/algorithm.md §5 where the paper is
//! silent) and the seed derivation every random stream of the GA comes from.

use serde::{Deserialize, Serialize};

use super::error::GaError;
use super::stopping::Tolerance;

/// How a failed evaluation run's task time `T` is formed (docs/algorithm.md §5.6, decision 13).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FailureTime {
    /// `T = time limit + penalty` (2250 / 2000 / 1750 s for 0 / 1 / 2 doors) — the default.
    #[default]
    LimitPlusPenalty,
    /// `T = penalty` only (1000 / 750 / 500 s), the paper's sentence read literally.
    PenaltyOnly,
}

/// Which cumulative RL score of a behaviour the seeds file stores (`E_ij` of eq 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StoredE {
    /// The score summed over the robot's final run without the cap: the paper's E (§4.2,
    /// which mentions no cap). With the cap at 100 a third of the final E sat at 100 and the
    /// ranking within an antigen came from the sets' fitness alone.
    #[default]
    Uncapped,
    /// The capped score the replacement rule reads (docs/algorithm.md §5.4 item 4).
    Capped,
}

/// The GA's knobs: the paper's constants (§4.2–4.4, §6.1) and the \[PROPOSED\] defaults of
/// docs/algorithm.md §5 for what it leaves open.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaKnobs {
    /// Mutation rate ε (§6.1: 5 %): the probability of complete antibody replacement per
    /// child and antigen, and of mutating each attribute.
    pub mutation_rate: f64,
    /// Smallest relative change of a mutated attribute (§4.3: 20 %).
    pub mutation_min: f64,
    /// Largest relative change of a mutated attribute (§4.3: 50 %).
    pub mutation_max: f64,
    /// ρ of eq 2 in the LTL (§4.2: 1).
    pub rho: f64,
    /// Time each robot is given to reach the finish line, s (§4.2: 1250).
    pub time_limit_s: f64,
    /// Penalties in s for failing robots that passed 0, 1, 2 (or more) doors (§4.2).
    pub door_penalties_s: [f64; 3],
    /// Failure time: limit + penalty (docs/algorithm.md §5.6) or the penalty alone.
    pub failure_time: FailureTime,
    /// Replace a behaviour when its cumulative RL score E falls below this (§4.2: −14).
    pub e_replace_below: f64,
    /// Replace the current antigen's behaviour when the antigen has not changed for this
    /// long, in simulated s (§4.2: 60).
    pub stale_antigen_s: f64,
    /// Upper cap on E (docs/algorithm.md §5.4 item 4: 100); `None` for no cap. It shapes the
    /// replacement rule (a capped behaviour is replaced after 114 points of losses).
    pub e_cap: Option<f64>,
    /// Which E the seeds file stores for eq 4: the uncapped cumulative score of the final
    /// run (the paper's E, default) or the capped one (docs/algorithm.md §5.4 item 4).
    pub stored_e: StoredE,
    /// How the `|Δf|` tolerances of Table 3 are read (docs/algorithm.md §5.6: relative).
    pub tolerance: Tolerance,
    /// Copy the fittest robot of each population unchanged into the next generation
    /// (docs/algorithm.md §5.6: off — the paper mentions no elitism).
    pub elitism: bool,
    /// How many of a single population's fittest are assessed for convergence and saved
    /// (§4.2: 5).
    pub assessed: usize,
    /// Evaluation runs per robot and generation; T and C are their means (the paper: 1).
    /// More runs average out the noise of single runs; the genome is carried from run to
    /// run and E is reset at the start of each.
    pub runs: u32,
}

impl Default for GaKnobs {
    fn default() -> Self {
        GaKnobs {
            mutation_rate: 0.05,
            mutation_min: 0.20,
            mutation_max: 0.50,
            rho: 1.0,
            time_limit_s: 1250.0,
            door_penalties_s: [1000.0, 750.0, 500.0],
            failure_time: FailureTime::LimitPlusPenalty,
            e_replace_below: -14.0,
            stale_antigen_s: 60.0,
            e_cap: Some(100.0),
            stored_e: StoredE::Uncapped,
            tolerance: Tolerance::Relative,
            elitism: false,
            assessed: 5,
            runs: 1,
        }
    }
}

impl GaKnobs {
    /// Check the ranges; the error names the key as `ga.key = value` and the allowed
    /// interval (the `[ga]` section of `epuckd evolve --config`).
    pub fn validate(&self) -> Result<(), GaError> {
        let bad = |field, value: f64, why| {
            Err(GaError::BadParam {
                field,
                value: value.to_string(),
                why,
            })
        };
        if !(0.0..=1.0).contains(&self.mutation_rate) {
            return bad("ga.mutation_rate", self.mutation_rate, "must be in [0, 1]");
        }
        // mutation_max first: a NaN there would otherwise be reported as mutation_min's fault
        if !(0.0..=1.0).contains(&self.mutation_max) {
            return bad("ga.mutation_max", self.mutation_max, "must be in [0, 1]");
        }
        if !(self.mutation_min >= 0.0 && self.mutation_min <= self.mutation_max) {
            return bad(
                "ga.mutation_min",
                self.mutation_min,
                "must be in [0, ga.mutation_max]",
            );
        }
        if !(self.rho.is_finite() && self.rho >= 0.0) {
            return bad("ga.rho", self.rho, "must be finite and in [0, ∞)");
        }
        if !(self.time_limit_s.is_finite() && self.time_limit_s > 0.0) {
            return bad(
                "ga.time_limit_s",
                self.time_limit_s,
                "must be finite and in (0, ∞)",
            );
        }
        const DOORS: [&str; 3] = [
            "ga.door_penalties_s[0]",
            "ga.door_penalties_s[1]",
            "ga.door_penalties_s[2]",
        ];
        for (field, p) in DOORS.into_iter().zip(self.door_penalties_s) {
            if !(p.is_finite() && p >= 0.0) {
                return bad(field, p, "must be finite and in [0, ∞)");
            }
        }
        if !(self.stale_antigen_s.is_finite() && self.stale_antigen_s > 0.0) {
            return bad(
                "ga.stale_antigen_s",
                self.stale_antigen_s,
                "must be finite and in (0, ∞)",
            );
        }
        if !self.e_replace_below.is_finite() {
            return bad("ga.e_replace_below", self.e_replace_below, "must be finite");
        }
        if let Some(cap) = self.e_cap
            && !(cap.is_finite() && cap > self.e_replace_below)
        {
            return bad(
                "ga.e_cap",
                cap,
                "must be finite and in (ga.e_replace_below, ∞)",
            );
        }
        if self.assessed == 0 {
            return bad("ga.assessed", 0.0, "must be in [1, ∞)");
        }
        if self.runs == 0 {
            return bad("ga.runs", 0.0, "must be in [1, ∞)");
        }
        Ok(())
    }
}

/// Derive an independent 64-bit seed from the run seed and a path of indices
/// (e.g. `[stream, generation, population, individual]`), by SplitMix64 mixing. Every random
/// stream of the GA comes from here, never from thread order.
pub fn derive_seed(run_seed: u64, path: &[u64]) -> u64 {
    fn mix(mut z: u64) -> u64 {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    let mut h = mix(run_seed);
    for &x in path {
        h = mix(h ^ mix(x));
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_seeds_differ() {
        let a = derive_seed(42, &[1, 0, 0, 0]);
        assert_eq!(a, derive_seed(42, &[1, 0, 0, 0]));
        let others = [
            derive_seed(43, &[1, 0, 0, 0]),
            derive_seed(42, &[2, 0, 0, 0]),
            derive_seed(42, &[1, 1, 0, 0]),
            derive_seed(42, &[1, 0, 1, 0]),
            derive_seed(42, &[1, 0, 0, 1]),
            derive_seed(42, &[1, 0, 0]),
        ];
        for o in others {
            assert_ne!(a, o);
        }
    }

    #[test]
    fn knobs_defaults_and_validation() {
        let k = GaKnobs::default();
        k.validate().unwrap();
        let k2: GaKnobs = serde_json::from_str("{}").unwrap();
        assert_eq!(k, k2);
        let e = serde_json::from_str::<GaKnobs>(r#"{"mutation_rat": 0.1}"#).unwrap_err();
        assert!(e.to_string().contains("mutation_rat"), "{e}");
        let bad = GaKnobs {
            mutation_rate: 1.5,
            ..GaKnobs::default()
        };
        let e = bad.validate().unwrap_err().to_string();
        assert!(e.contains("mutation_rate = 1.5"), "{e}");
    }

    #[test]
    fn knobs_ranges_name_key_and_interval() {
        let d = GaKnobs::default;
        let cases = [
            (
                GaKnobs {
                    mutation_rate: -0.1,
                    ..d()
                },
                "ga.mutation_rate = -0.1: must be in [0, 1]",
            ),
            (
                GaKnobs {
                    mutation_rate: f64::NAN,
                    ..d()
                },
                "ga.mutation_rate = NaN: must be in [0, 1]",
            ),
            (
                GaKnobs {
                    mutation_min: 0.6,
                    ..d()
                },
                "ga.mutation_min = 0.6: must be in [0, ga.mutation_max]",
            ),
            (
                GaKnobs {
                    mutation_max: f64::NAN,
                    ..d()
                },
                "ga.mutation_max = NaN: must be in [0, 1]",
            ),
            (
                GaKnobs {
                    time_limit_s: 0.0,
                    ..d()
                },
                "ga.time_limit_s = 0: must be finite and in (0, ∞)",
            ),
            (
                GaKnobs {
                    time_limit_s: f64::INFINITY,
                    ..d()
                },
                "ga.time_limit_s = inf: must be finite and in (0, ∞)",
            ),
            (
                GaKnobs {
                    door_penalties_s: [1000.0, -1.0, 500.0],
                    ..d()
                },
                "ga.door_penalties_s[1] = -1: must be finite and in [0, ∞)",
            ),
            (
                GaKnobs {
                    stale_antigen_s: -60.0,
                    ..d()
                },
                "ga.stale_antigen_s = -60: must be finite and in (0, ∞)",
            ),
            (
                GaKnobs {
                    e_cap: Some(-20.0),
                    ..d()
                },
                "ga.e_cap = -20: must be finite and in (ga.e_replace_below, ∞)",
            ),
            (GaKnobs { runs: 0, ..d() }, "ga.runs = 0: must be in [1, ∞)"),
        ];
        for (k, want) in cases {
            let e = k.validate().unwrap_err().to_string();
            assert!(e.ends_with(want), "{e}");
        }
    }
}
