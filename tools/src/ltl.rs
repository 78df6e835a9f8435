//! The LTL side of the reproduction: GA runs for Tables 6 and 7 (§6.1–6.3), and the GA run
//! that evolves the seeds of the STL comparison (§6.4: World 1, five autonomous populations
//! of ten, the reduced limits and the simplified stopping criterion).
//!
//! The GA is the library's ([`epuckd::ga`]); a thin [`Problem`] wrapper adds up the
//! simulated seconds of every evaluation run, which gives τ as simulated time (Webots ran the
//! evaluations one after another, so its τ is wall time ≈ simulated time / real-time factor).

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use anyhow::{Context, bail};
use epuck_sim::World;
use epuckd::antibody::LimitsKind;
use epuckd::antigen::AntigenScheme;
use epuckd::config::Config;
use epuckd::ga::evaluation::{EvalConfig, LtlProblem};
use epuckd::ga::ltl::Robot;
use epuckd::ga::seeding::{self, evolve_until_target};
use epuckd::ga::{Ga, GaKnobs, GaParams, GaResult, Problem, RunOutcome, StoppingRule};
use indicatif::{ProgressBar, ProgressStyle};
use rand_chacha::ChaCha8Rng;

use crate::inputs::{RunConfig, SeedsSource};
use crate::plan::{Experiment, TrialSpec, seeds_ga_seed, seeds_key};
use crate::record::dataset::seeds_file_name;
use crate::record::{HistoryRow, LtlRow, RERUNS};

/// An [`LtlProblem`] that also sums the simulated time of every evaluation (in integer
/// nanoseconds, so the sum does not depend on the order the threads finish in).
pub struct TimedProblem {
    inner: LtlProblem,
    sim_ns: AtomicU64,
}

impl TimedProblem {
    /// Wrap a problem.
    pub fn new(inner: LtlProblem) -> TimedProblem {
        TimedProblem {
            inner,
            sim_ns: AtomicU64::new(0),
        }
    }

    /// Simulated seconds of all evaluations so far.
    pub fn sim_seconds(&self) -> f64 {
        self.sim_ns.load(Ordering::Relaxed) as f64 * 1e-9
    }

    /// The wrapped problem.
    pub fn inner(&self) -> &LtlProblem {
        &self.inner
    }
}

impl Problem for TimedProblem {
    type Genome = Robot;

    fn describe(&self) -> serde_json::Value {
        self.inner.describe()
    }

    fn initial(&self, rng: &mut ChaCha8Rng) -> Robot {
        self.inner.initial(rng)
    }

    fn evaluate(&self, genome: &Robot, rng: ChaCha8Rng) -> Result<(Robot, RunOutcome), String> {
        let r = self.inner.evaluate(genome, rng)?;
        self.sim_ns
            .fetch_add((r.1.time_s * 1e9).round() as u64, Ordering::Relaxed);
        Ok(r)
    }

    fn breed(&self, first: &Robot, second: &Robot, rng: &mut ChaCha8Rng) -> Robot {
        self.inner.breed(first, second, rng)
    }

    fn type_and_speed(&self, genome: &Robot) -> Vec<(Option<u8>, Option<u16>)> {
        self.inner.type_and_speed(genome)
    }
}

/// One GA run and its simulated and wall time.
pub struct GaRun {
    /// The GA's result.
    pub result: GaResult<Robot>,
    /// τ as simulated time (s).
    pub tau_sim_s: f64,
    /// τ as wall time (s).
    pub tau_wall_s: f64,
}

/// The GA's evaluation settings from the experiments' configuration: its perception, RL
/// (the LTL column of Table 4), antibody semantics and simulator, so a `--config` such as
/// config/paper-literal.toml reaches the evolved seeds and the LTL experiments too. The
/// defaults are the GA's own (`EvalConfig::default()`).
pub fn eval_config(config: &Config) -> EvalConfig {
    let mut eval = EvalConfig {
        sim: config.sim,
        ..EvalConfig::default()
    };
    eval.ltl.perception = config.perception.clone();
    eval.ltl.rl = config.rl.clone();
    eval.ltl.antibody = config.antibody.clone();
    eval
}

/// Run one GA to the end.
pub fn run_ga(
    world: &str,
    eval: EvalConfig,
    limits: LimitsKind,
    params: GaParams,
) -> anyhow::Result<(GaRun, TimedProblem)> {
    let w = World::builtin(world).with_context(|| format!("world {world}"))?;
    let problem = TimedProblem::new(LtlProblem::new(
        world,
        w,
        eval,
        limits,
        params.knobs.clone(),
    ));
    let start = Instant::now();
    let result = {
        let ga = Ga::new(&problem, params).map_err(|e| anyhow::anyhow!("{e}"))?;
        ga.run(ga.start(), |_, _| Ok(()))
            .map_err(|e| anyhow::anyhow!("{world}: {e}"))?
    };
    let tau_wall_s = start.elapsed().as_secs_f64();
    let tau_sim_s = problem.sim_seconds();
    Ok((
        GaRun {
            result,
            tau_sim_s,
            tau_wall_s,
        },
        problem,
    ))
}

/// ᴸq of the chosen robots re-evaluated `RERUNS` times each with seeds derived from `seed`:
/// the mean T (with the failure penalty) and C over all re-runs, then `(T + 8C)/2`.
pub fn rerun_quality(
    problem: &LtlProblem,
    result: &GaResult<Robot>,
    seed: u64,
) -> anyhow::Result<f64> {
    use rand::SeedableRng;
    let knobs = &result.params.knobs;
    let (mut t, mut c, mut n) = (0.0, 0.0, 0.0);
    for (i, e) in result.chosen.iter().enumerate() {
        for r in 0..RERUNS {
            let rng = ChaCha8Rng::seed_from_u64(epuckd::ga::derive_seed(
                seed,
                &[0x2E2E, i as u64, u64::from(r)],
            ));
            let (_, out) = problem
                .evaluate(&e.genome, rng)
                .map_err(|why| anyhow::anyhow!("re-run of chosen robot {i}: {why}"))?;
            t += out.task_time(knobs);
            c += f64::from(out.collisions);
            n += 1.0;
        }
    }
    Ok(epuckd::ga::fitness::solution_quality(t / n, c / n))
}

/// GA runs tried for each seeds file before giving up (§6.4: the GA is re-run until its final
/// generation meets ᴸT < 500 and ᴸC < 25).
pub const SEEDS_ATTEMPTS: u32 = 10;

/// Evolve the seeds of the seeded STL systems (§6.4): World 1, 5 × 10, reduced limits,
/// simplified stopping criterion, re-run with the next derived seed until the target is met
/// (up to `attempts` runs; an error naming every attempt otherwise); `scheme` 8 or 9 antigens
/// (§6.6). The first GA seed is derived from (base seed, experiment, file), so every shard
/// evolves the same seeds. The file is saved as `<out>/seeds-<key>.json`
/// ([`crate::plan::seeds_key`]: `stl`, `stl-2`, …).
pub fn evolve_stl_seeds(
    config: &Config,
    base_seed: u64,
    e: Experiment,
    file_index: u8,
    scheme: AntigenScheme,
    out: &Path,
    attempts: u32,
) -> anyhow::Result<SeedsSource> {
    let mut eval = eval_config(config);
    eval.ltl.perception.antigens = scheme;
    let base = seeds_ga_seed(base_seed, e, file_index);
    let params = GaParams {
        populations: 5,
        size: 10,
        seed: base,
        rule: StoppingRule::Stl,
        knobs: GaKnobs::default(),
        max_generations: None,
    };
    let world = World::builtin("world1").context("world world1")?;
    let problem = LtlProblem::new("world1", world, eval, LimitsKind::Stl, params.knobs.clone());
    let evolved = evolve_until_target(
        base,
        attempts,
        Vec::new(),
        |_, seed| {
            let ga = Ga::new(
                &problem,
                GaParams {
                    seed,
                    ..params.clone()
                },
            )?;
            ga.run(ga.start(), |_, _| Ok(()))
        },
        |_| Ok(()),
    )
    .map_err(|err| {
        anyhow::anyhow!(
            "{} seeds (GA world1 5x10 --limits stl): {err}",
            seeds_key(e, file_index)
        )
    })?;
    // (No wall time in the origin: it goes into meta.json, which shards must agree on.)
    let n = evolved.attempts.len();
    let file = seeding::seeds_file(&evolved.result, &problem, evolved.attempts);
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let path = out.join(seeds_file_name(&seeds_key(e, file_index)));
    file.save(&path).map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(SeedsSource {
        origin: format!(
            "evolved by `experiments run` (GA world1 5x10 --limits stl, {n} attempt(s), the last {} generations), saved as {}",
            file.generations,
            path.file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        ),
        file,
    })
}

/// Run the LTL trials among `specs` (one GA run each, one after another so that each run's
/// wall time τ is measured with the whole machine; the GA parallelises its evaluations).
pub fn run_ltl_trials(
    cfg: &RunConfig,
    specs: &[TrialSpec],
) -> anyhow::Result<(Vec<LtlRow>, Vec<HistoryRow>)> {
    let ltl: Vec<&TrialSpec> = specs
        .iter()
        .filter(|t| matches!(t, TrialSpec::Ltl { .. }))
        .collect();
    let pb = if cfg.progress {
        let pb = ProgressBar::new(ltl.len() as u64);
        pb.set_style(
            ProgressStyle::with_template(
                "{prefix:>5} [{elapsed_precise}] {wide_bar} {pos}/{len} eta {eta} {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        pb.set_prefix("ltl");
        pb
    } else {
        ProgressBar::hidden()
    };
    let mut rows = Vec::new();
    let mut history = Vec::new();
    for spec in ltl {
        let TrialSpec::Ltl {
            world,
            scheme,
            repeat,
        } = *spec
        else {
            bail!("not an LTL trial");
        };
        pb.set_message(format!("{world} {} #{repeat}", scheme.label()));
        let seed = spec.seed(cfg.params.base_seed);
        let params = GaParams {
            populations: scheme.populations,
            size: scheme.size,
            seed,
            rule: if world == "world2" {
                StoppingRule::World2
            } else {
                StoppingRule::World1
            },
            knobs: GaKnobs::default(),
            max_generations: None,
        };
        let eval = eval_config(&cfg.config);
        let (run, problem) = run_ga(world, eval, LimitsKind::Table2, params)?;
        let lq_rerun = rerun_quality(problem.inner(), &run.result, seed)?;
        let last = run
            .result
            .history
            .last()
            .with_context(|| format!("{world} {}: the GA ran no generation", scheme.label()))?;
        rows.push(LtlRow {
            world,
            scheme,
            repeat,
            seed,
            generations: run.result.generations,
            converged: run.result.reason.is_some(),
            tau_sim_s: run.tau_sim_s,
            tau_wall_s: run.tau_wall_s,
            lq: last.quality,
            z_u: last.z_u,
            z_s: last.z_s,
            stop_reason: seeding::stop_reason_name(run.result.reason),
            lq_rerun,
        });
        for h in &run.result.history {
            history.push(HistoryRow {
                world,
                scheme,
                repeat,
                generation: h.generation,
                best_f: h.best.f,
                mean_f: h.mean_f,
                z_u: h.z_u,
                z_s: h.z_s,
            });
        }
        pb.inc(1);
    }
    pb.finish();
    Ok((rows, history))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The default configuration gives the GA's default evaluation: the checked-in seeds
    /// and LTL rows do not move.
    #[test]
    fn default_config_is_the_gas_default_evaluation() {
        assert_eq!(eval_config(&Config::default()), EvalConfig::default());
    }
}
