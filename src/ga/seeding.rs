//! From a finished GA run to the seeds file of the AIS (§4.2, §5.1, §6.4), in one place for
//! `epuckd evolve` and the experiments.
//!
//! * [`seeds_file`] assembles the `epuckd-seeds/1` file: the assessed robots of the final
//!   generation (the five fittest, or the fittest of each population) with their ᴸT, ᴸC and
//!   each behaviour's final E, plus the GA's provenance;
//! * [`evolve_until_target`] re-runs the GA with the next derived seed until its final
//!   generation meets the target (§6.4: "the GA is run again … `g > 0 AND ᴸT < 500 AND
//!   ᴸC < 25 OR g > 30`" — a run that stops at `g > 30` has not met it), up to a number of
//!   attempts, and records every attempt.

use super::engine::GaResult;
use super::error::GaError;
use super::evaluation::LtlProblem;
use super::knobs::{StoredE, derive_seed};
use super::ltl::Robot;
use super::stopping::{StopReason, StoppingRule};
use crate::seeds::{FORMAT, GaAttempt, SeedAntibody, SeedSet, SeedsFile};

/// Stream id of the attempt seeds in [`derive_seed`] (distinct from the engine's streams).
const STREAM_ATTEMPT: u64 = 0xA77E;

/// The §6.4 target: the assessed mean ᴸT below this (s)…
pub const STL_TARGET_T: f64 = 500.0;
/// …and the assessed mean ᴸC below this.
pub const STL_TARGET_C: f64 = 25.0;

/// The RNG seed of attempt `k` (0-based) of a run seeded with `base`: `base` itself for the
/// first attempt (so a run that meets the target at once is the plain `--seed` run), then
/// seeds derived from (`base`, attempt).
pub fn attempt_seed(base: u64, k: u32) -> u64 {
    if k == 0 {
        base
    } else {
        derive_seed(base, &[STREAM_ATTEMPT, u64::from(k)])
    }
}

/// The snake_case name of a stop reason (`max_generations` for a run a generation cap ended).
pub fn stop_reason_name(reason: Option<StopReason>) -> String {
    match reason {
        None => "max_generations".into(),
        Some(r) => serde_json::to_value(r)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_else(|| format!("{r:?}")),
    }
}

/// Whether a finished run met the target of its rule: for the §6.4 rule, its final
/// generation's assessed ᴸT < 500 and ᴸC < 25 (stopping at `g > 30` does not count); for the
/// Table 3 rules, any criterion but the generation limit.
pub fn met_target(result: &GaResult<Robot>) -> bool {
    match result.params.rule {
        StoppingRule::Stl => result.reason == Some(StopReason::StlTarget),
        StoppingRule::World1 | StoppingRule::World2 => matches!(
            result.reason,
            Some(StopReason::Converged | StopReason::GoodEnough | StopReason::Stalled)
        ),
    }
}

/// The record of one finished run.
pub fn attempt_of(result: &GaResult<Robot>) -> GaAttempt {
    let last = result.history.last();
    GaAttempt {
        seed: result.params.seed,
        generations: result.generations,
        stop_reason: stop_reason_name(result.reason),
        t: last.map_or(f64::NAN, |r| r.assessed.t),
        c: last.map_or(f64::NAN, |r| r.assessed.c),
        met: met_target(result),
    }
}

/// The seeds file of a finished run (`epuckd-seeds/1`): the assessed robots of the final
/// generation, each with its mean ᴸT, ᴸC (rounded) and every behaviour's E at the end of its
/// final run; `attempts` is every run made for this file, this one last.
pub fn seeds_file(
    result: &GaResult<Robot>,
    problem: &LtlProblem,
    attempts: Vec<GaAttempt>,
) -> SeedsFile {
    let scheme = problem.config().ltl.perception.antigens;
    let sets = result
        .chosen
        .iter()
        .map(|e| SeedSet {
            t: e.task_time,
            c: e.collisions.round().max(0.0) as u32,
            antibodies: (0..scheme.count())
                .map(|j| {
                    e.genome
                        .behaviours
                        .get(j)
                        .copied()
                        .flatten()
                        .map(|b| SeedAntibody {
                            antigen: j as u8,
                            antibody: b.antibody,
                            e: match result.params.knobs.stored_e {
                                StoredE::Uncapped => b.e_uncapped,
                                StoredE::Capped => b.e,
                            },
                        })
                })
                .collect(),
        })
        .collect();
    let last = result.history.last();
    SeedsFile {
        format: FORMAT.to_string(),
        antigens: scheme,
        world: problem.world_name().to_string(),
        limits: problem.limits_kind(),
        rng_seed: result.params.seed,
        generations: result.generations,
        knobs: serde_json::json!({
            "populations": result.params.populations,
            "size": result.params.size,
            "rule": result.params.rule,
            "stop_reason": result.reason,
            "max_generations": result.params.max_generations,
            "ga": result.params.knobs,
            "eval": problem.config(),
            "assessed": last.map(|r| serde_json::json!({
                "T": r.assessed.t, "C": r.assessed.c, "f": r.assessed.f,
                "Lq": r.quality, "Z_U": r.z_u, "Z_S": r.z_s,
            })),
        }),
        attempts,
        sets,
    }
}

/// What [`evolve_until_target`] gives back.
#[derive(Debug, Clone)]
pub struct Evolved {
    /// The run that met the target (the last attempt).
    pub result: GaResult<Robot>,
    /// Every attempt, in order; the last one is `result`'s.
    pub attempts: Vec<GaAttempt>,
}

/// Run `run(k, seed)` for attempts `k = done.len(), …` with [`attempt_seed`]`(base, k)`
/// until a run meets its target ([`met_target`]) or `max_attempts` runs have been made
/// (counting the `done` ones, e.g. from a resumed session). `after_failure` sees the
/// attempts so far after every run that missed (to persist them).
pub fn evolve_until_target<F, O>(
    base: u64,
    max_attempts: u32,
    mut done: Vec<GaAttempt>,
    mut run: F,
    mut after_failure: O,
) -> Result<Evolved, GaError>
where
    F: FnMut(u32, u64) -> Result<GaResult<Robot>, GaError>,
    O: FnMut(&[GaAttempt]) -> Result<(), GaError>,
{
    if max_attempts == 0 {
        return Err(GaError::BadParam {
            field: "attempts",
            value: "0".into(),
            why: "must be ≥ 1",
        });
    }
    let mut k = u32::try_from(done.len()).unwrap_or(u32::MAX);
    while k < max_attempts {
        let result = run(k, attempt_seed(base, k))?;
        let a = attempt_of(&result);
        let met = a.met;
        done.push(a);
        if met {
            return Ok(Evolved {
                result,
                attempts: done,
            });
        }
        after_failure(&done)?;
        k += 1;
    }
    Err(GaError::TargetNotMet {
        attempts: done.len(),
        summary: done
            .iter()
            .map(|a| {
                format!(
                    "seed {} ({} generations, {}, T={:.0} C={:.1})",
                    a.seed, a.generations, a.stop_reason, a.t, a.c
                )
            })
            .collect::<Vec<_>>()
            .join("; "),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attempt_seeds_start_at_the_base_and_differ() {
        assert_eq!(attempt_seed(42, 0), 42);
        let s: Vec<u64> = (0..5).map(|k| attempt_seed(42, k)).collect();
        for i in 0..5 {
            for j in 0..i {
                assert_ne!(s[i], s[j]);
            }
        }
        assert_eq!(attempt_seed(42, 3), attempt_seed(42, 3));
    }

    #[test]
    fn stop_reason_names_are_snake_case() {
        assert_eq!(stop_reason_name(Some(StopReason::StlTarget)), "stl_target");
        assert_eq!(
            stop_reason_name(Some(StopReason::GenerationLimit)),
            "generation_limit"
        );
        assert_eq!(stop_reason_name(None), "max_generations");
    }
}
