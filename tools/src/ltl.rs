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
use epuckd::ga::{Ga, GaKnobs, GaParams, GaResult, Problem, RunOutcome, StoppingRule};
use epuckd::seeds::{FORMAT, SeedAntibody, SeedSet, SeedsFile};
use indicatif::{ProgressBar, ProgressStyle};
use rand_chacha::ChaCha8Rng;

use crate::plan::{Experiment, TrialSpec, seeds_ga_seed};
use crate::record::{HistoryRow, LtlRow};
use crate::run::{RunConfig, SeedsSource};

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

/// The seeds file of a finished GA run (the core's `epuckd-seeds/1` schema; the same content
/// as `epuckd evolve` writes).
pub fn seeds_file(
    result: &GaResult<Robot>,
    problem: &LtlProblem,
    scheme: AntigenScheme,
) -> SeedsFile {
    let sets = result
        .chosen
        .iter()
        .map(|e| SeedSet {
            t: e.task_time,
            c: e.outcome.collisions,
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
                            e: b.e,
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
            "ga": result.params.knobs,
            "eval": problem.config(),
            "assessed": last.map(|r| serde_json::json!({
                "T": r.assessed.t, "C": r.assessed.c, "f": r.assessed.f,
                "Lq": r.quality, "Z_U": r.z_u, "Z_S": r.z_s,
            })),
        }),
        sets,
    }
}

/// Evolve the seeds of the seeded STL systems (§6.4): World 1, 5 × 10, reduced limits,
/// simplified stopping criterion; `scheme` 8 or 9 antigens (§6.6). The GA seed is derived
/// from (base seed, experiment), so every shard evolves the same seeds. The file is saved as
/// `<out>/seeds-<experiment>.json`.
pub fn evolve_stl_seeds(
    config: &Config,
    base_seed: u64,
    e: Experiment,
    scheme: AntigenScheme,
    out: &Path,
) -> anyhow::Result<SeedsSource> {
    let mut eval = EvalConfig {
        sim: config.sim,
        ..EvalConfig::default()
    };
    eval.ltl.perception.antigens = scheme;
    let seed = seeds_ga_seed(base_seed, e);
    let params = GaParams {
        populations: 5,
        size: 10,
        seed,
        rule: StoppingRule::Stl,
        knobs: GaKnobs::default(),
        max_generations: None,
    };
    let (run, problem) = run_ga("world1", eval, LimitsKind::Stl, params)?;
    let file = seeds_file(&run.result, problem.inner(), scheme);
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let path = out.join(crate::run::seeds_file_name(e.name()));
    file.save(&path).map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(SeedsSource {
        file,
        origin: format!(
            "evolved by `experiments run` (GA world1 5x10 --limits stl, {} generations, {:.1} s wall), saved as {}",
            run.result.generations,
            run.tau_wall_s,
            path.file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        ),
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
        let eval = EvalConfig {
            sim: cfg.config.sim,
            ..EvalConfig::default()
        };
        let (run, _) = run_ga(world, eval, LimitsKind::Table2, params)?;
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
